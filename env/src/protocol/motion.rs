//! The motion sentence: the first reasoning sentence of History Recall states the executed recent motion
//! (paper §3.3, P_motion in the appendix). The data engine's verbalizer writes it with [`motion_sentence`],
//! the reward reads it with [`parse_motion_sentence`] and checks it with [`motion_consistent`]; one grammar,
//! defined here.
//!
//! # Grammar
//! ```text
//! sentence   := "I have not moved yet."
//!             | "I " motion collisions? "."
//! motion     := move | turn | move " and " turn
//! move       := "moved forward about " DIST " meters"
//! turn       := "turned " ("left" | "right") " about " ANGLE " degrees" | "turned around"
//! collisions := ", with " COUNT (" collision" | " collisions")
//! DIST       := ASCII digits, optionally "." and more digits   (metres; the writer uses one decimal: "2.3")
//! ANGLE      := ASCII digits                                    (whole degrees: the writer rounds)
//! COUNT      := ASCII digits
//! ```
//! In a think block ([`claim_from_think`]) the sentence may be preceded by whitespace and the stage label
//! `History Recall:`.
//! The parser compares ASCII case-insensitively and treats any run of whitespace as one space; the
//! sentence ends at its first `.` that is followed by whitespace or the end of text ([`first_sentence`]).
//!
//! # Writer
//! From a [`MotionSummary`] (path length, signed net heading change wrapped to [-π, π], positive = left
//! = counter-clockwise about world Z-up, collision count): the distance clause appears when
//! `distance_m >= 0.1`, the turn clause when `|heading| >= 10°`, "turned around" when the heading rounds to
//! 180°; with neither the sentence is "I have not moved yet." (collisions are then not mentioned).
//!
//! # Consistency ([`MotionTolerances`], defaults)
//! * distance: a claimed distance `d` (or 0 when the clause is absent) matches the actual `a` when
//!   `|d - a| <= max(0.5 m, 25% · a)`;
//! * turn: a claimed left/right turn needs the actual turn's direction (an actual `|turn| < 10°` has no
//!   direction) and `|claimed - |actual|| <= 30°`; "turned around" needs `||actual| - 180°| <= 30°`; no turn
//!   clause is a claim of 0°, matching `|actual| <= 30°`;
//! * "I have not moved yet." only when `a < 0.1 m` and `|turn| < 10°`;
//! * collisions: the claimed count (0 when absent) equals the actual one (`check_collisions`).

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use thiserror::Error;

/// The mechanically recorded recent motion, since the previous decision.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MotionSummary {
    /// Path length travelled, metres (>= 0).
    pub distance_m: f64,
    /// Signed net heading change, rad; positive = left (counter-clockwise about world Z-up). Any finite value;
    /// it is wrapped to [-π, π].
    pub heading_change_rad: f64,
    /// Number of collisions during the motion.
    pub collisions: u32,
}

impl MotionSummary {
    /// No motion: what a first decision has recorded ("I have not moved yet.").
    pub const STILL: MotionSummary = MotionSummary {
        distance_m: 0.0,
        heading_change_rad: 0.0,
        collisions: 0,
    };
}

/// A claimed turn.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum TurnClaim {
    /// "turned left about A degrees"; the angle in rad (>= 0).
    Left(f64),
    /// "turned right about A degrees"; the angle in rad (>= 0).
    Right(f64),
    /// "turned around" (180°, either way).
    Around,
}

/// What a motion sentence claims.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum MotionClaim {
    /// "I have not moved yet."
    NotMoved,
    /// "I moved forward ... / turned ...".
    Moved {
        /// The claimed distance in metres, if the sentence has a distance clause.
        distance_m: Option<f64>,
        /// The claimed turn, if the sentence has a turn clause.
        turn: Option<TurnClaim>,
        /// The claimed collision count (0 when not mentioned).
        collisions: u32,
    },
}

/// Tolerances of [`motion_consistent`] (module docs). Angles in rad.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MotionTolerances {
    /// Absolute distance tolerance, metres.
    pub distance_abs_m: f64,
    /// Relative distance tolerance, fraction of the actual distance.
    pub distance_rel: f64,
    /// Turn angle tolerance, rad.
    pub angle_rad: f64,
    /// Below this distance the agent counts as not having moved, metres.
    pub still_distance_m: f64,
    /// Below this |heading change| the agent counts as not having turned, rad.
    pub still_angle_rad: f64,
    /// Whether the collision count must match.
    pub check_collisions: bool,
}

impl Default for MotionTolerances {
    fn default() -> Self {
        Self {
            distance_abs_m: 0.5,
            distance_rel: 0.25,
            angle_rad: 30f64.to_radians(),
            still_distance_m: WRITER_STILL_DISTANCE_M,
            still_angle_rad: WRITER_STILL_ANGLE_DEG.to_radians(),
            check_collisions: true,
        }
    }
}

/// Why a motion sentence could not be written or read.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum MotionError {
    /// The summary holds a non-finite or negative distance, or a non-finite heading.
    #[error("invalid motion summary: {0}")]
    InvalidSummary(String),
    /// The sentence does not follow the grammar; the message says where it stops matching.
    #[error("motion sentence {sentence:?} does not follow the grammar: {reason}")]
    Grammar {
        /// The sentence as given.
        sentence: String,
        /// The first mismatch.
        reason: String,
    },
}

const WRITER_STILL_DISTANCE_M: f64 = 0.1;
const WRITER_STILL_ANGLE_DEG: f64 = 10.0;
const NOT_MOVED: &str = "I have not moved yet.";

/// Wraps an angle to [-π, π].
fn wrap_pi(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w == -PI && a > 0.0 {
        PI
    } else {
        w
    }
}

/// Writes the motion sentence for `summary` (grammar and thresholds in the module docs).
/// Errors on a negative or non-finite distance or a non-finite heading.
///
/// ```
/// use gvln_env::protocol::{motion_consistent, motion_sentence, parse_motion_sentence, MotionSummary, MotionTolerances};
/// let actual = MotionSummary { distance_m: 2.31, heading_change_rad: std::f64::consts::FRAC_PI_2, collisions: 0 };
/// let s = motion_sentence(&actual).unwrap();
/// assert_eq!(s, "I moved forward about 2.3 meters and turned left about 90 degrees.");
/// assert!(motion_consistent(&parse_motion_sentence(&s).unwrap(), &actual, &MotionTolerances::default()));
/// ```
pub fn motion_sentence(summary: &MotionSummary) -> Result<String, MotionError> {
    if !summary.distance_m.is_finite() || summary.distance_m < 0.0 {
        return Err(MotionError::InvalidSummary(format!(
            "distance_m = {}",
            summary.distance_m
        )));
    }
    if !summary.heading_change_rad.is_finite() {
        return Err(MotionError::InvalidSummary(format!(
            "heading_change_rad = {}",
            summary.heading_change_rad
        )));
    }
    let heading = wrap_pi(summary.heading_change_rad);
    let deg = heading.to_degrees();
    let moved = summary.distance_m >= WRITER_STILL_DISTANCE_M;
    let turned = deg.abs() >= WRITER_STILL_ANGLE_DEG;
    if !moved && !turned {
        return Ok(NOT_MOVED.to_owned());
    }
    let mut s = String::from("I ");
    if moved {
        s.push_str(&format!("moved forward about {:.1} meters", summary.distance_m));
    }
    if turned {
        if moved {
            s.push_str(" and ");
        }
        let whole = deg.abs().round();
        if whole >= 180.0 {
            s.push_str("turned around");
        } else {
            let dir = if deg > 0.0 { "left" } else { "right" };
            s.push_str(&format!("turned {dir} about {whole} degrees"));
        }
    }
    if summary.collisions > 0 {
        let noun = if summary.collisions == 1 {
            "collision"
        } else {
            "collisions"
        };
        s.push_str(&format!(", with {} {noun}", summary.collisions));
    }
    s.push('.');
    Ok(s)
}

/// The first sentence of `text`: from the first non-whitespace character up to and including the first `.`
/// that is followed by whitespace or the end of text (so `2.3` does not end it). Without such a `.`, the
/// whole trimmed text.
pub fn first_sentence(text: &str) -> &str {
    let t = text.trim_start();
    let bytes = t.as_bytes();
    for (i, &b) in bytes.iter().enumerate() {
        if b == b'.' && (i + 1 == bytes.len() || t[i + 1..].starts_with(char::is_whitespace)) {
            return &t[..=i];
        }
    }
    t.trim_end()
}

/// Reads the motion claim of the first sentence of a think block. An optional stage label
/// `History Recall:` (ASCII case-insensitive) before the sentence is skipped.
pub fn claim_from_think(think: &str) -> Result<MotionClaim, MotionError> {
    let t = think.trim_start();
    let label = "history recall:";
    let t = match t.get(..label.len()) {
        Some(head) if head.eq_ignore_ascii_case(label) => &t[label.len()..],
        _ => t,
    };
    parse_motion_sentence(first_sentence(t))
}

/// The P_motion condition: `true` when the first reasoning sentence of `think` omits, cannot express, or
/// contradicts the recorded motion (it does not parse, or its claim is not [`motion_consistent`]).
pub fn motion_penalty_applies(think: &str, actual: &MotionSummary, tol: &MotionTolerances) -> bool {
    !claim_from_think(think).is_ok_and(|claim| motion_consistent(&claim, actual, tol))
}

/// Parses one motion sentence (grammar in the module docs).
pub fn parse_motion_sentence(sentence: &str) -> Result<MotionClaim, MotionError> {
    let norm = sentence
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
        .to_ascii_lowercase();
    let fail = |reason: String| MotionError::Grammar {
        sentence: sentence.to_owned(),
        reason,
    };
    if norm == NOT_MOVED.to_ascii_lowercase() {
        return Ok(MotionClaim::NotMoved);
    }
    let mut c = Cursor { s: &norm, at: 0 };
    c.expect("i ").map_err(&fail)?;
    let mut distance_m = None;
    let mut turn = None;
    if c.eat("moved forward about ") {
        let d = c.number(true).map_err(&fail)?;
        c.expect(" meters").map_err(&fail)?;
        distance_m = Some(d);
        if c.eat(" and ") {
            turn = Some(c.turn().map_err(&fail)?);
        }
    } else if c.rest().starts_with("turned") {
        turn = Some(c.turn().map_err(&fail)?);
    } else {
        return Err(fail(format!(
            "expected \"moved forward\" or \"turned\" at byte {}",
            c.at
        )));
    }
    let mut collisions = 0u32;
    if c.eat(", with ") {
        let n = c.number(false).map_err(&fail)?;
        if n > f64::from(u32::MAX) {
            return Err(fail("collision count too large".to_owned()));
        }
        collisions = n as u32;
        if !(c.eat(" collisions") || c.eat(" collision")) {
            return Err(fail(format!("expected \"collision(s)\" at byte {}", c.at)));
        }
    }
    c.expect(".").map_err(&fail)?;
    if !c.rest().is_empty() {
        return Err(fail(format!("unexpected text at byte {}", c.at)));
    }
    Ok(MotionClaim::Moved {
        distance_m,
        turn,
        collisions,
    })
}

struct Cursor<'a> {
    s: &'a str,
    at: usize,
}

impl Cursor<'_> {
    fn rest(&self) -> &str {
        &self.s[self.at..]
    }
    fn eat(&mut self, lit: &str) -> bool {
        if self.rest().starts_with(lit) {
            self.at += lit.len();
            true
        } else {
            false
        }
    }
    fn expect(&mut self, lit: &str) -> Result<(), String> {
        if self.eat(lit) {
            Ok(())
        } else {
            Err(format!("expected {lit:?} at byte {}", self.at))
        }
    }
    /// Digits, optionally `.digits` when `fraction`.
    fn number(&mut self, fraction: bool) -> Result<f64, String> {
        let rest = self.rest();
        let mut end = rest.bytes().take_while(u8::is_ascii_digit).count();
        if end == 0 {
            return Err(format!("expected a number at byte {}", self.at));
        }
        if fraction && rest[end..].starts_with('.') {
            let frac = rest[end + 1..].bytes().take_while(u8::is_ascii_digit).count();
            if frac > 0 {
                end += 1 + frac;
            }
        }
        let v: f64 = rest[..end]
            .parse()
            .map_err(|_| format!("bad number at byte {}", self.at))?;
        self.at += end;
        Ok(v)
    }
    fn turn(&mut self) -> Result<TurnClaim, String> {
        if self.eat("turned around") {
            return Ok(TurnClaim::Around);
        }
        self.expect("turned ")?;
        let left = if self.eat("left") {
            true
        } else if self.eat("right") {
            false
        } else {
            return Err(format!(
                "expected \"left\", \"right\" or \"around\" at byte {}",
                self.at
            ));
        };
        self.expect(" about ")?;
        let deg = self.number(false)?;
        self.expect(" degrees")?;
        let rad = deg.to_radians();
        Ok(if left {
            TurnClaim::Left(rad)
        } else {
            TurnClaim::Right(rad)
        })
    }
}

/// Whether `claim` agrees with the recorded motion `actual` under `tol` (rules in the module docs). A
/// summary with non-finite values is never consistent.
pub fn motion_consistent(claim: &MotionClaim, actual: &MotionSummary, tol: &MotionTolerances) -> bool {
    if !actual.distance_m.is_finite() || !actual.heading_change_rad.is_finite() {
        return false;
    }
    let heading = wrap_pi(actual.heading_change_rad);
    match claim {
        MotionClaim::NotMoved => actual.distance_m < tol.still_distance_m && heading.abs() < tol.still_angle_rad,
        MotionClaim::Moved {
            distance_m,
            turn,
            collisions,
        } => {
            let d = distance_m.unwrap_or(0.0);
            let dist_ok = (d - actual.distance_m).abs() <= tol.distance_abs_m.max(tol.distance_rel * actual.distance_m);
            let no_direction = heading.abs() < tol.still_angle_rad;
            let turn_ok = match turn {
                None => heading.abs() <= tol.angle_rad,
                Some(TurnClaim::Left(a)) => {
                    (heading > 0.0 || no_direction) && (a - heading.abs()).abs() <= tol.angle_rad
                }
                Some(TurnClaim::Right(a)) => {
                    (heading < 0.0 || no_direction) && (a - heading.abs()).abs() <= tol.angle_rad
                }
                Some(TurnClaim::Around) => (heading.abs() - PI).abs() <= tol.angle_rad,
            };
            let coll_ok = !tol.check_collisions || *collisions == actual.collisions;
            dist_ok && turn_ok && coll_ok
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn summary(distance_m: f64, heading_deg: f64, collisions: u32) -> MotionSummary {
        MotionSummary {
            distance_m,
            heading_change_rad: heading_deg.to_radians(),
            collisions,
        }
    }

    #[test]
    fn writes_the_documented_sentences() {
        assert_eq!(
            motion_sentence(&summary(2.31, 90.0, 0)).unwrap(),
            "I moved forward about 2.3 meters and turned left about 90 degrees."
        );
        assert_eq!(
            motion_sentence(&summary(0.0, -90.0, 0)).unwrap(),
            "I turned right about 90 degrees."
        );
        assert_eq!(
            motion_sentence(&summary(0.05, 5.0, 3)).unwrap(),
            "I have not moved yet."
        );
        assert_eq!(
            motion_sentence(&summary(1.0, 180.0, 1)).unwrap(),
            "I moved forward about 1.0 meters and turned around, with 1 collision."
        );
        // 270° left is 90° right after wrapping.
        assert_eq!(
            motion_sentence(&summary(0.0, 270.0, 2)).unwrap(),
            "I turned right about 90 degrees, with 2 collisions."
        );
        assert!(motion_sentence(&summary(-1.0, 0.0, 0)).is_err());
        assert!(motion_sentence(&summary(f64::NAN, 0.0, 0)).is_err());
    }

    #[test]
    fn parses_hand_written_sentences() {
        let c = parse_motion_sentence("I  moved forward about 3 meters and turned LEFT about 45 degrees.").unwrap();
        assert_eq!(
            c,
            MotionClaim::Moved {
                distance_m: Some(3.0),
                turn: Some(TurnClaim::Left(45f64.to_radians())),
                collisions: 0
            }
        );
        assert_eq!(
            parse_motion_sentence("I have not moved yet.").unwrap(),
            MotionClaim::NotMoved
        );
        assert_eq!(
            claim_from_think(" I turned around. Now I see a sofa.").unwrap(),
            MotionClaim::Moved {
                distance_m: None,
                turn: Some(TurnClaim::Around),
                collisions: 0
            }
        );
        for bad in [
            "I walked about 2 meters.",
            "I moved forward about meters.",
            "I moved forward about 2 meters",
            "I turned up about 9 degrees.",
            "I moved forward about 2 meters and then some.",
            "We turned left about 90 degrees.",
            "",
        ] {
            assert!(parse_motion_sentence(bad).is_err(), "{bad}");
        }
        assert_eq!(
            claim_from_think("History recall:  I have not moved yet. I see a bed.").unwrap(),
            MotionClaim::NotMoved
        );
        let tol = MotionTolerances::default();
        let still = MotionSummary {
            distance_m: 0.0,
            heading_change_rad: 0.0,
            collisions: 0,
        };
        assert!(!motion_penalty_applies(
            "I have not moved yet. Bed ahead.",
            &still,
            &tol
        ));
        assert!(motion_penalty_applies("Bed ahead. I have not moved yet.", &still, &tol));
        assert!(motion_penalty_applies("I turned left about 90 degrees.", &still, &tol));
        assert_eq!(
            first_sentence("I moved forward about 2.3 meters. Then"),
            "I moved forward about 2.3 meters."
        );
    }

    #[test]
    fn contradicting_claims_are_detected() {
        let tol = MotionTolerances::default();
        let actual = summary(2.0, 90.0, 0);
        let ok = |s: &str| motion_consistent(&parse_motion_sentence(s).unwrap(), &actual, &tol);
        assert!(ok(
            "I moved forward about 2.4 meters and turned left about 100 degrees."
        ));
        assert!(!ok(
            "I moved forward about 2.6 meters and turned left about 90 degrees."
        )); // > 0.5 m off
        assert!(!ok(
            "I moved forward about 2.0 meters and turned right about 90 degrees."
        )); // wrong way
        assert!(!ok(
            "I moved forward about 2.0 meters and turned left about 125 degrees."
        )); // > 30° off
        assert!(!ok("I moved forward about 2.0 meters.")); // omits the turn
        assert!(!ok("I turned left about 90 degrees.")); // omits the distance
        assert!(!ok("I have not moved yet."));
        assert!(!ok(
            "I moved forward about 2.0 meters and turned left about 90 degrees, with 1 collision."
        ));
        // Relative tolerance for long moves: 25% of 8 m = 2 m.
        let long = summary(8.0, 0.0, 0);
        let claim = parse_motion_sentence("I moved forward about 9.9 meters.").unwrap();
        assert!(motion_consistent(&claim, &long, &tol));
        let claim = parse_motion_sentence("I moved forward about 10.1 meters.").unwrap();
        assert!(!motion_consistent(&claim, &long, &tol));
        // Around either way, and not for a quarter turn.
        let around = parse_motion_sentence("I turned around.").unwrap();
        assert!(motion_consistent(&around, &summary(0.0, -170.0, 0), &tol));
        assert!(!motion_consistent(&around, &summary(0.0, 90.0, 0), &tol));
        // Not moved only when still.
        assert!(motion_consistent(&MotionClaim::NotMoved, &summary(0.05, 5.0, 0), &tol));
        assert!(!motion_consistent(&MotionClaim::NotMoved, &summary(0.2, 0.0, 0), &tol));
        assert!(!motion_consistent(&MotionClaim::NotMoved, &summary(0.0, 12.0, 0), &tol));
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]
        #[test]
        fn writer_output_parses_and_is_consistent(d in 0.0f64..30.0, h in -7.0f64..7.0, n in 0u32..5) {
            let s = MotionSummary { distance_m: d, heading_change_rad: h, collisions: n };
            let text = motion_sentence(&s).unwrap();
            let claim = parse_motion_sentence(&text).unwrap();
            prop_assert!(motion_consistent(&claim, &s, &MotionTolerances::default()), "{} for {:?}", text, s);
            let longer = format!("{text} More text.");
            prop_assert_eq!(first_sentence(&longer), text.as_str());
        }

        #[test]
        fn parser_never_panics(s in "\\PC{0,60}") {
            let _ = parse_motion_sentence(&s);
            let _ = claim_from_think(&s);
        }
    }
}
