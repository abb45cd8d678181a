//! `regseg status`: progress by state, split and category; `--stats` adds the review
//! statistics.

use std::path::PathBuf;

use anyhow::bail;
use serde::Serialize;

use regseg_core::category::Category;
use regseg_core::project::{Project, Role};
use regseg_workflow::quality::{self, QualityReport};
use regseg_workflow::state::IgnoredEvent;
use regseg_workflow::stats::{self, WorkflowStats};
use regseg_workflow::status::{self, StatusCounts};
use regseg_workflow::{Refusal, Workflow};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The project folder.
    pub project: PathBuf,
    /// Also the review statistics (reads every revision's mask for the IoU).
    #[arg(long)]
    pub stats: bool,
    /// The quality report: annotators' gold IoU and hits, reviewers' trap catches and
    /// false alarms, per category, with who is flagged (needs --user, a maintainer).
    #[arg(long)]
    pub quality: bool,
    /// Who asks (for --quality: a maintainer).
    #[arg(long)]
    pub user: Option<String>,
    /// Print as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct StatusJson<'a> {
    #[serde(flatten)]
    counts: &'a StatusCounts,
    #[serde(skip_serializing_if = "Option::is_none")]
    stats: Option<&'a WorkflowStats>,
    #[serde(skip_serializing_if = "Option::is_none")]
    quality: Option<&'a QualityReport>,
    problems: Vec<String>,
    chain_breaks: Vec<String>,
    refused_events: Vec<String>,
    /// Counted events without a signature (from before the project signed its events).
    unsigned_events: usize,
    /// Counted events whose signature was verified.
    verified_events: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    signing: Option<String>,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let project = Project::open(&args.project)?;
    let wf = Workflow::open(&project, None)?;
    let counts = status::of_workflow(project.samples(), &wf);
    let stats = args
        .stats
        .then(|| stats::compute(wf.true_state(), Some(wf.masks())));
    let quality = match (args.quality, args.user.as_deref()) {
        (false, _) => None,
        (true, Some(u)) if wf.true_state().has_role(u, Role::Maintainer) => {
            Some(quality::compute(wf.true_state(), wf.masks(), &|t| {
                wf.category_of(t).unwrap_or(Category::Other)
            }))
        }
        (true, u) => bail!(
            "--quality is the maintainers' report: name one with --user ({} is not)",
            u.unwrap_or("nobody")
        ),
    };
    let problems: Vec<String> = wf.problems().iter().map(|p| p.to_string()).collect();
    if args.json {
        let out = StatusJson {
            counts: &counts,
            stats: stats.as_ref(),
            quality: quality.as_ref(),
            problems,
            chain_breaks: wf.chain_breaks().iter().map(|p| p.to_string()).collect(),
            refused_events: wf.state().ignored.iter().map(|i| refused(&wf, i)).collect(),
            unsigned_events: wf.state().signing.unsigned,
            verified_events: wf.state().signing.verified,
            signing: wf.signing_note(),
        };
        outln!("{}", serde_json::to_string_pretty(&out)?)?;
        return Ok(());
    }
    outln!(
        "Project {} ({})",
        project.file.name,
        project.root().display()
    )?;
    out!("{}", counts.to_text())?;
    for p in &problems {
        outln!("warning: {p}")?;
    }
    // Forged, edited or foreign lines, and votes on another mask, are named one by one.
    for i in wf
        .state()
        .ignored
        .iter()
        .filter(|i| i.refusal != Refusal::Rule)
    {
        outln!("warning: {}", refused(&wf, i))?;
    }
    if let Some(hint) = wf.integrity_hint() {
        outln!("warning: {hint}")?;
    }
    if let Some(note) = wf.signing_note() {
        outln!("note: {note}")?;
    }
    if let Some(s) = stats {
        out!("{}", stats_text(&s))?;
    }
    if let Some(q) = quality {
        out!("{}", q.to_text())?;
    }
    Ok(())
}

/// A refused event with its file and line.
fn refused(wf: &Workflow, i: &IgnoredEvent) -> String {
    match wf.line_of(&i.user, i.seq) {
        Some((file, line)) => format!("{}: line {line}: {}: {}", file.display(), i.event, i.reason),
        None => format!("{}: {}", i.event, i.reason),
    }
}

fn pct(r: Option<f64>) -> String {
    r.map(|v| format!("{:.1} %", v * 100.0))
        .unwrap_or_else(|| "n/a".into())
}

fn stats_text(s: &WorkflowStats) -> String {
    let mut t = String::from("Review statistics:\n");
    let hist: Vec<String> = s
        .rounds_histogram
        .iter()
        .map(|(r, n)| format!("{r}: {n}"))
        .collect();
    t += &format!(
        "  rounds per sample: {} (mean {})\n",
        hist.join(", "),
        s.mean_rounds
            .map(|m| format!("{m:.2}"))
            .unwrap_or_else(|| "n/a".into())
    );
    t += "  first-round acceptance per annotator:\n";
    for (who, r) in &s.first_round_acceptance {
        t += &format!("    {who:<16} {} ({} of {})\n", pct(r.rate), r.count, r.of);
    }
    t += "  agreement with the final decision per reviewer:\n";
    for (who, r) in &s.reviewer_agreement {
        t += &format!("    {who:<16} {} ({} of {})\n", pct(r.rate), r.count, r.of);
    }
    t += &format!(
        "  Fleiss' kappa: {} over {} revisions\n",
        s.fleiss_kappa
            .map(|k| format!("{k:.3}"))
            .unwrap_or_else(|| "n/a".into()),
        s.kappa_revisions
    );
    t += &format!(
        "  IoU between consecutive revisions: {} over {} pairs\n",
        s.mean_iou_consecutive
            .map(|k| format!("{k:.3}"))
            .unwrap_or_else(|| "n/a".into()),
        s.iou_pairs
    );
    t += &format!(
        "  conflicting revisions: {}; late votes: {}\n",
        s.conflicts, s.late_votes
    );
    if s.gold_samples_left_out > 0 || s.trap_votes_left_out > 0 {
        t += &format!(
            "  left out: {} reference sample(s) with {} vote(s), {} check vote(s)\n",
            s.gold_samples_left_out, s.gold_votes_left_out, s.trap_votes_left_out
        );
    }
    if !s.preannotated.is_empty() {
        t += "  pre-annotated revisions per annotator (mean share of pixels changed by hand):\n";
        for (who, u) in &s.preannotated {
            t += &format!(
                "    {who:<16} {} ({} revisions)\n",
                pct(u.mean_edited),
                u.revisions
            );
        }
        let r = &s.preannotated_first_round_acceptance;
        t += &format!(
            "  pre-annotated first revisions accepted first time: {} ({} of {})\n",
            pct(r.rate),
            r.count,
            r.of
        );
    }
    for e in &s.mask_errors {
        t += &format!("  mask error: {e}\n");
    }
    t
}
