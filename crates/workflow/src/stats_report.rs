//! The maintainer's report: the dashboard's numbers (progress and review statistics) as
//! Markdown for people and CSV for spreadsheets. Same figures as `regseg status --stats`.

use super::status::StatusCounts;
use crate::stats::{Rate, WorkflowStats};

fn pct(r: Option<f64>) -> String {
    r.map(|v| format!("{:.1} %", v * 100.0))
        .unwrap_or_else(|| "n/a".into())
}

fn num(v: Option<f64>, digits: usize) -> String {
    v.map(|x| format!("{x:.digits$}"))
        .unwrap_or_else(|| "n/a".into())
}

fn table(title: &str, head: &str, rows: impl IntoIterator<Item = (String, String)>) -> String {
    let mut t = format!("### {title}\n\n| {head} | count |\n| --- | ---: |\n");
    for (k, v) in rows {
        t += &format!("| {k} | {v} |\n");
    }
    t + "\n"
}

fn rates(title: &str, who: &str, m: &std::collections::BTreeMap<String, Rate>) -> String {
    let mut t = format!("### {title}\n\n| {who} | rate | of |\n| --- | ---: | ---: |\n");
    for (k, r) in m {
        t += &format!("| {k} | {} | {} of {} |\n", pct(r.rate), r.count, r.of);
    }
    t + "\n"
}

pub fn to_markdown(project: &str, counts: &StatusCounts, stats: &WorkflowStats) -> String {
    let mut s = format!(
        "# Review report: {project}\n\n{} samples.\n\n## Progress\n\n",
        counts.samples
    );
    let owned = |m: &std::collections::BTreeMap<&'static str, usize>| {
        m.iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect::<Vec<_>>()
    };
    s += &table("By state", "state", owned(&counts.by_state));
    s += &table("By split", "split", owned(&counts.by_split));
    s += &table("By category", "category", owned(&counts.by_category));
    s += &table(
        "Revisions per annotator",
        "annotator",
        stats
            .revisions_per_annotator
            .iter()
            .map(|(k, v)| (k.clone(), v.to_string())),
    );
    s += &table(
        "Votes per reviewer",
        "reviewer",
        stats
            .votes_per_reviewer
            .iter()
            .map(|(k, v)| (k.clone(), v.to_string())),
    );
    s += "## Review statistics\n\n";
    s += &table(
        "Rounds per sample",
        "rounds",
        stats
            .rounds_histogram
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string())),
    );
    s += &format!("Mean rounds per sample: {}.\n\n", num(stats.mean_rounds, 2));
    s += &rates(
        "First-round acceptance per annotator",
        "annotator",
        &stats.first_round_acceptance,
    );
    s += &rates(
        "Agreement with the final decision per reviewer",
        "reviewer",
        &stats.reviewer_agreement,
    );
    s += &format!(
        "Fleiss' kappa of the panel: {} over {} revisions.\n\n\
         IoU between consecutive revisions: {} over {} pairs.\n\n\
         Conflicting revisions: {}. Late votes: {}.\n",
        num(stats.fleiss_kappa, 3),
        stats.kappa_revisions,
        num(stats.mean_iou_consecutive, 3),
        stats.iou_pairs,
        stats.conflicts,
        stats.late_votes
    );
    s
}

/// One row per figure: `section,key,value` (rates as fractions, n/a left empty).
pub fn to_csv(counts: &StatusCounts, stats: &WorkflowStats) -> String {
    let mut rows = vec!["section,key,value".to_string()];
    let mut push = |section: &str, key: &str, value: String| {
        // Keys are ids and roster names; quote anyway so a comma cannot shift columns.
        rows.push(format!(
            "{section},\"{}\",{value}",
            key.replace('"', "\"\"")
        ));
    };
    push("samples", "total", counts.samples.to_string());
    for (k, v) in &counts.by_state {
        push("state", k, v.to_string());
    }
    for (k, v) in &counts.by_split {
        push("split", k, v.to_string());
    }
    for (k, v) in &counts.by_category {
        push("category", k, v.to_string());
    }
    for (k, v) in &stats.revisions_per_annotator {
        push("revisions_per_annotator", k, v.to_string());
    }
    for (k, v) in &stats.votes_per_reviewer {
        push("votes_per_reviewer", k, v.to_string());
    }
    for (k, v) in &stats.rounds_histogram {
        push("rounds_histogram", &k.to_string(), v.to_string());
    }
    let opt = |v: Option<f64>| v.map(|x| x.to_string()).unwrap_or_default();
    push("review", "mean_rounds", opt(stats.mean_rounds));
    for (k, r) in &stats.first_round_acceptance {
        push("first_round_acceptance", k, opt(r.rate));
    }
    for (k, r) in &stats.reviewer_agreement {
        push("reviewer_agreement", k, opt(r.rate));
    }
    push("review", "fleiss_kappa", opt(stats.fleiss_kappa));
    push(
        "review",
        "kappa_revisions",
        stats.kappa_revisions.to_string(),
    );
    push(
        "review",
        "mean_iou_consecutive",
        opt(stats.mean_iou_consecutive),
    );
    push("review", "iou_pairs", stats.iou_pairs.to_string());
    push("review", "conflicts", stats.conflicts.to_string());
    push("review", "late_votes", stats.late_votes.to_string());
    rows.join("\n") + "\n"
}
