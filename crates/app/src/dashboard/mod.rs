//! The maintainer dashboard: progress by state, split, category and person; the review
//! statistics (computed on a worker thread: the IoU reads every revision's mask); roster
//! and settings editing, reopen with a reason; a report written as Markdown and CSV; and
//! the Export dialog. The numbers are `regseg status --stats`'s, from the same core code.

pub mod charts;
pub mod export_dialog;
pub mod model_compare;
mod model_jobs;
pub mod model_tab;
pub mod quality_tab;

use crate::counted::counted;
use std::path::{Path, PathBuf};

use egui::{Color32, RichText, Ui};

use regseg_core::atomic_file::write_atomic;
use regseg_core::mask_store::MaskStore;
use regseg_core::project::{Role, Settings};
use regseg_workflow::Workflow;
use regseg_workflow::stats::{self, WorkflowStats};
use regseg_workflow::stats_report;
use regseg_workflow::status::{self, StatusCounts};

use export_dialog::ExportDialog;

use super::task::Task;

/// What the maintainer asked of the workflow this frame.
pub enum DashboardAction {
    SetRoster {
        member: String,
        roles: Vec<Role>,
    },
    SetSettings(Settings),
    Reopen {
        token: String,
        reason: String,
    },
    Message {
        text: String,
        error: bool,
    },
    /// Open a sample in the annotate view (the Model tab's worst samples).
    OpenSample {
        token: String,
    },
    /// Make this model file the project's pre-annotation model.
    UseModel {
        path: PathBuf,
    },
    /// Mark (`on`) or unmark a gold sample.
    Gold {
        token: String,
        on: bool,
    },
    /// Make a review trap from a gold sample.
    Trap {
        token: String,
        kinds: Vec<String>,
    },
    /// Give samples to members (`core::workflow::assign_plan`).
    Assign(regseg_workflow::assign_plan::AssignRequest),
}

#[derive(Clone, Copy, PartialEq, Eq, Default)]
enum Tab {
    #[default]
    Progress,
    Review,
    Team,
    Quality,
    Export,
    Model,
}

#[derive(Default)]
pub struct DashboardView {
    tab: Tab,
    counts: Option<(usize, StatusCounts)>,
    /// The statistics for the number of events they were computed at, or the worker
    /// computing them.
    stats: Option<(usize, WorkflowStats)>,
    computing: Option<(usize, Task<WorkflowStats>)>,
    /// Why the statistics could not be computed (the worker failed), for that event count.
    stats_error: Option<(usize, String)>,
    /// The report being written (its message, when done, goes to the status bar).
    writing_report: Option<Task<DashboardAction>>,
    /// The folder dialog of the report's Browse button, while it is open.
    picking_report_dir: Option<Task<Option<PathBuf>>>,
    new_member: String,
    new_roles: [bool; 3],
    settings: Option<Settings>,
    reopen_token: String,
    reopen_reason: String,
    report_dir: String,
    export: ExportDialog,
    model: model_tab::ModelTab,
    quality: quality_tab::QualityTab,
}

impl DashboardView {
    /// The statistics as of the last finished computation (for tests and the report).
    pub fn stats(&self) -> Option<&WorkflowStats> {
        self.stats.as_ref().map(|(_, s)| s)
    }

    /// The Quality tab (for tests).
    pub fn quality_tab(&self) -> &quality_tab::QualityTab {
        &self.quality
    }

    /// Opens the Quality tab (for tests and screenshots).
    pub fn open_quality_tab(&mut self) {
        self.tab = Tab::Quality;
    }

    /// The Model tab (for tests).
    pub fn model_tab(&self) -> &model_tab::ModelTab {
        &self.model
    }

    pub fn model_tab_mut(&mut self) -> &mut model_tab::ModelTab {
        &mut self.model
    }

    /// Starts the statistics worker when the events changed; takes its answer when ready.
    fn refresh(
        &mut self,
        ctx: &egui::Context,
        wf: &Workflow,
        samples: &[regseg_core::sample::Sample],
        masks: MaskStore,
    ) {
        let events = wf.state().events;
        if self.counts.as_ref().is_none_or(|(n, _)| *n != events) {
            self.counts = Some((events, status::of_workflow(samples, wf)));
        }
        if let Some((n, task)) = &mut self.computing
            && let Some(answer) = task.poll()
        {
            let n = *n;
            self.computing = None;
            match answer {
                Ok(s) => self.stats = Some((n, s)),
                Err(e) => self.stats_error = Some((n, e.to_string())),
            }
        }
        let stale = self.stats.as_ref().is_none_or(|(n, _)| *n != events);
        let started = self.computing.as_ref().is_some_and(|(n, _)| *n == events);
        // A computation that failed is not retried until the events change.
        let failed = self.stats_error.as_ref().is_some_and(|(n, _)| *n == events);
        if stale && !started && !failed {
            let state = wf.true_state().clone();
            let task = Task::spawn("review-stats", ctx, move |_| {
                stats::compute(&state, Some(&masks))
            });
            self.computing = Some((events, task));
        }
    }

    pub fn show(
        &mut self,
        ui: &mut Ui,
        wf: &Workflow,
        project: &regseg_core::project::Project,
        user: &str,
    ) -> Vec<DashboardAction> {
        let mut actions = Vec::new();
        self.refresh(ui.ctx(), wf, project.samples(), project.masks());
        if let Some(task) = &mut self.picking_report_dir
            && let Some(answer) = task.poll()
        {
            self.picking_report_dir = None;
            match answer {
                Ok(Some(dir)) => self.report_dir = dir.display().to_string(),
                Ok(None) => {}
                Err(e) => actions.push(DashboardAction::Message {
                    text: format!("the folder dialog failed: {e}"),
                    error: true,
                }),
            }
        }
        if let Some(task) = &mut self.writing_report
            && let Some(answer) = task.poll()
        {
            self.writing_report = None;
            actions.push(answer.unwrap_or_else(|e| DashboardAction::Message {
                text: format!("report not written: {e}"),
                error: true,
            }));
        }
        self.model.poll();
        if self.model.busy() {
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(100));
        }
        let (project_root, project_name) = (project.root(), project.file.name.as_str());
        let maintainer = wf.state().has_role(user, Role::Maintainer);
        ui.horizontal(|ui| {
            ui.selectable_value(&mut self.tab, Tab::Progress, "Progress");
            ui.selectable_value(&mut self.tab, Tab::Review, "Review statistics");
            ui.selectable_value(&mut self.tab, Tab::Team, "Team and settings");
            if maintainer {
                ui.selectable_value(&mut self.tab, Tab::Quality, "Quality");
            }
            ui.selectable_value(&mut self.tab, Tab::Export, "Export");
            ui.selectable_value(&mut self.tab, Tab::Model, "Model");
            if !maintainer {
                ui.colored_label(
                    Color32::from_rgb(255, 170, 0),
                    format!("{user} is not a maintainer: changes here will be refused"),
                );
            }
        });
        ui.separator();
        egui::ScrollArea::vertical()
            .auto_shrink([false, false])
            .show(ui, |ui| match self.tab {
                Tab::Progress => self.progress(ui),
                Tab::Review => self.review_stats(ui, project_name),
                Tab::Team => self.team(ui, wf, &mut actions),
                Tab::Quality if maintainer => {
                    self.quality.show(ui, wf, project.masks(), &mut actions)
                }
                Tab::Quality => {}
                Tab::Export => {
                    self.export
                        .show(ui, project_root, project.samples(), wf.true_state())
                }
                Tab::Model => {
                    let info = model_tab::ProjectInfo {
                        root: project_root,
                        name: project_name,
                        preannotation_model: super::preannotate_flow::model_for(
                            project_root,
                            &wf.state().settings,
                        )
                        .path,
                    };
                    self.model.show(ui, &info, &mut actions);
                }
            });
        actions
    }

    fn progress(&mut self, ui: &mut Ui) {
        let Some((_, c)) = &self.counts else {
            return;
        };
        ui.label(RichText::new(counted(c.samples, "sample")).size(18.0));
        let by = |what| [what, "samples"];
        let state = &charts::from_map(&c.by_state);
        charts::counts(ui, "state", "By state", by("state"), state);
        let split = &charts::from_map(&c.by_split);
        charts::counts(ui, "split", "By split", by("split"), split);
        charts::counts(
            ui,
            "category",
            "By category",
            by("category"),
            &charts::from_map(&c.by_category),
        );
        match &self.stats {
            Some((_, s)) => {
                charts::counts(
                    ui,
                    "annotators",
                    "Revisions per annotator",
                    ["annotator", "revisions"],
                    &charts::from_map(&s.revisions_per_annotator),
                );
                charts::counts(
                    ui,
                    "reviewers",
                    "Votes per reviewer",
                    ["reviewer", "votes"],
                    &charts::from_map(&s.votes_per_reviewer),
                );
            }
            None => self.stats_pending(ui, "counting per person…"),
        }
    }

    /// In place of the statistics: the spinner while they are computed, or why they could
    /// not be.
    fn stats_pending(&self, ui: &mut Ui, what: &str) {
        match &self.stats_error {
            Some((_, e)) if self.computing.is_none() => {
                ui.colored_label(
                    Color32::from_rgb(255, 110, 110),
                    format!("the review statistics could not be computed: {e}"),
                );
            }
            _ => {
                ui.horizontal(|ui| {
                    ui.spinner();
                    ui.label(what);
                });
            }
        }
    }

    fn review_stats(&mut self, ui: &mut Ui, project_name: &str) {
        let Some((_, s)) = &self.stats else {
            self.stats_pending(
                ui,
                "computing the review statistics (reading every revision's mask)…",
            );
            return;
        };
        let pct = |r: Option<f64>| {
            r.map(|v| format!("{:.1} %", v * 100.0))
                .unwrap_or("n/a".into())
        };
        let num = |r: Option<f64>, d: usize| r.map(|v| format!("{v:.d$}")).unwrap_or("n/a".into());
        charts::counts(
            ui,
            "rounds",
            "Rounds per sample",
            ["rounds", "samples"],
            &charts::from_map(&s.rounds_histogram),
        );
        ui.label(format!("mean rounds per sample: {}", num(s.mean_rounds, 2)));
        ui.add_space(6.0);
        for (title, who_column, rates) in [
            (
                "First-round acceptance per annotator",
                "annotator",
                &s.first_round_acceptance,
            ),
            (
                "Agreement with the final decision per reviewer",
                "reviewer",
                &s.reviewer_agreement,
            ),
        ] {
            ui.strong(title);
            egui::Grid::new(title)
                .striped(true)
                .num_columns(3)
                .show(ui, |ui| {
                    ui.strong(who_column);
                    ui.strong("rate");
                    ui.strong("count");
                    ui.end_row();
                    for (who, r) in rates {
                        ui.label(who);
                        ui.label(pct(r.rate));
                        ui.label(format!("{} of {}", r.count, r.of));
                        ui.end_row();
                    }
                });
            ui.add_space(6.0);
        }
        ui.label(format!(
            "Fleiss' kappa of the panel: {} over {}",
            num(s.fleiss_kappa, 3),
            counted(s.kappa_revisions, "revision")
        ));
        if s.gold_samples_left_out > 0 || s.trap_votes_left_out > 0 {
            // The same words as `regseg status --stats`.
            ui.label(format!(
                "left out: {} reference sample(s) with {} vote(s), {} check vote(s)",
                s.gold_samples_left_out, s.gold_votes_left_out, s.trap_votes_left_out
            ));
        }
        ui.label(format!(
            "IoU between consecutive revisions: {} over {}",
            num(s.mean_iou_consecutive, 3),
            counted(s.iou_pairs, "pair")
        ));
        ui.label(format!(
            "conflicting revisions: {} · late votes: {}",
            s.conflicts, s.late_votes
        ));
        for e in &s.mask_errors {
            ui.colored_label(Color32::from_rgb(255, 110, 110), e);
        }
        ui.separator();
        ui.horizontal(|ui| {
            let label = ui.label("Report folder");
            ui.add(egui::TextEdit::singleline(&mut self.report_dir).desired_width(360.0))
                .labelled_by(label.id);
            if ui
                .add_enabled(
                    self.picking_report_dir.is_none(),
                    egui::Button::new("Browse…"),
                )
                .on_hover_text("choose the report folder")
                .clicked()
            {
                self.picking_report_dir = Some(Task::spawn("file-dialog", ui.ctx(), |_| {
                    rfd::FileDialog::new().pick_folder()
                }));
            }
            let writing = self.writing_report.is_some();
            if ui
                .add_enabled(
                    !self.report_dir.trim().is_empty() && !writing,
                    egui::Button::new("Export report"),
                )
                .on_hover_text("writes review-report.md and review-report.csv")
                .clicked()
            {
                let (Some((_, c)), Some((_, s))) = (&self.counts, &self.stats) else {
                    return;
                };
                let dir = PathBuf::from(self.report_dir.trim());
                let files = report_files(&dir, project_name, c, s);
                self.writing_report = Some(Task::spawn("report-writer", ui.ctx(), move |_| {
                    write_report(&files)
                }));
            }
            if writing {
                ui.spinner();
            }
        });
    }

    fn team(&mut self, ui: &mut Ui, wf: &Workflow, actions: &mut Vec<DashboardAction>) {
        let state = wf.state();
        ui.strong("Roster");
        egui::Grid::new("roster")
            .striped(true)
            .num_columns(4)
            .show(ui, |ui| {
                for (name, roles) in &state.roster {
                    ui.label(name);
                    let mut flags = [Role::Annotator, Role::Reviewer, Role::Maintainer]
                        .map(|r| roles.contains(&r));
                    let before = flags;
                    for (flag, role) in
                        flags
                            .iter_mut()
                            .zip(["annotator", "reviewer", "maintainer"])
                    {
                        ui.checkbox(flag, role);
                    }
                    if flags != before {
                        actions.push(DashboardAction::SetRoster {
                            member: name.clone(),
                            roles: roles_of(flags),
                        });
                    }
                    ui.end_row();
                }
            });
        ui.horizontal(|ui| {
            let label = ui.label("New member");
            ui.add(egui::TextEdit::singleline(&mut self.new_member).desired_width(140.0))
                .labelled_by(label.id);
            for (flag, role) in
                self.new_roles
                    .iter_mut()
                    .zip(["annotator", "reviewer", "maintainer"])
            {
                ui.checkbox(flag, role);
            }
            if ui
                .add_enabled(!self.new_member.trim().is_empty(), egui::Button::new("Add"))
                .clicked()
            {
                actions.push(DashboardAction::SetRoster {
                    member: self.new_member.trim().to_string(),
                    roles: roles_of(self.new_roles),
                });
                self.new_member.clear();
            }
        });
        ui.separator();
        ui.strong("Review settings");
        let settings = self.settings.get_or_insert_with(|| state.settings.clone());
        ui.horizontal(|ui| {
            ui.add(
                egui::Slider::new(&mut settings.panel_size, 1..=7).text("Reviewers per revision"),
            );
            ui.add(egui::Slider::new(&mut settings.quorum, 1..=7).text("Accepts needed"));
            ui.checkbox(&mut settings.blind_votes, "Blind votes");
        });
        let changed = *settings != state.settings;
        let edited = settings.clone();
        let mut revert = false;
        ui.horizontal(|ui| {
            if ui
                .add_enabled(changed, egui::Button::new("Apply settings"))
                .clicked()
            {
                actions.push(DashboardAction::SetSettings(edited));
            }
            revert = changed && ui.button("Revert").clicked();
        });
        if revert {
            self.settings = Some(state.settings.clone());
        }
        ui.separator();
        ui.strong("Reopen an accepted sample");
        ui.horizontal(|ui| {
            let label = ui.label("Sample token");
            ui.add(egui::TextEdit::singleline(&mut self.reopen_token).desired_width(300.0))
                .labelled_by(label.id);
            let label = ui.label("Reason");
            ui.add(egui::TextEdit::singleline(&mut self.reopen_reason).desired_width(300.0))
                .labelled_by(label.id);
            let ready =
                !self.reopen_token.trim().is_empty() && !self.reopen_reason.trim().is_empty();
            if ui
                .add_enabled(ready, egui::Button::new("Reopen"))
                .on_disabled_hover_text("a token and a reason")
                .clicked()
            {
                actions.push(DashboardAction::Reopen {
                    token: self.reopen_token.trim().to_string(),
                    reason: self.reopen_reason.trim().to_string(),
                });
            }
        });
    }

    /// After the engine applied (or refused) a settings change, show what holds.
    pub fn settings_applied(&mut self) {
        self.settings = None;
    }

    pub fn reopened(&mut self) {
        self.reopen_token.clear();
        self.reopen_reason.clear();
    }
}

fn roles_of(flags: [bool; 3]) -> Vec<Role> {
    [Role::Annotator, Role::Reviewer, Role::Maintainer]
        .into_iter()
        .zip(flags)
        .filter_map(|(r, on)| on.then_some(r))
        .collect()
}

/// `review-report.md` and `review-report.csv` in `dir`, and their text.
fn report_files(
    dir: &Path,
    project: &str,
    counts: &StatusCounts,
    stats: &WorkflowStats,
) -> [(PathBuf, String); 2] {
    [
        (
            dir.join("review-report.md"),
            stats_report::to_markdown(project, counts, stats),
        ),
        (
            dir.join("review-report.csv"),
            stats_report::to_csv(counts, stats),
        ),
    ]
}

/// Writes the report's files (atomically, each; on the report worker: fsyncs).
fn write_report(files: &[(PathBuf, String); 2]) -> DashboardAction {
    // A folder typed in that does not exist yet is made, as `regseg export` does.
    if let Some(dir) = files[0].0.parent()
        && let Err(e) = std::fs::create_dir_all(dir)
    {
        return DashboardAction::Message {
            text: format!("{}: cannot make the report folder: {e}", dir.display()),
            error: true,
        };
    }
    for (path, text) in files {
        if let Err(e) = write_atomic(path, text.as_bytes()) {
            return DashboardAction::Message {
                text: format!("{}: cannot write the report: {e}", path.display()),
                error: true,
            };
        }
    }
    DashboardAction::Message {
        text: format!(
            "report written to {} and {}",
            files[0].0.display(),
            files[1].0.display()
        ),
        error: false,
    }
}
