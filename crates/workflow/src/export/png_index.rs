//! The plain export: `masks/<command token>.png` (the project's 1-bit grayscale PNG, any
//! value > 0 is foreground) and `index.csv` with one row per sample (RFC 4180 quoting).
//!
//! A token is used as the file name as it is when it holds only ASCII letters, digits,
//! `-` and `_` (every Talk2Car token does); any other byte is written `%XX`, so a name
//! never leaves the folder and two tokens never share a file.

use std::fmt::Write as _;

use super::select::Selection;

pub const MASK_DIR: &str = "masks";
pub const INDEX_FILE: &str = "index.csv";

pub const COLUMNS: [&str; 14] = [
    "command_token",
    "split",
    "category",
    "state",
    "revision",
    "mask",
    "image",
    "width",
    "height",
    "box_x",
    "box_y",
    "box_w",
    "box_h",
    "command",
];

/// The token as a file name (see the module comment).
pub fn file_stem(token: &str) -> String {
    let mut s = String::with_capacity(token.len());
    for b in token.bytes() {
        if b.is_ascii_alphanumeric() || b == b'-' || b == b'_' {
            s.push(b as char);
        } else {
            let _ = write!(s, "%{b:02X}");
        }
    }
    if s.is_empty() {
        s.push('%');
    }
    s
}

/// `masks/<file_stem(token)>.png`.
pub fn mask_path(token: &str) -> String {
    format!("{MASK_DIR}/{}.png", file_stem(token))
}

fn field(out: &mut String, value: &str) {
    if value.contains([',', '"', '\n', '\r']) {
        out.push('"');
        out.push_str(&value.replace('"', "\"\""));
        out.push('"');
    } else {
        out.push_str(value);
    }
}

/// `index.csv`; `dims[i]` is the size of `sel.items[i]`'s mask.
pub fn index_csv(sel: &Selection<'_>, dims: &[(u32, u32)]) -> Vec<u8> {
    let mut out = COLUMNS.join(",");
    out.push('\n');
    let mut items: Vec<_> = sel.items.iter().zip(dims).collect();
    items.sort_by(|a, b| a.0.sample.token.cmp(&b.0.sample.token));
    for (item, (w, h)) in items {
        let s = item.sample;
        let b = s.box_in_image();
        let num = |v: Option<f64>| v.map(|v| v.to_string()).unwrap_or_default();
        let row = [
            s.token.clone(),
            s.split.to_string(),
            item.category.id().to_string(),
            item.state.id().to_string(),
            item.revision.to_string(),
            mask_path(&s.token),
            item.image_name.clone(),
            w.to_string(),
            h.to_string(),
            num(b.map(|b| b.x)),
            num(b.map(|b| b.y)),
            num(b.map(|b| b.w)),
            num(b.map(|b| b.h)),
            s.command.clone(),
        ];
        for (i, v) in row.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            field(&mut out, v);
        }
        out.push('\n');
    }
    out.into_bytes()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_become_safe_distinct_file_names() {
        assert_eq!(
            file_stem("aba3dffa03a427439e86dcb7d4246c77"),
            "aba3dffa03a427439e86dcb7d4246c77"
        );
        assert_eq!(file_stem("regseg_test_5"), "regseg_test_5");
        assert_eq!(file_stem("../x"), "%2E%2E%2Fx");
        assert_eq!(file_stem("a%2F"), "a%252F");
        assert_eq!(file_stem(""), "%");
        assert_ne!(file_stem("a/b"), file_stem("a%2Fb"));
    }

    #[test]
    fn csv_fields_are_quoted_when_needed() {
        let mut s = String::new();
        field(&mut s, "park, then \"wait\"");
        assert_eq!(s, "\"park, then \"\"wait\"\"\"");
        let mut s = String::new();
        field(&mut s, "plain");
        assert_eq!(s, "plain");
    }
}
