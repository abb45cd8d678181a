//! `regseg gold`: a maintainer marks and unmarks gold samples, makes review traps, and
//! lists them.

use std::path::PathBuf;

use anyhow::bail;

use regseg_core::degrade::Degrade;
use regseg_workflow::gold;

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
    /// Set the share of gold among the samples served to annotators (percent, 0-99).
    #[arg(long, value_name = "PERCENT")]
    pub rate: Option<u32>,
    /// Set the thresholds that flag people (percent): mean gold IoU, gold hits, trap
    /// catches (below: flagged) and false alarms (above: flagged).
    #[arg(long, value_name = "PERCENT")]
    pub min_iou: Option<u32>,
    #[arg(long, value_name = "PERCENT")]
    pub min_hits: Option<u32>,
    #[arg(long, value_name = "PERCENT")]
    pub min_catches: Option<u32>,
    #[arg(long, value_name = "PERCENT")]
    pub max_false_alarms: Option<u32>,
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &Args) -> anyhow::Result<()> {
    let settings = [
        a.rate,
        a.min_iou,
        a.min_hits,
        a.min_catches,
        a.max_false_alarms,
    ];
    let actions = [
        !a.add.is_empty(),
        !a.remove.is_empty(),
        a.trap.is_some(),
        a.list,
        settings.iter().any(Option::is_some),
    ];
    if actions.iter().filter(|x| **x).count() != 1 {
        bail!(
            "say one of --add, --remove, --trap (with --kind), --list, or the settings (--rate, --min-iou, --min-hits, --min-catches, --max-false-alarms)"
        );
    }
    let (project, mut wf) = open_for_writing(&a.project, &a.user)?;
    if actions[4] {
        let e = wf.set_team_settings(|t| {
            let set = |field: &mut u32, v: Option<u32>| *field = v.unwrap_or(*field);
            set(&mut t.gold_rate_percent, a.rate);
            set(&mut t.min_gold_iou_percent, a.min_iou);
            set(&mut t.min_gold_hit_percent, a.min_hits);
            set(&mut t.min_trap_catch_percent, a.min_catches);
            set(&mut t.max_false_alarm_percent, a.max_false_alarms);
        })?;
        return print_event(&e, a.json);
    }
    if a.list {
        let state = wf.true_state();
        if !state.has_role(&a.user, regseg_core::project::Role::Maintainer) {
            bail!(
                "{} is not a maintainer; only maintainers see gold samples",
                a.user
            );
        }
        let listed = gold::listing(state, project.samples());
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
                regseg_core::degrade::KINDS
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
