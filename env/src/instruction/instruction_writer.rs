//! [`InstructionWriter`]: route facts -> an instruction with its ground-truth subtask decomposition.
//!
//! Each subtask is one sentence (R2R style) or two (RxR style) and is an exact substring of the
//! instruction; its checklist names the 2-3 turns, rooms or landmarks that complete it, and it covers
//! a contiguous run of legs, hence of reference waypoints. Wording is drawn from several templates
//! and synonyms per part with the caller's seeded RNG, so instructions vary but are reproducible.

use rand::seq::IndexedRandom;
use rand::Rng;
use rand_pcg::Pcg64Mcg;

use super::route_facts::{Landmark, Leg, RouteFacts, Side, StairDirection, StairPlace, Turn};
use crate::episode::InstructionStyle;
use crate::error::{EnvError, Result};

/// One subtask as written: byte range in the instruction (ASCII text, so bytes = chars), checklist,
/// and the legs it covers.
#[derive(Clone, Debug, PartialEq)]
pub struct WrittenSubtask {
    /// Start offset in the instruction text.
    pub char_start: usize,
    /// End offset (exclusive).
    pub char_end: usize,
    /// 2-3 landmarks, rooms or turns that complete it.
    pub checklist: Vec<String>,
    /// First leg covered (index into [`RouteFacts::legs`]).
    pub leg_start: usize,
    /// Last leg covered (inclusive).
    pub leg_end: usize,
}

/// A written instruction.
#[derive(Clone, Debug, PartialEq)]
pub struct WrittenInstruction {
    /// The text.
    pub text: String,
    /// Subtasks in order.
    pub subtasks: Vec<WrittenSubtask>,
}

impl WrittenInstruction {
    /// Number of words.
    pub fn word_count(&self) -> usize {
        self.text.split_whitespace().count()
    }
}

/// Writes instructions in the R2R (~20-40 words) or RxR (≥ 2x longer, more landmarks and spatial
/// relations) style.
#[derive(Clone, Debug)]
pub struct InstructionWriter {
    /// Which style to write.
    pub style: InstructionStyle,
    /// R2R word budget (inclusive range).
    pub r2r_words: (usize, usize),
}

impl InstructionWriter {
    /// A writer for a style with the default R2R budget of 20-40 words.
    pub fn new(style: InstructionStyle) -> Self {
        InstructionWriter {
            style,
            r2r_words: (20, 40),
        }
    }

    /// Write an instruction for the route. Errors when the route has no legs.
    pub fn write(&self, facts: &RouteFacts, rng: &mut Pcg64Mcg) -> Result<WrittenInstruction> {
        if facts.legs.is_empty() {
            return Err(EnvError::Invalid("route facts have no legs".into()));
        }
        let groups = group_legs(&facts.legs, 5);
        let few_groups = group_legs(&facts.legs, 3);
        match self.style {
            InstructionStyle::Rxr => Ok(self.compose(facts, &groups, Detail::Rich, rng)),
            InstructionStyle::R2r => {
                // Try the normal detail level first; trim or enrich to land in the word budget.
                let (lo, hi) = self.r2r_words;
                let mut best: Option<WrittenInstruction> = None;
                for detail in [
                    Detail::Normal,
                    Detail::Terse,
                    Detail::Normal,
                    Detail::Full,
                    Detail::Full,
                ] {
                    let g = if detail == Detail::Terse { &few_groups } else { &groups };
                    let w = self.compose(facts, g, detail, rng);
                    let n = w.word_count();
                    if n >= lo && n <= hi {
                        return Ok(w);
                    }
                    let dist = |n: usize| if n < lo { lo - n } else { n.saturating_sub(hi) };
                    if best.as_ref().is_none_or(|b| dist(n) < dist(b.word_count())) {
                        best = Some(w);
                    }
                }
                Ok(best.expect("at least one attempt"))
            }
        }
    }

    fn compose(
        &self,
        facts: &RouteFacts,
        groups: &[(usize, usize)],
        detail: Detail,
        rng: &mut Pcg64Mcg,
    ) -> WrittenInstruction {
        let mut text = String::new();
        let mut subtasks = Vec::new();
        for (gi, &(a, b)) in groups.iter().enumerate() {
            let last = gi + 1 == groups.len();
            let mut clauses: Vec<String> = Vec::new();
            let mut checklist: Vec<String> = Vec::new();
            for (li, leg) in facts.legs[a..=b].iter().enumerate() {
                let first_leg_of_route = a + li == 0;
                leg_clauses(leg, first_leg_of_route, detail, rng, &mut clauses, &mut checklist);
            }
            let mut sentences = vec![join_clauses(&clauses, rng)];
            if last {
                let (stop, item) = stop_sentence(facts, detail, rng);
                checklist.push(item);
                sentences.push(stop);
            }
            if detail == Detail::Rich {
                if let Some(extra) = rich_observation(&facts.legs[a..=b], rng) {
                    sentences.insert(1, extra);
                }
            }
            dedup_keep_order(&mut checklist);
            // A plain straight stretch still needs two checkable items: its direction and length.
            if checklist.len() < 2 {
                checklist.push("go straight".into());
            }
            if checklist.len() < 2 {
                let len: f32 = facts.legs[a..=b].iter().map(|l| l.length_m).sum();
                checklist.push(format!(
                    "walk about {} meters",
                    number_word(len.round().max(1.0) as u32)
                ));
            }
            checklist.truncate(3);
            let sub_text = sentences.iter().map(|s| sentence_case(s)).collect::<Vec<_>>().join(" ");
            if !text.is_empty() {
                text.push(' ');
            }
            let start = text.len();
            text.push_str(&sub_text);
            subtasks.push(WrittenSubtask {
                char_start: start,
                char_end: text.len(),
                checklist,
                leg_start: a,
                leg_end: b,
            });
        }
        WrittenInstruction { text, subtasks }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Detail {
    /// Turns and rooms only, at most one landmark per subtask.
    Terse,
    /// One landmark per leg.
    Normal,
    /// Up to two landmarks per leg.
    Full,
    /// RxR: up to three landmarks per leg with sides, distances, and an observation sentence.
    Rich,
}

/// Group legs into at most `max_groups` subtasks: a turn, a room change or a flight of stairs
/// starts a new subtask, straight legs within one room join the previous one; then the
/// shortest neighbours merge.
fn group_legs(legs: &[Leg], max_groups: usize) -> Vec<(usize, usize)> {
    let mut groups: Vec<(usize, usize)> = Vec::new();
    for (i, leg) in legs.iter().enumerate() {
        let starts_new =
            i == 0 || leg.turn != Turn::Straight || legs[i - 1].enters_room.is_some() || leg.stairs.is_some();
        match groups.last_mut() {
            Some(g) if !starts_new => g.1 = i,
            _ => groups.push((i, i)),
        }
    }
    while groups.len() > max_groups {
        // merge the adjacent pair covering the fewest legs
        let k = (0..groups.len() - 1)
            .min_by_key(|&k| groups[k + 1].1 - groups[k].0)
            .expect("at least two groups");
        groups[k].1 = groups[k + 1].1;
        groups.remove(k + 1);
    }
    groups
}

fn pick<'a>(rng: &mut Pcg64Mcg, options: &[&'a str]) -> &'a str {
    options.choose(rng).copied().unwrap_or("")
}

/// Like [`pick`], but the terse level picks only among the wordings with the fewest words.
fn pick_d<'a>(rng: &mut Pcg64Mcg, detail: Detail, options: &[&'a str]) -> &'a str {
    if detail == Detail::Terse {
        let words = |o: &&str| o.split_whitespace().count();
        let fewest = options.iter().map(words).min().unwrap_or(0);
        let short: Vec<&'a str> = options.iter().filter(|o| words(o) == fewest).copied().collect();
        pick(rng, &short)
    } else {
        pick(rng, options)
    }
}

fn article(noun: &str) -> String {
    format!("the {noun}")
}

fn side_word(side: Side) -> &'static str {
    match side {
        Side::Left => "left",
        Side::Right => "right",
        Side::Ahead => "front",
    }
}

fn turn_phrase(turn: Turn, detail: Detail, rng: &mut Pcg64Mcg) -> Option<String> {
    let pick = |rng: &mut Pcg64Mcg, o: &[&'static str]| pick_d(rng, detail, o);
    let s = match turn {
        Turn::Straight => return None,
        Turn::Left => pick(
            rng,
            &[
                "turn left",
                "make a left",
                "take a left",
                "go left",
                "turn to your left",
            ],
        ),
        Turn::Right => pick(
            rng,
            &[
                "turn right",
                "make a right",
                "take a right",
                "go right",
                "turn to your right",
            ],
        ),
        Turn::SlightLeft => pick(
            rng,
            &["bear left", "veer slightly left", "curve left", "go slightly left"],
        ),
        Turn::SlightRight => pick(
            rng,
            &["bear right", "veer slightly right", "curve right", "go slightly right"],
        ),
        Turn::Around => pick(rng, &["turn around", "turn all the way around", "make a u-turn"]),
    };
    Some(s.to_string())
}

fn number_word(n: u32) -> String {
    const W: [&str; 11] = [
        "zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
    ];
    W.get(n as usize)
        .map(|s| s.to_string())
        .unwrap_or_else(|| n.to_string())
}

fn leg_clauses(
    leg: &Leg,
    first_leg_of_route: bool,
    detail: Detail,
    rng: &mut Pcg64Mcg,
    clauses: &mut Vec<String>,
    checklist: &mut Vec<String>,
) {
    // Leaving the start room is the most natural first instruction when the route does so.
    if first_leg_of_route && leg.enters_room.is_some() {
        if let Some(room) = &leg.from_room {
            let verb = pick_d(
                rng,
                detail,
                &["exit", "leave", "walk out of", "go out of", "head out of"],
            );
            clauses.push(format!("{verb} {}", article(room)));
            checklist.push(format!("exit {}", article(room)));
        }
    }
    if let Some(t) = turn_phrase(leg.turn, detail, rng) {
        let item = leg.turn.checklist_phrase().unwrap_or("turn").to_string();
        // after a flight the turn is placed: "at the top of the stairs turn left"
        match leg.after_stairs.map(|p| stair_place_phrase(p, detail, rng)) {
            Some((place, short)) => {
                checklist.push(format!("{item} {short}"));
                clauses.push(format!("{place} {t}"));
            }
            None => {
                checklist.push(item);
                clauses.push(t);
            }
        }
    }
    if let Some(dir) = leg.stairs {
        let (clause, item) = stairs_clause(dir, detail, rng);
        clauses.push(clause);
        checklist.push(item);
        if let Some(room) = &leg.enters_room {
            let verb = pick_d(rng, detail, &["enter", "go into", "walk into", "step into"]);
            clauses.push(format!("{verb} {}", article(room)));
            checklist.push(format!("enter {}", article(room)));
        }
        return;
    }
    let max_landmarks = match detail {
        Detail::Terse => 0,
        Detail::Normal => 1,
        Detail::Full => 2,
        Detail::Rich => 3,
    };
    let lms: Vec<&Landmark> = leg.landmarks.iter().take(max_landmarks).collect();
    if !lms.is_empty() {
        clauses.push(motion_with_landmarks(&lms, detail, leg.length_m, rng));
        for lm in &lms {
            checklist.push(lm.category.clone());
        }
    } else if (leg.turn == Turn::Straight && detail != Detail::Terse) || detail == Detail::Rich {
        let s = match detail {
            Detail::Rich => format!(
                "{} about {} meters",
                pick(rng, &["walk forward", "keep walking", "continue straight", "go ahead"]),
                number_word(leg.length_m.round().max(1.0) as u32)
            ),
            _ => pick(rng, &["go straight", "walk forward", "continue ahead", "keep going"]).to_string(),
        };
        clauses.push(s);
    }
    if let Some(room) = &leg.enters_room {
        let verb = pick_d(
            rng,
            detail,
            &["enter", "go into", "walk into", "step into", "head into"],
        );
        let mut c = format!("{verb} {}", article(room));
        if detail == Detail::Rich {
            c.push_str(pick(rng, &["", " ahead", " in front of you"]));
        }
        clauses.push(c);
        checklist.push(format!("enter {}", article(room)));
    }
}

/// Where a turn after a flight happens: (the clause's opening, the checklist's suffix).
fn stair_place_phrase(place: StairPlace, detail: Detail, rng: &mut Pcg64Mcg) -> (&'static str, &'static str) {
    match place {
        StairPlace::Top => (
            pick_d(
                rng,
                detail,
                &[
                    "at the top of the stairs",
                    "at the top of the stairs,",
                    "once you reach the top of the stairs,",
                ],
            ),
            "at the top of the stairs",
        ),
        StairPlace::Bottom => (
            pick_d(
                rng,
                detail,
                &[
                    "at the bottom of the stairs",
                    "at the bottom of the stairs,",
                    "once you reach the bottom of the stairs,",
                ],
            ),
            "at the bottom of the stairs",
        ),
        StairPlace::Landing => (
            pick_d(
                rng,
                detail,
                &["at the landing", "on the landing", "at the landing of the stairs,"],
            ),
            "at the landing",
        ),
    }
}

/// The clause of a leg that walks a flight and its checklist item ("go up the stairs").
fn stairs_clause(dir: StairDirection, detail: Detail, rng: &mut Pcg64Mcg) -> (String, String) {
    let (verbs, item): (&[&str], &str) = match dir {
        StairDirection::Up => (
            &[
                "go up the stairs",
                "walk up the stairs",
                "climb the stairs",
                "head up the stairs",
            ],
            "go up the stairs",
        ),
        StairDirection::Down => (
            &[
                "go down the stairs",
                "walk down the stairs",
                "head down the stairs",
                "take the stairs down",
            ],
            "go down the stairs",
        ),
    };
    let mut c = pick_d(rng, detail, verbs).to_string();
    if detail == Detail::Rich {
        let to = match dir {
            StairDirection::Up => pick(rng, &["", " to the next floor", " all the way up"]),
            StairDirection::Down => pick(rng, &["", " to the floor below", " all the way down"]),
        };
        c.push_str(to);
    }
    (c, item.to_string())
}

fn motion_with_landmarks(lms: &[&Landmark], detail: Detail, length_m: f32, rng: &mut Pcg64Mcg) -> String {
    let first = lms[0];
    let verb = pick(rng, &["walk past", "go past", "pass", "move past", "continue past"]);
    let mut s = if first.side == Side::Ahead {
        format!(
            "{} {}",
            pick(rng, &["walk toward", "head toward", "go toward", "move toward"]),
            article(&first.category)
        )
    } else if detail == Detail::Rich || detail == Detail::Full {
        format!("{verb} {} on your {}", article(&first.category), side_word(first.side))
    } else {
        format!("{verb} {}", article(&first.category))
    };
    for lm in &lms[1..] {
        let rel = match lm.side {
            Side::Ahead => format!("toward {}", article(&lm.category)),
            side => {
                if detail == Detail::Rich {
                    format!("with {} to your {}", article(&lm.category), side_word(side))
                } else {
                    format!("and {}", article(&lm.category))
                }
            }
        };
        s.push(' ');
        s.push_str(&rel);
    }
    if detail == Detail::Rich && length_m >= 1.5 {
        s.push_str(&format!(" for about {} meters", number_word(length_m.round() as u32)));
    }
    s
}

fn rich_observation(legs: &[Leg], rng: &mut Pcg64Mcg) -> Option<String> {
    let lm = legs
        .iter()
        .flat_map(|l| l.landmarks.iter())
        .nth(rng.random_range(0..2usize))?;
    let s = match lm.side {
        Side::Left => format!(
            "{} {} on your left",
            pick(rng, &["you will see", "you should notice", "there will be"]),
            article(&lm.category)
        ),
        Side::Right => format!(
            "{} {} on your right",
            pick(rng, &["you will see", "you should notice", "there will be"]),
            article(&lm.category)
        ),
        Side::Ahead => format!(
            "{} {} ahead of you",
            pick(rng, &["you will see", "you should be facing", "look for"]),
            article(&lm.category)
        ),
    };
    Some(format!("{s}."))
}

fn stop_sentence(facts: &RouteFacts, detail: Detail, rng: &mut Pcg64Mcg) -> (String, String) {
    match (&facts.goal_landmark, &facts.goal_room) {
        (Some(lm), room) => {
            let verb = pick_d(
                rng,
                detail,
                &[
                    "stop by",
                    "stop next to",
                    "wait next to",
                    "stop in front of",
                    "stop near",
                    "come to a stop beside",
                ],
            );
            let mut s = format!("{verb} {}", article(&lm.category));
            if let (Some(room), true) = (
                room,
                detail == Detail::Rich || (detail != Detail::Terse && rng.random_bool(0.3)),
            ) {
                s.push_str(&format!(" in {}", article(room)));
            }
            s.push('.');
            (s, format!("stop at {}", article(&lm.category)))
        }
        (None, Some(room)) => {
            let verb = pick(
                rng,
                &["stop in", "wait in", "stop once you are inside", "come to a stop in"],
            );
            (
                format!("{verb} {}.", article(room)),
                format!("stop in {}", article(room)),
            )
        }
        (None, None) => {
            let s = pick(rng, &["stop there.", "wait there.", "stop when you get there."]);
            (s.to_string(), "stop".to_string())
        }
    }
}

fn join_clauses(clauses: &[String], rng: &mut Pcg64Mcg) -> String {
    match clauses.len() {
        0 => "go straight.".to_string(),
        1 => format!("{}.", clauses[0]),
        n => {
            let mut s = String::new();
            for (i, c) in clauses.iter().enumerate() {
                if i > 0 {
                    let conj = if i + 1 == n {
                        pick(rng, &[" and ", ", then ", " and then "])
                    } else {
                        pick(rng, &[", ", ", then ", " and "])
                    };
                    s.push_str(conj);
                }
                s.push_str(c);
            }
            s.push('.');
            s
        }
    }
}

fn sentence_case(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_ascii_uppercase().to_string() + c.as_str(),
        None => String::new(),
    }
}

fn dedup_keep_order(v: &mut Vec<String>) {
    let mut seen = std::collections::HashSet::new();
    v.retain(|x| seen.insert(x.clone()));
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn lm(c: &str, side: Side) -> Landmark {
        Landmark {
            category: c.into(),
            side,
            instance: 1,
        }
    }

    fn route(seed: u64) -> RouteFacts {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let rooms = ["bedroom", "hallway", "kitchen", "living room", "bathroom"];
        let cats = ["sofa", "chair", "table", "lamp", "plant", "tv", "bookshelf", "oven"];
        let turns = [Turn::Straight, Turn::Left, Turn::Right, Turn::SlightLeft, Turn::Around];
        let n = rng.random_range(3..=6);
        let mut room = 0usize;
        let legs = (0..n)
            .map(|i| {
                let enters = rng.random_bool(0.5);
                let from = rooms[room % rooms.len()].to_string();
                if enters {
                    room += 1;
                }
                Leg {
                    waypoint_start: i,
                    waypoint_end: i + 1,
                    turn: *turns.choose(&mut rng).unwrap(),
                    from_room: Some(from),
                    enters_room: enters.then(|| rooms[room % rooms.len()].to_string()),
                    landmarks: (0..rng.random_range(0..4))
                        .map(|_| {
                            lm(
                                cats.choose(&mut rng).unwrap(),
                                *[Side::Left, Side::Right, Side::Ahead].choose(&mut rng).unwrap(),
                            )
                        })
                        .collect(),
                    length_m: rng.random_range(1.0..6.0),
                    stairs: None,
                    after_stairs: None,
                }
            })
            .collect();
        RouteFacts {
            legs,
            goal_landmark: Some(lm("oven", Side::Ahead)),
            goal_room: Some("kitchen".into()),
        }
    }

    fn check_structure(facts: &RouteFacts, w: &WrittenInstruction) {
        assert!(!w.subtasks.is_empty() && w.subtasks.len() <= 5);
        let mut prev_end = 0;
        let mut next_leg = 0;
        for s in &w.subtasks {
            assert!(s.char_start >= prev_end && s.char_end > s.char_start && s.char_end <= w.text.len());
            let sub = &w.text[s.char_start..s.char_end];
            assert!(w.text.contains(sub));
            assert!((2..=3).contains(&s.checklist.len()), "{:?}", s.checklist);
            assert_eq!(s.leg_start, next_leg, "subtasks must cover legs contiguously");
            assert!(s.leg_end >= s.leg_start);
            next_leg = s.leg_end + 1;
            prev_end = s.char_end;
        }
        assert_eq!(next_leg, facts.legs.len(), "every leg belongs to a subtask");
        // every mentioned landmark is a fact of the route
        let known: std::collections::HashSet<&str> = facts
            .legs
            .iter()
            .flat_map(|l| l.landmarks.iter().map(|m| m.category.as_str()))
            .chain(facts.goal_landmark.iter().map(|m| m.category.as_str()))
            .collect();
        for s in &w.subtasks {
            for item in &s.checklist {
                let noun = item.trim_start_matches("stop at the ");
                if !item.contains(' ') || item.starts_with("stop at") {
                    assert!(known.contains(noun), "checklist item {item} is not a route fact");
                }
            }
        }
    }

    #[test]
    fn r2r_instructions_fit_budget_and_structure() {
        let writer = InstructionWriter::new(InstructionStyle::R2r);
        let mut in_budget = 0;
        for seed in 0..200 {
            let facts = route(seed);
            let w = writer.write(&facts, &mut Pcg64Mcg::seed_from_u64(seed)).unwrap();
            check_structure(&facts, &w);
            let n = w.word_count();
            if (20..=40).contains(&n) {
                in_budget += 1;
            }
            assert!((8..=60).contains(&n), "{n} words: {}", w.text);
        }
        assert!(in_budget >= 180, "only {in_budget}/200 R2R instructions in 20-40 words");
    }

    #[test]
    fn rxr_is_at_least_twice_as_long_and_richer() {
        let (r2r, rxr) = (
            InstructionWriter::new(InstructionStyle::R2r),
            InstructionWriter::new(InstructionStyle::Rxr),
        );
        let (mut a, mut b) = (0usize, 0usize);
        for seed in 0..200 {
            let facts = route(seed);
            let x = r2r.write(&facts, &mut Pcg64Mcg::seed_from_u64(seed)).unwrap();
            let y = rxr.write(&facts, &mut Pcg64Mcg::seed_from_u64(seed)).unwrap();
            check_structure(&facts, &y);
            a += x.word_count();
            b += y.word_count();
        }
        assert!(b as f64 >= 2.0 * a as f64, "rxr {b} words vs r2r {a}");
    }

    #[test]
    fn same_seed_same_text_and_variety_across_seeds() {
        let writer = InstructionWriter::new(InstructionStyle::R2r);
        let facts = route(7);
        let a = writer.write(&facts, &mut Pcg64Mcg::seed_from_u64(1)).unwrap();
        let b = writer.write(&facts, &mut Pcg64Mcg::seed_from_u64(1)).unwrap();
        assert_eq!(a, b);
        let texts: std::collections::HashSet<String> = (0..30)
            .map(|s| writer.write(&facts, &mut Pcg64Mcg::seed_from_u64(s)).unwrap().text)
            .collect();
        assert!(
            texts.len() >= 20,
            "only {} distinct phrasings of one route",
            texts.len()
        );
        // and openings vary across routes: not one sentence pattern
        let firsts: std::collections::HashSet<String> = (0..60)
            .map(|s| writer.write(&route(s), &mut Pcg64Mcg::seed_from_u64(s)).unwrap().text)
            .map(|t| t.split_whitespace().take(2).collect::<Vec<_>>().join(" "))
            .collect();
        assert!(firsts.len() >= 8, "{firsts:?}");
    }

    #[test]
    fn turns_classified_from_signed_angles() {
        let d = |x: f32| x.to_radians();
        assert_eq!(Turn::from_heading_change(d(10.0)), Turn::Straight);
        assert_eq!(Turn::from_heading_change(d(45.0)), Turn::SlightLeft);
        assert_eq!(Turn::from_heading_change(d(-45.0)), Turn::SlightRight);
        assert_eq!(Turn::from_heading_change(d(90.0)), Turn::Left);
        assert_eq!(Turn::from_heading_change(d(-90.0)), Turn::Right);
        assert_eq!(Turn::from_heading_change(d(170.0)), Turn::Around);
        assert_eq!(Turn::from_heading_change(d(-179.0)), Turn::Around);
    }

    #[test]
    fn no_legs_is_an_error() {
        let facts = RouteFacts {
            legs: vec![],
            goal_landmark: None,
            goal_room: None,
        };
        assert!(InstructionWriter::new(InstructionStyle::R2r)
            .write(&facts, &mut Pcg64Mcg::seed_from_u64(0))
            .is_err());
    }
}
