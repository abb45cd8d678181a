//! The dashboard's Quality tab (maintainers): the quality report per person and per
//! category (`core::workflow::quality`, computed on a worker: it reads the gold and
//! attempt masks) as a table and a chart; each person's open assignments; and marking
//! gold samples and making traps.

use egui::{Color32, RichText, Ui};
use egui_plot::{Bar, BarChart, Legend, Plot};

use crate::task::Task;
use regseg_core::category::Category;
use regseg_core::mask_store::MaskStore;
use regseg_workflow::Workflow;
use regseg_workflow::assign::{self, Task as Job};
use regseg_workflow::quality::{self, QualityReport, Share};

use super::DashboardAction;

#[derive(Default)]
pub struct QualityTab {
    report: Option<(usize, QualityReport)>,
    computing: Option<(usize, Task<QualityReport>)>,
    gold_token: String,
    trap_kinds: String,
    /// The team settings being edited (None: as the project has them).
    editing: Option<regseg_core::team_settings::TeamSettings>,
    /// The assignment being prepared: members (comma-separated; empty: everyone with
    /// the role), the task, how many samples.
    assign_to: String,
    assign_review: bool,
    assign_count: usize,
}

fn share(s: &Share) -> String {
    match (s.rate, s.wilson) {
        (Some(r), Some([lo, hi])) => format!(
            "{:.1} % ({} of {}; {:.0}-{:.0} %)",
            r * 100.0,
            s.count,
            s.of,
            lo * 100.0,
            hi * 100.0
        ),
        _ => "n/a".into(),
    }
}

impl QualityTab {
    /// The report as of the last finished computation (for tests).
    pub fn report(&self) -> Option<&QualityReport> {
        self.report.as_ref().map(|(_, r)| r)
    }

    fn refresh(&mut self, ctx: &egui::Context, wf: &Workflow, masks: MaskStore) {
        let events = wf.true_state().events;
        if let Some((n, task)) = &mut self.computing
            && let Some(answer) = task.poll()
        {
            let n = *n;
            self.computing = None;
            if let Ok(r) = answer {
                self.report = Some((n, r));
            }
        }
        let stale = self.report.as_ref().is_none_or(|(n, _)| *n != events);
        let started = self.computing.as_ref().is_some_and(|(n, _)| *n == events);
        if stale && !started {
            let state = wf.true_state().clone();
            let categories: std::collections::HashMap<String, Category> = state
                .samples
                .keys()
                .filter_map(|t| Some((t.clone(), wf.category_of(t)?)))
                .collect();
            let task = Task::spawn("quality-report", ctx, move |_| {
                quality::compute(&state, &masks, &|t| {
                    categories.get(t).copied().unwrap_or(Category::Other)
                })
            });
            self.computing = Some((events, task));
        }
    }

    pub fn show(
        &mut self,
        ui: &mut Ui,
        wf: &Workflow,
        masks: MaskStore,
        actions: &mut Vec<DashboardAction>,
    ) {
        self.refresh(ui.ctx(), wf, masks);
        let Some((_, r)) = &self.report else {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label("scoring the gold attempts…");
            });
            return;
        };
        ui.label(
            RichText::new(format!(
                "{} gold sample(s), {} trap(s): {} attempt(s), {} trap vote(s), {} vote(s) on gold revisions",
                r.gold_samples, r.traps, r.attempts, r.trap_votes, r.gold_votes
            ))
            .size(16.0),
        );
        ui.add_space(4.0);
        ui.strong("Annotators: gold attempts");
        egui::Grid::new("quality-annotators")
            .striped(true)
            .num_columns(5)
            .show(ui, |ui| {
                for h in [
                    "annotator",
                    "category",
                    "attempts",
                    "mean IoU",
                    "centroid hits",
                ] {
                    ui.strong(h);
                }
                ui.end_row();
                for (who, q) in &r.annotators {
                    let rows = std::iter::once(("all", &q.all))
                        .chain(q.by_category.iter().map(|(c, s)| (*c, s)));
                    for (cat, s) in rows {
                        person_cell(ui, who, cat == "all", &q.flags);
                        ui.label(cat);
                        ui.label(s.attempts.to_string());
                        ui.label(
                            s.mean_iou
                                .map(|m| format!("{m:.3}"))
                                .unwrap_or("n/a".into()),
                        );
                        ui.label(share(&s.hits));
                        ui.end_row();
                    }
                }
            });
        ui.add_space(6.0);
        ui.strong("Reviewers: traps and gold revisions");
        egui::Grid::new("quality-reviewers")
            .striped(true)
            .num_columns(4)
            .show(ui, |ui| {
                for h in ["reviewer", "category", "trap catches", "false alarms"] {
                    ui.strong(h);
                }
                ui.end_row();
                for (who, q) in &r.reviewers {
                    let rows = std::iter::once(("all", &q.all))
                        .chain(q.by_category.iter().map(|(c, s)| (*c, s)));
                    for (cat, s) in rows {
                        person_cell(ui, who, cat == "all", &q.flags);
                        ui.label(cat);
                        ui.label(share(&s.catches));
                        ui.label(share(&s.false_alarms));
                        ui.end_row();
                    }
                }
            });
        for (who, why) in r.flagged() {
            ui.colored_label(
                Color32::from_rgb(255, 110, 110),
                format!("flagged: {who}: {why}"),
            );
        }
        ui.add_space(6.0);
        chart(ui, r);
        ui.add_space(6.0);
        ui.strong("Open assignments");
        let open = assign::open_counts(wf.true_state());
        egui::Grid::new("open-assignments")
            .striped(true)
            .num_columns(3)
            .show(ui, |ui| {
                for h in ["member", "to annotate", "to review"] {
                    ui.strong(h);
                }
                ui.end_row();
                for (who, tasks) in &open {
                    ui.label(who);
                    ui.label(tasks.get(&Job::Annotate).copied().unwrap_or(0).to_string());
                    ui.label(tasks.get(&Job::Review).copied().unwrap_or(0).to_string());
                    ui.end_row();
                }
            });
        if open.is_empty() {
            ui.label("nobody holds an assignment");
        }
        ui.horizontal(|ui| {
            ui.label("assign");
            ui.add(egui::DragValue::new(&mut self.assign_count).range(1..=5000));
            ui.label("samples nobody holds, to");
            ui.add(
                egui::TextEdit::singleline(&mut self.assign_to)
                    .hint_text("everyone with the role")
                    .desired_width(160.0),
            );
            ui.selectable_value(&mut self.assign_review, false, "annotate");
            ui.selectable_value(&mut self.assign_review, true, "review");
            if ui
                .button("Assign")
                .on_hover_text("several members share them round-robin")
                .clicked()
            {
                actions.push(DashboardAction::Assign(
                    regseg_workflow::assign_plan::AssignRequest {
                        to: self
                            .assign_to
                            .split(',')
                            .map(|m| m.trim().to_string())
                            .filter(|m| !m.is_empty())
                            .collect(),
                        task: Some(if self.assign_review {
                            Job::Review
                        } else {
                            Job::Annotate
                        }),
                        count: Some(self.assign_count.max(1)),
                        ..Default::default()
                    },
                ));
            }
        });
        ui.add_space(6.0);
        self.settings(ui, wf, actions);
        ui.add_space(6.0);
        ui.strong("Gold samples and traps");
        ui.horizontal(|ui| {
            ui.label("sample");
            ui.text_edit_singleline(&mut self.gold_token);
            if ui.button("Mark gold").clicked() {
                actions.push(DashboardAction::Gold {
                    token: self.gold_token.trim().to_string(),
                    on: true,
                });
            }
            if ui.button("Unmark").clicked() {
                actions.push(DashboardAction::Gold {
                    token: self.gold_token.trim().to_string(),
                    on: false,
                });
            }
            ui.label("trap kinds");
            ui.add(
                egui::TextEdit::singleline(&mut self.trap_kinds)
                    .hint_text("shift:40 erode:8")
                    .desired_width(140.0),
            );
            if ui.button("Make trap").clicked() {
                actions.push(DashboardAction::Trap {
                    token: self.gold_token.trim().to_string(),
                    kinds: self
                        .trap_kinds
                        .split_whitespace()
                        .map(str::to_string)
                        .collect(),
                });
            }
        });
    }
}

impl QualityTab {
    /// The gold rate, the thresholds and hiding unassigned work, applied as one
    /// `settings` event.
    fn settings(&mut self, ui: &mut Ui, wf: &Workflow, actions: &mut Vec<DashboardAction>) {
        let current = &wf.true_state().settings;
        let t = self.editing.get_or_insert_with(|| current.team.clone());
        ui.strong("Gold rate, thresholds, queues");
        ui.horizontal_wrapped(|ui| {
            for (value, label) in [
                (&mut t.gold_rate_percent, "gold rate %"),
                (&mut t.min_gold_iou_percent, "min gold IoU %"),
                (&mut t.min_gold_hit_percent, "min hits %"),
                (&mut t.min_trap_catch_percent, "min catches %"),
                (&mut t.max_false_alarm_percent, "max false alarms %"),
            ] {
                ui.add(egui::DragValue::new(value).range(0..=99));
                ui.label(label);
            }
            ui.checkbox(&mut t.hide_unassigned, "queues hide unassigned work");
        });
        let changed = *t != current.team;
        if ui
            .add_enabled(changed, egui::Button::new("Apply"))
            .clicked()
        {
            actions.push(DashboardAction::SetSettings(
                regseg_core::project::Settings {
                    team: t.clone(),
                    ..current.clone()
                },
            ));
            self.editing = None;
        } else if !changed {
            self.editing = None;
        }
    }
}

/// Per category: each annotator's mean gold IoU and each reviewer's catch rate, as bars.
fn chart(ui: &mut Ui, r: &QualityReport) {
    let cats: Vec<&'static str> = Category::ALL.iter().map(|c| c.id()).collect();
    let mut charts = Vec::new();
    let people = r.annotators.len() + r.reviewers.len();
    let width = 0.8 / people.max(1) as f64;
    let mut k = 0;
    for (who, q) in &r.annotators {
        let bars: Vec<Bar> = cats
            .iter()
            .enumerate()
            .filter_map(|(i, c)| {
                let m = q.by_category.get(c)?.mean_iou?;
                Some(Bar::new(i as f64 + (k as f64 + 0.5) * width - 0.4, m).width(width))
            })
            .collect();
        charts.push(BarChart::new(format!("{who} IoU"), bars));
        k += 1;
    }
    for (who, q) in &r.reviewers {
        let bars: Vec<Bar> = cats
            .iter()
            .enumerate()
            .filter_map(|(i, c)| {
                let m = q.by_category.get(c)?.catches.rate?;
                Some(Bar::new(i as f64 + (k as f64 + 0.5) * width - 0.4, m).width(width))
            })
            .collect();
        charts.push(BarChart::new(format!("{who} catches"), bars));
        k += 1;
    }
    ui.label("per category (0 to 1): annotators' mean gold IoU, reviewers' trap catch rate");
    Plot::new("quality-chart")
        .legend(Legend::default())
        .height(180.0)
        .width(150.0 * cats.len() as f32)
        // A chart, not a canvas: the wheel scrolls the tab.
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
        .include_x(-0.5)
        .include_x(cats.len() as f64 - 0.5)
        .include_y(0.0)
        .include_y(1.0)
        .x_grid_spacer(egui_plot::uniform_grid_spacer(|_| [1.0, 5.0, 10.0]))
        .y_grid_spacer(egui_plot::uniform_grid_spacer(|_| [0.25, 0.5, 1.0]))
        .y_axis_formatter(|m, _| format!("{:.2}", m.value))
        .x_axis_formatter(move |m, _| {
            let i = m.value.round();
            if (m.value - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < cats.len() {
                cats[i as usize].to_string()
            } else {
                String::new()
            }
        })
        .show(ui, |p| {
            for c in charts {
                p.bar_chart(c);
            }
        });
}

/// A table's first cell: the person's name on their "all" row (red with a flag and the
/// reasons on hover when flagged), empty on their category rows.
fn person_cell(ui: &mut egui::Ui, who: &str, first: bool, flags: &[String]) {
    if first && !flags.is_empty() {
        ui.colored_label(Color32::from_rgb(255, 110, 110), format!("{who} ⚑"))
            .on_hover_text(flags.join("; "));
    } else {
        ui.label(if first { who } else { "" });
    }
}
