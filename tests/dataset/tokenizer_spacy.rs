//! Our tokeniser (`core::text`, spaCy's English rules in Rust) against spaCy itself
//! (`spacy.blank("en")` in the project's venv) on every command of the two vendored
//! Talk2Car files: 2,447 test commands and the 508 Test-RegSeg commands.

use std::path::Path;
use std::process::Command;

use regseg_text::text;
use serde_json::{Value, json};

use crate::common::python;

fn commands() -> Vec<(String, String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/talk2car");
    let read = |name: &str| -> Value {
        let bytes = std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        serde_json::from_slice(&bytes).unwrap_or_else(|e| panic!("{name}: {e}"))
    };
    let mut out = Vec::new();
    let t2c = read("test_commands.json");
    for c in t2c["commands"].as_array().expect("commands list") {
        out.push((
            "test_commands".to_string(),
            c["command_token"]
                .as_str()
                .expect("command_token")
                .to_string(),
            c["command"].as_str().expect("command").to_string(),
        ));
    }
    let regseg = read("talk2car_test_regseg.json");
    let test = regseg["test"].as_object().expect("test object");
    let mut ids: Vec<&String> = test.keys().collect();
    ids.sort_by_key(|k| k.parse::<u64>().unwrap_or(u64::MAX));
    for id in ids {
        out.push((
            "talk2car_test_regseg".to_string(),
            id.clone(),
            test[id]["command"].as_str().expect("command").to_string(),
        ));
    }
    out
}

/// (source, id, command) triples tokenised by us and by spaCy; returns the result JSON
/// (`commands`, `identical`, `disagreements`), the disagreements printed.
fn compare_with_spacy(commands: &[(String, String, String)]) -> Value {
    let dir = tempfile::tempdir().expect("temp dir");
    let ours: Vec<Value> = commands
        .iter()
        .map(|(source, id, command)| {
            json!({"source": source, "id": id, "command": command,
                   "tokens": text::spacy_tokens(command)})
        })
        .collect();
    std::fs::write(
        dir.path().join("ours.json"),
        serde_json::to_vec(&ours).expect("json"),
    )
    .expect("write ours.json");

    let python = python();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/interop/spacy_tokens.py");
    let out = Command::new(&python)
        .arg(&script)
        .arg(dir.path())
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()));
    assert!(
        out.status.success(),
        "{} failed ({}); if spaCy is missing, run `./dev setup`:\n{}",
        script.display(),
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let result: Value = serde_json::from_slice(
        &std::fs::read(dir.path().join("result.json")).expect("result.json"),
    )
    .expect("result json");
    for d in result["disagreements"].as_array().expect("disagreements") {
        println!(
            "differs: {} {} {:?}\n  ours:  {}\n  spaCy: {}",
            d["source"], d["id"], d["command"], d["ours"], d["spacy"]
        );
    }
    assert_eq!(result["commands"].as_u64(), Some(commands.len() as u64));
    result
}

#[test]
fn tokens_agree_with_spacy_on_every_talk2car_command() {
    let commands = commands();
    assert_eq!(commands.len(), 2_447 + 508);
    let result = compare_with_spacy(&commands);
    let n = commands.len();
    let identical = result["identical"].as_u64().expect("identical");
    println!(
        "Talk2Car: tokens identical to spaCy {} for {identical} of {n} commands ({:.2} %)",
        result["spacy"],
        100.0 * identical as f64 / n as f64
    );
    assert_eq!(
        identical, n as u64,
        "some commands tokenise differently from spaCy (listed above)"
    );
}

/// Generated text that exercises the rules the real commands barely touch: exceptions in
/// every case, abbreviations, quotes and brackets around them, numbers with units and
/// currencies, hyphens, slashes, dots between letters, URLs, odd whitespace and Unicode.
#[test]
fn tokens_agree_with_spacy_on_generated_hard_text() {
    const PIECES: &[&str] = &[
        "don't",
        "Don't",
        "DON'T",
        "can't",
        "won't",
        "I'm",
        "i'm",
        "it's",
        "It's",
        "you're",
        "we'll",
        "they've",
        "she'd",
        "ain't",
        "y'all",
        "gonna",
        "Gonna",
        "cannot",
        "St.",
        "Mr.",
        "Dr.",
        "e.g.",
        "i.e.",
        "a.m.",
        "p.m.",
        "U.S.",
        "etc.",
        "vs.",
        "Jan.",
        "car",
        "Car",
        "CAR",
        "left",
        "u",
        "turn",
        "U",
        "3",
        "3.5",
        "10",
        "km",
        "m",
        "mph",
        "kg",
        "$",
        "€",
        "£",
        "US$",
        "%",
        "°C",
        "+",
        "-",
        "--",
        "—",
        "–",
        "/",
        ":",
        ";",
        ",",
        ".",
        "..",
        "...",
        "…",
        "!",
        "?",
        "(",
        ")",
        "[",
        "]",
        "{",
        "}",
        "\"",
        "'",
        "`",
        "‘",
        "’",
        "“",
        "”",
        "«",
        "»",
        "&",
        "*",
        "#",
        "@",
        "=",
        "<",
        ">",
        "_",
        "'s",
        "'S",
        "’s",
        "n't",
        "https://example.org/a-b",
        "www.example.com",
        "a@b.co",
        "10.0.0.1",
        "10.0.0.1:80/x",
        "8.8.8.8:80/x",
        "u@172.16.0.1/p",
        "192.168.1.1",
        "x",
        "Then",
        "Ü",
        "é",
        "ß",
        "日本",
        "🚗",
        "İ",
        "ﬁ",
        "\u{a0}",
        ":)",
        "<3",
        "o_O",
    ];
    const GLUE: &[&str] = &["", "", "", " ", " ", " ", "  ", "\n", "\t", " \n "];
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = |n: usize| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % n as u64) as usize
    };
    let commands: Vec<(String, String, String)> = (0..3000)
        .map(|i| {
            let mut s = String::new();
            for _ in 0..1 + next(8) {
                s.push_str(PIECES[next(PIECES.len())]);
                s.push_str(GLUE[next(GLUE.len())]);
            }
            ("generated".to_string(), i.to_string(), s)
        })
        .collect();
    let result = compare_with_spacy(&commands);
    let identical = result["identical"].as_u64().expect("identical");
    println!(
        "generated: tokens identical to spaCy for {identical} of {} texts",
        commands.len()
    );
    assert_eq!(
        identical,
        commands.len() as u64,
        "some texts tokenise differently from spaCy (listed above)"
    );
}
