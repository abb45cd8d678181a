//! Import of the real Talk2Car files (vendored in `tests/data/talk2car/`) and of broken inputs.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use regseg_core::category::Category;
use regseg_core::mask::Mask;
use regseg_core::mask_png;
use regseg_core::project::Project;
use regseg_core::sample::Split;
use regseg_workflow::talk2car_import::{ImageFolders, import_files};

fn talk2car_file(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/talk2car")
        .join(name)
}

fn no_images(dir: &Path) -> ImageFolders {
    ImageFolders {
        main: dir.to_path_buf(),
        regseg_test: None,
    }
}

fn regseg() -> Command {
    Command::new(env!("CARGO_BIN_EXE_regseg"))
}

#[test]
fn official_test_split_gives_2447_samples_with_2d_and_3d_boxes() {
    let dir = tempfile::tempdir().unwrap();
    let out = import_files(
        &[talk2car_file("test_commands.json")],
        &no_images(dir.path()),
    );
    assert_eq!(out.samples.len(), 2447);
    assert!(out.samples.iter().all(|s| s.split == Split::Test));
    assert!(
        out.samples
            .iter()
            .all(|s| s.box2d.is_some() && s.box3d.is_some())
    );
    assert!(
        out.samples
            .iter()
            .all(|s| s.object_class.is_some() && s.nuscenes.box_token.is_some())
    );
    let first = &out.samples[0];
    assert_eq!(first.token, "1e023448a8da8b9e8d18fbd563c0ffc8");
    assert_eq!(
        first.command,
        "follow the car in front of us in the left lane"
    );
    assert_eq!(first.suggested_category, Category::Follow);
    let b3 = first.box3d.as_ref().unwrap();
    assert_eq!(b3.size, [2.001, 4.777, 2.0]);
    assert!((b3.rotation[0] - -0.501628147282561).abs() < 1e-15);
    assert_eq!(out.report.records_skipped, 0);
    assert!(
        out.report.fields_missing.is_empty(),
        "{:?}",
        out.report.fields_missing
    );
    // No images were given: every one is reported missing, none is invented.
    assert_eq!(out.report.images_missing, 2447);
}

#[test]
fn test_regseg_gives_508_samples_with_stable_tokens() {
    let dir = tempfile::tempdir().unwrap();
    let out = import_files(
        &[talk2car_file("talk2car_test_regseg.json")],
        &no_images(dir.path()),
    );
    assert_eq!(out.samples.len(), 508);
    assert!(out.samples.iter().all(|s| s.split == Split::RegsegTest));
    assert_eq!(out.samples[0].token, "regseg_test_0");
    assert_eq!(out.samples[0].rnr_index, Some(0));
    assert_eq!(
        out.samples[10].token, "regseg_test_10",
        "numeric, not string, order"
    );
    assert_eq!(out.samples[1].command, "slow down behind the truck.");
    assert_eq!(out.samples[1].suggested_category, Category::GoSlowFast);
}

#[test]
fn categories_cover_most_real_commands() {
    let dir = tempfile::tempdir().unwrap();
    for (file, max_other_share) in [
        ("test_commands.json", 0.05),
        ("talk2car_test_regseg.json", 0.02),
    ] {
        let out = import_files(&[talk2car_file(file)], &no_images(dir.path()));
        let other = out
            .samples
            .iter()
            .filter(|s| s.suggested_category == Category::Other)
            .count();
        let share = other as f64 / out.samples.len() as f64;
        assert!(
            share <= max_other_share,
            "{file}: {other} of {} fell to other",
            out.samples.len()
        );
        for c in Category::ALL {
            assert!(
                out.samples.iter().any(|s| s.suggested_category == c),
                "{file}: no command placed in {c}"
            );
        }
    }
}

fn write_json(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    fs::write(&p, text).unwrap();
    p
}

fn record(token: &str, command: &str, img: &str) -> serde_json::Value {
    serde_json::json!({
        "command_token": token, "command": command, "t2c_img": img,
        "2d_box": [10, 10, 20, 20], "obj_name": "vehicle.car",
        "translation": [1.0, 1.5, 20.0], "size": [1.9, 4.5, 1.6],
        "rotation": ["0.5", "-0.5", "0.5", "-0.5"],
        "scene_token": "s", "sample_token": "t", "box_token": "b"
    })
}

fn commands_file(dir: &Path, name: &str, records: Vec<serde_json::Value>) -> PathBuf {
    let v = serde_json::json!({"scene_tokens": ["s"], "commands": records});
    write_json(dir, name, &v.to_string())
}

#[test]
fn truncated_json_names_the_file_and_other_files_still_import() {
    let dir = tempfile::tempdir().unwrap();
    let good = commands_file(
        dir.path(),
        "val_commands.json",
        vec![record("a1", "park behind the van", "img_val_0.jpg")],
    );
    let full = fs::read_to_string(talk2car_file("test_commands.json")).unwrap();
    let truncated = write_json(dir.path(), "test_commands.json", &full[..full.len() / 2]);
    let out = import_files(&[truncated.clone(), good], &no_images(dir.path()));
    assert_eq!(out.samples.len(), 1);
    let err = &out.report.file_errors[0];
    assert_eq!(err.file, truncated.display().to_string());
    assert!(err.message.contains("truncated"), "{}", err.message);
}

#[test]
fn wrong_field_types_drop_the_field_and_name_the_record() {
    let dir = tempfile::tempdir().unwrap();
    let mut bad_box = record("t1", "follow the car", "img_val_0.jpg");
    bad_box["2d_box"] = serde_json::json!("10,10,20,20");
    let mut bad_rot = record("t2", "follow the bus", "img_val_1.jpg");
    bad_rot["rotation"] = serde_json::json!(["x", "0", "0", "1"]);
    let mut bad_command = record("t3", "x", "img_val_2.jpg");
    bad_command["command"] = serde_json::json!(42);
    let f = commands_file(
        dir.path(),
        "val_commands.json",
        vec![bad_box, bad_rot, bad_command],
    );
    let out = import_files(&[f], &no_images(dir.path()));
    assert_eq!(out.samples.len(), 2);
    assert!(out.samples[0].box2d.is_none() && out.samples[0].box3d.is_some());
    assert!(out.samples[1].box3d.is_none() && out.samples[1].box2d.is_some());
    assert_eq!(out.report.fields_missing.get("2d_box"), Some(&1));
    assert_eq!(out.report.fields_missing.get("rotation"), Some(&1));
    let w: Vec<String> = out.report.warnings.iter().map(|p| p.to_string()).collect();
    assert!(
        w.iter()
            .any(|m| m.contains("record 0 (command_token t1…)") && m.contains("\"2d_box\"")),
        "{w:?}"
    );
    assert!(
        w.iter()
            .any(|m| m.contains("record 1") && m.contains("\"rotation\"")),
        "{w:?}"
    );
    let skipped = out.report.skipped[0].to_string();
    assert!(
        skipped.contains("record 2") && skipped.contains("no command text"),
        "{skipped}"
    );
}

#[test]
fn duplicate_tokens_keep_the_first_and_report_the_second() {
    let dir = tempfile::tempdir().unwrap();
    let f = commands_file(
        dir.path(),
        "train_commands.json",
        vec![
            record("dup", "park next to the van", "img_train_0.jpg"),
            record("dup", "follow the van", "img_train_1.jpg"),
        ],
    );
    let out = import_files(&[f], &no_images(dir.path()));
    assert_eq!(out.samples.len(), 1);
    assert_eq!(out.samples[0].command, "park next to the van");
    assert_eq!(out.report.records_skipped, 1);
    assert!(
        out.report.skipped[0]
            .message
            .contains("duplicate command token dup")
    );
}

#[test]
fn rnr_records_merge_with_talk2car_records_of_the_same_token() {
    let dir = tempfile::tempdir().unwrap();
    let t2c = commands_file(
        dir.path(),
        "val_commands.json",
        vec![record("m1", "stop behind the truck", "img_val_5.jpg")],
    );
    let rnr = write_json(
        dir.path(),
        "talk2car_w_rpn_no_duplicates.json",
        r#"{"val": {"3": {"img": "img_val_5.jpg", "command": "stop behind the truck", "command_token": "m1",
            "referred_object": [10, 10, 20, 20], "centernet": [{"bbox": [1, 2, 3, 4], "score": 0.9}]}}}"#,
    );
    let out = import_files(&[rnr, t2c], &no_images(dir.path()));
    assert_eq!(out.samples.len(), 1, "{:?}", out.report.skipped);
    let s = &out.samples[0];
    assert_eq!(s.rnr_index, Some(3));
    assert_eq!(s.proposals.len(), 1);
    assert!(s.box3d.is_some(), "the Talk2Car record's 3-D box fills in");
}

#[test]
fn empty_commands_are_skipped_with_their_record() {
    let dir = tempfile::tempdir().unwrap();
    let f = write_json(
        dir.path(),
        "talk2car_test.json",
        r#"{"test": {"0": {"command": "   ", "img": "img_test_0.jpg"}, "1": {"command": "park here", "img": "img_test_1.jpg"}}}"#,
    );
    let out = import_files(std::slice::from_ref(&f), &no_images(dir.path()));
    assert_eq!(out.samples.len(), 1);
    assert_eq!(
        out.report.skipped[0].to_string(),
        format!("{}: test/0: empty command", f.display())
    );
}

#[test]
fn non_utf8_bytes_are_replaced_and_located() {
    let dir = tempfile::tempdir().unwrap();
    let mut bytes = br#"{"test": {"0": {"command": "park next to "#.to_vec();
    bytes.extend_from_slice(&[0xff, 0xfe]);
    bytes.extend_from_slice(br#" car", "img": "img_test_0.jpg"}}}"#);
    let p = dir.path().join("talk2car_test.json");
    fs::write(&p, bytes).unwrap();
    let out = import_files(&[p], &no_images(dir.path()));
    assert_eq!(out.samples.len(), 1);
    assert!(out.samples[0].command.contains('\u{FFFD}'));
    let w = out.report.warnings[0].to_string();
    assert!(
        w.contains("invalid UTF-8") && w.contains("line 1 (byte 41)"),
        "{w}"
    );
}

#[test]
fn boxes_outside_the_image_are_clipped_and_unreadable_images_reported() {
    let dir = tempfile::tempdir().unwrap();
    let imgs = dir.path().join("imgs");
    fs::create_dir_all(&imgs).unwrap();
    image::RgbImage::new(200, 100)
        .save(imgs.join("img_val_0.jpg"))
        .unwrap();
    fs::write(
        imgs.join("img_val_1.jpg"),
        b"\xff\xd8\xff not really a jpeg",
    )
    .unwrap();
    let mut outside = record("o1", "park next to the car", "img_val_0.jpg");
    outside["2d_box"] = serde_json::json!([150, 50, 100, 80]);
    let mut gone = record("o2", "park next to the bus", "img_val_0.jpg");
    gone["2d_box"] = serde_json::json!([500, 500, 10, 10]);
    let broken = record("o3", "follow the bus", "img_val_1.jpg");
    let f = commands_file(dir.path(), "val_commands.json", vec![outside, gone, broken]);
    let out = import_files(&[f], &no_images(&imgs));
    assert_eq!(out.samples.len(), 3);
    let b = out.samples[0].box2d.unwrap();
    assert_eq!((b.x, b.y, b.w, b.h), (150.0, 50.0, 50.0, 50.0));
    assert_eq!(out.samples[0].image_size, Some([200, 100]));
    assert!(out.samples[1].box2d.is_none());
    assert_eq!(out.report.boxes_outside_image, 2);
    assert_eq!(out.report.images_unreadable, 1);
    let w: Vec<String> = out.report.warnings.iter().map(|p| p.to_string()).collect();
    assert!(
        w.iter().any(|m| m.contains("img_val_1.jpg")
            && m.contains("sample o3")
            && m.contains("unreadable")),
        "{w:?}"
    );
    assert!(
        w.iter()
            .any(|m| m.contains("sample o1") && m.contains("outside the 200 x 100 image; clipped")),
        "{w:?}"
    );
}

#[test]
fn a_mask_of_the_wrong_size_names_file_and_sizes() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("gt_img_ann_val_0.png");
    mask_png::write_png_file(&p, &Mask::new(800, 450)).unwrap();
    let err = mask_png::read_png_file_expecting(&p, 1600, 900)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("gt_img_ann_val_0.png")
            && err.contains("800 x 450")
            && err.contains("1600 x 900"),
        "{err}"
    );
}

#[test]
fn cli_import_then_status_json() {
    let dir = tempfile::tempdir().unwrap();
    let project = dir.path().join("proj");
    let out = regseg()
        .args(["import", "talk2car", "--commands"])
        .arg(talk2car_file("test_commands.json"))
        .arg(talk2car_file("talk2car_test_regseg.json"))
        .arg("--images")
        .arg(dir.path())
        .arg("--out")
        .arg(&project)
        .args(["--user", "maint", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["samples_per_split"]["test"], 2447);
    assert_eq!(summary["samples_per_split"]["regseg_test"], 508);
    assert_eq!(summary["images_missing"], 2447 + 508);

    let p = Project::open(&project).unwrap();
    assert_eq!(p.samples().len(), 2955);
    assert_eq!(p.file.roster[0].name, "maint");
    // Talk2Car's frames: the project records photos (what the model bar checks).
    assert_eq!(p.file.imagery, Some(regseg_core::imagery::Imagery::Photos));

    let out = regseg()
        .args(["status", "--json"])
        .arg(&project)
        .output()
        .unwrap();
    assert!(out.status.success());
    let status: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(status["samples"], 2955);
    assert_eq!(status["by_split"]["regseg_test"], 508);
    assert_eq!(status["by_state"]["unannotated"], 2955);
    let by_cat: u64 = status["by_category"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(by_cat, 2955);
}

#[test]
fn cli_import_of_only_broken_files_creates_no_project_and_fails() {
    let dir = tempfile::tempdir().unwrap();
    let bad = write_json(dir.path(), "x.json", "[1, 2");
    let project = dir.path().join("proj");
    let out = regseg()
        .args(["import", "talk2car", "--commands"])
        .arg(&bad)
        .arg("--images")
        .arg(dir.path())
        .arg("--out")
        .arg(&project)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("x.json") && stdout.contains("not valid JSON"),
        "{stdout}"
    );
    assert!(!project.join("project.json").exists());
}

#[test]
fn cli_status_refuses_a_newer_schema() {
    let dir = tempfile::tempdir().unwrap();
    fs::write(dir.path().join("project.json"), r#"{"schema_version": 7}"#).unwrap();
    let out = regseg().arg("status").arg(dir.path()).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("schema version 7") && err.contains("newer"),
        "{err}"
    );
}

#[test]
fn cli_import_with_copy_images_makes_a_self_contained_project() {
    let dir = tempfile::tempdir().unwrap();
    let imgs = dir.path().join("imgs");
    fs::create_dir_all(&imgs).unwrap();
    image::RgbImage::new(64, 36)
        .save(imgs.join("img_val_0.jpg"))
        .unwrap();
    let f = commands_file(
        dir.path(),
        "val_commands.json",
        vec![
            record("c1", "park behind the van", "img_val_0.jpg"),
            record("c2", "follow the van", "img_val_9.jpg"),
        ],
    );
    let project = dir.path().join("proj");
    let out = regseg()
        .args(["import", "talk2car", "--copy-images", "--commands"])
        .arg(&f)
        .arg("--images")
        .arg(&imgs)
        .arg("--out")
        .arg(&project)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("Images missing: 1"), "{text}");
    fs::remove_dir_all(&imgs).unwrap();
    let p = Project::open(&project).unwrap();
    let s = p.sample("c1").unwrap();
    assert_eq!(s.image_size, Some([64, 36]));
    assert!(
        p.image_path(s).is_file(),
        "the copy lives inside the project"
    );
}
