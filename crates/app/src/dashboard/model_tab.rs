//! The Model tab: every model the project can use compared on its accepted samples
//! (`model_compare`); evaluate a model (two side by side) on a split of the project's
//! accepted samples or of an RNR folder, on a worker with progress and Cancel; overall
//! PGM, Recall@k, IoU and the centre baseline, PGM per action category and per command
//! length as charts and tables, the paper's rows beside ours where the split matches; the
//! worst samples first, each opening in the annotate view; a training run on the accepted
//! samples in the background (loss and val PGM curves, Cancel, Resume); and the button
//! that makes a model the project's pre-annotation model (a settings event).

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use egui::{Color32, RichText, Ui};
use egui_plot::{Bar, BarChart, Legend, Line, Plot, PlotPoints};

use regseg_core::metrics::report::pct;
use regseg_core::metrics::{GroupScores, PaperReference, PaperSplit, paper::paper_reference};
use regseg_core::sample::Split;
use regseg_model::torchscript::{CodeConsent, NotConsented, RUNS_CODE, is_torchscript};
use regseg_model::train::{EpochRecord, TrainOutcome};
use regseg_workflow::trusted_code::TrustedCode;

use super::super::task::Task;
use super::DashboardAction;
use super::model_compare::ModelComparison;
use super::model_jobs::{self, EvalData, Evaluated, TrainProgress, TrainStart};

/// One model's column: its path, the evaluation running or done.
#[derive(Default)]
struct Slot {
    path: String,
    task: Option<Task<anyhow::Result<Evaluated>, (usize, usize)>>,
    cancel: Arc<AtomicBool>,
    result: Option<Evaluated>,
    error: Option<String>,
    /// A TorchScript module from outside the project's models/ waiting for the user's
    /// yes (loading it runs its code).
    confirm: Option<PathBuf>,
}

/// The background training run and what it has reported.
struct Trainer {
    epochs: u64,
    start: TrainStart,
    task: Option<Task<anyhow::Result<TrainOutcome>, TrainProgress>>,
    run_dir: Option<PathBuf>,
    history: Vec<EpochRecord>,
    /// (x = epochs done, as a fraction, batch loss).
    losses: Vec<[f64; 2]>,
    outcome: Option<Result<TrainOutcome, String>>,
}

impl Default for Trainer {
    fn default() -> Self {
        Trainer {
            epochs: 10,
            start: TrainStart::FineTune,
            task: None,
            run_dir: None,
            history: Vec::new(),
            losses: Vec::new(),
            outcome: None,
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, Default)]
enum DataKind {
    #[default]
    Project,
    Rnr,
}

pub struct ModelTab {
    slots: [Slot; 2],
    data: DataKind,
    rnr_dir: String,
    split: Split,
    /// Which slot's worst samples are listed.
    worst_of: usize,
    trainer: Trainer,
    /// Where training runs go (default: the data home's `runs/`).
    runs_root: Option<PathBuf>,
    /// Where yeses to TorchScript modules are kept (default: the data home's).
    trusted: Option<TrustedCode>,
    compare: ModelComparison,
}

impl Default for ModelTab {
    fn default() -> Self {
        ModelTab {
            slots: Default::default(),
            data: DataKind::Project,
            rnr_dir: String::new(),
            split: Split::Val,
            worst_of: 0,
            trainer: Trainer::default(),
            runs_root: None,
            trusted: None,
            compare: ModelComparison::default(),
        }
    }
}

/// What the tab needs of the project.
pub struct ProjectInfo<'a> {
    pub root: &'a std::path::Path,
    pub name: &'a str,
    /// The model the project pre-annotates with now.
    pub preannotation_model: PathBuf,
}

const COLOURS: [Color32; 2] = [
    Color32::from_rgb(90, 170, 255),
    Color32::from_rgb(255, 170, 60),
];

impl ModelTab {
    /// The finished evaluation of slot `i` (0 = A, 1 = B), for tests.
    pub fn evaluated(&self, i: usize) -> Option<&Evaluated> {
        self.slots.get(i)?.result.as_ref()
    }

    /// The comparison of the available models (for tests).
    pub fn comparison(&self) -> &ModelComparison {
        &self.compare
    }

    /// Takes the workers' answers (every frame, whatever tab is shown).
    pub fn poll(&mut self) {
        self.compare.poll();
        for slot in &mut self.slots {
            if let Some(task) = &mut slot.task
                && let Some(answer) = task.poll()
            {
                slot.task = None;
                match answer {
                    Ok(Ok(e)) => {
                        slot.result = Some(e);
                        slot.error = None;
                    }
                    Ok(Err(e)) => match e.downcast_ref::<NotConsented>() {
                        // A TorchScript module waits for the user's yes, on a row of its own.
                        Some(refused) => slot.confirm = Some(refused.path.clone()),
                        None => slot.error = Some(format!("{e:#}")),
                    },
                    Err(e) => slot.error = Some(e.to_string()),
                }
            }
        }
        let t = &mut self.trainer;
        if let Some(task) = &mut t.task {
            let (updates, end) = task.poll_updates();
            for u in updates {
                match u {
                    TrainProgress::Batch {
                        epoch,
                        batch,
                        batches,
                        loss,
                    } => t.losses.push([
                        (epoch - 1) as f64 + batch as f64 / batches.max(1) as f64,
                        loss,
                    ]),
                    TrainProgress::Epoch(r) => {
                        t.history.retain(|h| h.epoch < r.epoch);
                        t.history.push(r);
                    }
                }
            }
            if let Some(end) = end {
                t.task = None;
                t.outcome = Some(match end {
                    Ok(Ok(o)) => Ok(o),
                    Ok(Err(e)) => Err(format!("{e:#}")),
                    Err(e) => Err(e.to_string()),
                });
            }
        }
    }

    /// Puts training runs under `dir` instead of the data home's `runs/` (for tests).
    pub fn set_runs_root(&mut self, dir: PathBuf) {
        self.runs_root = Some(dir);
    }

    /// Keeps the yeses to TorchScript modules in `trusted` instead of the data home's.
    pub fn set_trusted_code(&mut self, trusted: TrustedCode) {
        self.trusted = Some(trusted);
    }

    /// How the last training run ended (for tests).
    pub fn training_outcome(&self) -> Option<&Result<TrainOutcome, String>> {
        self.trainer.outcome.as_ref()
    }

    /// Whether the training run is going (for tests).
    pub fn training_busy(&self) -> bool {
        self.trainer.task.is_some()
    }

    /// Whether a worker runs (the caller keeps frames coming for the progress).
    pub fn busy(&self) -> bool {
        self.slots.iter().any(|s| s.task.is_some())
            || self.trainer.task.is_some()
            || self.compare.busy()
    }

    pub fn show(
        &mut self,
        ui: &mut Ui,
        info: &ProjectInfo<'_>,
        actions: &mut Vec<DashboardAction>,
    ) {
        if self.slots[0].path.is_empty() {
            self.slots[0].path = shown_path(info.root, &info.preannotation_model);
        }
        let current = if info.preannotation_model == regseg_model::preannotate::shipped_demo_model()
        {
            "the shipped demo model".to_string()
        } else {
            shown_path(info.root, &info.preannotation_model)
        };
        ui.label(format!("Pre-annotation uses {current}"));
        ui.add_space(4.0);
        self.data_row(ui);
        let runs = self
            .runs_root()
            .ok()
            .map(|r| regseg_model::compare::project_runs(&r, info.name));
        self.compare.show(
            ui,
            info.root,
            runs,
            self.split,
            &info.preannotation_model,
            actions,
        );
        ui.separator();
        ui.strong("Evaluate a model in detail");
        for i in 0..2 {
            self.slot_row(ui, i, info, actions);
        }
        ui.separator();
        self.results(ui);
        ui.separator();
        self.worst(ui, actions);
        ui.separator();
        self.training(ui, info, actions);
    }

    /// Where training runs go: the data home's `runs/` unless a test said otherwise.
    fn runs_root(&self) -> Result<PathBuf, regseg_core::data_home::DataHomeError> {
        match &self.runs_root {
            Some(dir) => Ok(dir.clone()),
            None => regseg_core::data_home::data_home().map(|home| home.join("runs")),
        }
    }

    fn data_row(&mut self, ui: &mut Ui) {
        ui.horizontal(|ui| {
            ui.label("Evaluate on");
            ui.radio_value(
                &mut self.data,
                DataKind::Project,
                "this project's accepted samples",
            );
            ui.radio_value(&mut self.data, DataKind::Rnr, "an RNR folder");
            if self.data == DataKind::Rnr {
                let label = ui.label("folder");
                ui.add(egui::TextEdit::singleline(&mut self.rnr_dir).desired_width(260.0))
                    .labelled_by(label.id);
            }
            let label = ui.label("split");
            egui::ComboBox::from_id_salt("model_split")
                .selected_text(self.split.as_str())
                .show_ui(ui, |ui| {
                    for s in Split::ALL {
                        ui.selectable_value(&mut self.split, s, s.as_str());
                    }
                })
                .response
                .labelled_by(label.id);
        });
    }

    fn eval_data(&self, info: &ProjectInfo<'_>) -> Option<EvalData> {
        match self.data {
            DataKind::Project => Some(EvalData::Project(info.root.to_path_buf())),
            DataKind::Rnr => {
                let d = self.rnr_dir.trim();
                (!d.is_empty()).then(|| EvalData::Rnr(PathBuf::from(d)))
            }
        }
    }

    fn slot_row(
        &mut self,
        ui: &mut Ui,
        i: usize,
        info: &ProjectInfo<'_>,
        actions: &mut Vec<DashboardAction>,
    ) {
        let data = self.eval_data(info);
        let split = self.split;
        let trusted = self.trusted.clone();
        let slot = &mut self.slots[i];
        let name = ["Model A", "Model B"][i];
        let mut start = None;
        // A TorchScript module not said yes to waits for the yes, on a row of its own.
        if let Some(model) = slot.confirm.clone() {
            ui.horizontal_wrapped(|ui| {
                ui.colored_label(
                    Color32::from_rgb(255, 190, 80),
                    format!(
                        "{name}: {} {RUNS_CODE}. Load it?",
                        shown_path(info.root, &model)
                    ),
                );
                if ui
                    .button("Load and run it")
                    .on_hover_text("only for a module you trust: it runs with your rights")
                    .clicked()
                {
                    slot.confirm = None;
                    match CodeConsent::remembered_in(true, trusted.as_ref()) {
                        Ok(yes) => start = Some((model, yes)),
                        Err(e) => slot.error = Some(e.to_string()),
                    }
                }
                if ui.button("Cancel").clicked() {
                    slot.confirm = None;
                }
            });
        }
        ui.horizontal(|ui| {
            let label = ui.label(RichText::new(name).color(COLOURS[i]));
            ui.add(egui::TextEdit::singleline(&mut slot.path).desired_width(420.0))
                .labelled_by(label.id);
            let running = slot.task.is_some();
            let ready = !slot.path.trim().is_empty() && data.is_some() && !running;
            if ui
                .add_enabled(
                    ready && slot.confirm.is_none(),
                    egui::Button::new("Evaluate"),
                )
                .on_disabled_hover_text("a model file and the data to evaluate on")
                .clicked()
            {
                // A relative path is the project's.
                let model = info.root.join(slot.path.trim());
                // A module not said yes to comes back as `NotConsented` and asks (poll).
                let consent = if is_torchscript(&model) {
                    CodeConsent::remembered_in(false, trusted.as_ref())
                } else {
                    Ok(CodeConsent::REFUSED)
                };
                match consent {
                    Ok(c) => start = Some((model, c)),
                    Err(e) => slot.error = Some(e.to_string()),
                }
            }
            if let Some((model, consent)) = start
                && let Some(data) = data.clone()
            {
                let cancel = Arc::new(AtomicBool::new(false));
                slot.cancel = Arc::clone(&cancel);
                slot.error = None;
                slot.task = Some(Task::spawn("evaluate", ui.ctx(), move |r| {
                    model_jobs::evaluate(
                        &model,
                        &consent,
                        &data,
                        split,
                        cancel,
                        &mut |done, total| {
                            r.progress((done, total));
                        },
                    )
                }));
            }
            if let Some(task) = &slot.task {
                ui.spinner();
                let (done, total) = task.progress().copied().unwrap_or((0, 0));
                ui.label(format!("evaluating: {done} of {total} samples"));
                if ui.button("Cancel").clicked() {
                    slot.cancel.store(true, Ordering::Relaxed);
                    task.cancel();
                }
            } else if let Some(e) = &slot.result {
                ui.label(format!(
                    "{}: {} {} samples in {:.1} s",
                    e.name,
                    e.report.samples,
                    e.split.as_str(),
                    e.seconds
                ));
                if ui
                    .button("Use for pre-annotation")
                    .on_hover_text(
                        "copies the model into the project's models/ and records the choice",
                    )
                    .clicked()
                {
                    actions.push(DashboardAction::UseModel {
                        path: e.model.clone(),
                    });
                }
            }
        });
        if let Some(e) = &slot.error {
            ui.colored_label(Color32::from_rgb(255, 110, 110), format!("{name}: {e}"));
        }
    }

    fn done(&self) -> Vec<(usize, &Evaluated)> {
        self.slots
            .iter()
            .enumerate()
            .filter_map(|(i, s)| s.result.as_ref().map(|r| (i, r)))
            .collect()
    }

    fn results(&mut self, ui: &mut Ui) {
        let done = self.done();
        if done.is_empty() {
            ui.label("No evaluation yet: choose a model and press Evaluate.");
            return;
        }
        // The paper's rows when every shown evaluation is on the split the paper used.
        let paper = PaperSplit::for_split(done[0].1.split)
            .filter(|_| done.iter().all(|(_, e)| e.split == done[0].1.split))
            .map(paper_reference);
        overall_table(ui, &done, paper.as_ref());
        ui.add_space(6.0);
        let categories: Vec<String> = done[0]
            .1
            .report
            .by_category
            .iter()
            .map(|c| c.label.clone())
            .collect();
        let per_cat: Vec<Vec<Option<f64>>> = done
            .iter()
            .map(|(_, e)| e.report.by_category.iter().map(|c| c.scores.pgm).collect())
            .collect();
        let cat_counts: Vec<u64> = done[0]
            .1
            .report
            .by_category
            .iter()
            .map(|c| c.scores.samples)
            .collect();
        let paper_cat: Option<Vec<Option<f64>>> = paper.as_ref().map(|p| {
            done[0]
                .1
                .report
                .by_category
                .iter()
                .map(|c| p.methods.last().and_then(|m| m.category(c.category)))
                .collect()
        });
        grouped(
            ui,
            "pgm_category",
            "PGM per action category (%)",
            &categories,
            &cat_counts,
            &done,
            &per_cat,
            paper_cat.as_deref(),
        );
        let lengths: Vec<String> = done[0]
            .1
            .report
            .by_length
            .iter()
            .map(|l| l.label.clone())
            .collect();
        let per_len: Vec<Vec<Option<f64>>> = done
            .iter()
            .map(|(_, e)| e.report.by_length.iter().map(|l| l.scores.pgm).collect())
            .collect();
        let len_counts: Vec<u64> = done[0]
            .1
            .report
            .by_length
            .iter()
            .map(|l| l.scores.samples)
            .collect();
        let paper_len: Option<Vec<Option<f64>>> = paper.as_ref().map(|p| {
            done[0]
                .1
                .report
                .by_length
                .iter()
                .map(|l| p.methods.last().and_then(|m| m.length(l.bucket)))
                .collect()
        });
        grouped(
            ui,
            "pgm_length",
            "PGM per command length (%)",
            &lengths,
            &len_counts,
            &done,
            &per_len,
            paper_len.as_deref(),
        );
    }

    fn worst(&mut self, ui: &mut Ui, actions: &mut Vec<DashboardAction>) {
        let done: Vec<usize> = self.done().iter().map(|(i, _)| *i).collect();
        if done.is_empty() {
            return;
        }
        if !done.contains(&self.worst_of) {
            self.worst_of = done[0];
        }
        ui.horizontal(|ui| {
            ui.strong("Worst samples first");
            for i in &done {
                ui.radio_value(&mut self.worst_of, *i, ["of model A", "of model B"][*i]);
            }
        });
        let Some(e) = self.slots[self.worst_of].result.as_ref() else {
            return;
        };
        let openable = matches!(e.data, EvalData::Project(_));
        if e.worst.is_empty() {
            ui.label("Every sample's maximum lies in its region.");
            return;
        }
        ui.label(format!(
            "{} misses, by how many pixels score above the best ground-truth pixel{}",
            e.worst.len(),
            if openable {
                "; click one to open it"
            } else {
                ""
            }
        ));
        egui::ScrollArea::vertical()
            .id_salt("worst_list")
            .max_height(180.0)
            .show(ui, |ui| {
                egui::Grid::new("worst_grid")
                    .striped(true)
                    .num_columns(3)
                    .show(ui, |ui| {
                        for w in &e.worst {
                            if openable {
                                if ui.link(&w.token).clicked() {
                                    actions.push(DashboardAction::OpenSample {
                                        token: w.token.clone(),
                                    });
                                }
                            } else {
                                ui.label(&w.token);
                            }
                            ui.label(format!("{} px above", w.gt_rank));
                            ui.label(&w.command);
                            ui.end_row();
                        }
                    });
            });
    }

    fn training(
        &mut self,
        ui: &mut Ui,
        info: &ProjectInfo<'_>,
        actions: &mut Vec<DashboardAction>,
    ) {
        ui.strong("Train on the accepted samples");
        let runs_root = self.runs_root();
        let t = &mut self.trainer;
        let running = t.task.is_some();
        ui.horizontal(|ui| {
            let label = ui.label("Epochs");
            ui.add_enabled(!running, egui::DragValue::new(&mut t.epochs).range(1..=200))
                .labelled_by(label.id);
            ui.add_enabled_ui(!running, |ui| {
                ui.radio_value(
                    &mut t.start,
                    TrainStart::FineTune,
                    "fine-tune the pre-annotation model",
                );
                ui.radio_value(&mut t.start, TrainStart::Fresh, "from the demo preset");
            });
            if ui
                .add_enabled(!running, egui::Button::new("Start training"))
                .clicked()
            {
                match &runs_root {
                    Ok(root) => {
                        let run_dir = model_jobs::new_run_dir(root, info.name);
                        let start = Some((t.start, info.preannotation_model.clone()));
                        t.history.clear();
                        t.losses.clear();
                        spawn_training(ui.ctx(), t, info.root.to_path_buf(), run_dir, start);
                    }
                    Err(e) => t.outcome = Some(Err(e.to_string())),
                }
            }
            let resumable = !running
                && t.run_dir.is_some()
                && matches!(&t.outcome, Some(Ok(o)) if o.interrupted);
            if ui
                .add_enabled(resumable, egui::Button::new("Resume"))
                .on_disabled_hover_text("a run stopped by Cancel")
                .clicked()
                && let Some(dir) = t.run_dir.clone()
            {
                spawn_training(ui.ctx(), t, info.root.to_path_buf(), dir, None);
            }
            if let Some(task) = &t.task {
                ui.spinner();
                if ui.button("Cancel").clicked() {
                    task.cancel();
                }
            }
        });
        if let Some(dir) = &t.run_dir {
            ui.label(format!("run folder: {}", dir.display()));
        }
        if let Some([x, loss]) = t.losses.last() {
            ui.label(format!("epoch {:.2}: batch loss {loss:.4}", x));
        }
        match &t.outcome {
            Some(Ok(o)) => {
                let best = o
                    .best
                    .map(|(e, v)| format!("; best: epoch {e} (val PGM {v:.2} %)"))
                    .unwrap_or_default();
                let how = if o.interrupted {
                    "stopped (Resume goes on)"
                } else if o.early_stopped {
                    "stopped early"
                } else {
                    "finished"
                };
                ui.label(format!("{how} after {} epoch(s){best}", o.epochs));
            }
            Some(Err(e)) => {
                ui.colored_label(
                    Color32::from_rgb(255, 110, 110),
                    format!("training failed: {e}"),
                );
            }
            None => {}
        }
        let best = t
            .run_dir
            .as_ref()
            .map(|d| d.join(regseg_model::train::BEST_MODEL))
            .filter(|p| p.is_file());
        if let Some(best) = best {
            ui.horizontal(|ui| {
                if ui.button("Evaluate the best model as B").clicked() {
                    self.slots[1].path = best.display().to_string();
                }
                if ui
                    .add_enabled(!running, egui::Button::new("Use it for pre-annotation"))
                    .clicked()
                {
                    actions.push(DashboardAction::UseModel { path: best.clone() });
                }
            });
        }
        let t = &self.trainer;
        if !t.losses.is_empty() || !t.history.is_empty() {
            curves(ui, &t.losses, &t.history);
        }
    }
}

fn spawn_training(
    ctx: &egui::Context,
    t: &mut Trainer,
    project: PathBuf,
    run_dir: PathBuf,
    start: Option<(TrainStart, PathBuf)>,
) {
    let epochs = t.epochs;
    t.run_dir = Some(run_dir.clone());
    t.outcome = None;
    t.task = Some(Task::spawn("train", ctx, move |r| {
        model_jobs::train_on_project(
            &project,
            &run_dir,
            start,
            epochs,
            r.cancel_flag(),
            &mut |p| {
                r.progress(p);
            },
        )
    }));
}

/// A path inside the project relative to it (how a teammate finds it too), others whole.
fn shown_path(root: &std::path::Path, p: &std::path::Path) -> String {
    p.strip_prefix(root)
        .map(|r| r.display().to_string())
        .unwrap_or_else(|_| p.display().to_string())
}

/// Overall PGM, Recall@k, IoU and the centre baseline: one column per model, then the
/// paper's methods.
fn overall_table(ui: &mut Ui, done: &[(usize, &Evaluated)], paper: Option<&PaperReference>) {
    let first = &done[0].1.report;
    egui::Grid::new("overall")
        .striped(true)
        .num_columns(1 + done.len() + paper.map_or(0, |p| p.methods.len()))
        .show(ui, |ui| {
            ui.strong("%");
            for (i, e) in done {
                ui.colored_label(COLOURS[*i], format!("{} {}", ["A", "B"][*i], e.name));
            }
            if let Some(p) = paper {
                for m in &p.methods {
                    ui.strong(format!("paper {} ({})", m.method, p.split.label()));
                }
            }
            ui.end_row();
            let row = |ui: &mut Ui,
                       name: &str,
                       ours: &dyn Fn(&GroupScores) -> Option<f64>,
                       theirs: &dyn Fn(
                &regseg_core::metrics::paper::PaperMethod,
            ) -> Option<f64>| {
                ui.label(name);
                for (_, e) in done {
                    ui.label(pct(ours(&e.report.overall)));
                }
                if let Some(p) = paper {
                    for m in &p.methods {
                        ui.label(pct(theirs(m)));
                    }
                }
                ui.end_row();
            };
            row(ui, "PGM", &|g| g.pgm, &|m| Some(m.pgm));
            for (j, k) in first.ks.iter().enumerate().skip(1) {
                row(
                    ui,
                    &format!("Recall@{k}"),
                    &|g| g.recall.get(j).and_then(|r| r.percent),
                    &|m| m.recall_at(*k),
                );
            }
            for (j, t) in first.thresholds.iter().enumerate() {
                row(
                    ui,
                    &format!("IoU (p > {t})"),
                    &|g| g.iou.get(j).and_then(|r| r.percent),
                    &|m| Some(m.overall_iou),
                );
            }
            ui.label("centre baseline PGM");
            for (_, e) in done {
                ui.label(pct(e.report.overall.centre_pgm));
            }
            if let Some(p) = paper {
                for _ in &p.methods {
                    ui.label(pct(Some(p.centre_pgm)));
                }
            }
            ui.end_row();
            ui.label("samples");
            for (_, e) in done {
                ui.label(e.report.samples.to_string());
            }
            ui.end_row();
        });
}

/// PGM per group as bars (one colour per model, the paper's TBM in grey) and the same
/// numbers in a table.
#[allow(clippy::too_many_arguments)]
fn grouped(
    ui: &mut Ui,
    id: &str,
    title: &str,
    labels: &[String],
    counts: &[u64],
    done: &[(usize, &Evaluated)],
    values: &[Vec<Option<f64>>],
    paper: Option<&[Option<f64>]>,
) {
    ui.strong(title);
    ui.horizontal(|ui| {
        egui::Grid::new(format!("{id}_table"))
            .striped(true)
            .num_columns(2 + done.len() + usize::from(paper.is_some()))
            .show(ui, |ui| {
                ui.strong("group");
                ui.strong("n");
                for (i, _) in done {
                    ui.colored_label(COLOURS[*i], ["A", "B"][*i]);
                }
                if paper.is_some() {
                    ui.strong("paper TBM");
                }
                ui.end_row();
                for (g, label) in labels.iter().enumerate() {
                    ui.label(label);
                    ui.label(counts.get(g).copied().unwrap_or(0).to_string());
                    for v in values {
                        ui.label(pct(v.get(g).copied().flatten()));
                    }
                    if let Some(p) = paper {
                        ui.label(pct(p.get(g).copied().flatten()));
                    }
                    ui.end_row();
                }
            });
        let series = done.len() + usize::from(paper.is_some());
        let width = 0.8 / series as f64;
        let mut charts = Vec::new();
        for (s, (i, _)) in done.iter().enumerate() {
            let bars: Vec<Bar> = labels
                .iter()
                .enumerate()
                .map(|(g, l)| {
                    let v = values[s].get(g).copied().flatten().unwrap_or(0.0);
                    Bar::new(
                        g as f64 + (s as f64 - (series as f64 - 1.0) / 2.0) * width,
                        v,
                    )
                    .name(l)
                    .width(width * 0.9)
                })
                .collect();
            charts.push(BarChart::new(["A", "B"][*i], bars).color(COLOURS[*i]));
        }
        if let Some(p) = paper {
            let s = done.len();
            let bars: Vec<Bar> = labels
                .iter()
                .enumerate()
                .map(|(g, l)| {
                    let v = p.get(g).copied().flatten().unwrap_or(0.0);
                    Bar::new(
                        g as f64 + (s as f64 - (series as f64 - 1.0) / 2.0) * width,
                        v,
                    )
                    .name(l)
                    .width(width * 0.9)
                })
                .collect();
            charts.push(BarChart::new("paper TBM", bars).color(Color32::GRAY));
        }
        let names = labels.to_vec();
        Plot::new(format!("{id}_plot"))
            .height(160.0)
            .width((110.0 * labels.len() as f32).clamp(240.0, 900.0))
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .include_y(0.0)
            .include_y(100.0)
            .legend(Legend::default())
            .x_grid_spacer(egui_plot::uniform_grid_spacer(|_| [1.0, 5.0, 10.0]))
            .x_axis_formatter(move |mark, _| {
                let i = mark.value.round();
                if (mark.value - i).abs() < 1e-6 && i >= 0.0 {
                    names.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .show(ui, |plot| {
                for c in charts {
                    plot.bar_chart(c);
                }
            });
    });
}

/// The run's batch losses and its validation loss and PGM per epoch.
fn curves(ui: &mut Ui, losses: &[[f64; 2]], history: &[EpochRecord]) {
    ui.horizontal(|ui| {
        let val_loss: Vec<[f64; 2]> = history
            .iter()
            .filter_map(|r| r.val_loss.map(|l| [r.epoch as f64, l]))
            .collect();
        let train_loss: Vec<[f64; 2]> = history
            .iter()
            .map(|r| [r.epoch as f64, r.train_loss])
            .collect();
        let batches = losses.to_vec();
        Plot::new("train_loss")
            .height(160.0)
            .width(380.0)
            .legend(Legend::default())
            .x_axis_label("epoch")
            .show(ui, |plot| {
                plot.line(Line::new("batch loss", PlotPoints::from(batches)));
                plot.line(Line::new("train loss", PlotPoints::from(train_loss)));
                plot.line(Line::new("val loss", PlotPoints::from(val_loss)));
            });
        let pgm: Vec<[f64; 2]> = history
            .iter()
            .filter_map(|r| r.val_pgm.map(|p| [r.epoch as f64, p]))
            .collect();
        Plot::new("val_pgm")
            .height(160.0)
            .width(380.0)
            .include_y(0.0)
            .include_y(100.0)
            .legend(Legend::default())
            .x_axis_label("epoch")
            .show(ui, |plot| {
                plot.line(Line::new("val PGM %", PlotPoints::from(pgm)));
            });
    });
}
