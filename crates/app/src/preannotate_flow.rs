//! Pre-annotation in the annotate view: **Pre-annotate** (M) asks the model for the shown
//! sample's proposal (and the next samples' in the queue, so they are ready on N); the
//! answer shows as a heatmap over the image with a threshold slider; **Use as mask** (U)
//! takes `p > threshold` as the mask, one undo step, to edit with every tool. A submit of
//! a sample whose mask started from a proposal records the model, the threshold and the
//! share of pixels changed by hand.
//!
//! The model is the project's setting (Dashboard, Model tab), else its
//! `models/preannotate.model` when there is one, else the shipped demo model
//! (`assets/models/demo.model`); the worker (`proposals.rs`) loads it on the first
//! request, and starts again when the setting changes.

use std::collections::HashMap;
use std::path::Path;

use egui::{TextureHandle, TextureOptions};

use super::annotate::outline::outline_pixels;

use regseg_core::data_home::data_home;
use regseg_core::imagery::Imagery;
use regseg_core::mask::Mask;
use regseg_core::project::Settings;
use regseg_core::project_models::{self, ModelChoice};
use regseg_core::proposal_cache::ProbabilityMap;
use regseg_model::model_header::synthetic_only;
use regseg_model::torchscript::CodeConsent;
use regseg_workflow::Source;
use regseg_workflow::trusted_code::TrustedCode;

use super::proposals::{self, Proposal, Proposals, Request};
use super::task::waker;

/// A proposal taken as the mask, for the submit's record.
struct Taken {
    digest: String,
    threshold: f32,
    mask: std::sync::Arc<Mask>,
}

/// The shown proposal's textures, for one sample at one threshold.
struct Heatmap {
    token: String,
    threshold: f32,
    size: [u32; 2],
    heat: TextureHandle,
    /// The edge of p > threshold at the image's size.
    edge: TextureHandle,
}

/// What the toolbar asks for this frame.
#[derive(Debug, PartialEq)]
pub(super) enum PreAction {
    None,
    /// Ask for the shown sample (and its neighbours).
    Request,
    Cancel,
    UseProposal,
}

pub(super) struct PreannotateFlow {
    proposals: Option<Proposals>,
    /// Once asked for, moving to another sample asks for its proposal too.
    active: bool,
    pub(super) threshold: f32,
    pub(super) show_heatmap: bool,
    /// The heatmap texture of the shown sample, and the threshold it was drawn for.
    heatmap: Option<Heatmap>,
    taken: HashMap<String, Taken>,
    /// Where proposals are cached (default: the data home's `proposals/`).
    pub(super) cache_root: Option<std::path::PathBuf>,
    /// Why the last request was not started (no data home), shown in the model bar.
    refused: Option<String>,
    /// The TorchScript module the user just said yes to (taken by the next start).
    granted: Option<std::path::PathBuf>,
    /// Where yeses to TorchScript modules are kept (default: the data home's).
    pub(super) trusted: Option<TrustedCode>,
    /// When the shown sample's proposal was last asked for (the wait is shown).
    asked_at: Option<std::time::Instant>,
}

impl Default for PreannotateFlow {
    fn default() -> Self {
        PreannotateFlow {
            proposals: None,
            active: false,
            threshold: 0.5,
            show_heatmap: true,
            heatmap: None,
            taken: HashMap::new(),
            cache_root: None,
            refused: None,
            granted: None,
            trusted: None,
            asked_at: None,
        }
    }
}

/// The model the app pre-annotates with for a project.
pub fn model_for(project_root: &Path, settings: &Settings) -> ModelChoice {
    project_models::choose(project_root, settings).unwrap_or_else(|| ModelChoice {
        path: regseg_model::preannotate::shipped_demo_model(),
        sha256: None,
        origin: "the shipped demo model",
    })
}

impl PreannotateFlow {
    /// Takes the worker's answers; starts the worker on first use.
    pub(super) fn poll(&mut self, ctx: &egui::Context) {
        if let Some(p) = &mut self.proposals {
            let before = p.default_threshold;
            p.poll();
            if before.is_none()
                && let Some(t) = p.default_threshold
            {
                self.threshold = t as f32;
            }
            if p.busy() {
                // The spinner and elapsed time move while the worker runs.
                ctx.request_repaint_after(std::time::Duration::from_millis(100));
            }
        }
    }

    /// Asks for `first` (the shown sample) and `then` (its neighbours).
    pub(super) fn request(
        &mut self,
        ctx: &egui::Context,
        project_root: &Path,
        settings: &Settings,
        first: Request,
        then: Vec<Request>,
    ) {
        self.active = true;
        self.asked_at = Some(std::time::Instant::now());
        let cache_root = match &self.cache_root {
            Some(dir) => dir.clone(),
            None => match data_home() {
                Ok(home) => home.join("proposals"),
                Err(e) => {
                    self.refused = Some(e.to_string());
                    return;
                }
            },
        };
        let choice = model_for(project_root, settings);
        // The user's yes to a TorchScript module, for this start only.
        let yes = self.granted.take().is_some_and(|p| p == choice.path);
        if self
            .proposals
            .as_ref()
            .is_some_and(|p| *p.model() != choice || (yes && p.needs_yes.is_some()))
        {
            // The project's model changed (its proposals are another model's), or the
            // module waiting for a yes got it.
            self.proposals = None;
            self.heatmap = None;
        }
        if self.proposals.is_none() {
            let consent = match CodeConsent::remembered_in(yes, self.trusted.as_ref()) {
                Ok(c) => c,
                Err(e) => {
                    self.refused = Some(e.to_string());
                    return;
                }
            };
            self.proposals = Some(Proposals::start(choice, consent, cache_root, waker(ctx)));
        }
        self.refused = None;
        let Some(p) = self.proposals.as_mut() else {
            return;
        };
        p.request(Some(first), then);
    }

    /// Whether moving to a sample should ask for its proposal.
    pub(super) fn active(&self) -> bool {
        self.active
    }

    pub(super) fn cancel(&mut self) {
        if let Some(p) = &mut self.proposals {
            p.cancel();
        }
        // A module waiting for a yes got a no: the next request asks again.
        if self
            .proposals
            .as_ref()
            .is_some_and(|p| p.needs_yes.is_some())
        {
            self.proposals = None;
        }
        self.active = false;
    }

    fn proposal(&self, token: &str) -> Option<&Proposal> {
        self.proposals.as_ref()?.by_token.get(token)
    }

    /// The shown sample's ready map, if any.
    pub(super) fn ready_map(&self, token: &str) -> Option<&std::sync::Arc<ProbabilityMap>> {
        match self.proposal(token)? {
            Proposal::Ready { map, .. } => Some(map),
            _ => None,
        }
    }

    /// The heatmap texture to draw over `token`'s image and the outline of what U takes
    /// (p above the threshold, at the image's `size`): at a low threshold the heat is too
    /// faint to see, the outline never is. Both are remade when the threshold moves.
    pub(super) fn heatmap_for(
        &mut self,
        ctx: &egui::Context,
        token: &str,
        size: Option<[u32; 2]>,
    ) -> Option<(egui::TextureId, egui::TextureId)> {
        if !self.show_heatmap {
            return None;
        }
        // Not cloned each frame: the map is looked at only when the textures are remade.
        let map = self.ready_map(token)?;
        let [w, h] = size.unwrap_or([map.size as u32; 2]);
        let stale = !matches!(&self.heatmap,
            Some(m) if m.token == token && m.threshold == self.threshold && m.size == [w, h]);
        if stale {
            let rgba = proposals::heatmap_rgba(map, self.threshold);
            let image = egui::ColorImage::from_rgba_unmultiplied([map.size, map.size], &rgba);
            let taken = proposals::mask_from(map, self.threshold, w, h);
            let heat = ctx.load_texture(format!("heatmap:{token}"), image, TextureOptions::LINEAR);
            let edge = ctx.load_texture(
                format!("proposal-edge:{token}"),
                outline_pixels(&taken),
                TextureOptions::NEAREST,
            );
            self.heatmap = Some(Heatmap {
                token: token.to_string(),
                threshold: self.threshold,
                size: [w, h],
                heat,
                edge,
            });
        }
        self.heatmap.as_ref().map(|h| (h.heat.id(), h.edge.id()))
    }

    /// The proposal as a mask of `size`, remembered for the submit.
    pub(super) fn take(&mut self, token: &str, size: [u32; 2]) -> Option<Mask> {
        let digest = self.proposals.as_ref()?.digest.clone()?;
        let map = self.ready_map(token)?;
        let mask = proposals::mask_from(map, self.threshold, size[0], size[1]);
        self.taken.insert(
            token.to_string(),
            Taken {
                digest,
                threshold: self.threshold,
                mask: std::sync::Arc::new(mask.clone()),
            },
        );
        Some(mask)
    }

    /// The proposal as it was taken as `token`'s mask, if it was (the click tool may
    /// reshape a start that is still this).
    pub(super) fn taken_mask(&self, token: &str) -> Option<std::sync::Arc<Mask>> {
        self.taken
            .get(token)
            .map(|t| std::sync::Arc::clone(&t.mask))
    }

    /// Where a submitted mask came from: the model, if its proposal was taken for this
    /// sample (with the share of pixels changed since), else by hand.
    pub(super) fn source_of(&self, token: &str, submitted: &Mask) -> Source {
        match self.taken.get(token) {
            Some(t)
                if t.mask.width() == submitted.width() && t.mask.height() == submitted.height() =>
            {
                let changed = t
                    .mask
                    .as_bytes()
                    .iter()
                    .zip(submitted.as_bytes())
                    .filter(|(a, b)| a != b)
                    .count();
                let total = submitted.as_bytes().len().max(1);
                Source::Model {
                    id: t.digest.clone(),
                    edited: changed as f64 / total as f64,
                    threshold: Some(f64::from(t.threshold)),
                }
            }
            _ => Source::Manual,
        }
    }

    /// After a submit: the next revision starts from the submitted mask, not the proposal.
    pub(super) fn submitted(&mut self, token: &str) {
        self.taken.remove(token);
    }

    /// The model bar above the canvas: Pre-annotate / Cancel, what the model is doing,
    /// the heatmap switch, the threshold and Use as mask.
    pub(super) fn toolbar(
        &mut self,
        ui: &mut egui::Ui,
        token: &str,
        block: Option<&str>,
        imagery: Option<Imagery>,
    ) -> PreAction {
        let mut action = PreAction::None;
        // A TorchScript module (the project's own included) waits for the user's yes.
        if let Some((why, path)) = self
            .proposals
            .as_ref()
            .and_then(|p| Some((p.needs_yes.clone()?, p.model_path().clone())))
        {
            ui.horizontal_wrapped(|ui| {
                ui.colored_label(
                    egui::Color32::from_rgb(255, 190, 80),
                    format!("{why}. Load it?"),
                );
                if ui
                    .button("Load and run it")
                    .on_hover_text("only for a module you trust: it runs with your rights")
                    .clicked()
                {
                    self.granted = Some(path);
                    action = PreAction::Request;
                }
                if ui.button("Cancel").clicked() {
                    action = PreAction::Cancel;
                }
            });
            return action;
        }
        if let Some(notice) = self
            .proposals
            .as_ref()
            .and_then(|p| mismatch_notice(p, imagery))
        {
            ui.colored_label(egui::Color32::from_rgb(255, 190, 80), notice);
        }
        ui.horizontal(|ui| {
            let state = self.proposal(token).cloned();
            let running = matches!(state, Some(Proposal::Queued | Proposal::Running { .. }));
            if running {
                ui.spinner();
                let what = match &state {
                    Some(Proposal::Running { since }) => {
                        format!(
                            "the model is working ({:.1} s)",
                            since.elapsed().as_secs_f32()
                        )
                    }
                    // The first proposal waits for the model to load: say for how long.
                    _ => match self.asked_at {
                        Some(at) => format!(
                            "waiting for the model… ({:.1} s)",
                            at.elapsed().as_secs_f32()
                        ),
                        None => "waiting for the model…".to_string(),
                    },
                };
                ui.label(what);
                if ui
                    .button("Cancel")
                    .on_hover_text("Stop pre-annotating: nothing half-done is kept")
                    .clicked()
                {
                    action = PreAction::Cancel;
                }
            } else if ui
                .button("Pre-annotate (M)")
                .on_hover_text("Ask the model for this sample's region (and the next samples')")
                .clicked()
            {
                action = PreAction::Request;
            }
            match &state {
                Some(Proposal::Ready {
                    seconds, from_disk, ..
                }) => {
                    ui.label(if *from_disk {
                        "proposal ready (cached)".to_string()
                    } else {
                        format!("proposal ready ({seconds:.2} s)")
                    });
                    ui.checkbox(&mut self.show_heatmap, "heatmap");
                    ui.add(
                        egui::Slider::new(&mut self.threshold, 0.05..=0.95)
                            .step_by(0.05)
                            .text("threshold"),
                    )
                    .on_hover_text("Pixels above this probability become the mask");
                    let use_it = ui
                        .add_enabled(block.is_none(), egui::Button::new("Use as mask (U)"))
                        .on_hover_text("Replace the mask with p > threshold (one undo step)")
                        .on_disabled_hover_text(block.unwrap_or_default());
                    if use_it.clicked() {
                        action = PreAction::UseProposal;
                    }
                }
                Some(Proposal::Failed(why)) => {
                    ui.colored_label(
                        ui.visuals().error_fg_color,
                        format!("pre-annotation failed: {why}"),
                    );
                }
                _ => {}
            }
            if let Some(e) = &self.refused {
                ui.colored_label(ui.visuals().error_fg_color, e);
            }
            if let Some(e) = self.proposals.as_ref().and_then(|p| p.model_error.as_ref())
                && !matches!(state, Some(Proposal::Failed(_)))
            {
                ui.colored_label(ui.visuals().error_fg_color, e);
            }
        });
        action
    }
}

/// What the model bar says when the loaded model learned only from synthetic scenes and
/// the project's images are photos: its proposals will not be of use there.
fn mismatch_notice(p: &Proposals, imagery: Option<Imagery>) -> Option<String> {
    p.digest.as_ref()?;
    let photos = matches!(imagery, Some(Imagery::Photos | Imagery::Mixed));
    if !photos || synthetic_only(p.trained_on.as_deref()) != Some(true) {
        return None;
    }
    Some(format!(
        "This model learned only from synthetic scenes ({}), and this project's images are \
         {}: expect its proposals to miss. Fine-tune it on the accepted samples (Dashboard, \
         Model tab) or import the authors' weights (regseg model import-reference).",
        p.trained_on
            .iter()
            .flatten()
            .map(|s| s.data.as_str())
            .collect::<Vec<_>>()
            .join("; then "),
        imagery.map_or("photos", Imagery::describe),
    ))
}
