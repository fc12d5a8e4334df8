//! One high-level decision of the grounded protocol (DESIGN §5, paper §3.3): its types, the canonical
//! serializer [`Decision::to_text`] and the strict parser [`parse_decision`].
//!
//! The accepted text is
//! ```text
//! <think> ... <obj>LABEL|[X,Y]</obj> ... <prev_obj>LABEL|[X,Y]</prev_obj> ... <target>LABEL|[X,Y]</target> ... </think>
//! {"subtask": "...", "action": "MOVE", "target": {"label": "...", "point": [X, Y]}}
//! ```
//! optionally surrounded by whitespace. Rules, each a [`ProtocolError`] variant:
//! * exactly one `<think>` block with non-whitespace content, nothing but whitespace before it;
//! * grounding tags `<obj>`, `<prev_obj>`, `<target>` hold `LABEL|[X,Y]`: the label is everything before the
//!   last `|` (trimmed, non-empty after [`nu`]); the point is `[X,Y]` with optional spaces, X and Y decimal
//!   integers (ASCII digits only, no sign) in [0, 1000]; tags must not nest and must be closed inside the think
//!   block. Other `<` characters are plain text. Tag names are case-sensitive.
//! * then exactly one JSON object (no duplicate keys), then nothing but whitespace;
//! * JSON keys: always `subtask` (non-empty string) and `action` (`"MOVE"` | `"TURN"` | `"STOP"`); `MOVE`
//!   requires `target`; `TURN` requires `direction` (`"left"` | `"right"` | `"around"`) and may carry
//!   `target` (an explicit `null` is rejected: omit the key); `STOP` takes nothing else. `target` is
//!   `{"label": non-empty string, "point": [X, Y]}` with integers in [0, 1000]. Any other key is a violation.
//! * a target-bearing decision has exactly one `<target>` tag whose label equals the JSON label after ν and
//!   whose point equals the JSON point; a decision without a target has no `<target>` tag.

use super::nu::nu;
use super::protocol_error::ProtocolError;
use super::strict_json::{parse_first, JVal};
use serde::{Deserialize, Serialize};

/// Largest normalized coordinate.
pub const COORD_MAX: u16 = 1000;

/// Which grounding tag a [`Grounding`] came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GroundingKind {
    /// `<obj>`: a newly confirmed entity in the current view.
    Obj,
    /// `<prev_obj>`: a previously grounded entity that reappears in the current view.
    PrevObj,
    /// `<target>`: the walkable destination of the decision.
    Target,
}

impl GroundingKind {
    /// The tag name without brackets: `obj`, `prev_obj`, `target`.
    pub fn tag_name(self) -> &'static str {
        match self {
            GroundingKind::Obj => "obj",
            GroundingKind::PrevObj => "prev_obj",
            GroundingKind::Target => "target",
        }
    }
}

/// A coordinate-tagged reference inside `<think>`.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Grounding {
    /// The tag.
    pub kind: GroundingKind,
    /// The label as written (trimmed); compare with [`nu`].
    pub label: String,
    /// `[x, y]` in normalized coordinates [0, 1000]² over the stitched left|front|right image.
    pub point: [u16; 2],
}

impl Grounding {
    /// The canonical tag text, `<obj>label|[x,y]</obj>`.
    pub fn tag(&self) -> String {
        tag_text(self.kind, &self.label, self.point)
    }
}

/// A turn direction: in-place 90° for `Left`/`Right`, 180° for `Around`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TurnDirection {
    /// Turn left 90° in place.
    Left,
    /// Turn right 90° in place.
    Right,
    /// Turn 180° in place.
    Around,
}

impl TurnDirection {
    /// The JSON spelling: `left`, `right`, `around`.
    pub fn as_str(self) -> &'static str {
        match self {
            TurnDirection::Left => "left",
            TurnDirection::Right => "right",
            TurnDirection::Around => "around",
        }
    }
}

/// A pixel goal: the label of the walkable destination and its normalized point.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Target {
    /// The label as written in the JSON; compare with [`nu`].
    pub label: String,
    /// `[x, y]` in normalized coordinates [0, 1000]² over the stitched left|front|right image.
    pub point: [u16; 2],
}

impl Target {
    /// The canonical `<target>label|[x,y]</target>` tag for this target.
    pub fn tag(&self) -> String {
        tag_text(GroundingKind::Target, &self.label, self.point)
    }
}

/// The high-level action.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(tag = "action", rename_all = "UPPERCASE")]
pub enum Action {
    /// Walk to the pixel goal.
    Move {
        /// The pixel goal.
        target: Target,
    },
    /// Rotate in place; the target, when present, is the post-turn destination visible now.
    Turn {
        /// Which way.
        direction: TurnDirection,
        /// The visible post-turn destination, if any.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        target: Option<Target>,
    },
    /// End the episode.
    Stop,
}

impl Action {
    /// `MOVE`, `TURN` or `STOP`.
    pub fn name(&self) -> &'static str {
        match self {
            Action::Move { .. } => "MOVE",
            Action::Turn { .. } => "TURN",
            Action::Stop => "STOP",
        }
    }

    /// The pixel goal, if the action carries one.
    pub fn target(&self) -> Option<&Target> {
        match self {
            Action::Move { target } => Some(target),
            Action::Turn { target, .. } => target.as_ref(),
            Action::Stop => None,
        }
    }
}

/// One parsed (or to-be-serialized) model output.
///
/// Invariant for values returned by [`parse_decision`] / [`Decision::new`]: `groundings` lists the tags of
/// `think` in order of appearance. [`Decision::to_text`] writes `think` verbatim, so a hand-built value must
/// embed its tags in `think` (use [`Grounding::tag`] / [`Target::tag`]); `groundings` is not re-emitted.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Decision {
    /// The current subtask as predicted (non-empty).
    pub subtask: String,
    /// The action and its arguments.
    pub action: Action,
    /// The content of the `<think>` block, verbatim (tags included).
    pub think: String,
    /// Every grounding tag of `think`, in order.
    pub groundings: Vec<Grounding>,
}

impl Decision {
    /// Builds a decision from its parts, extracting `groundings` from `think` and checking every protocol rule
    /// (by parsing the canonical text). Errors name the first violation.
    pub fn new(subtask: impl Into<String>, action: Action, think: impl Into<String>) -> Result<Self, ProtocolError> {
        let draft = Decision {
            subtask: subtask.into(),
            action,
            think: think.into(),
            groundings: Vec::new(),
        };
        parse_decision(&draft.to_text())
    }

    /// The canonical text: `<think>{think}</think>\n{json}` with JSON keys in the order `subtask`, `action`,
    /// `direction`, `target`, one space after `:` and `,`, e.g.
    /// `{"subtask": "s", "action": "MOVE", "target": {"label": "door", "point": [500, 620]}}`.
    pub fn to_text(&self) -> String {
        let mut out = String::with_capacity(self.think.len() + 128);
        out.push_str("<think>");
        out.push_str(&self.think);
        out.push_str("</think>\n{\"subtask\": ");
        out.push_str(&json_string(&self.subtask));
        out.push_str(", \"action\": \"");
        out.push_str(self.action.name());
        out.push('"');
        if let Action::Turn { direction, .. } = &self.action {
            out.push_str(", \"direction\": \"");
            out.push_str(direction.as_str());
            out.push('"');
        }
        if let Some(t) = self.action.target() {
            out.push_str(", \"target\": {\"label\": ");
            out.push_str(&json_string(&t.label));
            out.push_str(&format!(", \"point\": [{}, {}]}}", t.point[0], t.point[1]));
        }
        out.push('}');
        out
    }

    /// The pixel goal, if the action carries one.
    pub fn target(&self) -> Option<&Target> {
        self.action.target()
    }

    /// The evidential groundings (`<obj>` and `<prev_obj>`), in order.
    pub fn evidence(&self) -> impl Iterator<Item = &Grounding> {
        self.groundings.iter().filter(|g| g.kind != GroundingKind::Target)
    }
}

fn tag_text(kind: GroundingKind, label: &str, point: [u16; 2]) -> String {
    let name = kind.tag_name();
    format!("<{name}>{label}|[{},{}]</{name}>", point[0], point[1])
}

fn json_string(s: &str) -> String {
    // Serializing a &str cannot fail.
    serde_json::to_string(s).unwrap_or_default()
}

const THINK_OPEN: &str = "<think>";
const THINK_CLOSE: &str = "</think>";
const KINDS: [GroundingKind; 3] = [GroundingKind::Obj, GroundingKind::PrevObj, GroundingKind::Target];

/// Parses one model output under the strict protocol (module docs). Never panics; the error names the first
/// violation in reading order.
///
/// ```
/// use gvln_env::protocol::{parse_decision, ProtocolError};
/// let text = "<think>I have not moved yet. The <target>door|[500,620]</target> is ahead.</think>\n\
///             {\"subtask\": \"go to the door\", \"action\": \"MOVE\", \
///             \"target\": {\"label\": \"Door\", \"point\": [500, 620]}}";
/// let d = parse_decision(text).unwrap();
/// assert_eq!(d.target().unwrap().point, [500, 620]);
/// assert_eq!(parse_decision(&d.to_text()).unwrap(), d);
/// assert_eq!(parse_decision("<think>x</think>"), Err(ProtocolError::MissingJson));
/// ```
pub fn parse_decision(text: &str) -> Result<Decision, ProtocolError> {
    let start = text.len() - text.trim_start().len();
    if start == text.len() {
        return Err(ProtocolError::Empty);
    }
    if !text[start..].starts_with(THINK_OPEN) {
        return Err(if text.contains(THINK_OPEN) {
            ProtocolError::LeadingText { pos: start }
        } else {
            ProtocolError::MissingThink
        });
    }
    let body_start = start + THINK_OPEN.len();
    let (body_end, groundings) = scan_think(text, start, body_start)?;
    let think = &text[body_start..body_end];
    if think.trim().is_empty() {
        return Err(ProtocolError::EmptyThink);
    }
    let after = body_end + THINK_CLOSE.len();
    let rest = &text[after..];
    let json_start = after + (rest.len() - rest.trim_start().len());
    let json_text = &text[json_start..];
    if json_text.is_empty() {
        return Err(ProtocolError::MissingJson);
    }
    if json_text.starts_with(THINK_OPEN) {
        return Err(ProtocolError::MultipleThink { pos: json_start });
    }
    if !json_text.starts_with('{') {
        return Err(ProtocolError::NotJsonObject { pos: json_start });
    }
    let (value, used) = match parse_first(json_text) {
        Ok(Some(v)) => v,
        Ok(None) => return Err(ProtocolError::MissingJson),
        Err(e) => {
            return Err(ProtocolError::InvalidJson {
                pos: json_start,
                message: e.to_string(),
            })
        }
    };
    let tail = &text[json_start + used..];
    let tail_pos = json_start + used + (tail.len() - tail.trim_start().len());
    let tail = tail.trim_start();
    if !tail.is_empty() {
        return Err(if tail.starts_with('{') {
            ProtocolError::MultipleJson { pos: tail_pos }
        } else if tail.starts_with(THINK_OPEN) {
            ProtocolError::MultipleThink { pos: tail_pos }
        } else {
            ProtocolError::TrailingText { pos: tail_pos }
        });
    }
    let (subtask, action) = parse_json(value)?;
    check_target_tags(&action, &groundings)?;
    Ok(Decision {
        subtask,
        action,
        think: think.to_owned(),
        groundings,
    })
}

/// Scans the think body from `body_start`; returns the byte offset of `</think>` and the groundings.
fn scan_think(text: &str, think_pos: usize, body_start: usize) -> Result<(usize, Vec<Grounding>), ProtocolError> {
    let mut groundings = Vec::new();
    // (kind, offset of the opening tag, offset of the content)
    let mut open: Option<(GroundingKind, usize, usize)> = None;
    let mut i = body_start;
    loop {
        let Some(rel) = text[i..].find('<') else {
            return Err(match open {
                Some((kind, pos, _)) => ProtocolError::UnclosedTag {
                    tag: kind.tag_name(),
                    pos,
                },
                None => ProtocolError::UnclosedThink { pos: think_pos },
            });
        };
        let at = i + rel;
        let rest = &text[at..];
        if rest.starts_with(THINK_CLOSE) {
            if let Some((kind, pos, _)) = open {
                return Err(ProtocolError::UnclosedTag {
                    tag: kind.tag_name(),
                    pos,
                });
            }
            return Ok((at, groundings));
        }
        if rest.starts_with(THINK_OPEN) {
            return Err(ProtocolError::MultipleThink { pos: at });
        }
        if let Some(kind) = KINDS.into_iter().find(|k| starts_with_tag(rest, k.tag_name(), false)) {
            if let Some((outer, _, _)) = open {
                return Err(ProtocolError::NestedTag {
                    outer: outer.tag_name(),
                    inner: kind.tag_name(),
                    pos: at,
                });
            }
            let len = kind.tag_name().len() + 2;
            open = Some((kind, at, at + len));
            i = at + len;
            continue;
        }
        if let Some(kind) = KINDS.into_iter().find(|k| starts_with_tag(rest, k.tag_name(), true)) {
            match open {
                None => {
                    return Err(ProtocolError::UnexpectedClosingTag {
                        tag: kind.tag_name(),
                        pos: at,
                    })
                }
                Some((o, pos, _)) if o != kind => {
                    return Err(ProtocolError::UnclosedTag { tag: o.tag_name(), pos });
                }
                Some((_, pos, content)) => {
                    groundings.push(parse_tag_content(kind, &text[content..at], pos)?);
                    open = None;
                    i = at + kind.tag_name().len() + 3;
                    continue;
                }
            }
        }
        i = at + 1;
    }
}

fn starts_with_tag(s: &str, name: &str, closing: bool) -> bool {
    let s = s.as_bytes();
    let prefix: &[u8] = if closing { b"</" } else { b"<" };
    let n = prefix.len();
    s.len() > n + name.len()
        && s.starts_with(prefix)
        && &s[n..n + name.len()] == name.as_bytes()
        && s[n + name.len()] == b'>'
}

fn parse_tag_content(kind: GroundingKind, content: &str, pos: usize) -> Result<Grounding, ProtocolError> {
    let place = || format!("<{}> at byte {pos}", kind.tag_name());
    let Some(bar) = content.rfind('|') else {
        return Err(ProtocolError::MissingSeparator {
            tag: kind.tag_name(),
            pos,
        });
    };
    let label = content[..bar].trim();
    if nu(label).is_empty() {
        return Err(ProtocolError::EmptyLabel { place: place() });
    }
    let point = parse_point_text(content[bar + 1..].trim(), &place)?;
    Ok(Grounding {
        kind,
        label: label.to_owned(),
        point,
    })
}

/// `[X,Y]` with optional spaces around the numbers.
fn parse_point_text(s: &str, place: &dyn Fn() -> String) -> Result<[u16; 2], ProtocolError> {
    let bad = |reason: &str| ProtocolError::BadPoint {
        place: place(),
        reason: reason.to_owned(),
    };
    let inner = s
        .strip_prefix('[')
        .and_then(|r| r.strip_suffix(']'))
        .ok_or_else(|| bad("expected `[X,Y]`"))?;
    let mut parts = inner.split(',');
    let (Some(x), Some(y), None) = (parts.next(), parts.next(), parts.next()) else {
        return Err(bad("expected exactly two coordinates"));
    };
    Ok([parse_coord_text(x.trim(), place)?, parse_coord_text(y.trim(), place)?])
}

fn parse_coord_text(s: &str, place: &dyn Fn() -> String) -> Result<u16, ProtocolError> {
    if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
        return Err(ProtocolError::BadPoint {
            place: place(),
            reason: format!("coordinate {s:?} is not a non-negative decimal integer"),
        });
    }
    let digits = s.trim_start_matches('0');
    match digits.parse::<u16>() {
        Ok(v) if v <= COORD_MAX => Ok(v),
        _ if digits.is_empty() => Ok(0),
        _ => Err(ProtocolError::CoordinateOutOfRange {
            place: place(),
            value: s.to_owned(),
        }),
    }
}

fn parse_json(value: JVal) -> Result<(String, Action), ProtocolError> {
    let JVal::Obj(entries) = value else {
        return Err(ProtocolError::WrongType {
            key: "<root>",
            expected: "an object",
        });
    };
    let get = |k: &str| entries.iter().find(|(key, _)| key == k).map(|(_, v)| v);
    let action_name = match get("action") {
        None => return Err(ProtocolError::MissingKey { key: "action" }),
        Some(JVal::Str(s)) => s.as_str(),
        Some(_) => {
            return Err(ProtocolError::WrongType {
                key: "action",
                expected: "a string",
            })
        }
    };
    let (name, allowed): (&'static str, &[&str]) = match action_name {
        "MOVE" => ("MOVE", &["subtask", "action", "target"]),
        "TURN" => ("TURN", &["subtask", "action", "direction", "target"]),
        "STOP" => ("STOP", &["subtask", "action"]),
        other => {
            return Err(ProtocolError::UnknownAction {
                found: other.to_owned(),
            })
        }
    };
    let subtask = match get("subtask") {
        None => return Err(ProtocolError::MissingKey { key: "subtask" }),
        Some(JVal::Str(s)) if s.trim().is_empty() => return Err(ProtocolError::EmptySubtask),
        Some(JVal::Str(s)) => s.clone(),
        Some(_) => {
            return Err(ProtocolError::WrongType {
                key: "subtask",
                expected: "a string",
            })
        }
    };
    for (key, _) in &entries {
        if !allowed.contains(&key.as_str()) {
            return Err(if name == "STOP" && key == "target" {
                ProtocolError::StopWithTarget
            } else {
                ProtocolError::UnknownKey {
                    key: key.clone(),
                    action: name,
                }
            });
        }
    }
    let target = get("target").map(parse_json_target).transpose()?;
    let action = match name {
        "MOVE" => Action::Move {
            target: target.ok_or(ProtocolError::MissingKey { key: "target" })?,
        },
        "TURN" => {
            let direction = match get("direction") {
                None => return Err(ProtocolError::MissingKey { key: "direction" }),
                Some(JVal::Str(s)) => match s.as_str() {
                    "left" => TurnDirection::Left,
                    "right" => TurnDirection::Right,
                    "around" => TurnDirection::Around,
                    other => {
                        return Err(ProtocolError::UnknownDirection {
                            found: other.to_owned(),
                        })
                    }
                },
                Some(_) => {
                    return Err(ProtocolError::WrongType {
                        key: "direction",
                        expected: "a string",
                    })
                }
            };
            Action::Turn { direction, target }
        }
        _ => Action::Stop,
    };
    Ok((subtask, action))
}

fn parse_json_target(v: &JVal) -> Result<Target, ProtocolError> {
    let JVal::Obj(entries) = v else {
        return Err(ProtocolError::WrongType {
            key: "target",
            expected: "an object {\"label\", \"point\"}",
        });
    };
    for (key, _) in entries {
        if key != "label" && key != "point" {
            return Err(ProtocolError::UnknownKey {
                key: key.clone(),
                action: "target",
            });
        }
    }
    let get = |k: &str| entries.iter().find(|(key, _)| key == k).map(|(_, v)| v);
    let label = match get("label") {
        None => return Err(ProtocolError::MissingKey { key: "target.label" }),
        Some(JVal::Str(s)) => s.clone(),
        Some(_) => {
            return Err(ProtocolError::WrongType {
                key: "target.label",
                expected: "a string",
            })
        }
    };
    if nu(&label).is_empty() {
        return Err(ProtocolError::EmptyLabel {
            place: "JSON target".to_owned(),
        });
    }
    let place = "JSON target".to_owned();
    let point = match get("point") {
        None => return Err(ProtocolError::MissingKey { key: "target.point" }),
        Some(JVal::Arr(items)) if items.len() == 2 => {
            let mut p = [0u16; 2];
            for (slot, item) in p.iter_mut().zip(items) {
                *slot = json_coord(item, &place)?;
            }
            p
        }
        Some(JVal::Arr(_)) => {
            return Err(ProtocolError::BadPoint {
                place,
                reason: "expected exactly two coordinates".to_owned(),
            });
        }
        Some(_) => {
            return Err(ProtocolError::WrongType {
                key: "target.point",
                expected: "an array [X, Y]",
            })
        }
    };
    Ok(Target { label, point })
}

fn json_coord(v: &JVal, place: &str) -> Result<u16, ProtocolError> {
    match v {
        JVal::Num(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) if u <= u64::from(COORD_MAX) => Ok(u as u16),
            (Some(_), _) | (None, Some(_)) => Err(ProtocolError::CoordinateOutOfRange {
                place: place.to_owned(),
                value: n.to_string(),
            }),
            // a whole number beyond 64 bits reaches us as a float: it is out of range, whatever
            // its spelling (18446744073709551616, 1e20)
            (None, None)
                if n.as_f64()
                    .is_some_and(|f| f.fract() == 0.0 && f.abs() > f64::from(COORD_MAX)) =>
            {
                Err(ProtocolError::CoordinateOutOfRange {
                    place: place.to_owned(),
                    value: n.to_string(),
                })
            }
            (None, None) => Err(ProtocolError::BadPoint {
                place: place.to_owned(),
                reason: format!("coordinate {n} is not an integer"),
            }),
        },
        other => Err(ProtocolError::BadPoint {
            place: place.to_owned(),
            reason: format!("coordinate is {}, not an integer", other.type_name()),
        }),
    }
}

fn check_target_tags(action: &Action, groundings: &[Grounding]) -> Result<(), ProtocolError> {
    let mut tags = groundings.iter().filter(|g| g.kind == GroundingKind::Target);
    let found = tags.clone().count();
    match action.target() {
        None if found == 0 => Ok(()),
        None => Err(ProtocolError::TargetTagCount { found, expected: 0 }),
        Some(_) if found != 1 => Err(ProtocolError::TargetTagCount { found, expected: 1 }),
        Some(t) => {
            let tag = tags
                .next()
                .ok_or(ProtocolError::TargetTagCount { found: 0, expected: 1 })?;
            let (a, b) = (nu(&tag.label), nu(&t.label));
            if a != b {
                return Err(ProtocolError::TargetLabelMismatch { tag: a, json: b });
            }
            if tag.point != t.point {
                return Err(ProtocolError::TargetPointMismatch {
                    tag: tag.point,
                    json: t.point,
                });
            }
            Ok(())
        }
    }
}
