//! The Plan toggle (T): on the sample project's revisions the annotate view draws a path
//! to the mask and the bird's-eye panel, plans a newly opened sample at once (an empty
//! mask has no goal) and an edit once it settles, and the review view plans the revision
//! under review.

use egui::{Event, Key, Modifiers, PointerButton, pos2};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use regseg_app::{RegsegApp, View};
use regseg_core::project::Project;
use regseg_core::sample_state::SampleState;
use regseg_plan::report::PlanStatus;
use regseg_workflow::Workflow;

use crate::common::app::{open_app, sample_copy, shows, step_until};

/// Steps until the shown view's plan has this status (the worker takes a moment).
fn step_until_plan(harness: &mut Harness<'_, RegsegApp>, want: PlanStatus) {
    for _ in 0..1000 {
        harness.step();
        if harness
            .state()
            .plan_picture()
            .is_some_and(|p| p.status == want)
        {
            harness.step();
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    panic!(
        "the plan never reached {want:?}: {:?}",
        harness
            .state()
            .plan_picture()
            .map(|p| (&p.status, &p.summary))
    );
}

/// A click on image point (x, y).
fn click_image(harness: &mut Harness<'_, RegsegApp>, x: f32, y: f32) {
    let at = harness
        .state()
        .canvas_transform()
        .unwrap()
        .to_screen(pos2(x, y));
    harness.hover_at(at);
    harness.step();
    for pressed in [true, false] {
        harness.event(Event::PointerButton {
            pos: at,
            button: PointerButton::Primary,
            pressed,
            modifiers: Modifiers::NONE,
        });
        harness.step();
    }
    // Past the double-click window, so the next click is a click of its own.
    std::thread::sleep(std::time::Duration::from_millis(320));
    harness.step();
}

fn token_in(project: &Project, state: SampleState, command: &str) -> String {
    let wf = Workflow::open(project, None).unwrap();
    project
        .samples()
        .iter()
        .find(|s| s.command.contains(command) && wf.state().state_of(&s.token) == state)
        .map(|s| s.token.clone())
        .unwrap_or_else(|| panic!("the sample project has a {state:?} {command:?} command"))
}

#[test]
fn t_plans_the_accepted_park_mask_a_new_sample_at_once_and_an_edit_once_it_settles() {
    let dir = tempfile::tempdir().unwrap();
    let project = sample_copy(dir.path());
    let park = token_in(&project, SampleState::Accepted, "park");
    let fresh = token_in(&project, SampleState::Unannotated, "");
    let mut harness = open_app(project, "ana");
    harness.state_mut().open_sample(&park);
    step_until(&mut harness, "image 1600 x 900");
    assert!(harness.state().plan_picture().is_none(), "off until asked");
    harness.key_press(Key::T);
    step_until_plan(&mut harness, PlanStatus::Solved);
    let p = harness.state().plan_picture().unwrap();
    assert!(p.path.len() > 20, "a path of {} points", p.path.len());
    // The panel prints each note once (the camera's choice opens the report's notes).
    let mut seen = std::collections::HashSet::new();
    assert!(
        p.notes.iter().all(|n| seen.insert(n)),
        "a note twice: {:?}",
        p.notes
    );
    let goal = p.goal.unwrap();
    let mask = harness.state().current_mask().unwrap();
    assert!(
        mask.get(goal.x as u32, goal.y as u32),
        "the goal {goal:?} lies on the mask"
    );
    assert!(shows(&harness, "reachable: a "), "the panel says so");
    assert!(
        harness
            .query_by_label("bird's-eye view of the plan")
            .is_some(),
        "the bird's-eye panel is there"
    );

    // Another sample plans at once: an empty mask has no goal.
    harness.state_mut().open_sample(&fresh);
    step_until(&mut harness, "image 1600 x 900");
    step_until_plan(&mut harness, PlanStatus::NoGoal);
    assert!(shows(&harness, "no goal"));

    // A lasso on the road ahead: replanned once the mask has settled.
    harness.key_press(Key::L);
    harness.step();
    for (x, y) in [
        (700.0, 560.0),
        (900.0, 560.0),
        (900.0, 610.0),
        (700.0, 610.0),
    ] {
        click_image(&mut harness, x, y);
    }
    harness.key_press(Key::Enter);
    harness.step();
    assert!(harness.state().current_mask().unwrap().get(800, 585));
    step_until_plan(&mut harness, PlanStatus::Solved);
    let g = harness.state().plan_picture().unwrap().goal.unwrap();
    assert!(
        (700.0..900.0).contains(&g.x) && (560.0..610.0).contains(&g.y),
        "{g:?}"
    );

    // T again hides it.
    harness.key_press(Key::T);
    harness.step();
    assert!(
        harness
            .query_by_label("bird's-eye view of the plan")
            .is_none()
    );
    assert!(!shows(&harness, "reachable: a "));
}

#[test]
fn the_reviewer_plans_the_revision_under_review() {
    let dir = tempfile::tempdir().unwrap();
    let project = sample_copy(dir.path());
    let mut harness = open_app(project, "rev-lee");
    harness.state_mut().set_view(View::Review);
    let mut shown = None;
    for _ in 0..300 {
        harness.step();
        shown = harness
            .state()
            .review_shown()
            .map(|(t, r)| (t.to_string(), r));
        if shown.is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let (token, rev) = shown.expect("rev-lee has revisions to review");
    harness.key_press(Key::T);
    for _ in 0..1000 {
        harness.step();
        if harness.state().plan_picture().is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let p = harness
        .state()
        .plan_picture()
        .expect("the review view plans the revision");
    let summary = p.summary.clone();
    harness.step();
    assert!(
        shows(&harness, &summary),
        "{token} revision {rev}: {summary}"
    );
    assert!(
        harness
            .query_by_label("bird's-eye view of the plan")
            .is_some()
    );
}
