//! The sample history panel (every role): each round with its revision's thumbnail, who
//! submitted and when, the time spent, every vote and comment with its time, late votes
//! marked, conflicting revisions flagged, category changes and reopenings. The current
//! round's votes stay hidden from a reviewer who has not voted yet (blind review).

use std::collections::HashMap;

use egui::{Color32, ColorImage, RichText, TextureHandle, TextureOptions, Ui};

use regseg_core::mask::Mask;
use regseg_core::mask_store::MaskStore;
use regseg_core::project::Role;
use regseg_workflow::state::{Revision, SampleFlow, VoteRecord};
use regseg_workflow::{Decision, Verdict, WorkflowState};

const THUMB_WIDTH: u32 = 160;

/// Thumbnails by mask hash: a mask never changes, so one upload each.
#[derive(Default)]
pub struct HistoryView {
    thumbs: HashMap<String, Option<TextureHandle>>,
}

/// The mask shrunk to `THUMB_WIDTH`: a thumbnail pixel is set when any pixel it covers is.
/// Unset pixels are transparent, so the thumbnail lies over the sample's image.
pub fn thumbnail(mask: &Mask) -> ColorImage {
    let (w, h) = (mask.width().max(1), mask.height().max(1));
    let tw = THUMB_WIDTH.min(w);
    let th = (h * tw / w).max(1);
    let mut pixels = vec![Color32::TRANSPARENT; (tw * th) as usize];
    for y in 0..h {
        let ty = (y * th / h) as usize;
        let row = mask.row(y);
        for (x, &v) in row.iter().enumerate() {
            if v != 0 {
                let tx = x * tw as usize / w as usize;
                pixels[ty * tw as usize + tx] = THUMB_FILL;
            }
        }
    }
    ColorImage::new([tw as usize, th as usize], pixels)
}

/// The region in a thumbnail: green, see-through enough to show the road under it.
const THUMB_FILL: Color32 = Color32::from_rgba_premultiplied(0, 170, 0, 170);

/// The sample's image dimmed, then the mask over it; a dark ground without an image.
fn draw_thumbnail(ui: &mut Ui, mask: &TextureHandle, backdrop: Option<egui::TextureId>) {
    let (rect, _) = ui.allocate_exact_size(mask.size_vec2(), egui::Sense::hover());
    let uv = egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0));
    let painter = ui.painter_at(rect);
    match backdrop {
        Some(image) => {
            painter.image(image, rect, uv, Color32::from_gray(150));
        }
        None => {
            painter.rect_filled(rect, 0.0, Color32::from_gray(30));
        }
    }
    painter.image(mask.id(), rect, uv, Color32::WHITE);
}

impl HistoryView {
    fn thumb(
        &mut self,
        ctx: &egui::Context,
        masks: &MaskStore,
        hash: &str,
    ) -> Option<&TextureHandle> {
        self.thumbs
            .entry(hash.to_string())
            .or_insert_with(|| {
                masks.get(hash).ok().map(|m| {
                    ctx.load_texture(
                        format!("thumb:{hash}"),
                        thumbnail(&m),
                        TextureOptions::LINEAR,
                    )
                })
            })
            .as_ref()
    }

    pub fn show(
        &mut self,
        ui: &mut Ui,
        token: &str,
        state: &WorkflowState,
        masks: &MaskStore,
        viewer: &str,
        backdrop: Option<egui::TextureId>,
    ) {
        ui.heading("History");
        ui.weak(token);
        let Some(flow) = state.sample(token) else {
            ui.label("No events yet: this sample was never submitted.");
            return;
        };
        ui.label(format!("state {}", flow.state.id()));
        let visible_now = state.visible_votes(token, viewer).len();
        egui::ScrollArea::vertical()
            .auto_shrink([false, false])
            .show(ui, |ui| {
                let latest = flow.revisions.last().map(|r| r.number);
                for rev in flow.revisions.iter().rev() {
                    // The open round's votes follow the blind rule; decided rounds show all.
                    let hide = Some(rev.number) == latest
                        && rev.decision.is_none()
                        && visible_now == 0
                        && !rev.votes.is_empty();
                    // Only a reviewer of someone else's revision can vote to see them.
                    let until = if state.has_role(viewer, Role::Reviewer) && rev.author != viewer {
                        "hidden until you vote"
                    } else {
                        "hidden until the round is decided"
                    };
                    self.revision(ui, masks, rev, hide.then_some(until), false, backdrop);
                    comments(ui, flow, rev.number);
                }
                for c in &flow.conflicts {
                    self.revision(ui, masks, c, None, true, backdrop);
                }
                for ch in &flow.category_changes {
                    ui.label(format!(
                        "{} category {} -> {} by {}",
                        short(&ch.time),
                        ch.from.label(),
                        ch.to.label(),
                        ch.user
                    ));
                }
                for r in &flow.reopenings {
                    ui.colored_label(
                        Color32::from_rgb(255, 170, 0),
                        format!(
                            "{} revision {} reopened by {}: {}",
                            short(&r.time),
                            r.revision,
                            r.user,
                            r.reason
                        ),
                    );
                }
            });
    }

    fn revision(
        &mut self,
        ui: &mut Ui,
        masks: &MaskStore,
        rev: &Revision,
        // Why the votes are hidden, when they are.
        hide_votes: Option<&str>,
        conflict: bool,
        backdrop: Option<egui::TextureId>,
    ) {
        let ctx = ui.ctx().clone();
        egui::Frame::group(ui.style()).show(ui, |ui| {
            ui.horizontal(|ui| {
                if let Some(t) = self.thumb(&ctx, masks, &rev.mask) {
                    draw_thumbnail(ui, t, backdrop);
                } else {
                    ui.colored_label(Color32::from_rgb(255, 110, 110), "mask unreadable");
                }
                ui.vertical(|ui| {
                    let title = if conflict {
                        RichText::new(format!("conflicting revision {}", rev.number))
                            .color(Color32::from_rgb(255, 170, 0))
                    } else {
                        RichText::new(format!("revision {}", rev.number)).strong()
                    };
                    ui.label(title);
                    ui.label(format!(
                        "by {} · {} · {:.0} s · {}",
                        rev.author,
                        short(&rev.time),
                        rev.time_spent,
                        rev.category.label()
                    ));
                    match rev.decision {
                        Some(Decision::Accepted) => {
                            ui.colored_label(Color32::from_rgb(120, 220, 120), "accepted");
                        }
                        Some(Decision::SentBack) => {
                            ui.colored_label(Color32::from_rgb(255, 150, 90), "sent back");
                        }
                        None if !conflict => {
                            ui.weak("in review");
                        }
                        None => {}
                    }
                });
            });
            if let Some(until) = hide_votes {
                ui.weak(format!(
                    "{} vote(s), {until} (blind review)",
                    rev.votes.len()
                ));
            } else {
                for v in &rev.votes {
                    vote(ui, v, false);
                }
            }
            for v in &rev.late_votes {
                vote(ui, v, true);
            }
            // Votes that judged another mask (another copy's revision): kept, not counted.
            for v in &rev.other_mask_votes {
                ui.colored_label(
                    Color32::from_rgb(255, 170, 0),
                    format!(
                        "conflict: {} voted on mask {}…, not this one (not counted)",
                        v.vote.user,
                        v.mask.get(..12).unwrap_or(&v.mask)
                    ),
                );
            }
        });
    }
}

fn vote(ui: &mut Ui, v: &VoteRecord, late: bool) {
    let (tag, colour) = match v.verdict {
        Verdict::Accept => ("accept", Color32::from_rgb(120, 220, 120)),
        Verdict::SendBack => ("send back", Color32::from_rgb(255, 150, 90)),
    };
    ui.horizontal_wrapped(|ui| {
        ui.weak(short(&v.time));
        ui.colored_label(colour, format!("{} {tag}", v.user));
        if late {
            ui.colored_label(Color32::GRAY, "(late, not counted)");
        }
        if !v.comment.is_empty() {
            ui.label(&v.comment);
        }
        if !v.pins.is_empty() {
            ui.weak(super::counted::counted(v.pins.len(), "pin"));
        }
        if !v.scribbles.is_empty() {
            ui.weak(super::counted::counted(v.scribbles.len(), "scribble"));
        }
    });
}

fn comments(ui: &mut Ui, flow: &SampleFlow, revision: u32) {
    for c in flow
        .comments
        .iter()
        .filter(|c| c.revision == Some(revision))
    {
        ui.horizontal_wrapped(|ui| {
            ui.weak(short(&c.time));
            ui.label(format!("{} commented: {}", c.user, c.text));
        });
    }
}

/// `2026-12-13T10:04:05.123Z` -> `2026-12-13 10:04`.
fn short(t: &str) -> String {
    match (t.get(0..10), t.get(11..16)) {
        (Some(d), Some(h)) => format!("{d} {h}"),
        _ => t.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thumbnails_keep_thin_regions_visible() {
        let mut m = Mask::new(1600, 900);
        m.fill_span(450, 800, 801, true);
        let t = thumbnail(&m);
        assert_eq!(t.size, [160, 90]);
        let set = t.pixels.iter().filter(|&&p| p == THUMB_FILL).count();
        assert_eq!(set, 1, "a one-pixel dot still shows");
    }

    /// The thumbnail lies over the sample's image: what is not region lets it through,
    /// and the region itself does not hide the road under it.
    #[test]
    fn thumbnails_let_the_image_show_through() {
        let mut m = Mask::new(1600, 900);
        m.fill_span(450, 0, 800, true);
        let t = thumbnail(&m);
        assert_eq!(t.pixels[0], Color32::TRANSPARENT, "outside the region");
        let inside = t.pixels[45 * 160 + 10];
        assert_eq!(inside, THUMB_FILL);
        assert!(inside.a() < 255, "the region is see-through");
    }
}
