//! [`Teacher`]: a pluggable rewriter of the verbalizer's prose (paper §3.4: "the teacher VLM verbalizes these
//! facts as a structured CoT"), with [`HttpTeacher`] for any OpenAI-compatible endpoint, and
//! [`apply_teacher`], the post-processing that keeps the labels geometry-owned.
//!
//! Whatever the teacher writes, [`enforce_labels`]:
//! * keeps only the think block (a reply without `<think>` is taken whole as the reasoning; any JSON the
//!   teacher adds is discarded);
//! * rewrites every `<obj>`/`<prev_obj>` tag with the deterministic kind, label and point of the anchor's
//!   entity of the same label (after ν); a tag naming no entity of the anchor is a failure (an invented
//!   grounding);
//! * removes the teacher's `<target>` tags (their label text stays as prose) and writes exactly one
//!   `<target>` with the deterministic label and point in Future Planning when the action carries a pixel
//!   goal (replacing the last plain mention of the target label there, else appending a sentence);
//! * takes the subtask and the action JSON from the deterministic decision.
//!
//! The result is then checked by the sample filters (stages, motion sentence, agreement, leakage); a teacher
//! error or an unusable reply gives [`TeacherStatus::Failed`] with the reason, and the sample is filtered.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::verbalizer::{think_stages, Mention, VerbalFacts, STAGE_LABELS};
use crate::protocol::{nu, ChatMessage, Decision, Role};
use crate::vlm::VlmClient;

/// How a sample's reasoning text came about.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum TeacherStatus {
    /// No teacher: the verbalizer's template text.
    Template,
    /// A teacher rewrote the prose and the labels were enforced.
    Rewritten {
        /// The teacher's name.
        teacher: String,
    },
    /// The teacher failed or its reply could not be used; the sample is filtered.
    Failed {
        /// The teacher's name.
        teacher: String,
        /// Why.
        reason: String,
    },
}

impl TeacherStatus {
    /// Whether the status lets the sample through the teacher filter.
    pub fn ok(&self) -> bool {
        !matches!(self, TeacherStatus::Failed { .. })
    }
}

/// What a teacher sees for one anchor.
#[derive(Debug, Clone, Copy)]
pub struct TeacherRequest<'a> {
    /// The navigation instruction.
    pub instruction: &'a str,
    /// The deterministic facts.
    pub facts: &'a VerbalFacts,
    /// The verbalizer's decision (template prose, correct labels).
    pub draft: &'a Decision,
}

/// Rewrites the prose of a draft decision. Implementations return the raw reply; [`apply_teacher`] enforces
/// the labels.
pub trait Teacher: Send + Sync {
    /// A short name recorded in [`TeacherStatus`].
    fn name(&self) -> String;
    /// The teacher's reply for `request` (a think block, possibly with other text), or why there is none.
    fn rewrite(&self, request: &TeacherRequest<'_>) -> Result<String, String>;
}

/// A teacher behind an OpenAI-compatible chat endpoint ([`crate::vlm::HttpVlmClient`] or any
/// [`VlmClient`]). Text only: it receives the instruction and the draft reasoning, not the images.
#[derive(Clone)]
pub struct HttpTeacher {
    client: Arc<dyn VlmClient>,
    name: String,
}

impl std::fmt::Debug for HttpTeacher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HttpTeacher").field("name", &self.name).finish()
    }
}

/// The system message [`HttpTeacher`] sends.
pub const TEACHER_SYSTEM_PROMPT: &str = "You rewrite the reasoning of an indoor navigation robot in fluent, \
varied English without changing any fact. Rules: keep the four stage labels \"History Recall:\", \
\"Current Perception:\", \"Progress Estimation:\", \"Future Planning:\" in this order; keep the first sentence \
after \"History Recall:\" exactly as given; keep every <obj>...</obj>, <prev_obj>...</prev_obj> and \
<target>...</target> tag exactly as given; in Future Planning state only the given action; never mention \
reference points, waypoints, annotations, overlays or ground truth. Reply with the rewritten reasoning inside \
one <think>...</think> block and nothing else.";

impl HttpTeacher {
    /// A teacher using `client`, recorded as `name`.
    pub fn new(client: Arc<dyn VlmClient>, name: impl Into<String>) -> Self {
        Self {
            client,
            name: name.into(),
        }
    }

    /// The chat messages sent for `request`.
    pub fn messages(request: &TeacherRequest<'_>) -> Vec<ChatMessage> {
        vec![
            ChatMessage::text(Role::System, TEACHER_SYSTEM_PROMPT),
            ChatMessage::text(
                Role::User,
                format!(
                    "Instruction: {}\nAction: {}\nReasoning to rewrite:\n<think>{}</think>",
                    request.instruction.trim(),
                    request.draft.action.name(),
                    request.draft.think
                ),
            ),
        ]
    }
}

impl Teacher for HttpTeacher {
    fn name(&self) -> String {
        self.name.clone()
    }
    fn rewrite(&self, request: &TeacherRequest<'_>) -> Result<String, String> {
        self.client
            .complete(&Self::messages(request))
            .map_err(|e| e.to_string())
    }
}

/// The teacher step of one sample: without a teacher the draft with [`TeacherStatus::Template`]; with one,
/// its reply through [`enforce_labels`], or the draft with [`TeacherStatus::Failed`] when the teacher errs or
/// the reply is unusable (the caller filters on the status).
pub fn apply_teacher(teacher: Option<&dyn Teacher>, request: &TeacherRequest<'_>) -> (Decision, TeacherStatus) {
    let Some(t) = teacher else {
        return (request.draft.clone(), TeacherStatus::Template);
    };
    let failed = |reason: String| {
        (
            request.draft.clone(),
            TeacherStatus::Failed {
                teacher: t.name(),
                reason,
            },
        )
    };
    let reply = match t.rewrite(request) {
        Ok(r) => r,
        Err(e) => return failed(format!("teacher error: {e}")),
    };
    match enforce_labels(&reply, request.draft, &request.facts.mentions) {
        Ok(d) => (d, TeacherStatus::Rewritten { teacher: t.name() }),
        Err(e) => failed(e),
    }
}

/// The think content of a reply: between the first `<think>` and the following `</think>`, else the whole
/// trimmed reply.
fn reply_think(reply: &str) -> Result<&str, String> {
    match reply.find("<think>") {
        Some(a) => {
            let body = &reply[a + "<think>".len()..];
            let end = body
                .find("</think>")
                .ok_or("the reply opens <think> but never closes it")?;
            Ok(&body[..end])
        }
        None => Ok(reply.trim()),
    }
}

/// Rewrites the grounding tags of a teacher's `reply` from the deterministic `draft` and the anchor's
/// `mentions` (rules in the module docs) and returns the decision. `Err` says why the reply is unusable.
pub fn enforce_labels(reply: &str, draft: &Decision, mentions: &[Mention]) -> Result<Decision, String> {
    let think = reply_think(reply)?;
    if think.trim().is_empty() {
        return Err("the reply's reasoning is empty".to_owned());
    }
    let mut out = String::with_capacity(think.len() + 64);
    let mut rest = think;
    'scan: while let Some(at) = rest.find('<') {
        out.push_str(&rest[..at]);
        let tail = &rest[at..];
        for name in ["obj", "prev_obj", "target"] {
            let open = format!("<{name}>");
            if !tail.starts_with(&open) {
                continue;
            }
            let close = format!("</{name}>");
            let body_end = tail[open.len()..]
                .find(&close)
                .ok_or_else(|| format!("the reply's <{name}> tag is not closed"))?;
            let body = &tail[open.len()..open.len() + body_end];
            let label = body.rfind('|').map_or(body, |bar| &body[..bar]).trim();
            if body.contains('<') {
                return Err(format!("the reply nests tags inside <{name}>"));
            }
            if name == "target" {
                out.push_str(label);
            } else {
                let m = mentions
                    .iter()
                    .find(|m| nu(&m.label) == nu(label))
                    .ok_or_else(|| format!("the reply grounds {label:?}, which is not an entity of this anchor"))?;
                let kind = if m.recalled { "prev_obj" } else { "obj" };
                out.push_str(&format!(
                    "<{kind}>{}|[{},{}]</{kind}>",
                    m.label.trim(),
                    m.point[0],
                    m.point[1]
                ));
            }
            rest = &tail[open.len() + body_end + close.len()..];
            continue 'scan;
        }
        if tail.starts_with("</obj>") || tail.starts_with("</prev_obj>") || tail.starts_with("</target>") {
            return Err("the reply has a closing tag without its opening tag".to_owned());
        }
        if tail.starts_with("<think>") || tail.starts_with("</think>") {
            return Err("the reply has more than one think block".to_owned());
        }
        out.push('<');
        rest = &tail[1..];
    }
    out.push_str(rest);
    let mut think = out;
    if let Some(target) = draft.target() {
        let plan_at = think
            .find(STAGE_LABELS[3])
            .ok_or("the reply has no \"Future Planning:\" stage")?;
        let plan = &think[plan_at..];
        let lower = plan.to_lowercase();
        let wanted = target.label.trim().to_lowercase();
        // `to_lowercase` can change byte lengths only outside ASCII; search positions are used on the
        // original only when the lowercased text has the same length.
        let found = (lower.len() == plan.len() && !wanted.is_empty())
            .then(|| lower.rfind(&wanted))
            .flatten();
        match found {
            Some(pos) => {
                let abs = plan_at + pos;
                think.replace_range(abs..abs + wanted.len(), &target.tag());
            }
            None => {
                let trimmed_len = think.trim_end().len();
                think.truncate(trimmed_len);
                think.push_str(&format!(" The destination is the {}.", target.tag()));
            }
        }
    }
    think_stages(&think)?;
    Decision::new(draft.subtask.clone(), draft.action.clone(), think)
        .map_err(|e| format!("the enforced reply does not parse: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::{VerbalFacts, Verbalizer};
    use crate::protocol::{Action, GroundingKind, MotionSummary, Target};

    fn facts() -> VerbalFacts {
        VerbalFacts {
            motion: MotionSummary {
                distance_m: 2.0,
                heading_change_rad: 0.0,
                collisions: 0,
            },
            subtasks: vec!["walk past the sofa".into()],
            current_subtask: 0,
            all_complete: false,
            checklist_done: vec![],
            checklist_open: vec!["sofa".into()],
            room: Some("living room".into()),
            mentions: vec![
                Mention {
                    label: "sofa".into(),
                    point: [400, 600],
                    recalled: false,
                },
                Mention {
                    label: "door".into(),
                    point: [120, 500],
                    recalled: true,
                },
            ],
            remembered: vec!["door".into()],
            action: Action::Move {
                target: Target {
                    label: "living room floor".into(),
                    point: [500, 800],
                },
            },
        }
    }

    struct Fixed(String);
    impl Teacher for Fixed {
        fn name(&self) -> String {
            "fixed".into()
        }
        fn rewrite(&self, _: &TeacherRequest<'_>) -> Result<String, String> {
            Ok(self.0.clone())
        }
    }

    #[test]
    fn labels_and_coordinates_are_overwritten() {
        let f = facts();
        let draft = Verbalizer.verbalize(&f, 1).unwrap();
        // The teacher moves coordinates, swaps a tag kind, adds a second target and a JSON of its own.
        let reply = "<think>History Recall: I moved forward about 2.0 meters. I recall the door.\n\
            Current Perception: A big <prev_obj>Sofa|[1,1]</prev_obj> and the <obj>door|[999,999]</obj>.\n\
            Progress Estimation: Working on the sofa part.\n\
            Future Planning: I will walk to the <target>rug|[3,3]</target>, on the living room floor.</think>\n\
            {\"subtask\": \"x\", \"action\": \"STOP\"}";
        let t = Fixed(reply.into());
        let (d, status) = apply_teacher(
            Some(&t),
            &TeacherRequest {
                instruction: "Go.",
                facts: &f,
                draft: &draft,
            },
        );
        assert_eq!(
            status,
            TeacherStatus::Rewritten {
                teacher: "fixed".into()
            }
        );
        assert_eq!(d.action, f.action);
        assert_eq!(d.subtask, "walk past the sofa");
        let tags: Vec<_> = d
            .groundings
            .iter()
            .map(|g| (g.kind, g.label.as_str(), g.point))
            .collect();
        assert_eq!(
            tags,
            vec![
                (GroundingKind::Obj, "sofa", [400, 600]),
                (GroundingKind::PrevObj, "door", [120, 500]),
                (GroundingKind::Target, "living room floor", [500, 800]),
            ]
        );
        assert!(d.think.contains("walk to the rug, on the"));
    }

    #[test]
    fn unusable_replies_fail_with_a_reason() {
        let f = facts();
        let draft = Verbalizer.verbalize(&f, 1).unwrap();
        let req = TeacherRequest {
            instruction: "Go.",
            facts: &f,
            draft: &draft,
        };
        for (reply, why) in [
            ("I think we should go left.", "Future Planning"),
            ("<think>History Recall: I moved forward about 2.0 meters. Current Perception: a <obj>unicorn|[5,5]</obj>. \
              Progress Estimation: p. Future Planning: walk.</think>", "unicorn"),
            ("<think>never closed", "never closes"),
            ("<think>History Recall: a <obj>sofa|[1,2] Current Perception: b</think>", "not closed"),
        ] {
            let (d, status) = apply_teacher(Some(&Fixed(reply.into())), &req);
            match status {
                TeacherStatus::Failed { reason, .. } => assert!(reason.contains(why), "{reason} for {reply}"),
                other => panic!("{other:?} for {reply}"),
            }
            assert_eq!(d, draft);
        }
        let (d, status) = apply_teacher(None, &req);
        assert_eq!((d, status), (draft, TeacherStatus::Template));
    }
}
