//! `regseg gold`: a maintainer marks and unmarks gold samples, makes review traps, and
//! lists them.

use std::path::PathBuf;

use anyhow::bail;
use serde::Serialize;

use crate::core::degrade::Degrade;
use crate::core::workflow::gold;

use super::workflow_common::{open_for_writing, print_event};

#[derive(clap::Args, Debug)]
pub struct Args {
    pub project: PathBuf,
    /// Who acts (a maintainer).
    #[arg(long)]
    pub user: String,
    /// Mark these accepted samples as gold.
    #[arg(long, num_args = 1.., value_name = "TOKEN")]
    pub add: Vec<String>,
    /// Unmark these gold samples (their attempts and traps stop counting).
    #[arg(long, num_args = 1.., value_name = "TOKEN")]
    pub remove: Vec<String>,
    /// Make a review trap from this gold sample (with --kind).
    #[arg(long, value_name = "TOKEN")]
    pub trap: Option<String>,
    /// How the trap degrades the gold mask, applied in order: shift:DX[,DY], erode:R,
    /// dilate:R, hole:R, wrong_lane.
    #[arg(long, value_name = "KIND")]
    pub kind: Vec<String>,
    /// The trap's name (default trap-N).
    #[arg(long)]
    pub name: Option<String>,
    /// List the gold samples and their traps.
    #[arg(long)]
    pub list: bool,
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Listed {
    sample: String,
    mask: String,
    revision: u32,
    attempts: usize,
    traps: Vec<ListedTrap>,
}

#[derive(Serialize)]
struct ListedTrap {
    name: String,
    kinds: Vec<String>,
    mask: String,
    votes: usize,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let actions = [
        !a.add.is_empty(),
        !a.remove.is_empty(),
        a.trap.is_some(),
        a.list,
    ];
    if actions.iter().filter(|x| **x).count() != 1 {
        bail!("say one of --add, --remove, --trap (with --kind) or --list");
    }
    let (project, mut wf) = open_for_writing(&a.project, &a.user)?;
    if a.list {
        let state = wf.true_state();
        if !state.has_role(&a.user, crate::core::project::Role::Maintainer) {
            bail!(
                "{} is not a maintainer; only maintainers see gold samples",
                a.user
            );
        }
        let listed: Vec<Listed> = project
            .samples()
            .iter()
            .filter_map(|s| {
                let g = gold::active(state.sample(&s.token)?)?;
                Some(Listed {
                    sample: s.token.clone(),
                    mask: g.mask.clone(),
                    revision: g.revision,
                    attempts: g.attempts.len(),
                    traps: g
                        .traps
                        .iter()
                        .map(|t| ListedTrap {
                            name: t.name.clone(),
                            kinds: t.kinds.clone(),
                            mask: t.mask.clone(),
                            votes: t.votes.len(),
                        })
                        .collect(),
                })
            })
            .collect();
        if a.json {
            outln!("{}", serde_json::to_string_pretty(&listed)?)?;
            return Ok(());
        }
        outln!("{} gold sample(s)", listed.len())?;
        for l in &listed {
            outln!(
                "  {} (revision {}, mask {}): {} attempt(s)",
                l.sample,
                l.revision,
                l.mask.get(..12).unwrap_or(&l.mask),
                l.attempts
            )?;
            for t in &l.traps {
                outln!(
                    "    trap {} [{}]: {} vote(s)",
                    t.name,
                    t.kinds.join(" "),
                    t.votes
                )?;
            }
        }
        return Ok(());
    }
    if let Some(sample) = &a.trap {
        if a.kind.is_empty() {
            bail!(
                "--trap needs at least one --kind ({})",
                crate::core::degrade::KINDS
            );
        }
        let kinds = a
            .kind
            .iter()
            .map(|k| Degrade::parse(k))
            .collect::<Result<Vec<_>, _>>()
            .map_err(anyhow::Error::msg)?;
        let e = wf.make_trap(sample, a.name.as_deref(), &kinds)?;
        return print_event(&e, a.json);
    }
    for t in &a.add {
        print_event(&wf.mark_gold(t)?, a.json)?;
    }
    for t in &a.remove {
        print_event(&wf.unmark_gold(t)?, a.json)?;
    }
    Ok(())
}
