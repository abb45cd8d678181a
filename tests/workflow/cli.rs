//! The workflow through the CLI, as a scripted team would use it: import with masks,
//! roster, votes, status --stats, history, verify (and verify catching a tampered log).

use std::fs;
use std::path::Path;

use crate::common::{ok, regseg};

fn synth_project(dir: &Path, masks: &str) -> (String, Vec<String>) {
    let data = dir.join("synth");
    let project = dir.join(format!("project-{masks}"));
    let (d, p) = (data.to_str().unwrap(), project.to_str().unwrap());
    if !data.exists() {
        ok(&regseg(&[
            "synth", "--out", d, "--scenes", "2", "--seed", "7", "--size", "320x180", "--split",
            "val",
        ]));
    }
    let commands = format!("{d}/val_commands.json");
    let rnr = format!("{d}/talk2car_w_rpn_no_duplicates.json");
    let imgs = format!("{d}/imgs");
    let out = ok(&regseg(&[
        "import",
        "talk2car",
        "--commands",
        &commands,
        &rnr,
        "--images",
        &imgs,
        "--out",
        p,
        "--user",
        "max",
        "--masks",
        masks,
        "--json",
    ]));
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    let n = report["samples_total"].as_u64().unwrap();
    assert_eq!(report["masks"]["imported"].as_u64(), Some(n), "{out}");
    let samples = fs::read_to_string(project.join("samples/samples.jsonl")).unwrap();
    let tokens = samples
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["token"]
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect();
    (p.to_string(), tokens)
}

fn status(project: &str) -> serde_json::Value {
    serde_json::from_str(&ok(&regseg(&["status", project, "--stats", "--json"]))).unwrap()
}

#[test]
fn a_scripted_team_reviews_imported_masks() {
    let dir = tempfile::tempdir().unwrap();
    let (p, tokens) = synth_project(dir.path(), "in-review");
    let n = tokens.len() as u64;
    assert_eq!(status(&p)["by_state"]["in_review"].as_u64(), Some(n));

    for r in ["r1", "r2", "r3"] {
        ok(&regseg(&[
            "roster", &p, "--user", "max", "--set", r, "--roles", "reviewer",
        ]));
    }
    let roster = ok(&regseg(&["roster", &p]));
    assert!(
        roster.contains("r3") && roster.contains("panel size 3, quorum 2"),
        "{roster}"
    );
    let s0 = tokens[0].as_str();
    let s1 = tokens[1].as_str();
    ok(&regseg(&[
        "vote", &p, "--user", "r1", "--sample", s0, "--accept",
    ]));
    ok(&regseg(&[
        "vote", &p, "--user", "r2", "--sample", s0, "--accept",
    ]));

    let refused = regseg(&["vote", &p, "--user", "r1", "--sample", s1, "--send-back"]);
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("needs a comment"));
    ok(&regseg(&[
        "vote",
        &p,
        "--user",
        "r1",
        "--sample",
        s1,
        "--send-back",
        "--comment",
        "too wide",
        "--pin",
        "10,20",
    ]));
    ok(&regseg(&[
        "vote",
        &p,
        "--user",
        "r3",
        "--sample",
        s1,
        "--send-back",
        "--comment",
        "misses the curb",
        "--scribble",
        "5,80;60,82;120,85",
    ]));
    let refused = regseg(&["vote", &p, "--user", "r1", "--sample", s0, "--accept"]);
    assert!(String::from_utf8_lossy(&refused.stderr).contains("already voted"));
    let refused = regseg(&[
        "reopen", &p, "--user", "r1", "--sample", s0, "--reason", "x",
    ]);
    assert!(String::from_utf8_lossy(&refused.stderr).contains("not a maintainer"));
    ok(&regseg(&[
        "reopen",
        &p,
        "--user",
        "max",
        "--sample",
        s0,
        "--reason",
        "include the bus lane",
    ]));

    let st = status(&p);
    assert_eq!(st["by_state"]["needs_rework"].as_u64(), Some(2), "{st}");
    assert_eq!(st["by_state"]["in_review"].as_u64(), Some(n - 2));
    assert_eq!(
        st["stats"]["reviewer_agreement"]["r1"]["of"].as_u64(),
        Some(2)
    );
    assert_eq!(
        st["stats"]["first_round_acceptance"]["import"]["of"].as_u64(),
        Some(2)
    );

    let history = ok(&regseg(&["history", &p, s1]));
    assert!(
        history.contains("sent back revision 1: too wide (1 pin)"),
        "{history}"
    );
    assert!(
        history.contains("sent back revision 1: misses the curb (0 pins, 1 scribble)"),
        "{history}"
    );
    assert!(history.contains("submitted revision 1"), "{history}");
    let refused = regseg(&[
        "vote",
        &p,
        "--user",
        "r2",
        "--sample",
        s1,
        "--send-back",
        "--comment",
        "x",
        "--scribble",
        "5,80",
    ]);
    assert!(String::from_utf8_lossy(&refused.stderr).contains("at least two points"));

    let v = ok(&regseg(&["verify", &p]));
    assert!(v.contains("no breaks"), "{v}");

    // Change r1's first vote (line 2, after r1's key; accept -> send_back): its signature
    // fails and the next line's chain breaks; verify names the files and lines, exit 1.
    let log = Path::new(&p).join("events/r1.jsonl");
    let text = fs::read_to_string(&log).unwrap();
    fs::write(
        &log,
        text.replacen("\"verdict\":\"accept\"", "\"verdict\":\"send_back\"", 1),
    )
    .unwrap();
    let out = regseg(&["verify", &p]);
    assert_eq!(out.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("r1.jsonl: line 3: hash chain broken"),
        "{stdout}"
    );
    assert!(
        stdout
            .contains("r1.jsonl: line 2: event r1#2 does not count: the signature does not match"),
        "{stdout}"
    );
}

#[test]
fn imported_masks_can_land_accepted_and_verify_checks_them() {
    let dir = tempfile::tempdir().unwrap();
    let (p, tokens) = synth_project(dir.path(), "accepted");
    assert_eq!(
        status(&p)["by_state"]["accepted"].as_u64(),
        Some(tokens.len() as u64)
    );
    ok(&regseg(&["verify", &p]));
    // A mask file gone: verify says which event needs it.
    let masks: Vec<_> = fs::read_dir(Path::new(&p).join("masks"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    fs::remove_file(&masks[0]).unwrap();
    let out = regseg(&["verify", &p, "--json"]);
    assert_eq!(out.status.code(), Some(1));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let msg = report["breaks"][0]["message"].as_str().unwrap();
    assert!(
        msg.contains("is missing")
            && report["breaks"][0]["file"]
                .as_str()
                .unwrap()
                .ends_with("import.jsonl"),
        "{report}"
    );
}
