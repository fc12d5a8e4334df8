//! [`Vocabulary`]: the R2R word list and tokenizer that fill `instruction_tokens`.

use std::collections::{BTreeSet, HashMap};

use crate::error::{EnvError, Result};

/// Padding token; always id 0 (VLN-CE pads `instruction_tokens` with 0).
pub const PAD_TOKEN: &str = "<pad>";
/// Unknown-word token.
pub const UNK_TOKEN: &str = "<unk>";

/// A word list with the R2R tokenizer (`instruction_vocab.word_list` in VLN-CE files).
///
/// Tokenization follows the R2R `Tokenizer.split_sentence` that VLN-CE's R2R vocabulary came from:
/// lowercase; split into runs of word characters (alphanumeric or `_`) and runs of other
/// characters; drop whitespace; a punctuation run is split into single characters unless it is all
/// full stops (`"..."` stays one token). So `"Don't stop, go!"` gives
/// `don ' t stop , go !`. One deliberate difference: a non-word run containing whitespace between
/// punctuation (`". ,"`) is split at the whitespace first, where R2R kept it as one token.
#[derive(Clone, Debug, PartialEq)]
pub struct Vocabulary {
    word_list: Vec<String>,
    index: HashMap<String, u32>,
    unk_id: u32,
}

impl Vocabulary {
    /// A vocabulary from an existing word list. `word_list[0]` must be `<pad>` and `<unk>` must be
    /// present (ASCII case-insensitive, so `<PAD>`/`<UNK>` are accepted); words must be unique.
    pub fn from_word_list(word_list: Vec<String>) -> Result<Self> {
        if !word_list.first().is_some_and(|w| w.eq_ignore_ascii_case(PAD_TOKEN)) {
            return Err(EnvError::Invalid(format!(
                "instruction_vocab.word_list[0] must be `{PAD_TOKEN}` (padding id 0), found {:?}",
                word_list.first()
            )));
        }
        let mut index = HashMap::with_capacity(word_list.len());
        for (i, w) in word_list.iter().enumerate() {
            let id = u32::try_from(i).map_err(|_| EnvError::Invalid("word list longer than u32::MAX".into()))?;
            if index.insert(w.clone(), id).is_some() {
                return Err(EnvError::Invalid(format!(
                    "instruction_vocab.word_list[{i}] = {w:?} is a duplicate"
                )));
            }
        }
        let unk_id = word_list
            .iter()
            .position(|w| w.eq_ignore_ascii_case(UNK_TOKEN))
            .ok_or_else(|| EnvError::Invalid(format!("instruction_vocab.word_list has no `{UNK_TOKEN}`")))?
            as u32;
        Ok(Self {
            word_list,
            index,
            unk_id,
        })
    }

    /// Builds a vocabulary from texts: `<pad>` (0), `<unk>` (1), then every token of the texts
    /// once, sorted (deterministic regardless of text order).
    pub fn build<'a>(texts: impl IntoIterator<Item = &'a str>) -> Self {
        let mut words = BTreeSet::new();
        for t in texts {
            words.extend(Self::tokenize(t));
        }
        words.remove(PAD_TOKEN);
        words.remove(UNK_TOKEN);
        let list = [PAD_TOKEN.to_string(), UNK_TOKEN.to_string()]
            .into_iter()
            .chain(words)
            .collect();
        Self::from_word_list(list).expect("built word list is well formed")
    }

    /// The word list; a token id is an index into it.
    pub fn word_list(&self) -> &[String] {
        &self.word_list
    }

    /// Number of words, including `<pad>` and `<unk>`.
    pub fn len(&self) -> usize {
        self.word_list.len()
    }

    /// Always false (a vocabulary holds at least `<pad>` and `<unk>`).
    pub fn is_empty(&self) -> bool {
        self.word_list.is_empty()
    }

    /// The padding id (0).
    pub fn pad_id(&self) -> u32 {
        0
    }

    /// The id of `<unk>`.
    pub fn unk_id(&self) -> u32 {
        self.unk_id
    }

    /// Id of one (already tokenized) word; `<unk>`'s id if absent.
    pub fn id(&self, word: &str) -> u32 {
        self.index.get(word).copied().unwrap_or(self.unk_id)
    }

    /// The word of an id, if in range.
    pub fn word(&self, id: u32) -> Option<&str> {
        self.word_list.get(id as usize).map(String::as_str)
    }

    /// Token ids of `text` (unpadded).
    pub fn encode(&self, text: &str) -> Vec<u32> {
        Self::tokenize(text).iter().map(|w| self.id(w)).collect()
    }

    /// Token ids of `text` padded with 0 to exactly `len` (VLN-CE R2R files use 200). Errors if the
    /// text has more than `len` tokens (nothing is truncated silently).
    pub fn encode_padded(&self, text: &str, len: usize) -> Result<Vec<u32>> {
        let mut ids = self.encode(text);
        if ids.len() > len {
            return Err(EnvError::Invalid(format!(
                "instruction has {} tokens, more than the {len} allowed",
                ids.len()
            )));
        }
        ids.resize(len, 0);
        Ok(ids)
    }

    /// Splits `text` into lowercase words and punctuation (see the type docs).
    pub fn tokenize(text: &str) -> Vec<String> {
        let lower = text.to_lowercase();
        let is_word = |c: char| c.is_alphanumeric() || c == '_';
        let mut out = Vec::new();
        let mut rest = lower.as_str();
        while let Some(c) = rest.chars().next() {
            let word = is_word(c);
            let end = rest.find(|ch: char| is_word(ch) != word).unwrap_or(rest.len());
            let (run, tail) = rest.split_at(end);
            if word {
                out.push(run.to_string());
            } else {
                for piece in run.split_whitespace() {
                    let all_stops = piece.chars().all(|ch| ch == '.');
                    if !all_stops && piece.chars().all(|ch| ch.is_ascii_punctuation()) {
                        out.extend(piece.chars().map(String::from));
                    } else {
                        out.push(piece.to_string());
                    }
                }
            }
            rest = tail;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toks(s: &str) -> Vec<String> {
        Vocabulary::tokenize(s)
    }

    #[test]
    fn tokenizer_splits_words_and_punctuation_like_r2r() {
        assert_eq!(
            toks("Walk past the Sofa, then turn left!"),
            ["walk", "past", "the", "sofa", ",", "then", "turn", "left", "!"]
        );
        assert_eq!(toks("Don't stop..."), ["don", "'", "t", "stop", "..."]);
        assert_eq!(toks("  wait?!  go_on  "), ["wait", "?", "!", "go_on"]);
        assert_eq!(toks("room 2-3"), ["room", "2", "-", "3"]);
        assert!(toks(" \t\n").is_empty());
    }

    #[test]
    fn encode_uses_unk_and_pad() {
        let v = Vocabulary::build(["Turn left.", "turn right"]);
        assert_eq!(v.word_list(), ["<pad>", "<unk>", ".", "left", "right", "turn"]);
        assert_eq!(v.encode("Turn LEFT at the sofa."), [5, 3, 1, 1, 1, 2]);
        assert_eq!(v.encode_padded("turn left", 4).unwrap(), [5, 3, 0, 0]);
        assert!(v.encode_padded("turn left turn", 2).is_err());
        assert_eq!(v.word(5), Some("turn"));
        assert_eq!(v.word(6), None);
    }

    #[test]
    fn word_list_validation() {
        let w = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert!(Vocabulary::from_word_list(w(&["<unk>", "<pad>"])).is_err());
        assert!(Vocabulary::from_word_list(w(&["<pad>", "a"])).is_err());
        assert!(Vocabulary::from_word_list(w(&["<pad>", "<unk>", "a", "a"])).is_err());
        let v = Vocabulary::from_word_list(w(&["<PAD>", "a", "<UNK>"])).unwrap();
        assert_eq!(v.unk_id(), 2);
        assert_eq!(v.encode("a b"), [1, 2]);
    }
}
