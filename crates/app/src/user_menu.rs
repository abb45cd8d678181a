//! The top bar's user menu: who the window works as, and one click to work as another
//! roster member (the project reopens as them; each keeps their own signing key).

use super::Workspace;

/// Draws "user NAME" as a menu of the roster; the member chosen, if another.
pub(super) fn user_menu(ui: &mut egui::Ui, ws: &Workspace) -> Option<String> {
    let members: Vec<(String, String)> = match &ws.workflow {
        Ok(wf) => wf
            .state()
            .roster
            .iter()
            .map(|(name, roles)| {
                let roles: Vec<&str> = roles
                    .iter()
                    .map(|r| match r {
                        regseg_core::project::Role::Annotator => "annotator",
                        regseg_core::project::Role::Reviewer => "reviewer",
                        regseg_core::project::Role::Maintainer => "maintainer",
                    })
                    .collect();
                (name.clone(), roles.join(", "))
            })
            .collect(),
        Err(_) => Vec::new(),
    };
    if members.is_empty() {
        ui.label(format!("user {}", ws.user));
        return None;
    }
    let mut chosen = None;
    ui.menu_button(format!("user {}", ws.user), |ui| {
        ui.label("Work as");
        for (name, roles) in &members {
            let me = *name == ws.user;
            if ui
                .selectable_label(me, format!("{name} ({roles})"))
                .clicked()
            {
                if !me {
                    chosen = Some(name.clone());
                }
                ui.close();
            }
        }
    })
    .response
    .on_hover_text("switch to another member of the roster");
    chosen
}
