//! Commands as the model reads them: words, truncated or padded to T = 40, with a mask.
//!
//! Tokenisation (docs/model.md, "Input preprocessing"):
//! - split on whitespace (any Unicode whitespace, as `str::split_whitespace`);
//! - case is kept (GloVe 840B is cased: "Park" and "park" are different vectors);
//! - leading and trailing ASCII punctuation is stripped from each word, so "car." and
//!   "(car" look up "car"; inner punctuation stays ("u-turn", "don't", "3.5m");
//! - a word that is only punctuation ("-", "...", ",") is dropped;
//! - non-ASCII characters are kept as they are (curly quotes included).
//!
//! The command-length buckets of the paper count whitespace-separated words of the raw
//! command (`length_bucket.rs`), not these tokens; the two differ only for punctuation-only
//! words.

use std::collections::HashSet;

/// The paper's maximum command length T.
pub const MAX_WORDS: usize = 40;

/// A command as `len` slots: the first words of the command, then padding.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Tokens {
    /// One entry per slot; padding slots hold the empty string.
    pub words: Vec<String>,
    /// True for real words, false for padding (the model's `word_mask`).
    pub mask: Vec<bool>,
}

impl Tokens {
    /// How many slots hold real words.
    pub fn real_len(&self) -> usize {
        self.mask.iter().filter(|&&m| m).count()
    }

    /// The real words (the padding is always at the end).
    pub fn real_words(&self) -> &[String] {
        &self.words[..self.real_len()]
    }
}

/// One word of a command as looked up: ASCII punctuation stripped from both ends; `None`
/// when nothing is left.
pub fn normalise_word(word: &str) -> Option<&str> {
    let w = word.trim_matches(|c: char| c.is_ascii_punctuation());
    (!w.is_empty()).then_some(w)
}

/// All words of a command, in order, untruncated.
pub fn words(command: &str) -> Vec<String> {
    command
        .split_whitespace()
        .filter_map(normalise_word)
        .map(str::to_string)
        .collect()
}

/// The first `max_words` words of `command`, padded to exactly `max_words` slots.
pub fn tokenize(command: &str, max_words: usize) -> Tokens {
    let mut words: Vec<String> = command
        .split_whitespace()
        .filter_map(normalise_word)
        .take(max_words)
        .map(str::to_string)
        .collect();
    let real = words.len();
    words.resize(max_words, String::new());
    let mut mask = vec![true; real];
    mask.resize(max_words, false);
    Tokens { words, mask }
}

/// Every word of every command (untruncated, so the vocabulary and a GloVe cache built
/// from it stay valid whatever T is).
pub fn vocabulary<'a>(commands: impl IntoIterator<Item = &'a str>) -> HashSet<String> {
    commands.into_iter().flat_map(words).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn punctuation_is_stripped_at_word_ends_only() {
        assert_eq!(
            words("Park behind the car. Then, make a U-turn (carefully)!"),
            [
                "Park",
                "behind",
                "the",
                "car",
                "Then",
                "make",
                "a",
                "U-turn",
                "carefully"
            ]
        );
        assert_eq!(
            words("don't stop -- \"now\" ... 3.5m"),
            ["don't", "stop", "now", "3.5m"]
        );
        assert_eq!(words("  \t\n "), Vec::<String>::new());
        assert_eq!(words("“quoted”"), ["“quoted”"]);
        assert_eq!(normalise_word("..."), None);
        assert_eq!(normalise_word("'s"), Some("s"));
    }

    #[test]
    fn case_is_kept() {
        assert_eq!(words("Follow THE van"), ["Follow", "THE", "van"]);
    }

    #[test]
    fn short_commands_are_padded_with_a_false_mask() {
        let t = tokenize("turn left.", MAX_WORDS);
        assert_eq!(t.words.len(), MAX_WORDS);
        assert_eq!(t.mask.len(), MAX_WORDS);
        assert_eq!(t.real_len(), 2);
        assert_eq!(t.real_words(), ["turn", "left"]);
        assert!(t.words[2..].iter().all(String::is_empty));
        assert!(!t.mask[2]);
        let empty = tokenize("", 4);
        assert_eq!((empty.words.len(), empty.real_len()), (4, 0));
    }

    #[test]
    fn long_commands_are_truncated() {
        let command: Vec<String> = (0..50).map(|i| format!("w{i}")).collect();
        let t = tokenize(&command.join(" "), MAX_WORDS);
        assert_eq!(t.real_len(), MAX_WORDS);
        assert_eq!(t.words[39], "w39");
        assert!(t.mask.iter().all(|&m| m));
        assert_eq!(tokenize("a b c", 0), Tokens::default());
    }

    #[test]
    fn vocabulary_of_commands() {
        let v = vocabulary(["Park here.", "park, here", "stop!"]);
        let mut v: Vec<&str> = v.iter().map(String::as_str).collect();
        v.sort();
        assert_eq!(v, ["Park", "here", "park", "stop"]);
    }
}
