//! The tokeniser: commands as the model reads them, and the one place a command is split
//! into words.
//!
//! [`Rules::Spacy`] (the default) is spaCy's English tokenizer, the rule set of
//! `spacy.blank("en")` and of `en_core_web_sm`'s tokenizer, which the RNR authors' loader
//! uses, ported to pure Rust (the tables in `text/spacy_en.rs` are generated from the
//! installed spaCy by `text/gen_spacy_en.py`):
//! - the text is cut into runs of whitespace and non-whitespace (Python's `str.isspace`);
//!   one space after a word belongs to it, any other whitespace run is a token of its own
//!   (as spaCy: a double space gives a `" "` token, a newline a `"\n"` token);
//! - each run: a tokenizer exception ("don't" -> "do" + "n't", "St.", "e.g.", "a.m.") is
//!   taken as it is; otherwise prefixes ("(", quotes, "$", ...) and suffixes (",", ".",
//!   "'s", units after digits, ...) are split off in spaCy's order, checking exceptions
//!   after each cut; the rest is kept whole if it is a URL, else split on infixes
//!   ("u-turn" -> "u" + "-" + "turn", "3-4", "a/b", "car.Then");
//! - spaCy's final pass re-joins exceptions that the affix rules had split.
//!
//! Case is kept (GloVe 840B is cased). Known differences from spaCy, none of which occurs
//! in the Talk2Car commands (the `tokenizer_spacy` dataset test compares every command,
//! and generated hard text, with spaCy itself): the URL rule uses the regex crate's
//! `\S`/`\w`/`\d` (Unicode, marginally different sets from Python's).
//!
//! [`Rules::WordsPunct`] and [`Rules::Whitespace`] are the earlier tokenisers, kept so
//! model files saved with them tokenise exactly as before.
//!
//! The command-length buckets of the paper count whitespace-separated words of the raw
//! command (`length_bucket.rs`), not these tokens.

use std::collections::{HashMap, HashSet};
use std::sync::OnceLock;

mod spacy_en;

pub use spacy_en::SPACY_VERSION;

/// The paper's maximum command length T.
pub const MAX_WORDS: usize = 40;

/// Which rules split a command into tokens.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Rules {
    /// spaCy's English tokenizer (the RNR authors' loader).
    #[default]
    Spacy,
    /// Split on whitespace; leading and trailing non-alphanumeric characters of each piece
    /// become tokens of their own, one per character ("(left)," -> "(", "left", ")", ",");
    /// inner punctuation stays ("don't", "U-turn").
    WordsPunct,
    /// Split on whitespace only.
    Whitespace,
}

/// The tokens of `text` under `rules`, untruncated. `lowercase` lower-cases the tokens
/// (for `Spacy` after splitting, so the split is the cased text's; for the two older rule
/// sets each whitespace piece before splitting, as they always did).
pub fn split(text: &str, rules: Rules, lowercase: bool) -> Vec<String> {
    match rules {
        Rules::Spacy => {
            let mut t = spacy_tokens(text);
            if lowercase {
                t.iter_mut().for_each(|w| *w = w.to_lowercase());
            }
            t
        }
        Rules::WordsPunct | Rules::Whitespace => legacy_tokens(text, rules, lowercase),
    }
}

/// A command as `len` slots: the first tokens of the command, then padding.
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

/// All tokens of a command (spaCy's rules), in order, untruncated.
pub fn words(command: &str) -> Vec<String> {
    spacy_tokens(command)
}

/// The first `max_words` tokens of `command` (spaCy's rules), padded to exactly
/// `max_words` slots.
pub fn tokenize(command: &str, max_words: usize) -> Tokens {
    let mut words = spacy_tokens(command);
    words.truncate(max_words);
    let real = words.len();
    words.resize(max_words, String::new());
    let mut mask = vec![true; real];
    mask.resize(max_words, false);
    Tokens { words, mask }
}

/// Every token of every command (untruncated, so the vocabulary and a GloVe cache built
/// from it stay valid whatever T is).
pub fn vocabulary<'a>(commands: impl IntoIterator<Item = &'a str>) -> HashSet<String> {
    commands.into_iter().flat_map(words).collect()
}

// ---------------------------------------------------------------------------------------
// The two earlier rule sets.

fn legacy_tokens(text: &str, rules: Rules, lowercase: bool) -> Vec<String> {
    let is_punct = |c: char| !c.is_alphanumeric();
    let mut out = Vec::new();
    for piece in text.split_whitespace() {
        let piece = if lowercase {
            piece.to_lowercase()
        } else {
            piece.to_string()
        };
        if rules == Rules::Whitespace {
            out.push(piece);
            continue;
        }
        let chars: Vec<char> = piece.chars().collect();
        let Some(start) = chars.iter().position(|&c| !is_punct(c)) else {
            out.extend(chars.iter().map(|c| c.to_string()));
            continue;
        };
        // A non-punctuation character exists, so `rposition` finds one.
        let end = chars
            .iter()
            .rposition(|&c| !is_punct(c))
            .map_or(start, |e| e)
            + 1;
        out.extend(chars[..start].iter().map(|c| c.to_string()));
        out.push(chars[start..end].iter().collect());
        out.extend(chars[end..].iter().map(|c| c.to_string()));
    }
    out
}

// ---------------------------------------------------------------------------------------
// spaCy's English tokenizer (spacy/tokenizer.pyx: `_tokenize_affixes`, `_split_affixes`,
// `_attach_tokens`, `_apply_special_cases`), over code points as Python indexes strings.

/// Sorted, disjoint code-point ranges.
type Class = &'static [(u32, u32)];

/// One prefix, suffix or infix pattern: `(?<=behind...)body(?=ahead)` / `(?!ahead)`, each
/// look-behind atom one character.
pub(crate) struct Rule {
    behind: &'static [Class],
    body: Body,
    /// `(negative, class)` of a one-character look-ahead.
    ahead: Option<(bool, Class)>,
}

pub(crate) enum Body {
    /// Alternatives, tried in order.
    Literals(&'static [&'static str]),
    /// One character of the class.
    Class(Class),
    /// `\.\.+`, greedy.
    DotRun,
}

fn in_class(c: char, class: Class) -> bool {
    let c = c as u32;
    class
        .binary_search_by(|&(lo, hi)| {
            if hi < c {
                std::cmp::Ordering::Less
            } else if lo > c {
                std::cmp::Ordering::Greater
            } else {
                std::cmp::Ordering::Equal
            }
        })
        .is_ok()
}

fn is_space(c: char) -> bool {
    in_class(c, spacy_en::WHITESPACE)
}

impl Rule {
    /// Where a match of this rule starting at `p` in `s` ends (the first one in the
    /// backtracking order of Python's `re`); `to_end`: it must end at `s.len()` (`$`).
    fn match_at(&self, s: &[char], p: usize, to_end: bool) -> Option<usize> {
        let n = self.behind.len();
        if p < n
            || !self
                .behind
                .iter()
                .enumerate()
                .all(|(k, class)| in_class(s[p - n + k], class))
        {
            return None;
        }
        let ok = |e: usize| {
            (!to_end || e == s.len())
                && self.ahead.is_none_or(|(negative, class)| {
                    let hit = s.get(e).is_some_and(|&c| in_class(c, class));
                    hit != negative
                })
        };
        let rest = &s[p..];
        match self.body {
            Body::Literals(lits) => lits.iter().find_map(|lit| {
                let mut e = p;
                for c in lit.chars() {
                    if s.get(e) != Some(&c) {
                        return None;
                    }
                    e += 1;
                }
                ok(e).then_some(e)
            }),
            Body::Class(class) => {
                (!rest.is_empty() && in_class(rest[0], class) && ok(p + 1)).then_some(p + 1)
            }
            Body::DotRun => {
                let run = rest.iter().take_while(|&&c| c == '.').count();
                (2..=run).rev().map(|k| p + k).find(|&e| ok(e))
            }
        }
    }
}

fn find_prefix(s: &[char]) -> usize {
    spacy_en::PREFIXES
        .iter()
        .find_map(|r| r.match_at(s, 0, false))
        .unwrap_or(0)
}

/// The longest literal of a rule list, in characters.
fn longest_literal(rules: &[Rule]) -> usize {
    rules
        .iter()
        .map(|r| match r.body {
            Body::Literals(lits) => lits.iter().map(|l| l.chars().count()).max().unwrap_or(0),
            Body::Class(_) => 1,
            Body::DotRun => 0,
        })
        .max()
        .unwrap_or(0)
}

/// `re.search` of the `$`-anchored suffix patterns: the leftmost start that any rule
/// matches to the end. Only the last few characters (the longest literal) or a trailing
/// run of dots can match, so only those starts are tried: linear in the text.
fn find_suffix(s: &[char]) -> usize {
    static LONGEST: OnceLock<usize> = OnceLock::new();
    let longest = *LONGEST.get_or_init(|| longest_literal(spacy_en::SUFFIXES));
    let dots = s.iter().rev().take_while(|&&c| c == '.').count();
    let lo = s.len().saturating_sub(longest);
    let dot_start = (dots >= 2).then(|| s.len() - dots).filter(|&d| d < lo);
    dot_start
        .into_iter()
        .chain(lo..s.len())
        .find(|&p| {
            spacy_en::SUFFIXES
                .iter()
                .any(|r| r.match_at(s, p, true).is_some())
        })
        .map_or(0, |p| s.len() - p)
}

/// Non-overlapping infix matches, left to right (`re.finditer`).
fn find_infixes(s: &[char]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut p = 0;
    while p < s.len() {
        match spacy_en::INFIXES
            .iter()
            .find_map(|r| r.match_at(s, p, false))
        {
            Some(e) => {
                out.push((p, e));
                p = e.max(p + 1);
            }
            None => p += 1,
        }
    }
    out
}

fn special(s: &[char]) -> Option<&'static [&'static str]> {
    static LONGEST: OnceLock<usize> = OnceLock::new();
    let longest = *LONGEST.get_or_init(|| {
        let keys = spacy_en::SPECIALS.iter().map(|(k, _)| k.chars().count());
        keys.max().unwrap_or(0)
    });
    if s.len() > longest {
        return None;
    }
    let key: String = s.iter().collect();
    spacy_en::SPECIALS
        .binary_search_by(|(k, _)| (*k).cmp(key.as_str()))
        .ok()
        .map(|i| spacy_en::SPECIALS[i].1)
}

/// spaCy's URL_MATCH: a URL with a host name, or with an IP address that is not a
/// private-network one (spaCy's look-aheads, checked where the address starts).
fn is_url(s: &[char]) -> bool {
    struct Url {
        host: regex::Regex,
        head: regex::Regex,
        ip: regex::Regex,
        excluded: regex::Regex,
    }
    static URL: OnceLock<Option<Url>> = OnceLock::new();
    let url = URL.get_or_init(|| {
        Some(Url {
            host: regex::Regex::new(spacy_en::URL_HOST_PATTERN).ok()?,
            head: regex::Regex::new(spacy_en::URL_HEAD_PATTERN).ok()?,
            ip: regex::Regex::new(spacy_en::URL_IP_PATTERN).ok()?,
            excluded: regex::Regex::new(spacy_en::URL_IP_EXCLUDED).ok()?,
        })
    });
    let Some(url) = url else {
        return false;
    };
    let text: String = s.iter().collect();
    if url.host.is_match(&text) {
        return true;
    }
    // The IP branch: the address starts at 0, after the protocol's "://" or after the
    // user part's "@"; Python backtracks through all of them, so try each.
    let starts = std::iter::once(0).chain(
        text.char_indices()
            .filter(|&(i, c)| c == '@' || (c == '/' && text[..i].ends_with(":/")))
            .map(|(i, c)| i + c.len_utf8()),
    );
    starts.into_iter().any(|q| {
        url.head.is_match(&text[..q])
            && url.ip.is_match(&text[q..])
            && !url.excluded.is_match(&text[q..])
    })
}

fn push(out: &mut Vec<String>, s: &[char]) {
    out.push(s.iter().collect());
}

/// `_split_affixes`: cuts prefixes and suffixes off `s`; returns what is left.
fn split_affixes<'a>(
    mut s: &'a [char],
    prefixes: &mut Vec<&'a [char]>,
    suffixes: &mut Vec<&'a [char]>,
    specials: bool,
) -> &'a [char] {
    let is_special = |t: &[char]| specials && special(t).is_some();
    let mut last = 0;
    while !s.is_empty() && s.len() != last {
        if is_special(s) {
            break;
        }
        last = s.len();
        let pre = find_prefix(s);
        if pre != 0 {
            let minus_pre = &s[pre..];
            if !minus_pre.is_empty() && is_special(minus_pre) {
                prefixes.push(&s[..pre]);
                s = minus_pre;
                break;
            }
        }
        let suf = find_suffix(&s[pre..]);
        if suf != 0 {
            let minus_suf = &s[..s.len() - suf];
            if !minus_suf.is_empty() && is_special(minus_suf) {
                suffixes.push(&s[s.len() - suf..]);
                s = minus_suf;
                break;
            }
        }
        if pre != 0 && suf != 0 && pre + suf <= s.len() {
            prefixes.push(&s[..pre]);
            suffixes.push(&s[s.len() - suf..]);
            s = &s[pre..s.len() - suf];
        } else if pre != 0 {
            prefixes.push(&s[..pre]);
            s = &s[pre..];
        } else if suf != 0 {
            suffixes.push(&s[s.len() - suf..]);
            s = &s[..s.len() - suf];
        }
    }
    s
}

/// `_tokenize` + `_attach_tokens` for one run of whitespace or non-whitespace.
fn tokenize_run(run: &[char], specials: bool, out: &mut Vec<String>) {
    if specials && let Some(orths) = special(run) {
        out.extend(orths.iter().map(|s| s.to_string()));
        return;
    }
    let (mut prefixes, mut suffixes) = (Vec::new(), Vec::new());
    let s = split_affixes(run, &mut prefixes, &mut suffixes, specials);
    for p in prefixes {
        push(out, p);
    }
    if !s.is_empty() {
        if let Some(orths) = special(s).filter(|_| specials) {
            out.extend(orths.iter().map(|s| s.to_string()));
        } else if is_url(s) {
            push(out, s);
        } else {
            let mut start = 0;
            for (is, ie) in find_infixes(s) {
                if is == 0 {
                    continue;
                }
                if is != start {
                    push(out, &s[start..is]);
                }
                if is != ie {
                    push(out, &s[is..ie]);
                }
                start = ie;
            }
            if start < s.len() {
                push(out, &s[start..]);
            }
        }
    }
    for x in suffixes.into_iter().rev() {
        push(out, x);
    }
}

/// `_tokenize_affixes`: the text cut into runs, each run tokenised.
fn tokenize_affixes(text: &str, specials: bool) -> Vec<Vec<String>> {
    let chars: Vec<char> = text.chars().collect();
    let mut runs = Vec::new();
    let Some(&first) = chars.first() else {
        return runs;
    };
    let mut in_ws = is_space(first);
    let mut start = 0;
    for (i, &c) in chars.iter().enumerate() {
        if is_space(c) != in_ws {
            if start < i {
                let mut out = Vec::new();
                tokenize_run(&chars[start..i], specials, &mut out);
                runs.push(out);
            }
            start = if c == ' ' { i + 1 } else { i };
            in_ws = !in_ws;
        }
    }
    if start < chars.len() {
        let mut out = Vec::new();
        tokenize_run(&chars[start..], specials, &mut out);
        runs.push(out);
    }
    runs
}

/// The exceptions that spaCy's final pass looks for (those the affix rules would split,
/// `faster_heuristics`): their tokens under the affix rules alone -> the exception,
/// indexed by first token.
type Patterns = HashMap<String, Vec<(Vec<String>, &'static [&'static str])>>;

fn special_patterns() -> &'static Patterns {
    static PATTERNS: OnceLock<Patterns> = OnceLock::new();
    PATTERNS.get_or_init(|| {
        let mut map: Patterns = HashMap::new();
        for &(key, orths) in spacy_en::SPECIALS {
            let chars: Vec<char> = key.chars().collect();
            if find_prefix(&chars) == 0
                && find_infixes(&chars).is_empty()
                && find_suffix(&chars) == 0
                && !key.contains(' ')
            {
                continue;
            }
            let tokens: Vec<String> = tokenize_affixes(key, false).concat();
            if let Some(first) = tokens.first() {
                map.entry(first.clone()).or_default().push((tokens, orths));
            }
        }
        map
    })
}

/// `_apply_special_cases` within one run (an exception never spans whitespace, so a match
/// across runs would not be replaced by spaCy either).
fn apply_special_cases(run: Vec<String>) -> Vec<String> {
    let patterns = special_patterns();
    // (len, start, orths) of every match.
    let mut matches = Vec::new();
    for start in 0..run.len() {
        for (pat, orths) in patterns.get(&run[start]).into_iter().flatten() {
            if run[start..].starts_with(pat) {
                matches.push((pat.len(), start, *orths));
            }
        }
    }
    if matches.is_empty() {
        return run;
    }
    // `_filter_special_spans`: longest first (then the later start), skipping a span whose
    // first or last token is taken.
    matches.sort_by_key(|&(len, start, _)| (len, start));
    let mut seen = vec![false; run.len()];
    let mut kept = Vec::new();
    for &(len, start, orths) in matches.iter().rev() {
        if !seen[start] && !seen[start + len - 1] {
            kept.push((start, len, orths));
        }
        seen[start..start + len].iter_mut().for_each(|s| *s = true);
    }
    kept.sort_by_key(|&(start, _, _)| start);
    let mut out = Vec::with_capacity(run.len());
    let mut i = 0;
    for (start, len, orths) in kept {
        out.extend(run[i..start].iter().cloned());
        out.extend(orths.iter().map(|s| s.to_string()));
        i = start + len;
    }
    out.extend(run[i..].iter().cloned());
    out
}

/// spaCy's English tokenizer (`spacy.blank("en")(text)`), token texts in order.
pub fn spacy_tokens(text: &str) -> Vec<String> {
    tokenize_affixes(text, true)
        .into_iter()
        .flat_map(apply_special_cases)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sp(text: &str) -> Vec<String> {
        spacy_tokens(text)
    }

    #[test]
    fn spacy_contractions_and_punctuation() {
        assert_eq!(sp("don't"), ["do", "n't"]);
        assert_eq!(sp("Don't stop"), ["Do", "n't", "stop"]);
        assert_eq!(sp("can't"), ["ca", "n't"]);
        assert_eq!(sp("won't"), ["wo", "n't"]);
        assert_eq!(sp("I'm here"), ["I", "'m", "here"]);
        assert_eq!(sp("it's"), ["it", "'s"]);
        assert_eq!(sp("you're"), ["you", "'re"]);
        assert_eq!(sp("we'll"), ["we", "'ll"]);
        assert_eq!(sp("they've"), ["they", "'ve"]);
        assert_eq!(sp("the car's door"), ["the", "car", "'s", "door"]);
        assert_eq!(sp("car."), ["car", "."]);
        assert_eq!(sp("don't."), ["do", "n't", "."]);
        assert_eq!(
            sp("Park behind the car."),
            ["Park", "behind", "the", "car", "."]
        );
        assert_eq!(
            sp("Then, make a U-turn (carefully)!"),
            [
                "Then",
                ",",
                "make",
                "a",
                "U",
                "-",
                "turn",
                "(",
                "carefully",
                ")",
                "!"
            ]
        );
        assert_eq!(sp("u-turn"), ["u", "-", "turn"]);
        assert_eq!(sp("car.Then"), ["car", ".", "Then"]);
        assert_eq!(sp("left.then"), ["left.then"]);
        assert_eq!(sp("\"now\" ..."), ["\"", "now", "\"", "..."]);
        assert_eq!(sp("wait..."), ["wait", "..."]);
        assert_eq!(sp("“quoted”"), ["“", "quoted", "”"]);
    }

    #[test]
    fn spacy_abbreviations_numbers_and_urls() {
        assert_eq!(sp("St."), ["St."]);
        assert_eq!(sp("Mr. Smith"), ["Mr.", "Smith"]);
        assert_eq!(sp("e.g."), ["e.g."]);
        assert_eq!(sp("e.g.,"), ["e.g.", ","]);
        assert_eq!(sp("(e.g.)"), ["(", "e.g.", ")"]);
        assert_eq!(sp("at 5 a.m."), ["at", "5", "a.m."]);
        assert_eq!(sp("U.S."), ["U.S."]);
        assert_eq!(sp("3.5m"), ["3.5", "m"]);
        assert_eq!(sp("10km"), ["10", "km"]);
        assert_eq!(sp("$5"), ["$", "5"]);
        assert_eq!(sp("3-4"), ["3", "-", "4"]);
        assert_eq!(sp("www.google.com."), ["www.google.com", "."]);
        assert_eq!(
            sp("see https://example.org/a-b"),
            ["see", "https://example.org/a-b"]
        );
        assert_eq!(sp("8.8.8.8:80/x"), ["8.8.8.8:80/x"]);
        assert_eq!(sp("10.0.0.1:80/x"), ["10.0.0.1:80", "/", "x"]);
        // Python backtracks out of the user part to an address that is not private.
        assert_eq!(
            sp("38.8.8.8:80/xu@172.16.0.1/p"),
            ["38.8.8.8:80/xu@172.16.0.1/p"]
        );
    }

    #[test]
    fn spacy_whitespace_runs() {
        assert_eq!(
            sp("  double  space\n x "),
            ["  ", "double", " ", "space", "\n ", "x"]
        );
        assert_eq!(sp("is. "), ["is", "."]);
        assert_eq!(sp(""), Vec::<String>::new());
        assert_eq!(sp(" "), [" "]);
    }

    #[test]
    fn spacy_never_panics_on_odd_unicode() {
        for s in [
            "\u{0}",
            "🚗🚕.",
            "a\u{301}.",
            "İ'S",
            "..",
            "'",
            "''",
            "-",
            "--x--",
            "\u{2028}x",
            "ﬁ.",
            "x:)",
            ":)",
            "$$$",
            "…",
            "((((",
            "a.b.c.D",
            "日本語。",
            "\u{ffff}",
        ] {
            let t = sp(s);
            let joined: String = t.concat();
            let squeezed: String = s.chars().filter(|&c| c != ' ').collect();
            assert_eq!(joined.replace(' ', ""), squeezed, "{s:?} -> {t:?}");
        }
    }

    #[test]
    fn spacy_is_linear_on_long_runs() {
        // spaCy: 20,000 "(", "x.x.…x", ".", 20,000 ")", "...".
        let long = "(".repeat(20_000) + &"x.".repeat(20_000) + &")".repeat(20_000) + "...";
        let t = sp(&long);
        assert_eq!(t.len(), 2 * 20_000 + 3);
        assert_eq!(t[20_001], ".");
        assert_eq!(t.last().map(String::as_str), Some("..."));
    }

    proptest::proptest! {
        /// Any text: no panic, and the tokens are the text less the spaces spaCy drops
        /// (one after a word); with every rule set.
        #[test]
        fn any_text_tokenises_to_its_own_characters(text in "\\PC{0,40}|[ a-z.'(),-]{0,40}") {
            let squeeze = |s: &str| s.replace(' ', "");
            proptest::prop_assert_eq!(squeeze(&sp(&text).concat()), squeeze(&text));
            for rules in [Rules::WordsPunct, Rules::Whitespace] {
                let plain: String = text.split_whitespace().collect();
                proptest::prop_assert_eq!(split(&text, rules, false).concat(), plain);
            }
            let _ = split(&text, Rules::Spacy, true);
        }
    }

    #[test]
    fn case_is_kept_unless_lowercase() {
        assert_eq!(words("Follow THE van"), ["Follow", "THE", "van"]);
        assert_eq!(
            split("Don't GO.", Rules::Spacy, true),
            ["do", "n't", "go", "."]
        );
    }

    #[test]
    fn legacy_rules_are_unchanged() {
        assert_eq!(
            split(
                "Park (behind) the red car, don't stop!  ...",
                Rules::WordsPunct,
                false
            ),
            [
                "Park", "(", "behind", ")", "the", "red", "car", ",", "don't", "stop", "!", ".",
                ".", "."
            ]
        );
        assert_eq!(
            split("Turn LEFT.", Rules::Whitespace, true),
            ["turn", "left."]
        );
        assert_eq!(
            split("(“x”)", Rules::WordsPunct, false),
            ["(", "“", "x", "”", ")"]
        );
    }

    #[test]
    fn short_commands_are_padded_with_a_false_mask() {
        let t = tokenize("turn left.", MAX_WORDS);
        assert_eq!(t.words.len(), MAX_WORDS);
        assert_eq!(t.mask.len(), MAX_WORDS);
        assert_eq!(t.real_len(), 3);
        assert_eq!(t.real_words(), ["turn", "left", "."]);
        assert!(t.words[3..].iter().all(String::is_empty));
        assert!(!t.mask[3]);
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
        assert_eq!(v, ["!", ",", ".", "Park", "here", "park", "stop"]);
    }
}
