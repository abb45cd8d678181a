//! The shell's side of the dashboard: the view over the workflow, and its actions
//! (roster, settings, reopen) applied through the engine with the refusal shown.

use super::{Notice, RegsegApp, dashboard};

impl RegsegApp {
    pub(super) fn dashboard_panel(&mut self, ui: &mut egui::Ui) {
        let mut actions = Vec::new();
        egui::CentralPanel::default_margins().show(ui, |ui| {
            let Ok(wf) = &self.workflow else {
                ui.label("The workflow could not be read; see the top bar.");
                return;
            };
            actions = self.dashboard.show(ui, wf, &self.project, &self.user);
        });
        for action in actions {
            use dashboard::DashboardAction as D;
            let (ok, text) = match (action, &mut self.workflow) {
                (D::Message { text, error }, _) => (!error, text),
                (_, Err(e)) => (false, e.clone()),
                (D::SetRoster { member, roles }, Ok(wf)) => match wf.set_roster(&member, roles) {
                    Ok(_) => (true, format!("roster: {member} updated")),
                    Err(e) => (false, format!("roster not changed: {e}")),
                },
                (D::SetSettings(settings), Ok(wf)) => {
                    let r = wf.set_settings(settings);
                    self.dashboard.settings_applied();
                    match r {
                        Ok(_) => (true, "review settings changed".into()),
                        Err(e) => (false, format!("settings not changed: {e}")),
                    }
                }
                (D::Reopen { token, reason }, Ok(wf)) => match wf.reopen(&token, &reason) {
                    Ok(_) => {
                        self.dashboard.reopened();
                        (true, format!("{token} reopened"))
                    }
                    Err(e) => (false, format!("not reopened: {e}")),
                },
            };
            self.notice = Some(Notice { text, error: !ok });
        }
    }
}
