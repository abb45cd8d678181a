//! The one grammar for names that become file names: user names (`events/<user>.jsonl`,
//! `drafts/<user>/`) and sample tokens (`<token>.png` in drafts and exports).
//!
//! A project folder may come from anyone, so a name is checked wherever it enters (CLI,
//! app, roster events, `project.json`, `samples.jsonl`, imports) and wherever it is read
//! back: a name that passes can never be a path (`/`, `..`), a hidden file, an option
//! (`-x`), or longer than a file name may be.

/// Longest user name: short enough for a log file name on any file system.
pub const MAX_USER_LEN: usize = 64;
/// Longest sample token (Talk2Car's are 32 hex digits): `<token>.png` must stay well
/// under the 255-byte file-name limit.
pub const MAX_TOKEN_LEN: usize = 128;

/// A name that breaks the grammar, and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{what} {shown} is not allowed: {why}")]
pub struct NameError {
    /// "user name" or "sample token".
    pub what: &'static str,
    /// The name as written, quoted and cut to a readable length.
    pub shown: String,
    pub why: String,
}

/// Checks a user name: 1-64 of `A-Z a-z 0-9 . _ -`, not starting with `.` or `-`.
pub fn check_user(name: &str) -> Result<(), NameError> {
    check("user name", name, MAX_USER_LEN)
}

/// Checks a sample token: 1-128 of `A-Z a-z 0-9 . _ -`, not starting with `.` or `-`.
pub fn check_token(token: &str) -> Result<(), NameError> {
    check("sample token", token, MAX_TOKEN_LEN)
}

fn check(what: &'static str, name: &str, max: usize) -> Result<(), NameError> {
    let fail = |why: String| {
        let mut shown: String = name.chars().take(40).collect();
        if shown.len() < name.len() {
            shown.push('…');
        }
        Err(NameError {
            what,
            shown: format!("{shown:?}"),
            why,
        })
    };
    if name.is_empty() {
        return fail("it is empty".into());
    }
    if name.len() > max {
        return fail(format!("it is {} bytes long (at most {max})", name.len()));
    }
    if let Some(c) = name.chars().find(|c| !allowed(*c)) {
        return fail(format!(
            "it contains {c:?}; only letters a-z and A-Z, digits, '.', '_' and '-' are allowed"
        ));
    }
    if let Some(c) = name.chars().next().filter(|c| *c == '.' || *c == '-') {
        return fail(format!("it starts with {c:?}"));
    }
    Ok(())
}

fn allowed(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ordinary_names_pass() {
        for n in ["ana", "rev-kim", "max.mustermann", "a_b", "A1", "x"] {
            check_user(n).unwrap();
        }
        for t in ["aba3dffa03a427439e86dcb7d4246c77", "regseg_test_12"] {
            check_token(t).unwrap();
        }
    }

    #[test]
    fn paths_hidden_files_options_and_long_names_fail_with_a_reason() {
        let cases = [
            ("../../evil", "'/'"),
            ("..", "starts with '.'"),
            (".hidden", "starts with '.'"),
            ("-rf", "starts with '-'"),
            ("a/b", "'/'"),
            ("a\\b", "'\\\\'"),
            ("", "empty"),
            ("zoë", "'ë'"),
            ("a b", "' '"),
            ("nul\0", "'\\0'"),
        ];
        for (name, why) in cases {
            let e = check_user(name).unwrap_err().to_string();
            assert!(e.contains(why), "{name:?}: {e}");
            assert!(e.starts_with("user name"), "{e}");
        }
        let long = "a".repeat(300);
        let e = check_token(&long).unwrap_err().to_string();
        assert!(e.contains("300 bytes long (at most 128)"), "{e}");
        assert!(e.len() < 200, "the message quotes a cut name: {e}");
        assert!(check_user(&"a".repeat(65)).is_err());
        check_user(&"a".repeat(64)).unwrap();
    }
}
