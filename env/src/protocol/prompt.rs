//! The prompt builder: OpenAI-style chat messages for one high-level decision (paper §3.3, DESIGN §5).
//!
//! Layout of [`build_messages`]:
//! 1. `system`: [`system_prompt`], the protocol (tags, JSON schemas, coordinates, TURN semantics, the
//!    motion sentence);
//! 2. `user`: the instruction, its numbered subtasks, then the context images (oldest first);
//! 3. for each previous reasoning turn (oldest first): `assistant` with that turn's text, and between two
//!    of them a `user` "Next decision step." so roles alternate;
//! 4. `user`: the current stitched image and the request. Without history, 4 is appended to 2's message.
//!
//! Limits: at most [`MAX_HISTORY_TURNS`] turns and [`MAX_CONTEXT_IMAGES`] context images; more is an
//! error, never a truncation.

use super::chat_message::{ChatMessage, ContentPart, ImageUrl, Role};
use super::prompt_error::PromptError;
use super::rgb_image::RgbImage;

/// Most previous reasoning turns a prompt carries.
pub const MAX_HISTORY_TURNS: usize = 3;
/// Most context images (earlier observations) a prompt carries.
pub const MAX_CONTEXT_IMAGES: usize = 3;

/// An example valid MOVE output, shown in the system prompt (a test parses it).
pub const EXAMPLE_MOVE: &str = "<think>I moved forward about 2.1 meters and turned left about 90 degrees. \
I am in a hallway; the <prev_obj>wooden door|[180,520]</prev_obj> I passed is on my left and a \
<obj>blue sofa|[505,610]</obj> is ahead. Subtask 1 is complete; subtask 2 asks me to walk past the sofa. \
I will walk to the <target>rug beside the sofa|[540,820]</target>.</think>\n\
{\"subtask\": \"walk past the blue sofa\", \"action\": \"MOVE\", \"target\": {\"label\": \"rug beside the sofa\", \
\"point\": [540, 820]}}";

/// An example valid TURN output without a target.
pub const EXAMPLE_TURN: &str = "<think>I have not moved yet. I face a wall with a \
<obj>painting|[500,300]</obj>; the kitchen is not visible. Nothing is done yet. I need to find the kitchen \
behind me.</think>\n{\"subtask\": \"go to the kitchen\", \"action\": \"TURN\", \"direction\": \"around\"}";

/// An example valid STOP output.
pub const EXAMPLE_STOP: &str = "<think>I moved forward about 1.4 meters. I stand next to the \
<prev_obj>bed|[500,700]</prev_obj>. Every subtask is complete.</think>\n\
{\"subtask\": \"stop next to the bed\", \"action\": \"STOP\"}";

/// The system message: the protocol, exactly as [`super::parse_decision`] and
/// [`super::parse_motion_sentence`] enforce it.
pub fn system_prompt() -> String {
    format!(
        "You are the high-level planner of a wheeled robot that follows a natural-language navigation \
instruction indoors.

Observation: every image is a stitched view of three cameras side by side, left | front | right. All \
coordinates are normalized integers over the whole stitched image: x from 0 (left edge) to 1000 (right edge), \
y from 0 (top edge) to 1000 (bottom edge).

Answer in exactly this format: one <think>...</think> block, then one JSON object, then nothing else.

Inside <think>, reason in four ordered stages:
1. History Recall: the first sentence states your recent motion in exactly one of these forms:
   \"I have not moved yet.\"
   \"I moved forward about D meters.\"
   \"I turned left about A degrees.\" / \"I turned right about A degrees.\" / \"I turned around.\"
   \"I moved forward about D meters and turned left about A degrees.\" (or right, or \"and turned around\")
   where D is in meters with one decimal and A is whole degrees; when you collided, add \", with N collisions\" \
before the final period. Then summarize the landmarks observed so far.
2. Current Perception: describe the scene and your orientation, and ground the visible instruction-relevant \
evidence: a newly confirmed entity as <obj>LABEL|[X,Y]</obj>, a previously grounded entity that reappears as \
<prev_obj>LABEL|[X,Y]</prev_obj>, with [X,Y] its location in the current image.
3. Progress Estimation: which requirements are satisfied, whether the current subtask is complete, what remains.
4. Future Planning: the next local objective, from the earliest unfinished instruction condition.
Tags never nest; X and Y are integers in [0,1000].

Then choose one action:
- MOVE: walk to a visible walkable destination (the pixel goal). JSON:
  {{\"subtask\": \"...\", \"action\": \"MOVE\", \"target\": {{\"label\": \"...\", \"point\": [X, Y]}}}}
- TURN: rotate in place by 90 degrees (\"left\", \"right\") or 180 degrees (\"around\"). JSON:
  {{\"subtask\": \"...\", \"action\": \"TURN\", \"direction\": \"left\"}}
  Add a \"target\" (same form as for MOVE) only when the destination you will walk to after the turn is visible \
in the current image.
- STOP: only when every instruction condition is satisfied. JSON: {{\"subtask\": \"...\", \"action\": \"STOP\"}} \
with no target.
A MOVE, or a TURN with a target, marks its destination in <think> with exactly one <target>LABEL|[X,Y]</target> \
whose label and point equal the JSON target's; any other decision has no <target> tag. \"subtask\" is the \
current subtask (non-empty). No other JSON keys are allowed.

Example (MOVE):
{EXAMPLE_MOVE}

Example (TURN):
{EXAMPLE_TURN}

Example (STOP):
{EXAMPLE_STOP}"
    )
}

/// Everything one decision's prompt shows the model.
#[derive(Debug, Clone, Copy)]
pub struct PromptInput<'a> {
    /// The navigation instruction (non-empty).
    pub instruction: &'a str,
    /// The ordered subtasks (numbered from 1 in the prompt); each non-empty.
    pub subtasks: &'a [String],
    /// Up to [`MAX_HISTORY_TURNS`] previous reasoning turns (full assistant outputs), oldest first.
    pub history: &'a [String],
    /// Up to [`MAX_CONTEXT_IMAGES`] stitched images of earlier decision steps, oldest first.
    pub context_images: &'a [RgbImage<'a>],
    /// The current stitched left|front|right image.
    pub current: RgbImage<'a>,
}

fn image_part(img: &RgbImage<'_>, what: String) -> Result<ContentPart, PromptError> {
    let url = img.data_url().map_err(|e| match e {
        PromptError::BadImage { reason, .. } => PromptError::BadImage { what, reason },
        other => other,
    })?;
    Ok(ContentPart::ImageUrl {
        image_url: ImageUrl { url },
    })
}

fn text_part(s: impl Into<String>) -> ContentPart {
    ContentPart::Text { text: s.into() }
}

/// Builds the chat messages for one decision (layout in the module docs). Errors on an empty instruction,
/// subtask or history turn, on more than 3 turns or 3 context images, and on an image that fails to encode.
///
/// ```
/// use gvln_env::protocol::{build_messages, PromptInput, RgbImage, Role};
/// let pixels = vec![128u8; 6 * 2 * 3];
/// let subtasks = vec!["leave the room".to_owned()];
/// let input = PromptInput {
///     instruction: "Leave the room.",
///     subtasks: &subtasks,
///     history: &[],
///     context_images: &[],
///     current: RgbImage::new(6, 2, &pixels).unwrap(),
/// };
/// let messages = build_messages(&input).unwrap();
/// assert_eq!(messages[0].role, Role::System);
/// let wire = serde_json::to_value(&messages).unwrap();
/// assert_eq!(wire[1]["content"][2]["type"], "image_url");
/// ```
pub fn build_messages(input: &PromptInput<'_>) -> Result<Vec<ChatMessage>, PromptError> {
    if input.history.len() > MAX_HISTORY_TURNS {
        return Err(PromptError::TooManyHistoryTurns {
            given: input.history.len(),
            max: MAX_HISTORY_TURNS,
        });
    }
    if input.context_images.len() > MAX_CONTEXT_IMAGES {
        return Err(PromptError::TooManyContextImages {
            given: input.context_images.len(),
            max: MAX_CONTEXT_IMAGES,
        });
    }
    if input.instruction.trim().is_empty() {
        return Err(PromptError::EmptyInstruction);
    }
    for (i, s) in input.subtasks.iter().enumerate() {
        if s.trim().is_empty() {
            return Err(PromptError::EmptyText {
                what: format!("subtasks[{i}]"),
            });
        }
    }
    for (i, s) in input.history.iter().enumerate() {
        if s.trim().is_empty() {
            return Err(PromptError::EmptyText {
                what: format!("history[{i}]"),
            });
        }
    }

    let mut intro = format!("Instruction: {}\n", input.instruction.trim());
    if !input.subtasks.is_empty() {
        intro.push_str("Subtasks:\n");
        for (i, s) in input.subtasks.iter().enumerate() {
            intro.push_str(&format!("{}. {}\n", i + 1, s.trim()));
        }
    }
    let mut first = vec![text_part(intro)];
    if !input.context_images.is_empty() {
        first.push(text_part("Context images from earlier decision steps, oldest first:"));
        for (i, img) in input.context_images.iter().enumerate() {
            first.push(text_part(format!("Context image {}:", i + 1)));
            first.push(image_part(img, format!("context[{i}]"))?);
        }
    }
    let current = vec![
        text_part("Current observation (stitched left | front | right):"),
        image_part(&input.current, "current".to_owned())?,
        text_part("Give your decision: one <think> block, then one JSON object."),
    ];

    let mut messages = vec![ChatMessage::text(Role::System, system_prompt())];
    if input.history.is_empty() {
        first.extend(current);
        messages.push(ChatMessage {
            role: Role::User,
            content: first,
        });
        return Ok(messages);
    }
    messages.push(ChatMessage {
        role: Role::User,
        content: first,
    });
    for (i, turn) in input.history.iter().enumerate() {
        if i > 0 {
            messages.push(ChatMessage::text(Role::User, "Next decision step."));
        }
        messages.push(ChatMessage::text(Role::Assistant, turn.clone()));
    }
    messages.push(ChatMessage {
        role: Role::User,
        content: current,
    });
    Ok(messages)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::{claim_from_think, parse_decision, Action, MotionClaim};
    use base64::Engine;

    fn rgb(w: u32, h: u32, seed: u8) -> Vec<u8> {
        (0..w * h * 3)
            .map(|i| (i as u8).wrapping_mul(31).wrapping_add(seed))
            .collect()
    }

    #[test]
    fn examples_in_the_system_prompt_are_valid_outputs() {
        let sys = system_prompt();
        for ex in [EXAMPLE_MOVE, EXAMPLE_TURN, EXAMPLE_STOP] {
            assert!(sys.contains(ex));
            let d = parse_decision(ex).unwrap_or_else(|e| panic!("{e}: {ex}"));
            claim_from_think(&d.think).unwrap();
        }
        assert!(matches!(
            parse_decision(EXAMPLE_MOVE).unwrap().action,
            Action::Move { .. }
        ));
        assert_eq!(
            claim_from_think(&parse_decision(EXAMPLE_TURN).unwrap().think).unwrap(),
            MotionClaim::NotMoved
        );
        // The schemas in the text are the ones the parser accepts (the {{ }} escapes rendered as braces).
        for needle in [
            "<obj>LABEL|[X,Y]</obj>",
            "<prev_obj>LABEL|[X,Y]</prev_obj>",
            "<target>LABEL|[X,Y]</target>",
        ] {
            assert!(sys.contains(needle), "{needle}");
        }
        assert!(sys.contains("{\"subtask\": \"...\", \"action\": \"STOP\"}"));
    }

    #[test]
    fn layout_alternates_roles_and_carries_all_images() {
        let (a, b, c) = (rgb(4, 2, 1), rgb(4, 2, 2), rgb(6, 3, 3));
        let ctx = [RgbImage::new(4, 2, &a).unwrap(), RgbImage::new(4, 2, &b).unwrap()];
        let subtasks = vec!["exit the bedroom".to_owned(), "stop at the sofa".to_owned()];
        let history = vec!["turn one".to_owned(), "turn two".to_owned(), "turn three".to_owned()];
        let input = PromptInput {
            instruction: "Leave the bedroom and stop at the sofa.",
            subtasks: &subtasks,
            history: &history,
            context_images: &ctx,
            current: RgbImage::new(6, 3, &c).unwrap(),
        };
        let msgs = build_messages(&input).unwrap();
        let roles: Vec<Role> = msgs.iter().map(|m| m.role).collect();
        use Role::*;
        assert_eq!(
            roles,
            vec![System, User, Assistant, User, Assistant, User, Assistant, User]
        );
        assert_eq!(msgs[1].image_count(), 2);
        assert_eq!(msgs[7].image_count(), 1);
        assert!(msgs[1]
            .joined_text()
            .contains("1. exit the bedroom\n2. stop at the sofa"));
        assert_eq!(msgs[6].joined_text(), "turn three");

        // OpenAI wire format, checked on the JSON value; the PNG decodes back to the same pixels.
        let v = serde_json::to_value(&msgs).unwrap();
        assert_eq!(v[0]["role"], "system");
        assert!(v[0]["content"].is_string());
        assert_eq!(v[2]["content"], "turn one");
        let parts = v[7]["content"].as_array().unwrap();
        assert_eq!(parts[1]["type"], "image_url");
        let url = parts[1]["image_url"]["url"].as_str().unwrap();
        let b64 = url.strip_prefix("data:image/png;base64,").unwrap();
        let png_bytes = base64::engine::general_purpose::STANDARD.decode(b64).unwrap();
        let mut reader = png::Decoder::new(std::io::Cursor::new(png_bytes)).read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height, info.color_type), (6, 3, png::ColorType::Rgb));
        assert_eq!(&buf[..info.buffer_size()], c.as_slice());
    }

    #[test]
    fn without_history_the_current_image_joins_the_first_message() {
        let c = rgb(2, 2, 0);
        let input = PromptInput {
            instruction: "Go.",
            subtasks: &[],
            history: &[],
            context_images: &[],
            current: RgbImage::new(2, 2, &c).unwrap(),
        };
        let msgs = build_messages(&input).unwrap();
        assert_eq!(msgs.len(), 2);
        assert_eq!(msgs[1].image_count(), 1);
    }

    #[test]
    fn limits_and_bad_inputs_are_errors() {
        let c = rgb(2, 2, 0);
        let img = RgbImage::new(2, 2, &c).unwrap();
        let four = vec!["t".to_owned(); 4];
        let base = PromptInput {
            instruction: "Go.",
            subtasks: &[],
            history: &[],
            context_images: &[],
            current: img,
        };
        let e = build_messages(&PromptInput { history: &four, ..base }).unwrap_err();
        assert_eq!(e, PromptError::TooManyHistoryTurns { given: 4, max: 3 });
        let imgs = [img; 4];
        let e = build_messages(&PromptInput {
            context_images: &imgs,
            ..base
        })
        .unwrap_err();
        assert_eq!(e, PromptError::TooManyContextImages { given: 4, max: 3 });
        assert_eq!(
            build_messages(&PromptInput {
                instruction: "  ",
                ..base
            })
            .unwrap_err(),
            PromptError::EmptyInstruction
        );
        let empty = vec![" ".to_owned()];
        assert!(matches!(
            build_messages(&PromptInput {
                subtasks: &empty,
                ..base
            })
            .unwrap_err(),
            PromptError::EmptyText { .. }
        ));
        assert!(RgbImage::new(2, 2, &c[..11]).is_err());
        assert!(RgbImage::new(0, 2, &[]).is_err());
    }
}
