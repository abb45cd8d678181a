//! The planner's budget (issue 16): RRT* with Dubins steering, 2,000 iterations (target
//! median <= 100 ms), the holonomic point robot (<= 20 ms), and filling the ground grid
//! from a 1600 x 900 mask (<= 5 ms). Cases are synthetic scenes (every object, the road)
//! whose direct motion is blocked, so every run spends its whole iteration budget; and
//! a 10 m lane with 10 obstacles, as the erdos-project RRT* planner reports on. And the
//! parking manoeuvre (Hybrid A*) on the scenes forward RRT* leaves unreached.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use regseg_plan as plan;
use regseg_plan::geometry::{OrientedRect, Pose};
use regseg_plan::grid::{GridSpec, Projection};
use regseg_plan::parking;
use regseg_plan::rrt_star::{self, PlannerConfig};
use regseg_plan::steer::Steering;
use regseg_plan::world::{Robot, World};
use regseg_plan::{boxes, goal};
use regseg_synth as synth;

/// (world, start, goal) for synthetic scenes where the direct motion is not free.
fn cases(robot: Robot, steering: Steering, n: usize) -> Vec<(World, Pose, Pose)> {
    let mut out = Vec::new();
    for i in 0..400u64 {
        if out.len() == n {
            break;
        }
        let s = synth::scene_geometry(20_260_016, i, (1600, 900));
        let Some(c) = s.commands.first() else {
            continue;
        };
        let cam = &s.camera;
        let projection = Projection::new(GridSpec::default(), cam);
        let extra = if robot == Robot::Point {
            plan::world::CAR_WIDTH / 2.0
        } else {
            0.0
        };
        let obstacles: Vec<OrientedRect> = s
            .objects
            .iter()
            .filter_map(|o| {
                let b = regseg_core::sample::Box3d {
                    translation: o.translation,
                    size: o.size,
                    rotation: o.rotation,
                };
                boxes::footprint(&b, cam)
            })
            .map(|f| f.inflated(plan::DEFAULT_MARGIN + extra))
            .collect();
        let off_road = plan::off_road_cells(&projection, &s.road);
        let world = World::new(projection.spec, robot, obstacles, Some(off_road));
        let grid = projection.sample_mask(&c.region);
        let start = plan::start_pose();
        if !world.pose_free(&start) {
            continue;
        }
        let Ok(g) = goal::choose_goal(
            &grid,
            0.5,
            &world,
            &start,
            goal::GoalMode::RegionCentroid,
            None,
        ) else {
            continue;
        };
        let direct_free = steering
            .connect(start, g.pose)
            .is_some_and(|m| world.motion_free(&m));
        if !direct_free {
            out.push((world, start, g.pose));
        }
    }
    out
}

/// A 10 m lane, 59 m long, with 10 staggered 2 x 4.5 m obstacles; the goal at its end.
fn lane(robot: Robot) -> (World, Pose, Pose) {
    let spec = GridSpec::default();
    let off: Vec<bool> = (0..spec.len())
        .map(|i| spec.centre(i).0.abs() > 5.0)
        .collect();
    let extra = if robot == Robot::Point {
        plan::world::CAR_WIDTH / 2.0
    } else {
        0.0
    };
    let obstacles = (0..10)
        .map(|k| {
            let x = if k % 2 == 0 { -2.2 } else { 2.2 };
            OrientedRect::new(
                x,
                8.0 + 4.8 * k as f64,
                std::f64::consts::FRAC_PI_2,
                2.25,
                1.0,
            )
            .inflated(0.3 + extra)
        })
        .collect();
    let world = World::new(spec, robot, obstacles, Some(off));
    (
        world,
        plan::start_pose(),
        Pose::new(0.0, 57.0, std::f64::consts::FRAC_PI_2),
    )
}

fn planners(c: &mut Criterion) {
    let mut g = c.benchmark_group("plan");
    g.sample_size(20);
    for (name, robot, steering) in [
        (
            "dubins_rrt_star_2000",
            Robot::Car,
            Steering::Dubins { radius: 5.0 },
        ),
        ("holonomic_rrt_star_2000", Robot::Point, Steering::Holonomic),
    ] {
        let cases = cases(robot, steering, 8);
        assert!(
            !cases.is_empty(),
            "no synthetic case with a blocked direct motion"
        );
        let mut k = 0usize;
        g.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) % cases.len();
                let (w, s, goal) = &cases[k];
                black_box(rrt_star::plan(
                    w,
                    *s,
                    *goal,
                    &PlannerConfig::new(steering, k as u64),
                ))
            })
        });
        let (w, s, goal) = lane(robot);
        g.bench_function(format!("{name}_lane_10_obstacles"), |b| {
            b.iter(|| {
                black_box(rrt_star::plan(
                    &w,
                    s,
                    goal,
                    &PlannerConfig::new(steering, 1),
                ))
            })
        });
    }
    // The parking manoeuvre, on the scenes whose goal forward RRT* leaves unreached.
    let dubins = Steering::Dubins { radius: 5.0 };
    let blocked = cases(Robot::Car, dubins, 400);
    if std::env::args().any(|a| a == "--bench") {
        per_run_spread(&blocked, dubins);
    }
    let left: Vec<_> = blocked
        .into_iter()
        .filter(|(w, s, goal)| !rrt_star::plan(w, *s, *goal, &PlannerConfig::new(dubins, 0)).solved)
        .collect();
    let cfg = parking::ParkingConfig::new(5.0);
    let found: Vec<_> = left
        .into_iter()
        .filter(|(w, s, goal)| parking::plan(w, *s, *goal, &cfg).is_some())
        .collect();
    eprintln!(
        "parking: {} scenes RRT* leaves that the manoeuvre reaches",
        found.len()
    );
    let mut k = 0usize;
    g.bench_function("parking_manoeuvre_after_rrt_star", |b| {
        b.iter(|| {
            k = (k + 1) % found.len().max(1);
            found
                .get(k)
                .map(|(w, s, goal)| black_box(parking::plan(w, *s, *goal, &cfg)))
        })
    });
    let scene = synth::scene_geometry(20_260_016, 0, (1600, 900));
    let cam = &scene.camera;
    let region = scene
        .commands
        .first()
        .map(|c| c.region.clone())
        .unwrap_or_else(|| scene.road.clone());
    g.bench_function("grid_fill_1600x900", |b| {
        b.iter(|| {
            let p = Projection::new(GridSpec::default(), cam);
            black_box(p.sample_mask(&region))
        })
    });
    g.finish();
}

/// The budget also sets a p95 (<= 400 ms) for one sample's Dubins RRT*, which
/// criterion's batch means do not give: time one plan on each blocked scene and print
/// the spread (only under `cargo bench`, not the test run's single pass).
fn per_run_spread(cases: &[(World, Pose, Pose)], steering: Steering) {
    let mut ms: Vec<f64> = cases
        .iter()
        .enumerate()
        .map(|(k, (w, s, goal))| {
            let t = std::time::Instant::now();
            black_box(rrt_star::plan(
                w,
                *s,
                *goal,
                &PlannerConfig::new(steering, k as u64),
            ));
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    if ms.is_empty() {
        return;
    }
    ms.sort_by(f64::total_cmp);
    let at = |q: f64| ms[((ms.len() - 1) as f64 * q).round() as usize];
    eprintln!(
        "dubins_rrt_star_2000, one plan on each of {} blocked scenes: median {:.1} ms, p95 {:.1} ms, max {:.1} ms",
        ms.len(),
        at(0.5),
        at(0.95),
        at(1.0)
    );
}

criterion_group!(benches, planners);
criterion_main!(benches);
