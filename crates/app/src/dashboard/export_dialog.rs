//! The Export dialog: format, splits, what to include, images; the export runs on a worker
//! thread (the core's `export_project`, rayon inside) with a progress bar and Cancel.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::sync::Arc;

use egui::{Color32, Ui};

use regseg_core::sample::{Sample, Split};
use regseg_workflow::WorkflowState;
use regseg_workflow::export::select;
use regseg_workflow::export::{
    ExportOptions, ExportReport, Format, ImageMode, Include, OnMissingImage, Progress, Stage,
    export_project,
};

use crate::counted::counted;
use crate::task::Task;

/// The export on its worker: the core's `Progress` (atomics the worker updates as it
/// goes, read by the UI every frame) and the task (its cancel flag is the core's).
struct Running {
    progress: Arc<Progress>,
    task: Task<Result<ExportReport, String>>,
}

pub struct ExportDialog {
    pub out: String,
    formats: BTreeSet<Format>,
    splits: BTreeSet<Split>,
    include: Include,
    images: ImageMode,
    skip_missing: bool,
    running: Option<Running>,
    picking: Option<Task<Option<PathBuf>>>,
    result: Option<Result<String, String>>,
}

impl Default for ExportDialog {
    fn default() -> Self {
        ExportDialog {
            out: String::new(),
            formats: BTreeSet::from([Format::Rnr]),
            splits: Split::ALL.into_iter().collect(),
            include: Include::Accepted,
            images: ImageMode::Copy,
            skip_missing: false,
            running: None,
            picking: None,
            result: None,
        }
    }
}

impl ExportDialog {
    pub fn is_running(&self) -> bool {
        self.running.is_some()
    }

    fn poll(&mut self) {
        if let Some(task) = &mut self.picking
            && let Some(answer) = task.poll()
        {
            self.picking = None;
            match answer {
                Ok(Some(p)) => self.out = p.display().to_string(),
                Ok(None) => self.result = Some(Err(crate::start_view::NO_PATH_CHOSEN.to_string())),
                Err(e) => self.result = Some(Err(e.to_string())),
            }
        }
        if let Some(r) = &mut self.running
            && let Some(answer) = r.task.poll()
        {
            self.running = None;
            let answer = answer.map_err(|e| e.to_string()).and_then(|r| r);
            self.result = Some(answer.map(|rep| {
                format!(
                    "exported {} ({}, {:.1} MB) to {}{}",
                    counted(rep.counts.samples, "sample"),
                    counted(rep.files, "file"),
                    rep.bytes as f64 / 1e6,
                    rep.out.display(),
                    if rep.skipped.is_empty() {
                        String::new()
                    } else {
                        format!("; {} skipped (missing images)", rep.skipped.len())
                    }
                )
            }));
        }
    }

    pub fn show(
        &mut self,
        ui: &mut Ui,
        project_root: &std::path::Path,
        samples: &[Sample],
        state: &WorkflowState,
    ) {
        self.poll();
        ui.horizontal(|ui| {
            let label = ui.label("Export folder");
            ui.add(egui::TextEdit::singleline(&mut self.out).desired_width(420.0))
                .labelled_by(label.id);
            if ui
                .add_enabled(self.picking.is_none(), egui::Button::new("Browse…"))
                .clicked()
            {
                self.picking = Some(Task::spawn("file-dialog", ui.ctx(), |_| {
                    rfd::FileDialog::new().pick_folder()
                }));
            }
        });
        ui.horizontal_wrapped(|ui| {
            ui.label("Formats");
            for f in Format::ALL {
                let mut on = self.formats.contains(&f);
                if ui.checkbox(&mut on, f.id()).changed() {
                    if on {
                        self.formats.insert(f);
                    } else {
                        self.formats.remove(&f);
                    }
                }
            }
        });
        ui.horizontal_wrapped(|ui| {
            ui.label("Splits");
            for s in Split::ALL {
                let mut on = self.splits.contains(&s);
                if ui.checkbox(&mut on, s.as_str()).changed() {
                    if on {
                        self.splits.insert(s);
                    } else {
                        self.splits.remove(&s);
                    }
                }
            }
        });
        ui.horizontal_wrapped(|ui| {
            ui.label("Include");
            ui.radio_value(&mut self.include, Include::Accepted, "accepted revisions");
            ui.radio_value(
                &mut self.include,
                Include::AllLatest,
                "latest revision of all",
            );
            ui.separator();
            ui.label("Images");
            ui.radio_value(&mut self.images, ImageMode::Copy, "copy");
            ui.radio_value(&mut self.images, ImageMode::Link, "link");
            ui.radio_value(&mut self.images, ImageMode::None, "none");
            ui.checkbox(
                &mut self.skip_missing,
                "skip samples whose image is missing",
            );
        });
        // What is still to choose, named in Start's tooltip while it is greyed out.
        let missing: Vec<&str> = [
            (self.out.trim().is_empty(), "a folder"),
            (self.formats.is_empty(), "a format"),
            (self.splits.is_empty(), "a split"),
        ]
        .into_iter()
        .filter_map(|(missing, what)| missing.then_some(what))
        .collect();
        let ready = missing.is_empty();
        if let Some(r) = &self.running {
            let (done, total) = (r.progress.done(), r.progress.total());
            let stage = match r.progress.stage() {
                Stage::Selecting => "selecting",
                Stage::Writing => "writing",
                Stage::Finishing => "finishing",
                Stage::Done => "done",
            };
            let fraction = if total == 0 {
                0.0
            } else {
                done as f32 / total as f32
            };
            ui.horizontal(|ui| {
                ui.add(
                    egui::ProgressBar::new(fraction)
                        .text(format!("{stage}: {done} of {total}"))
                        .desired_width(360.0),
                );
                if ui.button("Cancel").clicked() {
                    r.task.cancel();
                }
            });
            // Keep the bar moving while the worker runs.
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(100));
        } else {
            // What will go out, before Start (images are checked when it runs).
            let n = select::count_wanted(samples, state, &self.options());
            ui.label(format!(
                "to export: {} (their images are checked as it runs)",
                counted(n, "sample")
            ));
            if ui
                .add_enabled(ready, egui::Button::new("Start export"))
                .on_disabled_hover_text(format!("choose {}", and_list(&missing)))
                .clicked()
            {
                self.start(ui.ctx(), project_root.to_path_buf());
            }
        }
        match &self.result {
            Some(Ok(text)) => {
                ui.colored_label(Color32::from_rgb(120, 220, 120), text);
            }
            Some(Err(text)) => {
                ui.colored_label(Color32::from_rgb(255, 110, 110), text);
            }
            None => {}
        }
    }

    /// The export the dialog's choices describe.
    fn options(&self) -> ExportOptions {
        let mut opts = ExportOptions::new(self.formats.iter().copied());
        // Only the splits some chosen format can hold (RNR has no official test split).
        let held: BTreeSet<Split> = self
            .splits
            .iter()
            .copied()
            .filter(|s| self.formats.iter().any(|f| f.holds(*s)))
            .collect();
        opts.splits = Some(held);
        opts.include = self.include;
        opts.images = self.images;
        opts.on_missing_image = if self.skip_missing {
            OnMissingImage::Skip
        } else {
            OnMissingImage::Fail
        };
        opts
    }

    fn start(&mut self, ctx: &egui::Context, project: PathBuf) {
        let opts = self.options();
        let progress = Arc::new(Progress::new());
        let p = Arc::clone(&progress);
        let out = PathBuf::from(self.out.trim());
        let task = Task::spawn("export", ctx, move |r| {
            export_project(&project, &out, &opts, &p, r.cancel_flag()).map_err(|e| e.to_string())
        });
        self.running = Some(Running { progress, task });
        self.result = None;
    }
}

/// "a", "a and b", "a, b and c".
fn and_list(items: &[&str]) -> String {
    match items {
        [] => String::new(),
        [one] => one.to_string(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}
