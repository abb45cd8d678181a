//! `regseg key`: a user's signing key in a project (docs/workflow.md, "Signed events"):
//! show it, register it, rotate it, or (a maintainer, or the owner) revoke or set one.

use std::path::PathBuf;

use anyhow::bail;

use regseg_core::project::Project;
use regseg_workflow::Workflow;
use regseg_workflow::sign::fingerprint;
use regseg_workflow::state::KeyState;

use super::workflow_common::{open_for_writing, print_event};

#[derive(clap::Args, Debug)]
pub struct Args {
    pub project: PathBuf,
    /// Who acts (a roster member). Without a change: whose key to show (all without).
    #[arg(long)]
    pub user: Option<String>,
    /// Register this machine's key for --user now (otherwise their next event does).
    #[arg(long)]
    pub register: bool,
    /// Make a new key for --user and register it, signed by the old one.
    #[arg(long, conflicts_with = "register")]
    pub rotate: bool,
    /// Revoke this member's key (their own, or anyone's as a maintainer).
    #[arg(long, conflicts_with_all = ["register", "rotate"])]
    pub revoke: Option<String>,
    /// Register a public key (64 hex digits, `--public`) for this member (maintainers).
    #[arg(long, requires = "public", conflicts_with_all = ["register", "rotate", "revoke"])]
    pub set: Option<String>,
    #[arg(long)]
    pub public: Option<String>,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let changing = a.register || a.rotate || a.revoke.is_some() || a.set.is_some();
    if changing {
        let Some(user) = &a.user else {
            bail!("changing a key needs --user");
        };
        let (_p, mut wf) = open_for_writing(&a.project, user)?;
        let e = if a.rotate {
            wf.rotate_key()?
        } else if let Some(member) = &a.revoke {
            wf.set_key(member, None)?
        } else if let Some(member) = &a.set {
            wf.set_key(member, a.public.as_deref())?
        } else {
            let public = wf.signing_key_hex()?;
            wf.set_key(user, Some(&public))?
        };
        return print_event(&e, a.json);
    }
    let project = Project::open(&a.project)?;
    let wf = Workflow::open(&project, None)?;
    let keys = &wf.state().signing.keys;
    let shown: Vec<(&String, &KeyState)> = keys
        .iter()
        .filter(|(u, _)| a.user.as_ref().is_none_or(|w| w == *u))
        .collect();
    if a.json {
        let map: std::collections::BTreeMap<&str, Option<String>> = shown
            .iter()
            .map(|(u, k)| (u.as_str(), k.active().map(hex::encode)))
            .collect();
        outln!("{}", serde_json::to_string_pretty(&map)?)?;
        return Ok(());
    }
    if shown.is_empty() {
        outln!("no signing keys registered")?;
    }
    for (u, k) in shown {
        match k {
            KeyState::Active(k) => outln!("{u:<16} {} ({})", hex::encode(k), fingerprint(k))?,
            KeyState::Revoked => outln!("{u:<16} revoked")?,
        }
    }
    if let Some(note) = wf.signing_note() {
        outln!("note: {note}")?;
    }
    Ok(())
}
