//! The click tool's work for one sample: the engine's per-image context, built on a worker
//! once the superpixels are ready, and each click's region computed on a worker too (the
//! UI never waits). Answers are applied in click order, each as one undo step through the
//! editing session, and only while the mask is still the one the click was made on.
//!
//! The prompt in force lives in the session's history (`EditSession::click_session`), so
//! an undo takes the click's point back with its region; a click still being computed is
//! drawn from here until its answer lands. Each click corrects the answer on screen
//! (`click_region::Start::next`); a click made while earlier ones are still computed
//! computes their answers first on its own worker, and removing a point recomputes the
//! rest from the session's start.

use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Instant;

use crate::task::Task;
use regseg_core::click_region::{self, Click, ClickContext, Prior, Prompt, Start};
use regseg_core::mask::{Mask, PixelRect};
use regseg_core::proposal_cache::ProbabilityMap;
use regseg_core::superpixels::Superpixels;

use super::session::EditSession;

/// One click session: the prompt so far and the mask as it was before its first click.
#[derive(Clone, Debug, PartialEq)]
pub struct ClickSession {
    pub prompt: Prompt,
    pub start: Arc<Mask>,
    /// The start is the model's proposal as taken (Use as mask), untouched since: the
    /// clicks may reshape it (`click_region::Start::first`).
    pub start_is_proposal: bool,
}

/// The model's map for this sample and the weight it is given, when a proposal exists.
#[derive(Clone)]
pub struct PriorInput {
    pub map: Arc<ProbabilityMap>,
    pub weight: f32,
    /// The proposal as it was taken as the mask, if it was.
    pub taken: Option<Arc<Mask>>,
}

enum ContextSlot {
    /// The superpixels are still being computed.
    Waiting,
    Building(Task<ClickContext>),
    Ready(Arc<ClickContext>),
    Failed(String),
}

/// One click (or a removed point, or a box) to answer: its prompt and what it starts from.
#[derive(Clone)]
struct Step {
    prompt: Prompt,
    /// From the session's start, not the answer before (a point was removed).
    from_start: bool,
}

/// A click whose region is being computed.
struct Pending {
    task: Task<(Mask, f64)>,
    session: ClickSession,
    /// The mask on screen when the first click still in flight was made, and the steps
    /// from it to this one's answer (those of the clicks in flight before it, then its own).
    base: Arc<Mask>,
    steps: Vec<Step>,
    /// The session's edit count the answer must find: anything else done to the mask
    /// meanwhile (a stroke, an undo) makes the answer stale.
    base_edits: u64,
}

/// What the tool bar says about the click tool.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ClickStatus {
    pub points: usize,
    pub has_box: bool,
    pub computing: bool,
    /// How long the last answer took on its worker, in milliseconds.
    pub last_ms: Option<f64>,
}

pub struct ClickTool {
    context: ContextSlot,
    pending: VecDeque<Pending>,
    last_ms: Option<f64>,
}

impl Default for ClickTool {
    fn default() -> Self {
        ClickTool {
            context: ContextSlot::Waiting,
            pending: VecDeque::new(),
            last_ms: None,
        }
    }
}

impl ClickTool {
    /// The superpixels are ready: the engine's context for this image is built on a worker.
    pub fn build_context(&mut self, ctx: &egui::Context, rgb: Vec<u8>, sp: Arc<Superpixels>) {
        self.context = ContextSlot::Building(Task::spawn("click context", ctx, move |_| {
            ClickContext::new(&rgb, sp)
        }));
    }

    pub fn superpixels_failed(&mut self, why: &str) {
        self.context = ContextSlot::Failed(format!("no superpixels: {why}"));
    }

    /// Why the tool cannot be used yet (None once it can).
    pub fn unavailable(&self) -> Option<String> {
        match &self.context {
            ContextSlot::Waiting => Some("computing superpixels…".into()),
            ContextSlot::Building(_) => Some("preparing the click tool…".into()),
            ContextSlot::Ready(_) => None,
            ContextSlot::Failed(why) => Some(why.clone()),
        }
    }

    /// Takes finished work: the context, and click answers in order. Returns a message
    /// when a worker failed.
    pub fn poll(&mut self, session: &mut EditSession) -> Option<String> {
        let mut message = None;
        if let ContextSlot::Building(task) = &mut self.context
            && let Some(answer) = task.poll()
        {
            self.context = match answer {
                Ok(c) => ContextSlot::Ready(Arc::new(c)),
                Err(e) => {
                    message = Some(format!("the click tool cannot be used: {e}"));
                    ContextSlot::Failed(e.to_string())
                }
            };
        }
        while let Some(front) = self.pending.front_mut() {
            if front.base_edits != session.edits() {
                // The mask changed under the clicks in flight: their answers are stale.
                self.drop_pending();
                break;
            }
            let Some(answer) = front.task.poll() else {
                break;
            };
            let done = self.pending.pop_front().expect("the front exists");
            match answer {
                Ok((mask, ms)) => {
                    self.last_ms = Some(ms);
                    session.apply_click(&mask, done.session);
                }
                Err(e) => {
                    self.drop_pending();
                    message = Some(format!("the click was not applied: {e}"));
                }
            }
        }
        message
    }

    /// Ctrl+Z while a click is still being computed takes that click back (it was the
    /// latest thing done), not the step before it. Returns whether there was one.
    pub fn undo_pending(&mut self) -> bool {
        match self.pending.pop_back() {
            Some(p) => {
                p.task.cancel();
                true
            }
            None => false,
        }
    }

    fn drop_pending(&mut self) {
        for p in self.pending.drain(..) {
            p.task.cancel();
        }
    }

    /// The click session to draw: the latest click still computing, else the one in force.
    pub fn shown<'a>(&'a self, session: &'a EditSession) -> Option<&'a ClickSession> {
        match self.pending.back() {
            Some(p) => Some(&p.session),
            None => session.click_session().map(|c| c.as_ref()),
        }
    }

    pub fn status(&self, session: &EditSession) -> ClickStatus {
        let shown = self.shown(session);
        ClickStatus {
            points: shown.map_or(0, |s| s.prompt.clicks.len()),
            has_box: shown.is_some_and(|s| s.prompt.bbox.is_some()),
            computing: !self.pending.is_empty(),
            last_ms: self.last_ms,
        }
    }

    /// The session the next click builds on: the one shown, or a new one that starts
    /// from the mask as it is now.
    fn next_session(&self, session: &EditSession, prior: Option<&PriorInput>) -> ClickSession {
        self.shown(session)
            .cloned()
            .unwrap_or_else(|| ClickSession {
                prompt: Prompt::default(),
                start: Arc::new(session.mask().clone()),
                start_is_proposal: prior
                    .and_then(|p| p.taken.as_ref())
                    .is_some_and(|t| t.as_bytes() == session.mask().as_bytes()),
            })
    }

    /// A click at `at` (image pixels): removes the point within `reach` (image pixels) of
    /// it if there is one, else adds a point, "region" when `positive`. Returns false when
    /// the tool is not ready.
    pub fn click(
        &mut self,
        ctx: &egui::Context,
        session: &EditSession,
        at: (f32, f32),
        positive: bool,
        reach: f32,
        prior: Option<PriorInput>,
    ) -> bool {
        let mut next = self.next_session(session, prior.as_ref());
        let from_start = match point_at(&next.prompt.clicks, at, reach) {
            Some(i) => {
                next.prompt.clicks.remove(i);
                true
            }
            None => {
                next.prompt.clicks.push(Click {
                    x: at.0,
                    y: at.1,
                    positive,
                    // Read off the answer on screen, which this click corrects.
                    gap: click_region::gap(session.mask(), at.0, at.1, positive),
                });
                false
            }
        };
        self.spawn(ctx, session, next, from_start, prior)
    }

    /// A box dragged with the tool: outside it is "not region"; it replaces an earlier box.
    pub fn drag_box(
        &mut self,
        ctx: &egui::Context,
        session: &EditSession,
        bbox: PixelRect,
        prior: Option<PriorInput>,
    ) -> bool {
        let mut next = self.next_session(session, prior.as_ref());
        next.prompt.bbox = Some(bbox);
        self.spawn(ctx, session, next, false, prior)
    }

    fn spawn(
        &mut self,
        ctx: &egui::Context,
        session: &EditSession,
        next: ClickSession,
        from_start: bool,
        prior: Option<PriorInput>,
    ) -> bool {
        let ContextSlot::Ready(context) = &self.context else {
            return false;
        };
        let context = Arc::clone(context);
        let step = Step {
            prompt: next.prompt.clone(),
            from_start,
        };
        let (base, steps, base_edits) = match self.pending.back() {
            Some(p) => {
                let mut steps = p.steps.clone();
                steps.push(step);
                (Arc::clone(&p.base), steps, p.base_edits + 1)
            }
            None => (
                Arc::new(session.mask().clone()),
                vec![step],
                session.edits(),
            ),
        };
        let (first, taken) = (Arc::clone(&next.start), next.start_is_proposal);
        let (task_base, task_steps) = (Arc::clone(&base), steps.clone());
        let task = Task::spawn("click region", ctx, move |_| {
            let mut shown = Arc::unwrap_or_clone(task_base);
            let mut ms = 0.0;
            for step in &task_steps {
                let began = Instant::now();
                shown = region(&context, step, (&first, taken), &shown, prior.as_ref());
                ms = began.elapsed().as_secs_f64() * 1e3;
            }
            (shown, ms)
        });
        self.pending.push_back(Pending {
            task,
            session: next,
            base,
            steps,
            base_edits,
        });
        true
    }
}

/// The region for one step, given the session's first start (and whether it is the
/// proposal as taken) and the answer on screen before it; with every point and the box
/// removed, the mask goes back to the session's start. The one call into the engine.
fn region(
    context: &ClickContext,
    step: &Step,
    (first, taken): (&Mask, bool),
    shown: &Mask,
    prior: Option<&PriorInput>,
) -> Mask {
    let prompt = &step.prompt;
    if prompt.clicks.is_empty() && prompt.bbox.is_none() {
        return first.clone();
    }
    let prior = prior.map(|p| Prior {
        map: &p.map,
        weight: p.weight,
    });
    let start = Start::first(first, taken);
    let start = if step.from_start {
        start
    } else {
        start.next(shown)
    };
    click_region::segment(context, prompt, start, prior)
}

/// The point nearest to `at` within `reach`.
fn point_at(clicks: &[Click], at: (f32, f32), reach: f32) -> Option<usize> {
    clicks
        .iter()
        .enumerate()
        .map(|(i, c)| (i, (c.x - at.0).hypot(c.y - at.1)))
        .filter(|&(_, d)| d <= reach)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;
    use regseg_core::superpixels::{self, SlicParams};

    const W: u32 = 64;
    const H: u32 = 48;

    /// A ready tool over a dark road below a light pavement, and its editing session.
    fn ready_tool(ctx: &egui::Context) -> (ClickTool, EditSession) {
        let rgb: Vec<u8> = (0..W * H)
            .flat_map(|i| {
                if i / W > H / 2 {
                    [60, 60, 62]
                } else {
                    [200, 190, 180]
                }
            })
            .collect();
        let sp =
            superpixels::compute(&rgb, W, H, SlicParams::default(), &Default::default()).unwrap();
        let mut tool = ClickTool::default();
        tool.build_context(ctx, rgb, Arc::new(sp));
        let mut session = EditSession::new("t".into(), Mask::new(W, H), None);
        wait(&mut tool, &mut session, |t| t.unavailable().is_none());
        (tool, session)
    }

    fn wait(tool: &mut ClickTool, s: &mut EditSession, until: impl Fn(&ClickTool) -> bool) {
        let deadline = Instant::now() + std::time::Duration::from_secs(20);
        while !until(tool) {
            assert_eq!(tool.poll(s), None);
            assert!(Instant::now() < deadline, "the click tool never answered");
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
    }

    #[test]
    fn answers_land_in_click_order_one_step_each_and_a_stroke_makes_them_stale() {
        let ctx = egui::Context::default();
        let (mut tool, mut s) = ready_tool(&ctx);
        let idle = |t: &ClickTool| t.pending.is_empty();
        // Two clicks before either is answered: two steps, in order.
        assert!(tool.click(&ctx, &s, (20.5, 40.5), true, 1.0, None));
        assert!(tool.click(&ctx, &s, (50.5, 40.5), false, 1.0, None));
        assert_eq!(tool.status(&s).points, 2, "drawn before they are answered");
        wait(&mut tool, &mut s, idle);
        assert_eq!(s.history().len(), 2);
        assert_eq!(s.click_session().unwrap().prompt.clicks.len(), 2);
        assert!(s.undo());
        assert_eq!(s.click_session().unwrap().prompt.clicks.len(), 1);

        // A stroke while a click is computed: its answer is dropped, not applied.
        assert!(tool.click(&ctx, &s, (30.5, 40.5), true, 1.0, None));
        s.begin_stroke((5.0, 5.0), 1.0, true);
        s.end_stroke();
        let painted = s.mask().clone();
        wait(&mut tool, &mut s, idle);
        assert_eq!(s.mask().as_bytes(), painted.as_bytes());
        assert!(
            s.click_session().is_none(),
            "the stroke ended the click session"
        );

        // Undo while a click is computed takes that click back, not the stroke.
        assert!(tool.click(&ctx, &s, (30.5, 40.5), true, 1.0, None));
        assert!(tool.undo_pending());
        assert!(!tool.undo_pending());
        wait(&mut tool, &mut s, idle);
        assert_eq!(s.mask().as_bytes(), painted.as_bytes());
    }

    /// The second click corrects the first one's answer, also when it is made before that
    /// answer lands; removing a point recomputes the others from the session's start.
    #[test]
    fn each_click_corrects_the_answer_before_it_and_a_removed_point_restarts() {
        let ctx = egui::Context::default();
        let (mut tool, mut s) = ready_tool(&ctx);
        let ContextSlot::Ready(context) = &tool.context else {
            unreachable!("the tool is ready")
        };
        let context = Arc::clone(context);
        let idle = |t: &ClickTool| t.pending.is_empty();
        let empty = Mask::new(W, H);
        let (a, b) = ((20.5, 40.5), (50.5, 44.5));
        assert!(tool.click(&ctx, &s, a, true, 1.0, None));
        assert!(tool.click(&ctx, &s, b, false, 1.0, None));
        wait(&mut tool, &mut s, idle);
        let prompt = |clicks: &[Click]| Prompt {
            clicks: clicks.to_vec(),
            bbox: None,
        };
        let clicks = s.click_session().unwrap().prompt.clicks.clone();
        let first = click_region::segment(
            &context,
            &prompt(&clicks[..1]),
            Start::first(&empty, false),
            None,
        );
        let second = click_region::segment(
            &context,
            &prompt(&clicks),
            Start::first(&empty, false).next(&first),
            None,
        );
        assert_eq!(s.mask().as_bytes(), second.as_bytes());
        let from_scratch = click_region::segment(
            &context,
            &prompt(&clicks),
            Start::first(&empty, false),
            None,
        );
        assert_ne!(
            second.as_bytes(),
            from_scratch.as_bytes(),
            "the chain is what is checked, not a cut that ignores the start"
        );

        // Removing the first point: the second alone, from the empty start.
        assert!(tool.click(&ctx, &s, a, true, 1.0, None));
        wait(&mut tool, &mut s, idle);
        let rest = click_region::segment(
            &context,
            &prompt(&clicks[1..]),
            Start::first(&empty, false),
            None,
        );
        assert_eq!(s.click_session().unwrap().prompt.clicks, clicks[1..]);
        assert_eq!(s.mask().as_bytes(), rest.as_bytes());
    }

    #[test]
    fn a_click_keeps_its_gap_to_the_answer_on_screen() {
        let ctx = egui::Context::default();
        let (mut tool, mut s) = ready_tool(&ctx);
        let idle = |t: &ClickTool| t.pending.is_empty();
        assert!(tool.click(&ctx, &s, (20.5, 40.5), true, 1.0, None));
        wait(&mut tool, &mut s, idle);
        // The first click had no answer to correct.
        assert_eq!(s.click_session().unwrap().prompt.clicks[0].gap, None);
        let answer = s.mask().clone();
        assert!(answer.get(50, 40), "the road is region");
        assert!(tool.click(&ctx, &s, (50.5, 40.5), false, 1.0, None));
        wait(&mut tool, &mut s, idle);
        let second = s.click_session().unwrap().prompt.clicks[1];
        let expected = click_region::gap(&answer, 50.5, 40.5, false);
        assert!(expected.is_some());
        assert_eq!(second.gap, expected, "read off the answer it corrected");
    }

    #[test]
    fn the_nearest_point_within_reach_is_found() {
        let clicks = [
            Click {
                x: 10.0,
                y: 10.0,
                positive: true,
                gap: None,
            },
            Click {
                x: 14.0,
                y: 10.0,
                positive: false,
                gap: None,
            },
        ];
        assert_eq!(point_at(&clicks, (13.0, 10.0), 3.0), Some(1));
        assert_eq!(point_at(&clicks, (30.0, 10.0), 3.0), None);
    }
}
