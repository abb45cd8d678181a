//! The egui app: small views over core state. Long work runs on worker threads.

mod canvas_view;
mod image_loader;
mod queue_view;

use egui::{RichText, TextureHandle, TextureOptions};

use crate::core::project::Project;
use crate::core::workflow::Workflow;

use image_loader::{ImageLoader, Loaded};

/// What the canvas shows for the current sample.
enum ImageSlot {
    Loading,
    Ready(TextureHandle, [u32; 2]),
    Failed(String),
}

pub struct RegsegApp {
    project: Project,
    /// The folded review state (read-only here; writing comes with the annotate view).
    workflow: Result<Workflow, String>,
    user: String,
    selected: usize,
    loader: ImageLoader,
    /// The token the image slot belongs to.
    shown: Option<String>,
    image: ImageSlot,
}

impl RegsegApp {
    pub fn new(ctx: &egui::Context, project: Project, user: String) -> RegsegApp {
        let wake_ctx = ctx.clone();
        let loader = ImageLoader::spawn(move || wake_ctx.request_repaint());
        let workflow = Workflow::open(&project, None).map_err(|e| e.to_string());
        RegsegApp {
            project,
            workflow,
            user,
            selected: 0,
            loader,
            shown: None,
            image: ImageSlot::Loading,
        }
    }

    pub fn project(&self) -> &Project {
        &self.project
    }

    /// Asks for the selected sample's image when the selection changed.
    fn sync_image_request(&mut self) {
        let Some(sample) = self.project.samples().get(self.selected) else {
            return;
        };
        if self.shown.as_deref() != Some(sample.token.as_str()) {
            self.shown = Some(sample.token.clone());
            self.image = ImageSlot::Loading;
            self.loader
                .request(sample.token.clone(), self.project.image_path(sample));
        }
    }

    fn receive_images(&mut self, ctx: &egui::Context) {
        for Loaded { key, result } in self.loader.poll() {
            // A late answer for a sample no longer shown is dropped.
            if self.shown.as_deref() != Some(key.as_str()) {
                continue;
            }
            self.image = match result {
                Ok(img) => {
                    let color = egui::ColorImage::from_rgba_unmultiplied(
                        [img.width as usize, img.height as usize],
                        &img.rgba,
                    );
                    let tex =
                        ctx.load_texture(format!("image:{key}"), color, TextureOptions::LINEAR);
                    ImageSlot::Ready(tex, [img.width, img.height])
                }
                Err(message) => ImageSlot::Failed(message),
            };
        }
    }

    fn select(&mut self, index: usize) {
        if index < self.project.samples().len() {
            self.selected = index;
        }
    }
}

impl eframe::App for RegsegApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.receive_images(&ctx);
        let n = self.project.samples().len();
        let (next, prev) =
            ctx.input(|i| (i.key_pressed(egui::Key::N), i.key_pressed(egui::Key::P)));
        if next && self.selected + 1 < n {
            self.select(self.selected + 1);
        }
        if prev && self.selected > 0 {
            self.select(self.selected - 1);
        }
        self.sync_image_request();

        egui::Panel::top("top_bar").show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.heading("regseg");
                ui.label(format!(
                    "project {} · {} samples",
                    self.project.file.name, n
                ));
                ui.label(format!("user {}", self.user));
            });
        });
        egui::Panel::bottom("status_bar").show(ui, |ui| {
            ui.horizontal(|ui| {
                if let Some(s) = self.project.samples().get(self.selected) {
                    ui.label(format!("sample {} ({}/{})", s.token, self.selected + 1, n));
                    ui.label(format!("split {}", s.split));
                    match &self.workflow {
                        Ok(wf) => ui.label(format!("state {}", wf.state().state_of(&s.token).id())),
                        Err(e) => ui.label(format!("workflow unavailable: {e}")),
                    };
                }
                let image_state = match &self.image {
                    ImageSlot::Loading => "image loading…".to_string(),
                    ImageSlot::Ready(_, [w, h]) => format!("image {w} x {h}"),
                    ImageSlot::Failed(_) => "image unavailable".to_string(),
                };
                ui.label(image_state);
            });
        });
        let mut clicked = None;
        egui::Panel::left("queue")
            .default_size(300.0)
            .show(ui, |ui| {
                let workflow = self.workflow.as_ref().ok();
                let state_of = |token: &str| {
                    workflow
                        .map(|wf| wf.state().state_of(token).id())
                        .unwrap_or("?")
                };
                clicked = queue_view::show(ui, self.project.samples(), &state_of, self.selected);
            });
        if let Some(i) = clicked {
            self.select(i);
            self.sync_image_request();
        }
        egui::CentralPanel::default_margins().show(ui, |ui| {
            let Some(sample) = self.project.samples().get(self.selected) else {
                ui.label("This project has no samples.");
                return;
            };
            ui.label(RichText::new(&sample.command).size(22.0).strong());
            ui.label(format!(
                "suggested category: {} · referred object: {}",
                sample.suggested_category.label(),
                sample.object_class.as_deref().unwrap_or("unknown")
            ));
            match &self.image {
                ImageSlot::Loading => {
                    ui.spinner();
                }
                ImageSlot::Failed(message) => {
                    ui.add_space(40.0);
                    ui.vertical_centered(|ui| {
                        ui.label(RichText::new("Cannot show this sample's image").size(18.0));
                        ui.label(message);
                        ui.label("Use N / P or the queue to move on.");
                    });
                }
                ImageSlot::Ready(texture, size) => canvas_view::show(ui, texture, *size, sample),
            }
        });
    }
}
