//! Small-order ed25519 keys (issue 22, item 2): the identity point and the other seven
//! torsion points "verify" signatures nobody made (with the identity as key, the
//! signature `01 00…00` verifies every line under a non-strict check). They are refused
//! as keys wherever a key enters (a maintainer's `--set … --public`, a member's first-use
//! registration) and lines are checked strictly (`verify_strict`).

use std::fs;

use ed25519_dalek::VerifyingKey;
use regseg_workflow::sign;
use regseg_workflow::verify::verify;
use regseg_workflow::{EventKind, Refusal, Verdict};

use crate::acknowledged::{Sig, hand_made};
use crate::signatures::{Team, work};

/// The eight points of small order, as encoded (identity; order 2; two of order 4; four
/// of order 8).
const SMALL_ORDER: [&str; 8] = [
    "0100000000000000000000000000000000000000000000000000000000000000",
    "ecffffffffffffffffffffffffffffffffffffffffffffffffffffffffffff7f",
    "0000000000000000000000000000000000000000000000000000000000000000",
    "0000000000000000000000000000000000000000000000000000000000000080",
    "c7176a703d4dd84fba3c0b760d10670f2a2053fa2c39ccc64ec7fd7792ac037a",
    "c7176a703d4dd84fba3c0b760d10670f2a2053fa2c39ccc64ec7fd7792ac03fa",
    "26e8958fc2b227b045c3f489f2ef98f0d5dfac05d3c63339b13802886d53fc05",
    "26e8958fc2b227b045c3f489f2ef98f0d5dfac05d3c63339b13802886d53fc85",
];

/// The identity's "signature" of anything: R = identity, S = 0.
fn identity_sig() -> String {
    format!("01{}", "0".repeat(126))
}

#[test]
fn the_small_order_points_are_curve_points_and_weak() {
    for hex_key in SMALL_ORDER {
        let bytes: [u8; 32] = hex::decode(hex_key).unwrap().try_into().unwrap();
        let key = VerifyingKey::from_bytes(&bytes).expect("a curve point");
        assert!(key.is_weak(), "{hex_key}");
        let why = sign::parse_key(hex_key).expect_err(hex_key);
        assert!(why.contains("weak"), "{why}");
    }
}

#[test]
fn a_maintainer_cannot_set_a_small_order_key() {
    let team = Team::new();
    work(&team);
    let mut boss = team.open("boss");
    let log = team.log("boss");
    let before = fs::read(&log).unwrap_or_default();
    for hex_key in SMALL_ORDER {
        let err = boss.set_key("ann", Some(hex_key)).expect_err(hex_key);
        assert!(err.to_string().contains("weak"), "{err}");
    }
    drop(boss);
    assert_eq!(
        fs::read(&log).unwrap_or_default(),
        before,
        "nothing written"
    );
    let out = team.cli(&[
        "key",
        team.root.to_str().unwrap(),
        "--user",
        "boss",
        "--set",
        "ann",
        "--public",
        SMALL_ORDER[0],
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("weak") && !err.contains("panicked"), "{err}");
}

#[test]
fn a_hand_made_registration_of_the_identity_counts_for_nothing() {
    let team = Team::new();
    work(&team);
    let sig = identity_sig();
    // rev3 has written nothing: a first-use registration of the identity, "signed" by it,
    // then an accept of s2 "signed" the same way.
    for (seq, kind) in [
        (
            1,
            EventKind::Key {
                member: "rev3".into(),
                public: Some(SMALL_ORDER[0].into()),
            },
        ),
        (
            2,
            EventKind::Vote {
                sample: "s2".into(),
                revision: 1,
                of: None,
                mask: None,
                verdict: Verdict::Accept,
                comment: String::new(),
                pins: vec![],
                scribbles: vec![],
            },
        ),
    ] {
        let clock = team.reader().state().max_clock + seq;
        let line = hand_made(&team, "rev3", "rev3", seq, clock, kind, Sig::Hex(&sig));
        team.append("rev3", line);
    }
    // boss, properly signed, sets ann's key to the identity; then a comment "by ann".
    team.open("boss")
        .comment("s1", None, "boss was here", vec![])
        .expect("boss's key registered");
    let boss_key = team.secret("boss");
    let n = team.lines("boss").len() as u64 + 1;
    let clock = team.reader().state().max_clock + 1;
    let line = hand_made(
        &team,
        "boss",
        "boss",
        n,
        clock,
        EventKind::Key {
            member: "ann".into(),
            public: Some(SMALL_ORDER[0].into()),
        },
        Sig::By(&boss_key),
    );
    team.append("boss", line);
    let n = team.lines("ann").len() as u64 + 1;
    let ann_id = format!("ann#{n}");
    let line = hand_made(
        &team,
        "ann",
        "ann",
        n,
        clock + 1,
        EventKind::Comment {
            sample: "s1".into(),
            revision: None,
            text: "forged".into(),
            pins: vec![],
        },
        Sig::Hex(&sig),
    );
    team.append("ann", line);

    let reader = team.reader();
    let s = reader.state();
    assert!(!s.signing.keys.contains_key("rev3"), "{:?}", s.signing.keys);
    let identity = sign::parse_key(SMALL_ORDER[0]).ok();
    assert!(
        s.signing.keys["ann"].active().copied() != identity,
        "ann's key is still her own"
    );
    let votes = &s.sample("s2").expect("s2").revisions[0].votes;
    assert!(votes.iter().all(|v| v.user != "rev3"), "{votes:?}");
    assert!(
        s.sample("s1")
            .expect("s1")
            .comments
            .iter()
            .all(|c| c.text != "forged")
    );
    for id in ["rev3#1", "rev3#2", ann_id.as_str()] {
        let ig = s.ignored.iter().find(|i| i.event == id).expect(id);
        assert_eq!(ig.refusal, Refusal::Signature, "{id}: {}", ig.reason);
    }
    let boss_line = s
        .ignored
        .iter()
        .find(|i| i.user == "boss")
        .expect("boss's key event refused");
    assert!(boss_line.reason.contains("weak"), "{}", boss_line.reason);
    let report = verify(&team.project());
    assert!(!report.breaks.is_empty());
}
