//! The verified-signature cache in the data home (`crates/workflow/src/sigcache.rs`): a warm
//! open checks no signature it has seen verify, and the cache never makes a line count
//! that a cold open (an empty data home) would refuse: an edited line after a cached open,
//! a log changed in place to the same length, a tampered or foreign cache file, a rotated
//! key. Every case compares the warm open with a cold one.

use std::fs;
use std::path::PathBuf;

use regseg_core::project::Project;
use regseg_core::sample_state::SampleState;
use regseg_workflow::sign;
use regseg_workflow::{EventKind, KeyStore, Refusal, Verdict, Workflow};
use sha2::{Digest, Sha256};

use crate::signatures::{Team, seen, work};

/// A reader with the team's data home (and so its cache).
fn warm(team: &Team) -> Workflow {
    Workflow::open_with_keys(&team.project(), None, team.keys()).expect("open")
}

/// A reader with an empty data home: every signature is checked.
fn cold(team: &Team) -> Workflow {
    let home = tempfile::tempdir().expect("temp dir");
    let wf = Workflow::open_with_keys(&team.project(), None, KeyStore::at(home.path().join("k")))
        .expect("open");
    assert_eq!(wf.signature_cache().loaded(), 0);
    wf
}

fn cache_file(team: &Team) -> PathBuf {
    let p = team.project();
    let id = sign::project_id(&p.file.name, &p.file.created);
    team.home()
        .join("verified")
        .join(format!("{}.bin", hex::encode(id)))
}

fn refused(wf: &Workflow) -> Vec<(String, Refusal)> {
    wf.state()
        .ignored
        .iter()
        .map(|i| (i.event.clone(), i.refusal))
        .collect()
}

#[test]
fn a_warm_open_checks_no_signature_and_folds_the_same_state() {
    let team = Team::new();
    work(&team);
    let first = warm(&team);
    let signed = first.state().signing.verified;
    assert!(signed > 0);
    assert!(cache_file(&team).is_file(), "the cache is in the data home");
    assert!(
        !team.root.join("verified").exists(),
        "nothing is written into the project"
    );
    let again = warm(&team);
    assert_eq!(again.signature_cache().loaded(), signed);
    assert_eq!(again.signature_cache().added(), 0, "nothing verified again");
    assert_eq!(seen(&again), seen(&cold(&team)));
    assert_eq!(again.state().signing.verified, signed);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        for f in [cache_file(&team), team.home().join("verified/mac.key")] {
            let mode = fs::metadata(&f).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode, 0o600, "{}", f.display());
        }
    }
}

#[test]
fn an_edited_line_after_a_cached_open_does_not_count() {
    let team = Team::new();
    work(&team);
    drop(warm(&team));
    let mut lines = team.lines("rev1");
    let last = lines.len();
    let text = String::from_utf8(lines[last - 1].clone()).unwrap();
    let edited = text.replace(
        r#""verdict":"accept""#,
        r#""verdict":"send_back","comment":"the lane is wrong""#,
    );
    assert_ne!(edited, text);
    lines[last - 1] = edited.into_bytes();
    team.write_lines("rev1", &lines);

    let wf = warm(&team);
    assert!(wf.signature_cache().loaded() > 0, "the cache was used");
    assert_eq!(seen(&wf), seen(&cold(&team)));
    let r = refused(&wf);
    assert_eq!(r.len(), 1, "{r:?}");
    assert_eq!(r[0], (format!("rev1#{last}"), Refusal::Signature));
    assert!(
        wf.state().sample("s2").unwrap().revisions[0]
            .votes
            .is_empty()
    );
}

#[test]
fn a_log_changed_in_place_to_the_same_length_is_verified_again() {
    let team = Team::new();
    work(&team);
    drop(warm(&team));
    // ann's comment in the middle of her log, one letter changed: same length, same
    // line count, so a cache keyed by the log's size would vouch for it.
    let log = team.log("ann");
    let before = fs::read(&log).unwrap();
    let text = String::from_utf8(before.clone()).unwrap();
    let changed = text.replace("the kerb is ambiguous", "the kerb is ambiguouz");
    assert_eq!(changed.len(), before.len());
    assert_ne!(changed.as_bytes(), &before[..]);
    fs::write(&log, &changed).unwrap();

    let wf = warm(&team);
    let r = refused(&wf);
    assert!(
        r.iter().any(|(_, why)| *why == Refusal::Signature),
        "the changed line counted: {r:?}"
    );
    assert_eq!(seen(&wf), seen(&cold(&team)));
    assert_eq!(r, refused(&cold(&team)));
    assert!(
        wf.state()
            .sample("s1")
            .unwrap()
            .comments
            .iter()
            .all(|c| !c.text.contains("ambiguouz"))
    );
}

#[test]
fn a_tampered_cache_file_is_refused_and_every_line_verified_again() {
    let team = Team::new();
    work(&team);
    // eve forges an accept of s2 in rev2's log, signed with her own key: refused.
    let eve = team.secret("eve");
    let mask = team.reader().state().sample("s2").unwrap().revisions[0]
        .mask
        .clone();
    let forged = team.forge(
        "rev2",
        "rev2",
        EventKind::Vote {
            sample: "s2".into(),
            revision: 1,
            of: Some("ann#4".into()),
            mask: Some(mask),
            verdict: Verdict::Accept,
            comment: String::new(),
            pins: vec![],
            scribbles: vec![],
        },
        Some(&eve),
    );
    let forged_hash: [u8; 32] = Sha256::digest(&forged).into();
    team.append("rev2", forged);
    let honest = warm(&team);
    let signed = honest.state().signing.verified;
    assert_eq!(refused(&honest).len(), 1);
    assert_eq!(honest.state().state_of("s2"), SampleState::InReview);

    // The cache is edited to vouch for the forged line under rev2's key, keeping the old
    // MAC (the MAC key is not someone else's to read); then a bit flipped; then a cache
    // made with another MAC key (a copy from another machine).
    let rev2_key = honest.state().signing.keys["rev2"]
        .active()
        .copied()
        .unwrap();
    let path = cache_file(&team);
    let good = fs::read(&path).unwrap();
    let (body, tag) = good.split_at(good.len() - 32);
    let mut added = body.to_vec();
    added.extend_from_slice(&forged_hash);
    added.extend_from_slice(&rev2_key);
    let count = u64::from_le_bytes(added[48..56].try_into().unwrap()) + 1;
    added[48..56].copy_from_slice(&count.to_le_bytes());
    added.extend_from_slice(tag);
    let mut flipped = good.clone();
    flipped[60] ^= 0x01;
    let elsewhere = tempfile::tempdir().unwrap();
    let other_home = KeyStore::at(elsewhere.path().join("keys"));
    let other = Workflow::open_with_keys(&team.project(), None, other_home).unwrap();
    drop(other);
    let foreign = fs::read(
        elsewhere
            .path()
            .join("verified")
            .join(path.file_name().unwrap()),
    )
    .expect("the other machine's cache");
    for (what, bytes) in [
        ("an added entry", added),
        ("a flipped bit", flipped),
        ("another machine's cache", foreign),
    ] {
        fs::write(&path, &bytes).unwrap();
        let wf = warm(&team);
        let c = wf.signature_cache();
        assert_eq!(c.loaded(), 0, "{what}: the cache file was trusted");
        assert!(c.refused().is_some(), "{what}");
        // Every line checked again (the forged one also against the others' keys, to
        // name whose it is: eve's, which the cache then holds for eve's key).
        assert!(c.added() >= signed, "{what}: every line verified again");
        assert_eq!(refused(&wf).len(), 1, "{what}");
        assert_eq!(refused(&wf)[0].1, Refusal::Signature, "{what}");
        assert_eq!(wf.state().state_of("s2"), SampleState::InReview, "{what}");
        assert_eq!(seen(&wf), seen(&honest), "{what}");
    }
    // The rewritten cache is good again.
    assert_eq!(warm(&team).signature_cache().added(), 0);
}

#[test]
fn a_rotated_key_is_checked_again_and_old_lines_stay_cached() {
    let team = Team::new();
    work(&team);
    drop(warm(&team));
    {
        let mut ann = team.open("ann");
        ann.rotate_key().expect("rotate");
        ann.comment("s1", None, "with the new key", vec![])
            .expect("comment");
    }
    let wf = warm(&team);
    // At most the two new lines were checked; the state is a cold open's.
    assert!(wf.signature_cache().added() <= 2);
    assert_eq!(seen(&wf), seen(&cold(&team)));
    assert!(refused(&wf).is_empty(), "{:?}", refused(&wf));

    // A line the old key signs after the rotation does not count, cached or not.
    let old = team
        .keys()
        .keys("ann")
        .unwrap()
        .into_iter()
        .find(|(_, retired)| *retired)
        .map(|(k, _)| k)
        .expect("the retired key");
    team.append(
        "ann",
        team.forge(
            "ann",
            "ann",
            EventKind::Comment {
                sample: "s1".into(),
                revision: None,
                text: "old key".into(),
                pins: vec![],
            },
            Some(&old),
        ),
    );
    let n = team.lines("ann").len();
    let wf = warm(&team);
    assert_eq!(refused(&wf), [(format!("ann#{n}"), Refusal::Signature)]);
    assert_eq!(seen(&wf), seen(&cold(&team)));
}

#[test]
fn the_cache_is_per_project() {
    let team = Team::new();
    work(&team);
    drop(warm(&team));
    // A copy renamed (another project id): its own cache, every line checked, and every
    // signature fails there, as without the cache.
    let copy = team.dir.path().join("copy");
    crate::signatures::copy_tree(&team.root, &copy);
    let json = copy.join("project.json");
    let text = fs::read_to_string(&json).unwrap();
    fs::write(&json, text.replacen("\"signed\"", "\"signed-copy\"", 1)).unwrap();
    let project = Project::open(&copy).unwrap();
    let wf = Workflow::open_with_keys(&project, None, team.keys()).unwrap();
    assert_eq!(wf.signature_cache().loaded(), 0);
    assert_eq!(wf.state().signing.verified, 0);
    assert!(
        refused(&wf)
            .iter()
            .all(|(_, why)| *why == Refusal::Signature)
    );
}
