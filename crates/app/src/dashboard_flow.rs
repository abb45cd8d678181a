//! The shell's side of the dashboard: the view over the workflow, and its actions
//! (roster, settings, reopen) applied through the engine with the refusal shown.

use super::Workspace;
use super::dashboard::{DashboardAction, DashboardView};

/// Returns the sample to open in the annotate view, if the maintainer clicked one.
pub(super) fn panel(
    ui: &mut egui::Ui,
    dashboard: &mut DashboardView,
    ws: &mut Workspace,
) -> Option<String> {
    let mut open = None;
    let mut actions = Vec::new();
    egui::CentralPanel::default_margins().show(ui, |ui| {
        let Ok(wf) = &ws.workflow else {
            ui.label("The workflow could not be read; see the top bar.");
            return;
        };
        actions = dashboard.show(ui, wf, &ws.project, &ws.user);
    });
    for action in actions {
        use DashboardAction as D;
        let (ok, text) = match (action, &mut ws.workflow) {
            (D::Message { text, error }, _) => (!error, text),
            (D::OpenSample { token }, _) => {
                open = Some(token);
                continue;
            }
            (_, Err(e)) => (false, e.clone()),
            (D::SetRoster { member, roles }, Ok(wf)) => match wf.set_roster(&member, roles) {
                Ok(_) => (true, format!("roster: {member} updated")),
                Err(e) => (false, format!("roster not changed: {e}")),
            },
            (D::SetSettings(settings), Ok(wf)) => {
                let r = wf.set_settings(settings);
                dashboard.settings_applied();
                match r {
                    Ok(_) => (true, "review settings changed".into()),
                    Err(e) => (false, format!("settings not changed: {e}")),
                }
            }
            (D::Reopen { token, reason }, Ok(wf)) => match wf.reopen(&token, &reason) {
                Ok(_) => {
                    dashboard.reopened();
                    (true, format!("{token} reopened"))
                }
                Err(e) => (false, format!("not reopened: {e}")),
            },
            (D::Gold { token, on }, Ok(wf)) => {
                let r = if on {
                    wf.mark_gold(&token)
                } else {
                    wf.unmark_gold(&token)
                };
                match r {
                    Ok(_) if on => (true, format!("{token} is a gold sample")),
                    Ok(_) => (true, format!("{token} is no longer a gold sample")),
                    Err(e) => (false, format!("gold not changed: {e}")),
                }
            }
            (D::Trap { token, kinds }, Ok(wf)) => {
                let made = kinds
                    .iter()
                    .map(|k| regseg_core::degrade::Degrade::parse(k))
                    .collect::<Result<Vec<_>, _>>()
                    .and_then(|ks| wf.make_trap(&token, None, &ks).map_err(|e| e.to_string()));
                match made {
                    Ok(_) => (true, format!("trap made from {token}")),
                    Err(e) => (false, format!("no trap made: {e}")),
                }
            }
            (D::Assign(req), Ok(wf)) => {
                match regseg_workflow::assign_plan::run(&ws.project, wf, &req) {
                    Ok(out) if out.members.is_empty() => {
                        (true, "nothing to assign: nobody's samples left".into())
                    }
                    Ok(out) => (
                        true,
                        out.members
                            .iter()
                            .map(|(m, s)| format!("{} to {m}", s.len()))
                            .collect::<Vec<_>>()
                            .join(", ")
                            + &format!(" for {}", out.task),
                    ),
                    Err(e) => (false, format!("nothing assigned: {e}")),
                }
            }
            (D::UseModel { path }, Ok(wf)) => match use_model(ws.project.root(), wf, &path) {
                Ok(rel) => (true, format!("pre-annotation now uses {rel}")),
                Err(e) => (false, format!("pre-annotation model not changed: {e}")),
            },
        };
        ws.say(text, !ok);
    }
    open
}

/// Copies the model into the project's `models/` and records it as the setting.
fn use_model(
    root: &std::path::Path,
    wf: &mut regseg_workflow::Workflow,
    path: &std::path::Path,
) -> Result<String, String> {
    let setting = regseg_core::project_models::install(root, path).map_err(|e| e.to_string())?;
    let rel = setting.path.clone();
    let settings = regseg_core::project::Settings {
        preannotation_model: Some(setting),
        ..wf.state().settings.clone()
    };
    wf.set_settings(settings).map_err(|e| e.to_string())?;
    Ok(rel)
}
