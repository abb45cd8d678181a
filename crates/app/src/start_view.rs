//! The start screen: who am I, which project (a folder, a recent one, the sample project),
//! or a new project from a Talk2Car import. Folder dialogs, the roster and the import run
//! on worker threads; their answers come back through channels.

use std::path::{Path, PathBuf};

use egui::{Color32, RichText, Ui};

use regseg_core::project::Project;
use regseg_workflow::Workflow;
use regseg_workflow::new_project::{ImportRequest, import_project};
use regseg_workflow::sample_project;
use regseg_workflow::talk2car_import::ImageFolders;

use super::task::Task;

/// What a file dialog that answered nothing means: cancelled, or (without a desktop
/// portal or zenity, as under a bare X server) no dialog could open at all; rfd cannot
/// tell the two apart, so the window says both, and where the path can go instead.
pub const NO_PATH_CHOSEN: &str = "no path chosen: if no dialog opened, this desktop has no \
     file chooser (xdg-desktop-portal or zenity); type or paste the path in the field";

/// A project's member names, or why they cannot be read.
type Roster = Result<Vec<String>, String>;

/// What the user chose.
pub enum StartAction {
    Open { root: PathBuf, user: String },
    Close,
}

/// A folder or file dialog running on its own thread, and which field it fills.
struct Picking {
    field: Field,
    answer: Task<Option<PathBuf>>,
}

/// What the start screen's import runs (the core's `import_project`; tests put a failing
/// one in its place).
pub type ImportRunner = fn(&ImportRequest) -> Result<PathBuf, String>;

fn run_import(req: &ImportRequest) -> Result<PathBuf, String> {
    import_project(req)
        .map(|imported| imported.project.root().to_path_buf())
        .map_err(|e| e.to_string())
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Field {
    Project,
    Commands,
    Images,
    Out,
}

pub struct StartView {
    project: String,
    user: String,
    /// The roster of the project in the field (or why it cannot be read); `None` while a
    /// worker reads it.
    roster: Option<Roster>,
    roster_for: String,
    /// The worker reading a roster, answering with the project field it read it for.
    roster_reading: Option<Task<(String, Roster)>>,
    recent: Vec<PathBuf>,
    commands: String,
    images: String,
    out: String,
    picking: Option<Picking>,
    importing: Option<Task<Result<PathBuf, String>>>,
    import_runner: ImportRunner,
    message: Option<(String, bool)>,
    /// Whether a project is open behind the screen (so it can be closed).
    closable: bool,
}

impl StartView {
    pub fn new(current: Option<&Path>, user: &str, recent: Vec<PathBuf>) -> StartView {
        StartView {
            project: current.map(|p| p.display().to_string()).unwrap_or_default(),
            user: user.to_string(),
            roster: Some(Ok(Vec::new())),
            roster_for: String::new(),
            roster_reading: None,
            recent,
            commands: String::new(),
            images: String::new(),
            out: String::new(),
            picking: None,
            importing: None,
            import_runner: run_import,
            message: None,
            closable: current.is_some(),
        }
    }

    pub fn say(&mut self, text: String, error: bool) {
        self.message = Some((text, error));
    }

    /// Replaces what Import runs (for tests: a worker that fails or panics).
    pub fn set_import_runner(&mut self, runner: ImportRunner) {
        self.import_runner = runner;
    }

    /// Re-reads the roster when the project field changed. The roster is `project.json`'s
    /// changed by every `roster` event since, so it takes a fold of the project's logs: on
    /// a worker thread, as a big project's fold takes a moment.
    fn refresh_roster(&mut self, ctx: &egui::Context) {
        if let Some(task) = &mut self.roster_reading
            && let Some(answer) = task.poll()
        {
            self.roster_reading = None;
            match answer {
                Ok((path, roster)) if path == self.project => self.roster = Some(roster),
                Ok(_) => {}
                Err(e) => self.roster = Some(Err(e.to_string())),
            }
        }
        if self.roster_for == self.project {
            return;
        }
        self.roster_for = self.project.clone();
        if self.project.trim().is_empty() {
            self.roster = Some(Ok(Vec::new()));
            return;
        }
        self.roster = None;
        let path = self.project.clone();
        self.roster_reading = Some(Task::spawn("roster-reader", ctx, move |_| {
            let roster = read_roster(Path::new(path.trim()));
            (path, roster)
        }));
    }

    fn poll_workers(&mut self) {
        if let Some(p) = &mut self.picking
            && let Some(answer) = p.answer.poll()
        {
            let field = p.field;
            self.picking = None;
            match answer {
                Ok(Some(path)) => *self.field_mut(field) = path.display().to_string(),
                Ok(None) => self.message = Some((NO_PATH_CHOSEN.to_string(), false)),
                Err(e) => self.message = Some((e.to_string(), true)),
            }
        }
        if let Some(task) = &mut self.importing
            && let Some(result) = task.poll()
        {
            self.importing = None;
            match result.map_err(|e| e.to_string()).and_then(|r| r) {
                Ok(root) => {
                    self.message = Some((format!("imported into {}", root.display()), false));
                    self.project = root.display().to_string();
                }
                Err(e) => self.message = Some((format!("import failed: {e}"), true)),
            }
        }
    }

    fn field_mut(&mut self, field: Field) -> &mut String {
        match field {
            Field::Project => &mut self.project,
            Field::Commands => &mut self.commands,
            Field::Images => &mut self.images,
            Field::Out => &mut self.out,
        }
    }

    /// Opens the system dialog off the UI thread (rfd's dialogs block until answered).
    fn pick(&mut self, ctx: &egui::Context, field: Field, folder: bool) {
        let answer = Task::spawn("file-dialog", ctx, move |_| {
            let dialog = rfd::FileDialog::new();
            if folder {
                dialog.pick_folder()
            } else {
                dialog.add_filter("JSON", &["json"]).pick_file()
            }
        });
        self.picking = Some(Picking { field, answer });
    }

    fn path_row(&mut self, ui: &mut Ui, field: Field, label: &str, folder: bool) {
        ui.horizontal(|ui| {
            let label_id = ui.label(label).id;
            ui.add(egui::TextEdit::singleline(self.field_mut(field)).desired_width(420.0))
                .labelled_by(label_id);
            if ui
                .add_enabled(self.picking.is_none(), egui::Button::new("Browse…"))
                .on_hover_text(format!("choose the {label}"))
                .clicked()
            {
                self.pick(ui.ctx(), field, folder);
            }
        });
    }

    pub fn show(&mut self, ui: &mut Ui) -> Option<StartAction> {
        self.poll_workers();
        self.refresh_roster(ui.ctx());
        let mut action = None;
        ui.heading("Open a project");
        ui.add_space(6.0);
        self.path_row(ui, Field::Project, "Project folder", true);
        ui.horizontal_wrapped(|ui| {
            if ui.button("Sample project").clicked() {
                match regseg_core::data_home::data_home() {
                    Ok(home) => {
                        let dest = home.join("sample-project");
                        match sample_project::ensure_working_copy(
                            &sample_project::bundled_dir(),
                            &dest,
                        ) {
                            Ok(root) => self.project = root.display().to_string(),
                            Err(e) => {
                                self.message = Some((
                                    format!(
                                        "cannot prepare the sample project in {}: {e}",
                                        dest.display()
                                    ),
                                    true,
                                ))
                            }
                        }
                    }
                    Err(e) => self.message = Some((e.to_string(), true)),
                }
            }
            for recent in self.recent.clone() {
                let name = recent
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| recent.display().to_string());
                if ui
                    .button(format!("Recent: {name}"))
                    .on_hover_text(recent.display().to_string())
                    .clicked()
                {
                    self.project = recent.display().to_string();
                }
            }
        });
        ui.add_space(6.0);
        ui.horizontal(|ui| {
            ui.label("Who am I");
            match &self.roster {
                None => {
                    ui.spinner();
                    ui.weak("reading the project's roster…");
                }
                Some(Ok(names)) if !names.is_empty() => {
                    let names = names.clone();
                    egui::ComboBox::new("who_am_i", "Roster member")
                        .selected_text(self.user.as_str())
                        .show_ui(ui, |ui| {
                            for n in names {
                                ui.selectable_value(&mut self.user, n.clone(), n);
                            }
                        });
                }
                Some(Ok(_)) => {
                    ui.weak("choose a project to see its roster");
                }
                Some(Err(e)) => {
                    ui.colored_label(Color32::from_rgb(255, 110, 110), e);
                }
            }
        });
        let in_roster = matches!(&self.roster, Some(Ok(r)) if r.contains(&self.user));
        ui.horizontal(|ui| {
            if ui
                .add_enabled(in_roster, egui::Button::new("Open"))
                .on_disabled_hover_text("choose a project and a roster member")
                .clicked()
            {
                action = Some(StartAction::Open {
                    root: PathBuf::from(self.project.trim()),
                    user: self.user.clone(),
                });
            }
            if self.closable && ui.button("Back").clicked() {
                action = Some(StartAction::Close);
            }
        });

        ui.add_space(16.0);
        ui.separator();
        ui.heading("New project from a Talk2Car import");
        self.path_row(ui, Field::Commands, "Commands JSON", false);
        self.path_row(ui, Field::Images, "Images folder", true);
        self.path_row(ui, Field::Out, "New project folder", true);
        let missing: Vec<&str> = [
            (&self.commands, "the commands JSON"),
            (&self.images, "the images folder"),
            (&self.out, "the new project folder"),
        ]
        .into_iter()
        .filter(|(s, _)| s.trim().is_empty())
        .map(|(_, what)| what)
        .collect();
        let why_not = if self.importing.is_some() {
            "an import is running".to_string()
        } else {
            format!("choose {}", missing.join(", "))
        };
        ui.horizontal(|ui| {
            if ui
                .add_enabled(
                    missing.is_empty() && self.importing.is_none(),
                    egui::Button::new("Import"),
                )
                .on_disabled_hover_text(why_not)
                .clicked()
            {
                self.start_import(ui.ctx());
            }
            if self.importing.is_some() {
                ui.spinner();
                ui.label("importing…");
            }
        });
        if let Some((text, error)) = &self.message {
            let colour = if *error {
                Color32::from_rgb(255, 110, 110)
            } else {
                Color32::from_rgb(120, 220, 120)
            };
            ui.label(RichText::new(text).color(colour));
        }
        action
    }

    /// Runs the same import as `regseg import talk2car` (the core's `import_project`) on a
    /// worker thread; the importer is the new project's first roster member.
    fn start_import(&mut self, ctx: &egui::Context) {
        let out = PathBuf::from(self.out.trim());
        let user = Some(self.user.trim())
            .filter(|u| !u.is_empty())
            .unwrap_or("maintainer");
        let req = ImportRequest::new(
            vec![PathBuf::from(self.commands.trim())],
            ImageFolders {
                main: PathBuf::from(self.images.trim()),
                regseg_test: None,
            },
            out,
            user,
        );
        let runner = self.import_runner;
        self.importing = Some(Task::spawn("import", ctx, move |_| runner(&req)));
        self.message = None;
    }
}

/// The members of the project at `root` as its logs leave them (everyone with a role).
fn read_roster(root: &Path) -> Roster {
    let project = Project::open(root).map_err(|e| e.to_string())?;
    let wf = Workflow::open(&project, None).map_err(|e| e.to_string())?;
    Ok(wf
        .state()
        .roster
        .iter()
        .filter(|(_, roles)| !roles.is_empty())
        .map(|(name, _)| name.clone())
        .collect())
}
