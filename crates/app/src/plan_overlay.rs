//! The Plan toggle (T) of the annotate and review views: the path a car would drive to
//! the region on screen, drawn over the image, and a bird's-eye panel beside the canvas.
//! The plan (`core::plan`, the defaults of `core::plan::for_sample`) runs on a worker
//! thread once the mask has stayed unchanged for a moment, so painting never waits for it;
//! until the new plan arrives the last one stays drawn, dimmed.

use egui::{Color32, Pos2, RichText, Stroke, TextureHandle, TextureOptions, Ui};

use super::annotate::coords::ImageTransform;
use super::task::Task;
use regseg_core::mask::Mask;
use regseg_core::proposal_cache::ProbabilityMap;
use regseg_plan as plan;
use regseg_plan::for_sample::SampleFrame;
use regseg_plan::report::PlanStatus;
use regseg_plan::world::car_rect;
use regseg_plan::{Region, for_sample, render};

/// How long the region must stay unchanged before it is planned again, seconds.
const SETTLE_SECS: f64 = 0.4;
/// Width of the bird's-eye panel, points.
const PANEL_WIDTH: f32 = 260.0;

const PATH_COLOUR: Color32 = Color32::from_rgb(40, 150, 255);
const GOAL_COLOUR: Color32 = Color32::from_rgb(255, 200, 0);

/// What the region on screen is: the sample's token and a number that changes with it
/// (the edit count while annotating, the revision while reviewing).
pub type RegionKey = (String, u64);

/// What one plan is made from; the worker owns it.
pub struct PlanInput {
    /// The sample's boxes and its frame's (`for_sample::frame_of`).
    pub frame: SampleFrame,
    pub region: RegionInput,
}

pub enum RegionInput {
    Mask(Mask),
    /// The model's proposal (stretched over the image of `width` x `height`), and the
    /// threshold the view shows.
    Map {
        map: ProbabilityMap,
        width: u32,
        height: u32,
        threshold: f32,
    },
}

/// A finished plan, as the views draw it.
pub struct PlanPicture {
    pub status: PlanStatus,
    /// One line for the panel: the length, or why there is no path.
    pub summary: String,
    /// The camera's choice and the planner's notes.
    pub notes: Vec<String>,
    /// The path in image pixels.
    pub path: Vec<Pos2>,
    pub goal: Option<Pos2>,
    /// The car's outline where the path ends.
    pub car: Vec<Pos2>,
    birdseye: egui::ColorImage,
}

/// Plans `input` with the shared defaults and draws what the views need.
pub fn compute(input: &PlanInput) -> Result<PlanPicture, String> {
    let values: Vec<f32>;
    let (region, size, threshold) = match &input.region {
        RegionInput::Mask(m) => (Region::Mask(m), (m.width(), m.height()), 0.5),
        RegionInput::Map {
            map,
            width,
            height,
            threshold,
        } => {
            values = map.at_size(*width, *height);
            (Region::Map(&values), (*width, *height), *threshold)
        }
    };
    let req = for_sample::request(&input.frame, region, threshold, size);
    let outcome = plan::plan(&req);
    let cam = &outcome.report.camera.camera;
    let px = |x: f64, z: f64| {
        cam.ground_to_pixel(x, z)
            .map(|(u, v)| Pos2::new(u as f32, v as f32))
    };
    let r = &outcome.report;
    let path: Vec<Pos2> = r.path.iter().filter_map(|p| px(p.x, p.z)).collect();
    let end = r
        .path
        .last()
        .map(|p| plan::geometry::Pose::new(p.x, p.z, p.heading));
    let car = end
        .map(|p| {
            car_rect(&p)
                .corners()
                .iter()
                .filter_map(|c| px(c.0, c.1))
                .collect()
        })
        .unwrap_or_default();
    let summary = match (r.status, r.length_m) {
        (PlanStatus::Solved, Some(len)) => format!("reachable: a {len:.1} m path"),
        (PlanStatus::Approximate, Some(len)) => format!(
            "not reached: the closest path ({len:.1} m) ends {:.1} m short",
            r.goal_gap_m.unwrap_or(f64::NAN)
        ),
        (status, _) => format!(
            "{}: {}",
            status.as_str().replace('_', " "),
            r.reason.as_deref().unwrap_or("no path")
        ),
    };
    // The report's notes open with the camera's (`PlanReport::new`): once, not twice.
    let notes = r.notes.clone();
    let (w, h, rgba) = render::birds_eye_rgba(&outcome).map_err(|e| format!("{e:#}"))?;
    Ok(PlanPicture {
        status: r.status,
        summary,
        notes,
        path,
        goal: r.goal.as_ref().and_then(|g| px(g.pose.x, g.pose.z)),
        car,
        birdseye: egui::ColorImage::from_rgba_premultiplied([w as usize, h as usize], &rgba),
    })
}

struct Shown {
    key: RegionKey,
    picture: PlanPicture,
    texture: TextureHandle,
}

/// The toggle, the worker and the last plan.
#[derive(Default)]
pub struct PlanOverlay {
    pub enabled: bool,
    /// The region key last seen and when it changed (the settle clock).
    seen: Option<(RegionKey, f64)>,
    running: Option<(RegionKey, Task<Result<PlanPicture, String>>)>,
    shown: Option<Shown>,
    failed: Option<(RegionKey, String)>,
}

impl PlanOverlay {
    /// Whether the plan drawn is the one of the region on screen.
    pub fn is_current(&self, key: &RegionKey) -> bool {
        self.shown.as_ref().is_some_and(|s| &s.key == key)
    }

    /// The plan drawn now, if any.
    pub fn picture(&self) -> Option<&PlanPicture> {
        self.shown.as_ref().map(|s| &s.picture)
    }

    /// Takes a finished plan, and starts the next one once the region has settled.
    /// `input` is asked for only when a plan starts (`None`: nothing to plan yet).
    pub fn update(
        &mut self,
        ctx: &egui::Context,
        key: RegionKey,
        input: impl FnOnce() -> Option<PlanInput>,
    ) {
        if let Some((done_key, task)) = &mut self.running
            && let Some(answer) = task.poll()
        {
            let done_key = done_key.clone();
            self.running = None;
            match answer.map_err(|e| e.to_string()).and_then(|r| r) {
                Ok(picture) => {
                    let texture = ctx.load_texture(
                        "plan:birdseye",
                        picture.birdseye.clone(),
                        TextureOptions::LINEAR,
                    );
                    self.failed = None;
                    self.shown = Some(Shown {
                        key: done_key,
                        picture,
                        texture,
                    });
                }
                Err(why) => self.failed = Some((done_key, why)),
            }
        }
        if !self.enabled
            || self.is_current(&key)
            || self.failed.as_ref().is_some_and(|(k, _)| k == &key)
        {
            return;
        }
        let now = ctx.input(|i| i.time);
        let since = match &self.seen {
            Some((k, at)) if k == &key => now - at,
            _ => {
                self.seen = Some((key.clone(), now));
                0.0
            }
        };
        if self.running.is_some() {
            return;
        }
        // A new sample plans at once; edits of the same one wait until they settle.
        let same_sample = self.shown.as_ref().is_some_and(|s| s.key.0 == key.0);
        if same_sample && since < SETTLE_SECS {
            ctx.request_repaint_after(std::time::Duration::from_secs_f64(SETTLE_SECS - since));
            return;
        }
        let Some(input) = input() else {
            return;
        };
        let task = Task::spawn("plan", ctx, move |_| compute(&input));
        self.running = Some((key, task));
    }

    /// Forgets the plan of another sample (so its path is not drawn over this one).
    pub fn forget_unless(&mut self, token: &str) {
        if self.shown.as_ref().is_some_and(|s| s.key.0 != token) {
            self.shown = None;
        }
    }

    /// The path, the goal and the car's outline at the end, over the image.
    pub fn draw_on_image(&self, painter: &egui::Painter, t: &ImageTransform, token: &str) {
        let Some(s) = self
            .shown
            .as_ref()
            .filter(|s| self.enabled && s.key.0 == token)
        else {
            return;
        };
        // A plan of an earlier state of the mask is drawn dimmed until the new one comes.
        let fresh = self.running.is_none() && self.seen.as_ref().is_none_or(|(k, _)| k == &s.key);
        let alpha = if fresh { 255 } else { 110 };
        let p = &s.picture;
        let screen: Vec<Pos2> = p.path.iter().map(|q| t.to_screen(*q)).collect();
        if screen.len() >= 2 {
            painter.add(egui::Shape::line(
                screen.clone(),
                Stroke::new(7.0, Color32::from_black_alpha(alpha / 2)),
            ));
            painter.add(egui::Shape::line(
                screen,
                Stroke::new(4.0, PATH_COLOUR.gamma_multiply_u8(alpha)),
            ));
        }
        if p.car.len() == 4 {
            let car: Vec<Pos2> = p.car.iter().map(|q| t.to_screen(*q)).collect();
            painter.add(egui::Shape::closed_line(
                car,
                Stroke::new(2.0, Color32::WHITE.gamma_multiply_u8(alpha)),
            ));
        }
        if let Some(g) = p.goal {
            painter.circle(
                t.to_screen(g),
                7.0,
                GOAL_COLOUR.gamma_multiply_u8(alpha),
                Stroke::new(1.5, Color32::BLACK),
            );
        }
    }

    /// The bird's-eye panel at the right of `ui` (before the canvas takes the rest).
    pub fn side_panel(&self, ui: &mut Ui, id: &str, token: &str) {
        if !self.enabled {
            return;
        }
        egui::Panel::right(id.to_string())
            .resizable(false)
            .exact_size(PANEL_WIDTH)
            .show(ui, |ui| {
                ui.label(RichText::new("Plan").strong());
                let shown = self.shown.as_ref().filter(|s| s.key.0 == token);
                match (shown, &self.failed) {
                    (_, Some((k, why))) if k.0 == token => {
                        ui.colored_label(Color32::from_rgb(255, 120, 90), why);
                    }
                    (None, _) => {
                        ui.horizontal(|ui| {
                            ui.spinner();
                            ui.label("planning…");
                        });
                    }
                    (Some(s), _) => {
                        let colour = match s.picture.status {
                            PlanStatus::Solved => Color32::from_rgb(120, 220, 120),
                            _ => Color32::from_rgb(255, 170, 90),
                        };
                        ui.colored_label(colour, &s.picture.summary);
                        if self.running.is_some() {
                            ui.weak("replanning…");
                        }
                        let size = s.texture.size_vec2();
                        let width = ui.available_width();
                        ui.add(
                            egui::Image::new((s.texture.id(), size * (width / size.x)))
                                .alt_text("bird's-eye view of the plan"),
                        )
                        .on_hover_text(
                            "from above, 0.1 m a pixel, 50 m wide and 60 m deep: green the \
                             region, red the obstacles, blue the path, white the car's outline \
                             every 3 m, yellow the car now and the goal",
                        );
                        for n in &s.picture.notes {
                            ui.weak(n);
                        }
                    }
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_road_patch_gives_a_path_on_the_image_and_an_empty_mask_says_why_not() {
        let mut m = Mask::new(1600, 900);
        for y in 560..600 {
            for x in 700..900 {
                m.set(x, y, true);
            }
        }
        let input = PlanInput {
            frame: SampleFrame::default(),
            region: RegionInput::Mask(m),
        };
        let p = compute(&input).unwrap();
        assert_eq!(p.status, PlanStatus::Solved, "{}", p.summary);
        assert!(p.path.len() > 10);
        let g = p.goal.unwrap();
        assert!(
            (700.0..900.0).contains(&g.x) && (555.0..605.0).contains(&g.y),
            "{g:?}"
        );
        assert_eq!(p.birdseye.size, [500, 595]);
        let empty = PlanInput {
            frame: SampleFrame::default(),
            region: RegionInput::Mask(Mask::new(1600, 900)),
        };
        let p = compute(&empty).unwrap();
        assert_eq!(p.status, PlanStatus::NoGoal);
        assert!(
            p.path.is_empty() && p.summary.starts_with("no goal"),
            "{}",
            p.summary
        );
    }
}
