//! A project folder from a careless or hostile collaborator (issue: "a shared project
//! folder may be hostile"). Each test is one probe: the input, the exit code, the message,
//! and that nothing saved was lost and nothing outside the project was touched.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Output;

use regseg_core::mask::Mask;
use regseg_core::mask_png;
use regseg_core::mask_store::sha256_hex;
use regseg_core::project::{Member, Project, ProjectFile, Role, SCHEMA_VERSION, Settings};
use regseg_core::sample::Split;

use crate::common::{ok, regseg, sample};

const W: u32 = 32;
const H: u32 = 18;

/// A project with a maintainer, an annotator and three reviewers, two samples of 32 x 18
/// (tokens `s0`, `s1`), and a mask file to submit.
struct Fixture {
    _dir: tempfile::TempDir,
    /// Beside the project: what a hostile path would reach.
    outside: PathBuf,
    project: PathBuf,
    mask: PathBuf,
}

impl Fixture {
    fn new() -> Fixture {
        let dir = tempfile::tempdir().unwrap();
        let outside = dir.path().join("outside");
        fs::create_dir_all(&outside).unwrap();
        fs::write(outside.join("victim.txt"), "keep me\n").unwrap();
        let project = dir.path().join("p");
        let roster = [
            ("max", vec![Role::Maintainer]),
            ("ann", vec![Role::Annotator]),
            ("r1", vec![Role::Reviewer]),
            ("r2", vec![Role::Reviewer]),
            ("r3", vec![Role::Reviewer]),
        ]
        .into_iter()
        .map(|(n, roles)| Member {
            name: n.into(),
            roles,
        })
        .collect();
        let file = ProjectFile {
            imagery: None,
            schema_version: SCHEMA_VERSION,
            name: "hostile".into(),
            created: "2026-12-17T00:00:00Z".into(),
            settings: Settings::default(),
            roster,
            image_roots: BTreeMap::from([("main".to_string(), "images".to_string())]),
        };
        let samples: Vec<_> = (0..2)
            .map(|i| sample(format!("s{i}"), Split::Val, i, [W, H]))
            .collect();
        Project::create(&project, file, &samples).unwrap();
        let mut m = Mask::new(W, H);
        for y in 9..H {
            for x in 0..W {
                m.set(x, y, true);
            }
        }
        let mask = dir.path().join("mask.png");
        mask_png::write_png_file(&mask, &m).unwrap();
        Fixture {
            _dir: dir,
            outside,
            project,
            mask,
        }
    }

    fn p(&self) -> &str {
        self.project.to_str().unwrap()
    }

    fn submit(&self, user: &str, token: &str) -> Output {
        regseg(&[
            "submit",
            self.p(),
            "--user",
            user,
            "--sample",
            token,
            "--mask",
            self.mask.to_str().unwrap(),
        ])
    }

    fn accept(&self, token: &str) {
        for r in ["r1", "r2"] {
            ok(&regseg(&[
                "vote",
                self.p(),
                "--user",
                r,
                "--sample",
                token,
                "--accept",
            ]));
        }
    }

    fn status(&self) -> serde_json::Value {
        serde_json::from_str(&ok(&regseg(&["status", self.p(), "--json"]))).unwrap()
    }

    fn state_count(&self, state: &str) -> u64 {
        self.status()["by_state"][state].as_u64().unwrap()
    }

    fn log(&self, user: &str) -> PathBuf {
        self.project.join("events").join(format!("{user}.jsonl"))
    }

    /// The outside folder's files and contents: must never change.
    fn outside_listing(&self) -> BTreeMap<PathBuf, Vec<u8>> {
        listing(self.outside.parent().unwrap())
            .into_iter()
            .filter(|(p, _)| !p.starts_with("p"))
            .collect()
    }
}

/// Every file under `root` (relative path -> bytes), links not followed.
fn listing(root: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in fs::read_dir(&d).unwrap().map(Result::unwrap) {
            let t = e.file_type().unwrap();
            let rel = e.path().strip_prefix(root).unwrap().to_path_buf();
            if t.is_dir() {
                stack.push(e.path());
            } else if t.is_symlink() {
                out.insert(
                    rel,
                    fs::read_link(e.path())
                        .unwrap()
                        .into_os_string()
                        .into_encoded_bytes(),
                );
            } else {
                out.insert(rel, fs::read(e.path()).unwrap());
            }
        }
    }
    out
}

fn failed(out: &Output) -> String {
    assert!(
        !out.status.success(),
        "expected a refusal; stdout: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!err.contains("panicked"), "{err}");
    err
}

fn no_panic(out: &Output) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
}

fn event_line(user: &str, seq: u64, clock: u64, prev: &str, kind: &str) -> String {
    format!(
        r#"{{"v":1,"user":"{user}","seq":{seq},"clock":{clock},"time":"2026-12-17T00:00:00.000Z","prev":"{prev}",{kind}}}"#
    )
}

const GENESIS: &str = "0000000000000000000000000000000000000000000000000000000000000000";

/// 1. A re-export never removes a file its old manifest names outside the target, even
///    with a valid self-hash.
#[test]
fn a_forged_manifest_cannot_make_a_re_export_delete_outside_files() {
    let f = Fixture::new();
    ok(&f.submit("ann", "s0"));
    f.accept("s0");
    let out = f.outside.parent().unwrap().join("export");
    let o = out.to_str().unwrap();
    ok(&regseg(&[
        "export",
        f.p(),
        "--out",
        o,
        "--format",
        "png",
        "--images",
        "none",
    ]));
    let victim_dir = f.outside.join("a/b");
    fs::create_dir_all(&victim_dir).unwrap();
    fs::write(victim_dir.join("f"), "precious").unwrap();
    // The attacker lists the outside file and recomputes the self-hash (anyone can).
    let mpath = out.join("manifest.json");
    let m: serde_json::Value = serde_json::from_slice(&fs::read(&mpath).unwrap()).unwrap();
    for path in [
        victim_dir.join("f").display().to_string(),
        "../outside/victim.txt".into(),
    ] {
        let mut forged = m.clone();
        forged["files"]
            .as_array_mut()
            .unwrap()
            .push(serde_json::json!({
                "path": path, "size": 8, "sha256": sha256_hex(b"precious"),
            }));
        forged["self_sha256"] = GENESIS.into();
        let text = serde_json::to_string_pretty(&forged).unwrap();
        let text = text.replacen(GENESIS, &sha256_hex(text.as_bytes()), 1);
        fs::write(&mpath, &text).unwrap();
        let before = f.outside_listing();
        let err = failed(&regseg(&[
            "export",
            f.p(),
            "--out",
            o,
            "--format",
            "png",
            "--images",
            "none",
        ]));
        assert!(
            err.contains("manifest.json") && err.contains("not a file inside the export"),
            "{err}"
        );
        assert_eq!(f.outside_listing(), before, "nothing outside touched");
        assert!(victim_dir.join("f").exists());
        // --verify flags it too.
        let v = regseg(&["export", "--verify", o]);
        no_panic(&v);
        assert!(!v.status.success());
    }
}

/// 2. A user name is never a path: the roster refuses it, and a submit under it writes
///    nothing anywhere.
#[test]
fn user_names_that_are_paths_are_refused_everywhere() {
    let f = Fixture::new();
    let before = f.outside_listing();
    let err = failed(&regseg(&[
        "roster",
        f.p(),
        "--user",
        "max",
        "--set",
        "../../evil",
        "--roles",
        "annotator",
    ]));
    assert!(
        err.contains("user name \"../../evil\" is not allowed"),
        "{err}"
    );
    let err = failed(&f.submit("../../evil", "s0"));
    assert!(
        err.contains("user name \"../../evil\" is not allowed"),
        "{err}"
    );
    let err = failed(&f.submit("../outside/victim", "s0"));
    assert!(err.contains("is not allowed"), "{err}");
    assert_eq!(f.outside_listing(), before);
    assert!(!f.project.parent().unwrap().join("evil.jsonl").exists());
    assert_eq!(f.state_count("unannotated"), 2);
    // A hand-made project.json with such a name opens with a message naming it.
    let pj = f.project.join("project.json");
    let text = fs::read_to_string(&pj)
        .unwrap()
        .replace("\"ann\"", "\"../ann\"");
    fs::write(&pj, text).unwrap();
    let err = failed(&regseg(&["status", f.p()]));
    assert!(
        err.contains("project.json") && err.contains("\"../ann\""),
        "{err}"
    );
}

/// 3. A symbolic link in events/ is never followed: not read, not appended to.
#[cfg(unix)]
#[test]
fn a_symlinked_log_is_neither_read_nor_written() {
    let f = Fixture::new();
    ok(&regseg(&[
        "roster",
        f.p(),
        "--user",
        "max",
        "--set",
        "zoe",
        "--roles",
        "annotator",
    ]));
    std::os::unix::fs::symlink(f.outside.join("victim.txt"), f.log("zoe")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", f.log("zed")).unwrap();
    let before = f.outside_listing();
    let err = failed(&f.submit("zoe", "s0"));
    assert!(
        err.contains("zoe.jsonl") && err.contains("symbolic link"),
        "{err}"
    );
    assert_eq!(f.outside_listing(), before, "the outside file is unchanged");
    // Reading (status, verify) does not follow /dev/zero; both say why.
    let st = ok(&regseg(&["status", f.p()]));
    assert!(
        st.contains("zed.jsonl") && st.contains("symbolic link"),
        "{st}"
    );
    let v = regseg(&["verify", f.p()]);
    no_panic(&v);
    let text = String::from_utf8_lossy(&v.stdout);
    assert!(!v.status.success() && text.contains("zoe.jsonl"), "{text}");
    // Others keep working.
    ok(&f.submit("ann", "s0"));
    assert_eq!(f.state_count("in_review"), 1);
}

/// 4. A line with an absurd clock or seq is a reported break, never a panic, and never
///    stops anyone else's writes from counting.
#[test]
fn absurd_clocks_and_seqs_are_breaks_and_writers_go_on() {
    let f = Fixture::new();
    ok(&f.submit("ann", "s0"));
    // A stranger's file with u64::MAX, and an annotator line with a huge seq and clock.
    let kind = r#""kind":"comment","sample":"s0","text":"hi""#;
    fs::write(
        f.log("zz"),
        event_line("zz", 1, u64::MAX, GENESIS, kind) + "\n",
    )
    .unwrap();
    let ann = fs::read_to_string(f.log("ann")).unwrap();
    let last = sha256_hex(ann.trim_end().as_bytes());
    let mut ann2 = ann.clone();
    ann2.push_str(&(event_line("ann", u64::MAX, 1 << 60, &last, kind) + "\n"));
    fs::write(f.log("ann"), &ann2).unwrap();
    let v = regseg(&["verify", f.p()]);
    no_panic(&v);
    let text = String::from_utf8_lossy(&v.stdout);
    assert!(!v.status.success(), "{text}");
    assert!(
        text.contains("zz.jsonl: line 1: clock 18446744073709551615"),
        "{text}"
    );
    assert!(
        text.contains("ann.jsonl: line 3: seq 18446744073709551615"),
        "{text}"
    );
    // Every later write is made and counted.
    ok(&regseg(&[
        "vote",
        f.p(),
        "--user",
        "r1",
        "--sample",
        "s0",
        "--accept",
    ]));
    ok(&regseg(&[
        "vote",
        f.p(),
        "--user",
        "r2",
        "--sample",
        "s0",
        "--accept",
    ]));
    ok(&f.submit("ann", "s1"));
    assert_eq!(f.state_count("accepted"), 1);
    assert_eq!(f.state_count("in_review"), 1);
    let st = ok(&regseg(&["status", f.p()]));
    assert!(
        st.contains("not counted") && st.contains("regseg verify"),
        "{st}"
    );
}

/// 5. A whole last line without its newline is an event: counted, finished with a
///    newline, never cut, and its seq is not reused.
#[test]
fn a_complete_last_line_without_its_newline_is_kept() {
    let f = Fixture::new();
    ok(&f.submit("ann", "s0"));
    let log = f.log("ann");
    let text = fs::read_to_string(&log).unwrap();
    fs::write(&log, text.trim_end_matches('\n')).unwrap();
    assert_eq!(f.state_count("in_review"), 1, "read as counted");
    ok(&f.submit("ann", "s1"));
    assert_eq!(f.state_count("in_review"), 2);
    let after = fs::read_to_string(&log).unwrap();
    assert!(after.starts_with(&text), "the first line is intact");
    let seqs: Vec<u64> = after
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["seq"]
                .as_u64()
                .unwrap()
        })
        .collect();
    assert_eq!(seqs, [1, 2, 3], "ann's key, s0, s1");
    let v = ok(&regseg(&["verify", f.p()]));
    assert!(v.contains("no breaks"), "{v}");
}

/// 6. Settings and roster are checked when project.json is read.
#[test]
fn impossible_settings_and_duplicate_members_are_refused_on_open() {
    let f = Fixture::new();
    ok(&f.submit("ann", "s0"));
    let pj = f.project.join("project.json");
    let good = fs::read_to_string(&pj).unwrap();
    let events_before = listing(&f.project.join("events"));
    for (edit, says) in [
        (good.replace("\"quorum\": 2", "\"quorum\": 0"), "quorum 0"),
        (
            good.replace("\"quorum\": 2", "\"quorum\": 5"),
            "quorum 5 with a panel of 3",
        ),
        (
            good.replace("\"name\": \"r3\"", "\"name\": \"ann\""),
            "\"ann\" is listed twice",
        ),
    ] {
        assert_ne!(edit, good);
        fs::write(&pj, &edit).unwrap();
        for cmd in [
            vec!["status", f.p()],
            vec![
                "export",
                f.p(),
                "--out",
                "/nonexistent/x",
                "--format",
                "png",
            ],
        ] {
            let err = failed(&regseg(&cmd));
            assert!(err.contains("project.json") && err.contains(says), "{err}");
        }
        assert_eq!(listing(&f.project.join("events")), events_before);
    }
    fs::write(&pj, &good).unwrap();
    assert_eq!(f.state_count("in_review"), 1);
}

/// 7. An export into the project it reads is refused before anything is written.
#[test]
fn an_export_inside_the_project_is_refused() {
    let f = Fixture::new();
    ok(&f.submit("ann", "s0"));
    f.accept("s0");
    let before = listing(&f.project);
    for inside in ["events/zz.jsonl", "masks", "new/folder", "."] {
        let out = f.project.join(inside);
        let err = failed(&regseg(&[
            "export",
            f.p(),
            "--out",
            out.to_str().unwrap(),
            "--format",
            "png",
            "--images",
            "none",
        ]));
        assert!(err.contains("inside the project"), "{err}");
    }
    assert_eq!(listing(&f.project), before);
    assert_eq!(f.state_count("accepted"), 1);
}

/// 8. An image name that leaves its image folder is skipped at import; in samples.jsonl
///    it stops the project from opening, with the line named.
#[test]
fn image_paths_that_leave_the_image_folder_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let commands = dir.path().join("test_commands.json");
    let rec = |token: &str, img: &str| serde_json::json!({"command_token": token, "command": "park behind the van", "t2c_img": img});
    fs::write(
        &commands,
        serde_json::json!({"commands": [
            rec("aa", "../../../../etc/hostname"),
            rec("bb", "/etc/hostname"),
            rec("cc", "img_test_1.jpg"),
            rec(&"t".repeat(300), "img_test_2.jpg"),
        ]})
        .to_string(),
    )
    .unwrap();
    let project = dir.path().join("p");
    let out = regseg(&[
        "import",
        "talk2car",
        "--commands",
        commands.to_str().unwrap(),
        "--images",
        dir.path().join("imgs").to_str().unwrap(),
        "--out",
        project.to_str().unwrap(),
        "--json",
    ]);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["samples_total"].as_u64(), Some(1), "{report}");
    let skipped = report["skipped"].to_string();
    assert!(
        skipped.contains("not a path inside the image folder"),
        "{skipped}"
    );
    assert!(
        skipped.contains("300 bytes long (at most 128)"),
        "{skipped}"
    );
    // A hand-edited samples.jsonl.
    let sj = project.join("samples/samples.jsonl");
    let text = fs::read_to_string(&sj).unwrap();
    fs::write(
        &sj,
        text.replace("img_test_1.jpg", "../../../../etc/hostname"),
    )
    .unwrap();
    let err = failed(&regseg(&["status", project.to_str().unwrap()]));
    assert!(
        err.contains("samples.jsonl: line 1") && err.contains("\"..\""),
        "{err}"
    );
}

/// 8b. A symbolic link in the image folder that leads out of it is not copied out.
#[cfg(unix)]
#[test]
fn an_image_link_leaving_the_image_folder_is_not_exported() {
    let f = Fixture::new();
    ok(&f.submit("ann", "s0"));
    f.accept("s0");
    let images = f.project.join("images");
    fs::create_dir_all(&images).unwrap();
    std::os::unix::fs::symlink(f.outside.join("victim.txt"), images.join("img_val_0.jpg")).unwrap();
    let out = f.outside.parent().unwrap().join("export");
    let err = failed(&regseg(&[
        "export",
        f.p(),
        "--out",
        out.to_str().unwrap(),
        "--format",
        "png",
    ]));
    assert!(
        err.contains("outside") && err.contains("img_val_0.jpg"),
        "{err}"
    );
    assert!(!out.exists());
}

/// 9a. A small PNG claiming a huge image is refused from its header.
#[test]
fn a_mask_claiming_a_huge_size_is_refused_from_its_header() {
    let f = Fixture::new();
    // IHDR of 16384 x 16384 RGBA 16-bit, then a tiny IDAT and IEND.
    let mut png = b"\x89PNG\r\n\x1a\n".to_vec();
    let chunk = |png: &mut Vec<u8>, kind: &[u8], data: &[u8]| {
        png.extend((data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend(data);
        png.extend(&body);
        png.extend(crc32(&body).to_be_bytes());
    };
    let mut ihdr = Vec::new();
    ihdr.extend(16384u32.to_be_bytes());
    ihdr.extend(16384u32.to_be_bytes());
    ihdr.extend([16, 6, 0, 0, 0]);
    chunk(&mut png, b"IHDR", &ihdr);
    chunk(
        &mut png,
        b"IDAT",
        &[0x78, 0x9c, 0x03, 0x00, 0x00, 0x00, 0x00, 0x01],
    );
    chunk(&mut png, b"IEND", &[]);
    let path = f.project.parent().unwrap().join("huge.png");
    fs::write(&path, &png).unwrap();
    let err = failed(&regseg(&[
        "submit",
        f.p(),
        "--user",
        "ann",
        "--sample",
        "s0",
        "--mask",
        path.to_str().unwrap(),
    ]));
    assert!(err.contains("16384 x 16384, expected 32 x 18"), "{err}");
    assert_eq!(f.state_count("unannotated"), 2);
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xedb8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// 9b. Numbers that mean nothing are refused: negative time, pins off the image.
#[test]
fn negative_time_and_pins_off_the_image_are_refused() {
    let f = Fixture::new();
    let err = failed(&regseg(&[
        "submit",
        f.p(),
        "--user",
        "ann",
        "--sample",
        "s0",
        "--mask",
        f.mask.to_str().unwrap(),
        "--time-spent=-5",
    ]));
    assert!(err.contains("time spent: -5 s"), "{err}");
    ok(&f.submit("ann", "s0"));
    let err = failed(&regseg(&[
        "vote",
        f.p(),
        "--user",
        "r1",
        "--sample",
        "s0",
        "--send-back",
        "--comment",
        "x",
        "--pin",
        "500,5",
    ]));
    assert!(
        err.contains("(500, 5) lies outside the 32 x 18 image"),
        "{err}"
    );
    let err = failed(&regseg(&[
        "vote",
        f.p(),
        "--user",
        "r1",
        "--sample",
        "s0",
        "--send-back",
        "--comment",
        "x",
        "--scribble",
        "1,1;5,-3",
    ]));
    assert!(err.contains("outside the 32 x 18 image"), "{err}");
    assert_eq!(f.state_count("in_review"), 1);
}

/// 9c. A negative box or an over-long token in samples.jsonl is named on open.
#[test]
fn negative_boxes_and_long_tokens_in_samples_are_named() {
    let f = Fixture::new();
    let sj = f.project.join("samples/samples.jsonl");
    let good = fs::read_to_string(&sj).unwrap();
    for (edit, says) in [
        (
            good.replacen("\"w\":8.0", "\"w\":-8.0", 1),
            "box2d [4, 4, -8, 6]",
        ),
        (
            good.replacen("\"s1\"", &format!("\"{}\"", "s".repeat(300)), 1),
            "at most 128",
        ),
    ] {
        assert_ne!(edit, good);
        fs::write(&sj, &edit).unwrap();
        let err = failed(&regseg(&["status", f.p()]));
        assert!(
            err.contains("samples.jsonl: line") && err.contains(says),
            "{err}"
        );
    }
}

/// 9d. status and history say when verify has something to say.
#[test]
fn status_and_history_hint_at_breaks_and_refused_events() {
    let f = Fixture::new();
    ok(&f.submit("ann", "s0"));
    ok(&regseg(&[
        "vote",
        f.p(),
        "--user",
        "r1",
        "--sample",
        "s0",
        "--accept",
    ]));
    let st = ok(&regseg(&["status", f.p()]));
    assert!(!st.contains("regseg verify"), "clean: {st}");
    // A hand-written vote (r1 voted already): unsigned in a signed log, it is not counted.
    let log = f.log("ann");
    let r1 = fs::read_to_string(f.log("r1")).unwrap();
    let last = sha256_hex(r1.trim_end().as_bytes());
    let vote = r#""kind":"vote","sample":"s0","revision":1,"verdict":"accept""#;
    fs::write(
        f.log("r1"),
        r1.clone() + &event_line("r1", 3, 9, &last, vote) + "\n",
    )
    .unwrap();
    let st = ok(&regseg(&["status", f.p()]));
    assert!(
        st.contains("r1.jsonl: line 3: an unsigned line after signed ones"),
        "{st}"
    );
    assert!(st.contains("1 log line(s) or file(s) not counted"), "{st}");
    let h = ok(&regseg(&["history", f.p(), "s0"]));
    assert!(h.contains("regseg verify"), "{h}");
    // A changed line in the middle of a log: a chain break.
    ok(&f.submit("ann", "s1"));
    let text = fs::read_to_string(&log).unwrap();
    // (Line 1 is ann's key; line 2 her submit of s0.)
    let first = text.lines().nth(1).unwrap();
    let changed = first.replace("\"s0\"", "\"s1\"");
    fs::write(&log, text.replacen(first, &changed, 1)).unwrap();
    let st = ok(&regseg(&["status", f.p()]));
    assert!(st.contains("hash-chain break"), "{st}");
}

/// 9e. Line endings converted by git: verify says so; new projects carry .gitattributes.
#[test]
fn crlf_logs_get_a_line_ending_hint_and_projects_carry_gitattributes() {
    let f = Fixture::new();
    let attrs = fs::read_to_string(f.project.join(".gitattributes")).unwrap();
    assert!(attrs.contains("* -text"), "{attrs}");
    ok(&f.submit("ann", "s0"));
    ok(&f.submit("ann", "s1"));
    let log = f.log("ann");
    let text = fs::read_to_string(&log).unwrap();
    fs::write(&log, text.replace('\n', "\r\n")).unwrap();
    let v = regseg(&["verify", f.p()]);
    let text = String::from_utf8_lossy(&v.stdout);
    assert!(!v.status.success());
    assert!(
        text.contains("end in CR LF") && text.contains("autocrlf"),
        "{text}"
    );
}

/// 9f. Two exports into one folder: the second is refused while the first runs, and
///     `--verify` never calls a running export's staging folder removable.
#[test]
fn a_second_export_into_a_busy_folder_is_refused() {
    let f = Fixture::new();
    ok(&f.submit("ann", "s0"));
    f.accept("s0");
    let parent = f.outside.parent().unwrap();
    let out = parent.join("export");
    let o = out.to_str().unwrap();
    ok(&regseg(&[
        "export",
        f.p(),
        "--out",
        o,
        "--format",
        "png",
        "--images",
        "none",
    ]));
    // Stand in for a running export: hold its lock, with its staging folder beside.
    let lock = fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(parent.join(".export.export.lock"))
        .unwrap();
    lock.lock().unwrap();
    fs::create_dir(parent.join(".export.export-1-0-0")).unwrap();
    let err = failed(&regseg(&[
        "export",
        f.p(),
        "--out",
        o,
        "--format",
        "png",
        "--images",
        "none",
    ]));
    assert!(
        err.contains("another export into this folder is running"),
        "{err}"
    );
    let v = regseg(&["export", "--verify", o]);
    let text =
        String::from_utf8_lossy(&v.stdout).into_owned() + &String::from_utf8_lossy(&v.stderr);
    assert!(!text.contains("export-1-0-0"), "{text}");
    drop(lock);
    let v = regseg(&["export", "--verify", o]);
    let text =
        String::from_utf8_lossy(&v.stdout).into_owned() + &String::from_utf8_lossy(&v.stderr);
    assert!(
        text.contains("export-1-0-0"),
        "once no export runs it is reported: {text}"
    );
}

/// An event written into another user's log does not count as that user's.
#[test]
fn an_event_in_someone_elses_log_does_not_count() {
    let f = Fixture::new();
    let submit = format!(
        r#""kind":"submit","sample":"s0","revision":1,"mask":"{}","category":"stop_park","source":{{"type":"manual"}}"#,
        "0".repeat(64)
    );
    fs::write(
        f.log("zoe"),
        event_line("ann", 1, 1, GENESIS, &submit) + "\n",
    )
    .unwrap();
    assert_eq!(f.state_count("unannotated"), 2);
    let st = ok(&regseg(&["status", f.p()]));
    assert!(
        st.contains("zoe.jsonl: line 1") && st.contains("only the log's owner"),
        "{st}"
    );
}

/// A drafts folder replaced by a link out of the project is not written through.
#[cfg(unix)]
#[test]
fn drafts_are_not_written_through_a_linked_folder() {
    use regseg_core::drafts::DraftStore;
    let f = Fixture::new();
    let drafts = f.project.join("drafts");
    std::os::unix::fs::symlink(&f.outside, drafts.join("ann")).unwrap();
    let project = Project::open(&f.project).unwrap();
    let before = f.outside_listing();
    let err = DraftStore::new(&project, "ann")
        .save("s0", &Mask::new(W, H), None, 1.0)
        .unwrap_err();
    assert!(err.to_string().contains("symbolic link"), "{err}");
    assert_eq!(f.outside_listing(), before);
}

/// A box reaching past the image is exported clipped; one without area is dropped at
/// import with a warning.
#[test]
fn boxes_leave_as_parts_of_the_image() {
    let f = Fixture::new();
    let sj = f.project.join("samples/samples.jsonl");
    let text = fs::read_to_string(&sj).unwrap();
    fs::write(
        &sj,
        text.replacen("\"x\":4.0", "\"x\":20.0", 1)
            .replacen("\"w\":8.0", "\"w\":30.0", 1),
    )
    .unwrap();
    ok(&f.submit("ann", "s0"));
    f.accept("s0");
    let out = f.outside.parent().unwrap().join("export");
    ok(&regseg(&[
        "export",
        f.p(),
        "--out",
        out.to_str().unwrap(),
        "--format",
        "png",
        "--images",
        "none",
    ]));
    let csv = fs::read_to_string(out.join("index.csv")).unwrap();
    let row = csv.lines().find(|l| l.starts_with("s0,")).unwrap();
    assert!(
        row.contains(",20,4,12,6,"),
        "clipped to the 32 x 18 image: {row}"
    );
    // At import, a box of negative width is dropped and said so.
    let dir = tempfile::tempdir().unwrap();
    let commands = dir.path().join("val_commands.json");
    fs::write(
        &commands,
        serde_json::json!({"commands": [{"command_token": "aa", "command": "park here",
            "t2c_img": "img_val_1.jpg", "2d_box": [10, 10, -5, 4]}]})
        .to_string(),
    )
    .unwrap();
    let out = ok(&regseg(&[
        "import",
        "talk2car",
        "--commands",
        commands.to_str().unwrap(),
        "--images",
        dir.path().to_str().unwrap(),
        "--out",
        dir.path().join("p").to_str().unwrap(),
        "--json",
    ]));
    assert!(
        out.contains("has no area") && out.contains("dropped"),
        "{out}"
    );
}
