//! [`Verbalizer`]: the templated four-stage grounded chain of thought (paper §3.4 "Grounded CoT Synthesis",
//! DESIGN §7) written from an anchor's deterministic facts.
//!
//! The think block always holds the four stages in this order, each introduced by its label:
//! ```text
//! History Recall: <motion sentence> <landmarks recalled so far>
//! Current Perception: <room / orientation> <<obj>/<prev_obj> tags of the visible entities>
//! Progress Estimation: <completed subtasks, the current one, its checklist>
//! Future Planning: <the action, with exactly one <target> tag when the action carries a pixel goal>
//! ```
//! The motion sentence is [`motion_sentence`] of the recorded motion, so the P_motion grammar
//! ([`crate::protocol::claim_from_think`]) reads it back and [`crate::protocol::motion_consistent`] accepts it.
//! Phrasing varies by template, chosen with a [`Pcg64Mcg`] seeded by the caller; the facts, the tags and the
//! JSON never vary. Future Planning states the action with the vocabulary [`planned_actions`] reads (MOVE:
//! walk / head / move / go / proceed; TURN: "turn left|right|around"; STOP: "stop") and never names
//! another action, so action–reasoning agreement holds by construction.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use crate::protocol::{motion_sentence, nu, Action, Decision, GroundingKind, MotionSummary, TurnDirection};
use crate::{EnvError, Result};

/// The four stage labels, in the order they must appear in a think block.
pub const STAGE_LABELS: [&str; 4] = [
    "History Recall:",
    "Current Perception:",
    "Progress Estimation:",
    "Future Planning:",
];

/// One entity visible at the anchor, as the verbalizer grounds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mention {
    /// The entity's label (a scene category such as `sofa`); must not contain `<`, `>`, `|`, `[`, `]` or a
    /// line break, and must be non-empty after ν.
    pub label: String,
    /// Its representative pixel, normalized `[x, y]` in [0, 1000]² over the stitched image.
    pub point: [u16; 2],
    /// `true` when the entity was grounded at an earlier anchor and reappears (`<prev_obj>`), `false` for
    /// newly established evidence (`<obj>`).
    pub recalled: bool,
}

/// Everything the verbalizer states about one anchor (all deterministic, from geometry and the episode).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VerbalFacts {
    /// The executed motion since the previous anchor (zero at the first anchor).
    pub motion: MotionSummary,
    /// The ordered subtask texts of the instruction (non-empty).
    pub subtasks: Vec<String>,
    /// Index of the current subtask in `subtasks`; the ones before it are complete.
    pub current_subtask: usize,
    /// Whether every instruction condition is met (the STOP anchor).
    pub all_complete: bool,
    /// Checklist items of the current subtask already satisfied.
    pub checklist_done: Vec<String>,
    /// Checklist items of the current subtask still open.
    pub checklist_open: Vec<String>,
    /// The room the agent stands in, as a noun (`kitchen`), if known.
    pub room: Option<String>,
    /// The visible instruction-relevant entities, in the order they are mentioned.
    pub mentions: Vec<Mention>,
    /// Labels of entities grounded at earlier anchors (for History Recall), oldest first.
    pub remembered: Vec<String>,
    /// The geometry-owned action label (with its pixel goal).
    pub action: Action,
}

/// Writes [`VerbalFacts`] as a protocol [`Decision`] (module docs). Stateless; the configuration is the
/// template set, so one value serves every thread.
#[derive(Debug, Clone, Copy, Default)]
pub struct Verbalizer;

/// What Future Planning says the agent will do ([`planned_actions`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PlannedAction {
    /// Walk to a pixel goal.
    Move,
    /// Turn in place.
    Turn(TurnDirection),
    /// Stop.
    Stop,
}

impl PlannedAction {
    /// The planned action an [`Action`] corresponds to.
    pub fn of(action: &Action) -> PlannedAction {
        match action {
            Action::Move { .. } => PlannedAction::Move,
            Action::Turn { direction, .. } => PlannedAction::Turn(*direction),
            Action::Stop => PlannedAction::Stop,
        }
    }
}

fn pick<'a, R: Rng>(rng: &mut R, options: &[&'a str]) -> &'a str {
    options[rng.random_range(0..options.len())]
}

/// `a`, `a and b`, `a, b and c`.
fn join_list(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [a] => a.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

fn check_label(what: &str, label: &str) -> Result<()> {
    if nu(label).is_empty() {
        return Err(EnvError::Invalid(format!(
            "verbalizer: {what} label {label:?} is empty after ν"
        )));
    }
    if label.contains(['<', '>', '|', '[', ']', '\n', '\r']) {
        return Err(EnvError::Invalid(format!(
            "verbalizer: {what} label {label:?} contains markup characters (< > | [ ] or a line break)"
        )));
    }
    Ok(())
}

fn check_text(what: &str, text: &str) -> Result<()> {
    if text.trim().is_empty() {
        return Err(EnvError::Invalid(format!("verbalizer: {what} is empty")));
    }
    if text.contains(['<', '>']) {
        return Err(EnvError::Invalid(format!(
            "verbalizer: {what} {text:?} contains `<` or `>`"
        )));
    }
    Ok(())
}

impl Verbalizer {
    /// Checks the facts: a non-empty subtask list, `current_subtask` in range, well-formed labels and texts,
    /// a finite motion. Errors name the offending field.
    pub fn validate(facts: &VerbalFacts) -> Result<()> {
        if facts.subtasks.is_empty() {
            return Err(EnvError::Invalid("verbalizer: the facts have no subtasks".into()));
        }
        if facts.current_subtask >= facts.subtasks.len() {
            return Err(EnvError::Invalid(format!(
                "verbalizer: current_subtask {} is out of range for {} subtasks",
                facts.current_subtask,
                facts.subtasks.len()
            )));
        }
        for (i, s) in facts.subtasks.iter().enumerate() {
            check_text(&format!("subtasks[{i}]"), s)?;
        }
        for (i, s) in facts.checklist_done.iter().chain(&facts.checklist_open).enumerate() {
            check_text(&format!("checklist item {i}"), s)?;
        }
        if let Some(room) = &facts.room {
            check_text("room", room)?;
        }
        for m in &facts.mentions {
            check_label("mention", &m.label)?;
        }
        for l in &facts.remembered {
            check_label("remembered", l)?;
        }
        if let Some(t) = facts.action.target() {
            check_label("target", &t.label)?;
        }
        Ok(())
    }

    /// The decision for `facts`, phrased with templates drawn from `Pcg64Mcg::seed_from_u64(seed)`. Errors on
    /// invalid facts ([`Self::validate`]) or, defensively, when the text would not parse.
    pub fn verbalize(&self, facts: &VerbalFacts, seed: u64) -> Result<Decision> {
        Self::validate(facts)?;
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let motion = motion_sentence(&facts.motion).map_err(|e| EnvError::Invalid(format!("verbalizer: {e}")))?;
        let think = [
            format!("{} {motion} {}", STAGE_LABELS[0], recall(facts, &mut rng)),
            format!("{} {}", STAGE_LABELS[1], perception(facts, &mut rng)),
            format!("{} {}", STAGE_LABELS[2], progress(facts, &mut rng)),
            format!("{} {}", STAGE_LABELS[3], planning(&facts.action, &mut rng)),
        ]
        .join("\n");
        let subtask = facts.subtasks[facts.current_subtask].trim().to_owned();
        Decision::new(subtask, facts.action.clone(), think)
            .map_err(|e| EnvError::Invalid(format!("verbalizer wrote an invalid decision: {e}")))
    }
}

fn recall(facts: &VerbalFacts, rng: &mut Pcg64Mcg) -> String {
    if facts.remembered.is_empty() {
        return pick(
            rng,
            &[
                "No landmarks have been recorded yet.",
                "I have not noted any landmarks so far.",
                "Nothing relevant has been observed before this point.",
            ],
        )
        .to_owned();
    }
    let list = join_list(&facts.remembered);
    let frame = pick(
        rng,
        &[
            "So far I have noted the {}.",
            "Earlier I observed the {}.",
            "Along the way I have seen the {}.",
            "My memory holds the {}.",
        ],
    );
    frame.replace("{}", &list)
}

fn perception(facts: &VerbalFacts, rng: &mut Pcg64Mcg) -> String {
    let mut out = match &facts.room {
        Some(room) => pick(
            rng,
            &[
                "I am in the {}.",
                "I appear to be in the {}.",
                "This looks like the {}.",
                "I stand in the {}.",
            ],
        )
        .replace("{}", room.trim()),
        None => pick(
            rng,
            &[
                "I am inside the house.",
                "I face an indoor area.",
                "The room around me is unclear.",
            ],
        )
        .to_owned(),
    };
    out.push(' ');
    if facts.mentions.is_empty() {
        out.push_str(pick(
            rng,
            &[
                "No instruction-relevant landmark is visible right now.",
                "I cannot see any landmark from the instruction in this view.",
                "Nothing named in the instruction is in view.",
            ],
        ));
        return out;
    }
    let parts: Vec<String> = facts
        .mentions
        .iter()
        .map(|m| {
            let kind = if m.recalled {
                GroundingKind::PrevObj
            } else {
                GroundingKind::Obj
            };
            let name = kind.tag_name();
            let tag = format!("<{name}>{}|[{},{}]</{name}>", m.label.trim(), m.point[0], m.point[1]);
            if m.recalled {
                format!("the {tag} {}", pick(rng, &["again", "seen earlier", "from before"]))
            } else {
                let article = if m.label.trim().starts_with(['a', 'e', 'i', 'o', 'u']) {
                    "an"
                } else {
                    "a"
                };
                format!("{article} {tag}")
            }
        })
        .collect();
    let frame = pick(
        rng,
        &[
            "I can see {}.",
            "In view are {}.",
            "Visible now: {}.",
            "The view shows {}.",
        ],
    );
    out.push_str(&frame.replace("{}", &join_list(&parts)));
    out
}

fn progress(facts: &VerbalFacts, rng: &mut Pcg64Mcg) -> String {
    let n = facts.subtasks.len();
    if facts.all_complete {
        return pick(
            rng,
            &[
                "Every subtask is complete.",
                "All subtasks of the instruction are done.",
                "The whole instruction has been carried out.",
            ],
        )
        .to_owned();
    }
    let k = facts.current_subtask;
    // The template closes the quotation with its own period.
    let current = facts.subtasks[k].trim().trim_end_matches(['.', '!', '?', ';']);
    let mut out = if k == 0 {
        pick(
            rng,
            &[
                "I am on subtask 1 of {n}: \"{s}\".",
                "Subtask 1 of {n} is in progress: \"{s}\".",
            ],
        )
        .replace("{n}", &n.to_string())
        .replace("{s}", current)
    } else {
        let done = if k == 1 {
            "Subtask 1 is".to_owned()
        } else {
            format!("Subtasks 1-{k} are")
        };
        pick(
            rng,
            &[
                "{done} complete; I am now on subtask {k1} of {n}: \"{s}\".",
                "{done} finished, and subtask {k1} of {n} is in progress: \"{s}\".",
            ],
        )
        .replace("{done}", &done)
        .replace("{k1}", &(k + 1).to_string())
        .replace("{n}", &n.to_string())
        .replace("{s}", current)
    };
    if !facts.checklist_done.is_empty() {
        out.push(' ');
        out.push_str(
            &pick(rng, &["Already satisfied: {}.", "Done so far: {}."]).replace(
                "{}",
                &join_list(
                    &facts
                        .checklist_done
                        .iter()
                        .map(|s| s.trim().to_owned())
                        .collect::<Vec<_>>(),
                ),
            ),
        );
    }
    if !facts.checklist_open.is_empty() {
        out.push(' ');
        out.push_str(
            &pick(rng, &["Still remaining: {}.", "Not yet done: {}."]).replace(
                "{}",
                &join_list(
                    &facts
                        .checklist_open
                        .iter()
                        .map(|s| s.trim().to_owned())
                        .collect::<Vec<_>>(),
                ),
            ),
        );
    }
    out
}

fn planning(action: &Action, rng: &mut Pcg64Mcg) -> String {
    match action {
        Action::Move { target } => pick(
            rng,
            &[
                "Next I will walk to the {}.",
                "I should head toward the {}.",
                "The next local objective is to move to the {}.",
                "I will proceed to the {}.",
            ],
        )
        .replace("{}", &target.tag()),
        Action::Turn { direction, target } => {
            let dir = direction.as_str();
            let mut s = pick(
                rng,
                &[
                    "I need to turn {d} in place.",
                    "The way on is not ahead, so I will turn {d}.",
                    "I should turn {d} before going on.",
                ],
            )
            .replace("{d}", dir);
            if let Some(t) = target {
                s.push(' ');
                s.push_str(
                    &pick(
                        rng,
                        &["After that I will walk to the {}.", "Then I will head to the {}."],
                    )
                    .replace("{}", &t.tag()),
                );
            }
            s
        }
        Action::Stop => pick(
            rng,
            &[
                "I have arrived, so I will stop here.",
                "The goal is reached; I should stop.",
                "Nothing remains, so I stop now.",
            ],
        )
        .to_owned(),
    }
}

/// Splits a think block into its four stages (the text after each label, trimmed). Errors when a label is
/// missing, repeated or out of order, when text precedes the first label, or when a stage is empty.
pub fn think_stages(think: &str) -> std::result::Result<[&str; 4], String> {
    let mut starts = [0usize; 4];
    let mut from = 0usize;
    for (i, label) in STAGE_LABELS.iter().enumerate() {
        let Some(rel) = think[from..].find(label) else {
            return Err(format!("stage {label:?} is missing or out of order"));
        };
        starts[i] = from + rel;
        from = starts[i] + label.len();
        if think[from..].contains(label) {
            return Err(format!("stage {label:?} appears twice"));
        }
    }
    if !think[..starts[0]].trim().is_empty() {
        return Err("text before \"History Recall:\"".to_owned());
    }
    let mut out = [""; 4];
    for i in 0..4 {
        let body_start = starts[i] + STAGE_LABELS[i].len();
        let end = if i + 1 < 4 { starts[i + 1] } else { think.len() };
        let body = think[body_start..end].trim();
        if body.is_empty() {
            return Err(format!("stage {:?} is empty", STAGE_LABELS[i]));
        }
        out[i] = body;
    }
    Ok(out)
}

/// Text with grounding-tag contents removed (`<obj>sofa|[1,2]</obj>` → `<obj></obj>`), so keyword checks do
/// not read labels.
fn without_tag_contents(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    'outer: while !rest.is_empty() {
        for name in ["obj", "prev_obj", "target"] {
            let open = format!("<{name}>");
            let close = format!("</{name}>");
            if rest.starts_with(&open) {
                if let Some(end) = rest.find(&close) {
                    out.push(' ');
                    rest = &rest[end + close.len()..];
                    continue 'outer;
                }
            }
        }
        let mut chars = rest.chars();
        if let Some(c) = chars.next() {
            out.push(c);
        }
        rest = chars.as_str();
    }
    out
}

/// The actions the Future Planning stage of `think` names, read with a fixed vocabulary (ASCII
/// case-insensitive words, tag contents ignored): `stop`/`stopping` → STOP; `turn`/`turning` followed within
/// three words by `left`/`right`/`around` → TURN in that direction (a bare turn counts as a TURN of unknown
/// direction, returned as an error); `walk`, `head`, `move`, `go`, `proceed`, `advance`, `approach` and their
/// `-ing`/`-s` forms → MOVE. Errors when the stages cannot be split ([`think_stages`]).
pub fn planned_actions(think: &str) -> std::result::Result<Vec<PlannedAction>, String> {
    let plan = think_stages(think)?[3];
    let plain = without_tag_contents(plan).to_ascii_lowercase();
    let words: Vec<&str> = plain
        .split(|c: char| !c.is_ascii_alphabetic())
        .filter(|w| !w.is_empty())
        .collect();
    const MOVES: [&str; 7] = ["walk", "head", "move", "go", "proceed", "advance", "approach"];
    let mut found = Vec::new();
    let push = |a: PlannedAction, found: &mut Vec<PlannedAction>| {
        if !found.contains(&a) {
            found.push(a);
        }
    };
    for (i, w) in words.iter().enumerate() {
        let is_move = |w: &str| {
            let cands = [
                Some(w.to_owned()),
                w.strip_suffix("ing").map(str::to_owned),
                w.strip_suffix("ing").map(|s| format!("{s}e")),
                w.strip_suffix("es").map(str::to_owned),
                w.strip_suffix('s').map(str::to_owned),
            ];
            cands.iter().flatten().any(|c| MOVES.contains(&c.as_str()))
        };
        if *w == "stop" || *w == "stopping" || *w == "stops" {
            push(PlannedAction::Stop, &mut found);
        } else if *w == "turn" || *w == "turning" || *w == "turns" {
            let dir = words[i + 1..].iter().take(3).find_map(|n| match *n {
                "left" => Some(TurnDirection::Left),
                "right" => Some(TurnDirection::Right),
                "around" => Some(TurnDirection::Around),
                _ => None,
            });
            match dir {
                Some(d) => push(PlannedAction::Turn(d), &mut found),
                None => return Err("Future Planning names a turn without a direction".to_owned()),
            }
        } else if is_move(w) {
            push(PlannedAction::Move, &mut found);
        }
    }
    Ok(found)
}

/// Action–reasoning agreement: whether the Future Planning stage of `think` states `action` and names no
/// contradicting one. MOVE: a MOVE word, no stop, no turn. TURN: the same direction, no other turn, no stop
/// (a following walk to a post-turn target is allowed). STOP: a stop, no turn. `Err` names the disagreement.
pub fn action_agrees(think: &str, action: &Action) -> std::result::Result<(), String> {
    let found = planned_actions(think)?;
    let want = PlannedAction::of(action);
    let has = |a: PlannedAction| found.contains(&a);
    let any_turn = found.iter().any(|a| matches!(a, PlannedAction::Turn(_)));
    let ok = match want {
        PlannedAction::Move => has(PlannedAction::Move) && !has(PlannedAction::Stop) && !any_turn,
        PlannedAction::Turn(_) => {
            has(want)
                && !has(PlannedAction::Stop)
                && found.iter().all(|a| matches!(a, PlannedAction::Move) || *a == want)
        }
        PlannedAction::Stop => has(PlannedAction::Stop) && !any_turn,
    };
    if ok {
        Ok(())
    } else {
        Err(format!("Future Planning names {found:?}, the label is {want:?}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::{claim_from_think, motion_consistent, parse_decision, MotionTolerances, Target};

    const LABELS: [&str; 8] = [
        "sofa",
        "wooden door",
        "bed",
        "armchair",
        "kitchen table",
        "lamp",
        "oven",
        "plant",
    ];
    const TEXTS: [&str; 5] = [
        "walk out of the bedroom",
        "turn left at the hallway",
        "go past the sofa",
        "stop next to the oven",
        "enter the kitchen",
    ];

    fn random_facts(rng: &mut Pcg64Mcg) -> VerbalFacts {
        let n_sub = rng.random_range(1..=4);
        let subtasks: Vec<String> = (0..n_sub)
            .map(|_| TEXTS[rng.random_range(0..TEXTS.len())].to_owned())
            .collect();
        let current = rng.random_range(0..n_sub);
        let label = |rng: &mut Pcg64Mcg| LABELS[rng.random_range(0..LABELS.len())].to_owned();
        let point = |rng: &mut Pcg64Mcg| [rng.random_range(0..=1000u16), rng.random_range(0..=1000u16)];
        let mentions = (0..rng.random_range(0..5))
            .map(|_| Mention {
                label: label(rng),
                point: point(rng),
                recalled: rng.random_bool(0.4),
            })
            .collect();
        let target = |rng: &mut Pcg64Mcg| Target {
            label: format!("{} floor", ["kitchen", "hallway", "bedroom"][rng.random_range(0..3)]),
            point: point(rng),
        };
        let dirs = [TurnDirection::Left, TurnDirection::Right, TurnDirection::Around];
        let action = match rng.random_range(0..3) {
            0 => Action::Move { target: target(rng) },
            1 => Action::Turn {
                direction: dirs[rng.random_range(0..3)],
                target: rng.random_bool(0.5).then(|| target(rng)),
            },
            _ => Action::Stop,
        };
        let all_complete = matches!(action, Action::Stop);
        VerbalFacts {
            motion: MotionSummary {
                distance_m: if rng.random_bool(0.2) {
                    0.0
                } else {
                    rng.random_range(0.0..15.0)
                },
                heading_change_rad: if rng.random_bool(0.2) {
                    0.0
                } else {
                    rng.random_range(-7.0..7.0)
                },
                collisions: if rng.random_bool(0.8) {
                    0
                } else {
                    rng.random_range(1..4)
                },
            },
            subtasks,
            current_subtask: current,
            all_complete,
            checklist_done: (0..rng.random_range(0..2))
                .map(|_| TEXTS[rng.random_range(0..5)].to_owned())
                .collect(),
            checklist_open: (0..rng.random_range(0..3))
                .map(|_| TEXTS[rng.random_range(0..5)].to_owned())
                .collect(),
            room: rng
                .random_bool(0.7)
                .then(|| ["kitchen", "living room", "hallway"][rng.random_range(0..3)].to_owned()),
            mentions,
            remembered: (0..rng.random_range(0..4)).map(|_| label(rng)).collect(),
            action,
        }
    }

    #[test]
    fn ten_thousand_random_fact_sets_parse_and_agree() {
        let mut rng = Pcg64Mcg::seed_from_u64(7);
        let tol = MotionTolerances::default();
        let v = Verbalizer;
        for i in 0..10_000u64 {
            let facts = random_facts(&mut rng);
            let d = v.verbalize(&facts, i).unwrap_or_else(|e| panic!("{e}: {facts:?}"));
            let text = d.to_text();
            let parsed = parse_decision(&text).unwrap_or_else(|e| panic!("{e}: {text}"));
            assert_eq!(parsed, d);
            assert_eq!(parsed.action, facts.action);
            assert_eq!(parsed.subtask, facts.subtasks[facts.current_subtask]);
            // P_motion: the first sentence is a motion claim consistent with the facts.
            let claim = claim_from_think(&parsed.think).unwrap_or_else(|e| panic!("{e}: {text}"));
            assert!(
                motion_consistent(&claim, &facts.motion, &tol),
                "{text} for {:?}",
                facts.motion
            );
            // Exactly one <target> tag on a target-bearing action, equal to the label; none otherwise.
            let tags: Vec<_> = parsed
                .groundings
                .iter()
                .filter(|g| g.kind == GroundingKind::Target)
                .collect();
            match facts.action.target() {
                Some(t) => {
                    assert_eq!(tags.len(), 1, "{text}");
                    assert_eq!((tags[0].label.as_str(), tags[0].point), (t.label.as_str(), t.point));
                }
                None => assert!(tags.is_empty(), "{text}"),
            }
            // Evidence tags are the mentions, in order, with their kinds and points.
            let ev: Vec<_> = parsed.evidence().map(|g| (g.kind, g.label.clone(), g.point)).collect();
            let want: Vec<_> = facts
                .mentions
                .iter()
                .map(|m| {
                    let k = if m.recalled {
                        GroundingKind::PrevObj
                    } else {
                        GroundingKind::Obj
                    };
                    (k, m.label.clone(), m.point)
                })
                .collect();
            assert_eq!(ev, want);
            think_stages(&parsed.think).unwrap_or_else(|e| panic!("{e}: {text}"));
            action_agrees(&parsed.think, &parsed.action).unwrap_or_else(|e| panic!("{e}: {text}"));
            // P_stop: a finished instruction never reads as incomplete, and the mid-episode
            // wording of open checklist items does (so a STOP that repeats it is penalized)
            let incomplete = crate::gear::states_incomplete(&parsed.think);
            if facts.all_complete {
                assert!(!incomplete, "{text}");
            } else if !facts.checklist_open.is_empty() {
                assert!(incomplete, "{text}");
            }
        }
    }

    #[test]
    fn phrasing_varies_with_the_seed_but_facts_do_not() {
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let facts = random_facts(&mut rng);
        let texts: std::collections::BTreeSet<String> = (0..50)
            .map(|s| Verbalizer.verbalize(&facts, s).unwrap().think)
            .collect();
        assert!(texts.len() > 5, "only {} phrasings", texts.len());
        assert_eq!(
            Verbalizer.verbalize(&facts, 9).unwrap(),
            Verbalizer.verbalize(&facts, 9).unwrap()
        );
    }

    #[test]
    fn bad_facts_are_errors() {
        let mut rng = Pcg64Mcg::seed_from_u64(1);
        let base = random_facts(&mut rng);
        let mut f = base.clone();
        f.current_subtask = f.subtasks.len();
        assert!(Verbalizer
            .verbalize(&f, 0)
            .unwrap_err()
            .to_string()
            .contains("out of range"));
        let mut f = base.clone();
        f.mentions = vec![Mention {
            label: "so|fa".into(),
            point: [1, 2],
            recalled: false,
        }];
        assert!(Verbalizer.verbalize(&f, 0).unwrap_err().to_string().contains("markup"));
        let mut f = base.clone();
        f.motion.distance_m = f64::NAN;
        assert!(Verbalizer.verbalize(&f, 0).is_err());
        let mut f = base;
        f.subtasks = vec![];
        assert!(Verbalizer.verbalize(&f, 0).is_err());
    }

    #[test]
    fn planned_actions_read_hand_written_plans() {
        let t = |plan: &str| {
            format!("History Recall: I have not moved yet. x Current Perception: y Progress Estimation: z Future Planning: {plan}")
        };
        assert_eq!(
            planned_actions(&t("I will walk to the <target>stop sign|[1,2]</target>.")).unwrap(),
            vec![PlannedAction::Move]
        );
        assert_eq!(
            planned_actions(&t("Turning to the left, then heading on.")).unwrap(),
            vec![PlannedAction::Turn(TurnDirection::Left), PlannedAction::Move]
        );
        assert!(planned_actions(&t("I turn now.")).is_err());
        let mv = Action::Move {
            target: Target {
                label: "door".into(),
                point: [1, 2],
            },
        };
        assert!(action_agrees(&t("I am moving on."), &mv).is_ok());
        assert!(action_agrees(&t("I will walk, then stop."), &mv).is_err());
        assert!(action_agrees(&t("I will turn right."), &mv).is_err());
        let tl = Action::Turn {
            direction: TurnDirection::Left,
            target: None,
        };
        assert!(action_agrees(&t("I will turn left."), &tl).is_ok());
        assert!(action_agrees(&t("I will turn right."), &tl).is_err());
        assert!(action_agrees(&t("I stop here."), &Action::Stop).is_ok());
        assert!(action_agrees(&t("Nothing to do."), &Action::Stop).is_err());
        assert!(
            think_stages("Current Perception: a History Recall: b Progress Estimation: c Future Planning: d").is_err()
        );
        assert!(
            think_stages("History Recall: a Current Perception: Progress Estimation: c Future Planning: d").is_err()
        );
        assert!(
            think_stages("x History Recall: a Current Perception: b Progress Estimation: c Future Planning: d")
                .is_err()
        );
    }
}
