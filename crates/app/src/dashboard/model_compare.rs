//! The Model tab's comparison: every model the project can use
//! (`regseg_model::compare`: the shipped one, its `models/`, its training runs' best
//! models) on the same accepted samples, on a worker with progress and Cancel. PGM and
//! IoU overall and per action category, the best marked, how far it leads the shipped
//! model, how many of the samples each trained on, and "Use for pre-annotation" on each
//! row: so a team sees when a fine-tuned model has overtaken the shipped one.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use egui::{Color32, RichText, Ui};

use regseg_core::metrics::report::pct;
use regseg_core::sample::Split;
use regseg_model::compare::{self, Compared};

use super::super::task::Task;
use super::DashboardAction;
use super::model_jobs::{self, EvalData};

/// (model being evaluated, models, samples done, samples).
type Progress = (usize, usize, usize, usize);

/// What a finished comparison was run on.
struct Done {
    split: Split,
    samples: usize,
    rows: Vec<Compared>,
}

#[derive(Default)]
pub struct ModelComparison {
    task: Option<Task<anyhow::Result<Done>, Progress>>,
    cancel: Arc<AtomicBool>,
    done: Option<Done>,
    error: Option<String>,
}

const GOOD: Color32 = Color32::from_rgb(120, 220, 120);
const WARN: Color32 = Color32::from_rgb(255, 190, 80);
const BAD: Color32 = Color32::from_rgb(255, 110, 110);

impl ModelComparison {
    /// The finished comparison's rows (for tests).
    pub fn rows(&self) -> Option<&[Compared]> {
        self.done.as_ref().map(|d| d.rows.as_slice())
    }

    pub fn busy(&self) -> bool {
        self.task.is_some()
    }

    pub fn poll(&mut self) {
        if let Some(task) = &mut self.task
            && let Some(answer) = task.poll()
        {
            self.task = None;
            match answer {
                Ok(Ok(done)) => {
                    self.done = Some(done);
                    self.error = None;
                }
                Ok(Err(e)) => self.error = Some(format!("{e:#}")),
                Err(e) => self.error = Some(e.to_string()),
            }
        }
    }

    /// `runs`: the project's training runs folder; `in_use`: the model pre-annotating now.
    pub fn show(
        &mut self,
        ui: &mut Ui,
        root: &Path,
        runs: Option<PathBuf>,
        split: Split,
        in_use: &Path,
        actions: &mut Vec<DashboardAction>,
    ) {
        ui.strong("Compare the available models");
        ui.horizontal(|ui| {
            let what = format!("Compare them on the accepted {split} samples");
            if ui
                .add_enabled(self.task.is_none(), egui::Button::new(what))
                .on_hover_text(
                    "the shipped model, the project's models/ and its training runs' best models",
                )
                .clicked()
            {
                self.start(ui.ctx(), root, runs, split);
            }
            if let Some(task) = &self.task {
                ui.spinner();
                let (m, n, d, t) = task.progress().copied().unwrap_or((0, 0, 0, 0));
                ui.label(format!("model {} of {n}: {d} of {t} samples", m + 1));
                if ui.button("Cancel").clicked() {
                    self.cancel.store(true, Ordering::Relaxed);
                    task.cancel();
                }
            }
        });
        if let Some(e) = &self.error {
            ui.colored_label(BAD, format!("The comparison failed: {e}"));
        }
        if let Some(done) = &self.done {
            table(ui, root, done, in_use, actions);
        }
    }

    fn start(&mut self, ctx: &egui::Context, root: &Path, runs: Option<PathBuf>, split: Split) {
        let cancel = Arc::new(AtomicBool::new(false));
        self.cancel = Arc::clone(&cancel);
        self.error = None;
        let root = root.to_path_buf();
        self.task = Some(Task::spawn("compare models", ctx, move |r| {
            // Listing reads every file's digest: on the worker too.
            let candidates = compare::available(&root, runs.as_deref());
            let samples = model_jobs::samples_of(&EvalData::Project(root), split)?;
            let device = regseg_model::device::choose().map_err(anyhow::Error::msg)?;
            let rows =
                compare::compare(&candidates, &samples, device, cancel, &mut |m, n, d, t| {
                    r.progress((m, n, d, t));
                })?;
            Ok(Done {
                split,
                samples: samples.len(),
                rows,
            })
        }));
    }
}

/// A model's name as a teammate finds it: its path in the project, a run's folder and
/// file (every run's file is `best.model`), else its file name.
fn shown(root: &Path, c: &compare::Candidate) -> String {
    if let Ok(r) = c.path.strip_prefix(root) {
        return r.display().to_string();
    }
    let file = |p: &Path| {
        p.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    match c.path.parent() {
        Some(run) if file(&c.path) == regseg_model::train::BEST_MODEL => {
            format!("{}/{}", file(run), file(&c.path))
        }
        _ => file(&c.path),
    }
}

/// What a model learned from, in two words (the whole story on hover).
fn learned(r: &Compared) -> &'static str {
    if r.trained_on == regseg_model::model_header::describe_trained_on(Some(&[])) {
        return "nothing (random weights)";
    }
    match r.synthetic_only {
        Some(true) => "synthetic scenes",
        Some(false) => "photos",
        None => "not known",
    }
}

/// The leader and how far it is ahead of the shipped model (row 0), in words.
fn headline(ui: &mut Ui, root: &Path, done: &Done) {
    let Some(b) = compare::best(&done.rows) else {
        ui.colored_label(BAD, "No model could be evaluated.");
        return;
    };
    let pgm = |i: usize| {
        done.rows[i]
            .report
            .as_ref()
            .and_then(|r| r.overall.pgm)
            .unwrap_or(0.0)
    };
    let leader = &done.rows[b];
    let shipped = done
        .rows
        .first()
        .filter(|r| r.candidate.path == regseg_model::preannotate::shipped_demo_model());
    let text = match shipped {
        Some(_) if b == 0 => format!("The shipped demo model leads: PGM {:.2} %.", pgm(0)),
        Some(_) => format!(
            "{} leads: PGM {:.2} % against the shipped model's {:.2} % ({:+.2} points).",
            shown(root, &leader.candidate),
            pgm(b),
            pgm(0),
            pgm(b) - pgm(0)
        ),
        None => format!(
            "{} leads: PGM {:.2} %.",
            shown(root, &leader.candidate),
            pgm(b)
        ),
    };
    ui.label(RichText::new(text).color(GOOD).strong());
    if leader.trained_on_compared > 0 {
        ui.colored_label(
            WARN,
            format!(
                "It trained on {} of these {} samples, which flatters it: compare on a split it did not train on.",
                leader.trained_on_compared, done.samples
            ),
        );
    } else if leader.validated_on_compared > 0 {
        ui.colored_label(
            WARN,
            format!(
                "Its best epoch was chosen on {} of these {} samples: its lead is a little flattered.",
                leader.validated_on_compared, done.samples
            ),
        );
    }
}

fn table(ui: &mut Ui, root: &Path, done: &Done, in_use: &Path, actions: &mut Vec<DashboardAction>) {
    headline(ui, root, done);
    let best = compare::best(&done.rows);
    ui.label(format!(
        "{} accepted {} samples; PGM and IoU (%) at each model's threshold.",
        done.samples, done.split
    ));
    egui::Grid::new("compare_models")
        .striped(true)
        .num_columns(7)
        .show(ui, |ui| {
            for h in [
                "model",
                "found",
                "learned from",
                "PGM",
                "IoU",
                "trained / validated on these",
                "",
            ] {
                ui.strong(h);
            }
            ui.end_row();
            for (i, r) in done.rows.iter().enumerate() {
                let name = shown(root, &r.candidate);
                let name = if best == Some(i) {
                    RichText::new(format!("{name} (best)")).color(GOOD).strong()
                } else {
                    RichText::new(name)
                };
                ui.label(name)
                    .on_hover_text(r.candidate.path.display().to_string());
                ui.label(&r.candidate.found);
                ui.label(learned(r)).on_hover_text(&r.trained_on);
                match (&r.report, &r.error) {
                    (Some(rep), _) => {
                        ui.label(pct(rep.overall.pgm));
                        ui.label(pct(compare::iou(&rep.overall)));
                    }
                    (None, e) => {
                        ui.colored_label(BAD, "failed")
                            .on_hover_text(e.as_deref().unwrap_or_default());
                        ui.label("");
                    }
                }
                let trained = format!("{} / {}", r.trained_on_compared, r.validated_on_compared);
                if r.trained_on_compared + r.validated_on_compared > 0 {
                    ui.colored_label(WARN, trained);
                } else {
                    ui.label(trained);
                }
                if r.candidate.path == in_use {
                    ui.label("pre-annotates now");
                } else if r.report.is_none() {
                    ui.label("");
                } else if ui
                    .button("Use for pre-annotation")
                    .on_hover_text(
                        "copies the model into the project's models/ and records the choice",
                    )
                    .clicked()
                {
                    actions.push(DashboardAction::UseModel {
                        path: r.candidate.path.clone(),
                    });
                }
                ui.end_row();
            }
        });
    for r in done.rows.iter().filter(|r| r.error.is_some()) {
        ui.colored_label(
            BAD,
            format!(
                "{}: {}",
                shown(root, &r.candidate),
                r.error.as_deref().unwrap_or_default()
            ),
        );
    }
    by_category(ui, root, done, best);
}

/// PGM / IoU per action category: one column per model, the best of each row marked.
fn by_category(ui: &mut Ui, root: &Path, done: &Done, best: Option<usize>) {
    let Some(first) = done.rows.iter().find_map(|r| r.report.as_ref()) else {
        return;
    };
    ui.add_space(4.0);
    ui.label("PGM / IoU per action category (%)");
    egui::Grid::new("compare_categories")
        .striped(true)
        .num_columns(2 + done.rows.len())
        .show(ui, |ui| {
            ui.strong("category");
            ui.strong("samples");
            for (i, r) in done.rows.iter().enumerate() {
                let name = shown(root, &r.candidate);
                if best == Some(i) {
                    ui.label(RichText::new(format!("{name} (best)")).color(GOOD).strong());
                } else {
                    ui.strong(name);
                }
            }
            ui.end_row();
            for (c, cat) in first.by_category.iter().enumerate() {
                if cat.scores.samples == 0 {
                    continue;
                }
                ui.label(&cat.label);
                ui.label(cat.scores.samples.to_string());
                let scores: Vec<Option<(Option<f64>, Option<f64>)>> = done
                    .rows
                    .iter()
                    .map(|r| {
                        let s = &r.report.as_ref()?.by_category.get(c)?.scores;
                        Some((s.pgm, compare::iou(s)))
                    })
                    .collect();
                let top = scores
                    .iter()
                    .filter_map(|s| s.and_then(|s| s.0))
                    .fold(f64::NEG_INFINITY, f64::max);
                for s in scores {
                    match s {
                        Some((pgm, iou)) => {
                            let text = format!("{} / {}", pct(pgm), pct(iou));
                            if pgm == Some(top) {
                                ui.label(RichText::new(text).strong());
                            } else {
                                ui.label(text);
                            }
                        }
                        None => {
                            ui.label("-");
                        }
                    }
                }
                ui.end_row();
            }
        });
}
