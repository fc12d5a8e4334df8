//! [`ChatMessage`]: one OpenAI chat-completions message (text and `image_url` content parts).

use serde::{Deserialize, Serialize, Serializer};

/// Who speaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// The system message (the protocol).
    System,
    /// The environment: instruction, observations.
    User,
    /// The model's previous turns.
    Assistant,
}

/// The `image_url` object of a content part.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ImageUrl {
    /// A `data:image/png;base64,...` URL (or any URL the server accepts).
    pub url: String,
}

/// One content part, serialised as `{"type": "text", "text": ...}` or
/// `{"type": "image_url", "image_url": {"url": ...}}`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ContentPart {
    /// Text.
    Text {
        /// The text.
        text: String,
    },
    /// An image.
    ImageUrl {
        /// Where it is.
        image_url: ImageUrl,
    },
}

/// One chat message. A message whose content is a single text part serialises its content as a plain string
/// (what every OpenAI-compatible server accepts for system and assistant messages); otherwise as the array
/// of parts.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ChatMessage {
    /// Who speaks.
    pub role: Role,
    /// The content parts, in order.
    #[serde(serialize_with = "serialize_content")]
    pub content: Vec<ContentPart>,
}

impl ChatMessage {
    /// A message with one text part.
    pub fn text(role: Role, text: impl Into<String>) -> Self {
        Self {
            role,
            content: vec![ContentPart::Text { text: text.into() }],
        }
    }

    /// The concatenated text parts.
    pub fn joined_text(&self) -> String {
        self.content
            .iter()
            .filter_map(|p| match p {
                ContentPart::Text { text } => Some(text.as_str()),
                ContentPart::ImageUrl { .. } => None,
            })
            .collect()
    }

    /// The number of image parts.
    pub fn image_count(&self) -> usize {
        self.content
            .iter()
            .filter(|p| matches!(p, ContentPart::ImageUrl { .. }))
            .count()
    }
}

fn serialize_content<S: Serializer>(content: &[ContentPart], s: S) -> Result<S::Ok, S::Error> {
    match content {
        [ContentPart::Text { text }] => s.serialize_str(text),
        parts => parts.serialize(s),
    }
}
