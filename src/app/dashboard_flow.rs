//! The shell's side of the dashboard: the view over the workflow, and its actions
//! (roster, settings, reopen) applied through the engine with the refusal shown.

use super::Workspace;
use super::dashboard::{DashboardAction, DashboardView};

pub(super) fn panel(ui: &mut egui::Ui, dashboard: &mut DashboardView, ws: &mut Workspace) {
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
        };
        ws.say(text, !ok);
    }
}
