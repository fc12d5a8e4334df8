//! ν, the label normalisation every label comparison of the protocol goes through.

use unicode_normalization::UnicodeNormalization;

/// ν: the canonical form in which two labels are compared (DESIGN §5).
///
/// Steps, in order:
/// 1. Unicode NFKC (full-width letters and compatibility forms fold to their plain form, `ﬁ` → `fi`);
/// 2. Unicode lowercase (`str::to_lowercase`), then NFKC again, because lowercasing can leave a
///    non-normalised sequence (`İ` → `i` + combining dot);
/// 3. every run of Unicode whitespace becomes one ASCII space, leading and trailing whitespace is dropped;
/// 4. trailing punctuation is removed: ASCII punctuation and the common Unicode sentence marks
///    (`。 、 ， ！ ？ … « » “ ” ‘ ’ ¡ ¿ – —`), repeatedly, together with any whitespace they expose.
///
/// ν is idempotent (`nu(&nu(s)) == nu(s)`, a property test), and never panics. Inner punctuation is kept:
/// `"arm-chair."` → `"arm-chair"`.
pub fn nu(s: &str) -> String {
    let folded: String = s.nfkc().collect::<String>().to_lowercase().nfkc().collect();
    let mut out = String::with_capacity(folded.len());
    for word in folded.split_whitespace() {
        if !out.is_empty() {
            out.push(' ');
        }
        out.push_str(word);
    }
    loop {
        let trimmed = out.trim_end_matches(|c: char| is_trailing_punct(c) || c.is_whitespace());
        if trimmed.len() == out.len() {
            break;
        }
        let keep = trimmed.len();
        out.truncate(keep);
    }
    out
}

/// The punctuation ν strips from the end of a label.
fn is_trailing_punct(c: char) -> bool {
    c.is_ascii_punctuation()
        || matches!(
            c,
            '。' | '、'
                | '，'
                | '！'
                | '？'
                | '…'
                | '«'
                | '»'
                | '“'
                | '”'
                | '‘'
                | '’'
                | '¡'
                | '¿'
                | '–'
                | '—'
        )
}

#[cfg(test)]
mod tests {
    use super::nu;
    use proptest::prelude::*;

    #[test]
    fn folds_case_width_space_and_trailing_punctuation() {
        assert_eq!(nu("  Wooden   Chair. "), "wooden chair");
        assert_eq!(nu("ＣＨＡＩＲ"), "chair");
        assert_eq!(nu("door!?"), "door");
        assert_eq!(nu("arm-chair."), "arm-chair");
        assert_eq!(nu("sofa\t\n bed"), "sofa bed");
        assert_eq!(nu("table …"), "table");
        assert_eq!(nu("ﬁre place"), "fire place");
        assert_eq!(nu("..."), "");
        assert_eq!(nu(""), "");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        #[test]
        fn is_idempotent(s in "\\PC{0,24}") {
            let once = nu(&s);
            prop_assert_eq!(nu(&once), once.clone());
        }
    }
}
