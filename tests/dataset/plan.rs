//! The downstream planner's acceptance (issue 16): geometry round trips, Talk2Car's
//! calibrations against the real test file, exact Dubins lengths, and on synthetic scenes
//! (exact geometry, every object, the road) the solved rate against a grid A*, an
//! independent dense collision and curvature check, holonomic lengths against the
//! visibility-graph optimum, determinism, and clear statuses for bad input.

use std::collections::HashMap;
use std::f64::consts::FRAC_PI_2;

use rayon::prelude::*;
use regseg_core::camera::Camera;
use regseg_core::mask::Mask;
use regseg_core::sample::{Box2d, Box3d};
use regseg_plan as plan;
use regseg_plan::calibration::{self, CalibrationChoice, ChosenCamera};
use regseg_plan::geometry::{OrientedRect, Pose};
use regseg_plan::goal::GoalMode;
use regseg_plan::grid::{GridSpec, Projection};
use regseg_plan::report::{PlanReport, PlanStatus};
use regseg_plan::rrt_star::PlannerConfig;
use regseg_plan::steer::Steering;
use regseg_plan::world::{CAR_LENGTH, CAR_WIDTH, Robot, START_Z, World};
use regseg_plan::{PlanRequest, Region, boxes};
use regseg_synth as synth;
use serde_json::Value;

fn chosen(camera: Camera) -> ChosenCamera {
    ChosenCamera {
        camera,
        residual_px: None,
        note: None,
    }
}

fn request<'a>(
    cam: Camera,
    region: &'a Mask,
    boxes: Vec<Box3d>,
    road: Option<&'a Mask>,
    steering: Steering,
) -> PlanRequest<'a> {
    PlanRequest {
        camera: chosen(cam),
        region: Region::Mask(region),
        threshold: 0.5,
        boxes,
        road,
        margin: plan::DEFAULT_MARGIN,
        goal_mode: GoalMode::RegionCentroid,
        planner: PlannerConfig::new(steering, 7),
        notes: Vec::new(),
    }
}

/// A ground rectangle rasterised through the camera: pixels whose centre ray hits it.
fn rasterise(cam: &Camera, x0: f64, x1: f64, z0: f64, z1: f64) -> Mask {
    let mut m = Mask::new(cam.width, cam.height);
    for y in 0..cam.height {
        for x in 0..cam.width {
            if let Some((gx, gz)) = cam.pixel_to_ground(x as f64 + 0.5, y as f64 + 0.5)
                && (x0..=x1).contains(&gx)
                && (z0..=z1).contains(&gz)
            {
                m.set(x, y, true);
            }
        }
    }
    m
}

#[test]
fn ground_pixel_ground_round_trips_for_both_calibrations() {
    for cam in [calibration::talk2car_a(), calibration::talk2car_b()] {
        for &(x, z) in &[(0.0, 4.0), (-6.5, 15.0), (9.0, 33.0), (-2.0, 58.0)] {
            let (u, v) = cam.ground_to_pixel(x, z).unwrap();
            let (x2, z2) = cam.pixel_to_ground(u, v).unwrap();
            assert!(
                (x - x2).abs() < 1e-6 && (z - z2).abs() < 1e-6,
                "{}: {x},{z}",
                cam.name
            );
        }
        assert_eq!(cam.pixel_to_ground(800.0, 0.0), None, "sky");
    }
}

#[test]
fn a_rasterised_ground_rectangle_gives_back_its_centroid() {
    let cams = [
        synth::camera::for_image(1600, 900),
        calibration::talk2car_a(),
        calibration::talk2car_b(),
    ];
    for cam in cams {
        let mut tested = 0;
        for z in [6.0, 12.0, 20.0, 30.0, 40.0, 50.0, 55.0] {
            for x in [-4.0, -1.0, 0.0, 3.5] {
                let (x0, x1, z0, z1) = (x - 1.5, x + 1.5, z - 2.0, z + 2.0);
                // Only rectangles the image sees whole: a clipped one has another centroid.
                let seen = [(x0, z0), (x1, z0), (x0, z1), (x1, z1)]
                    .iter()
                    .all(|&(a, b)| {
                        cam.ground_to_pixel(a, b).is_some_and(|(u, v)| {
                            u >= 0.0 && v >= 0.0 && u < cam.width as f64 && v < cam.height as f64
                        })
                    });
                if !seen {
                    continue;
                }
                tested += 1;
                let region = rasterise(&cam, x0, x1, z0, z1);
                let o = plan::plan(&request(
                    cam.clone(),
                    &region,
                    vec![],
                    None,
                    Steering::Holonomic,
                ));
                let g = o
                    .goal
                    .unwrap_or_else(|| panic!("{} ({x}, {z}): {:?}", cam.name, o.report.reason));
                let err = (g.centroid.0 - x).hypot(g.centroid.1 - z);
                let range = x.hypot(z);
                assert!(
                    err <= 0.1 + 0.01 * range,
                    "{} ({x}, {z}): centroid {:?}, error {err:.3} m",
                    cam.name,
                    g.centroid
                );
            }
        }
        assert!(tested >= 20, "{}: {tested} rectangles seen whole", cam.name);
    }
}

fn num(v: &Value) -> Option<f64> {
    v.as_f64()
        .or_else(|| v.as_str().and_then(|s| s.parse().ok()))
}

fn nums<const N: usize>(v: &Value) -> Option<[f64; N]> {
    let a = v.as_array()?;
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(a) {
        *o = num(x)?;
    }
    (a.len() == N).then_some(out)
}

#[test]
fn auto_calibration_reproduces_the_real_2d_boxes() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/talk2car/test_commands.json"
    );
    let file: Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    let (mut unclipped, mut within, mut picked_b) = (0usize, 0usize, 0usize);
    for r in file["commands"].as_array().unwrap() {
        let (Some(t), Some(s), Some(q), Some(b)) = (
            nums::<3>(&r["translation"]),
            nums::<3>(&r["size"]),
            nums::<4>(&r["rotation"]),
            nums::<4>(&r["2d_box"]),
        ) else {
            continue;
        };
        let b3 = Box3d {
            translation: t,
            size: s,
            rotation: q,
        };
        let b2 = Box2d {
            x: b[0],
            y: b[1],
            w: b[2],
            h: b[3],
        };
        // Unclipped: the box keeps a pixel off every image edge, all corners ahead.
        let ahead = boxes::corners(&b3).is_some_and(|c| c.iter().all(|p| p[2] > 0.5));
        if !(ahead && b2.x >= 1.0 && b2.y >= 1.0 && b2.x + b2.w <= 1599.0 && b2.y + b2.h <= 899.0) {
            continue;
        }
        unclipped += 1;
        let c = calibration::choose(CalibrationChoice::Auto, Some(&b3), Some(&b2), (1600, 900));
        picked_b += (c.camera.name == "talk2car_b") as usize;
        within += c.residual_px.is_some_and(|r| r <= 3.0) as usize;
    }
    let rate = within as f64 / unclipped as f64;
    eprintln!(
        "auto calibration: {within} / {unclipped} unclipped boxes within 3 px ({:.1} %), {picked_b} chose B",
        100.0 * rate
    );
    assert!(unclipped > 1500, "{unclipped}");
    assert!(rate >= 0.90, "{:.3}", rate);
    assert!(
        picked_b > unclipped / 4 && picked_b < unclipped * 3 / 4,
        "both calibrations occur: {picked_b} B"
    );
}

#[test]
fn with_no_obstacles_the_path_is_the_exact_dubins_path() {
    use dubins_paths::f64::{DubinsPath, PosRot};
    let world = World::new(GridSpec::default(), Robot::Car, vec![], None);
    let start = Pose::new(0.0, START_Z, FRAC_PI_2);
    for goal in [
        Pose::new(3.4, 25.0, FRAC_PI_2),
        Pose::new(-12.0, 18.0, 2.8),
        Pose::new(8.0, 9.0, 0.2),
    ] {
        let p = plan::rrt_star::plan(
            &world,
            start,
            goal,
            &PlannerConfig::new(Steering::Dubins { radius: 5.0 }, 1),
        );
        let exact = DubinsPath::shortest_from(
            PosRot::from_floats(start.x, start.z, start.heading),
            PosRot::from_floats(goal.x, goal.z, goal.heading),
            5.0,
        )
        .unwrap()
        .length();
        assert!(p.solved);
        assert!((p.length - exact).abs() < 1e-9, "{} vs {exact}", p.length);
    }
}

/// One synthetic case: the first command of a scene, with every object and the road.
struct Case {
    index: u64,
    cam: Camera,
    region: Mask,
    road: Mask,
    boxes: Vec<Box3d>,
}

fn cases(n: u64) -> Vec<Case> {
    (0..n)
        .into_par_iter()
        .filter_map(|i| {
            let s = synth::scene_geometry(20_260_016, i, (1600, 900));
            let c = s.commands.first()?;
            Some(Case {
                index: i,
                cam: s.camera.clone(),
                region: c.region.clone(),
                road: s.road.clone(),
                boxes: s
                    .objects
                    .iter()
                    .map(|o| Box3d {
                        translation: o.translation,
                        size: o.size,
                        rotation: o.rotation,
                    })
                    .collect(),
            })
        })
        .collect()
}

/// Obstacles as the tests see them: footprints grown by the margin (and `extra`).
fn footprints(case: &Case, extra: f64) -> Vec<OrientedRect> {
    case.boxes
        .iter()
        .filter_map(|b| boxes::footprint(b, &case.cam))
        .map(|f| f.inflated(plan::DEFAULT_MARGIN + extra))
        .collect()
}

/// Grid A* for a point robot (the car's centre, kept half its width off obstacles) from
/// just ahead of the car to the goal's cell.
fn point_reaches(spec: &GridSpec, blocked: &[bool], goal: (f64, f64)) -> bool {
    let (Some(s), Some(g)) = (spec.index(0.0, spec.z0 + 0.05), spec.index(goal.0, goal.1)) else {
        return false;
    };
    if blocked[s] || blocked[g] {
        return false;
    }
    let nx = spec.nx as i64;
    let (gx, gz) = ((g % spec.nx) as i64, (g / spec.nx) as i64);
    pathfinding::prelude::astar(
        &s,
        |&i| {
            let (x, z) = ((i % spec.nx) as i64, (i / spec.nx) as i64);
            let mut out = Vec::with_capacity(8);
            for (dx, dz, c) in [
                (1, 0, 10),
                (-1, 0, 10),
                (0, 1, 10),
                (0, -1, 10),
                (1, 1, 14),
                (1, -1, 14),
                (-1, 1, 14),
                (-1, -1, 14),
            ] {
                let (a, b) = (x + dx, z + dz);
                if a >= 0 && b >= 0 && a < nx && b < spec.nz as i64 {
                    let j = (b * nx + a) as usize;
                    if !blocked[j] {
                        out.push((j, c));
                    }
                }
            }
            out
        },
        |&i| {
            let (x, z) = ((i % spec.nx) as i64, (i / spec.nx) as i64);
            10 * (x - gx).abs().max((z - gz).abs())
        },
        |&i| i == g,
    )
    .is_some()
}

/// Independent of the planner's checks: poses every 2 cm along the reported path, and at
/// each a 10 cm lattice over the whole car, every point outside every obstacle and on road.
fn dense_collision_free(
    report: &PlanReport,
    obstacles: &[OrientedRect],
    spec: &GridSpec,
    off_road: &[bool],
) -> Result<(), String> {
    let reach = CAR_LENGTH.hypot(CAR_WIDTH) / 2.0;
    let (nl, nw) = (
        (CAR_LENGTH / 0.1).round() as i64,
        (CAR_WIDTH / 0.1).round() as i64,
    );
    for w in report.path.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        for k in 0..5 {
            let t = k as f64 / 5.0;
            let x = a.x + (b.x - a.x) * t;
            let z = a.z + (b.z - a.z) * t;
            let dh = (b.heading - a.heading + std::f64::consts::PI)
                .rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            let h = a.heading + dh * t;
            let (s, c) = h.sin_cos();
            let near: Vec<&OrientedRect> = obstacles
                .iter()
                .filter(|o| (o.cx - x).hypot(o.cz - z) <= reach + o.half_length.hypot(o.half_width))
                .collect();
            for i in 0..=nl {
                for j in 0..=nw {
                    let (l, wd) = (
                        -CAR_LENGTH / 2.0 + CAR_LENGTH * i as f64 / nl as f64,
                        -CAR_WIDTH / 2.0 + CAR_WIDTH * j as f64 / nw as f64,
                    );
                    let (px, pz) = (x + c * l - s * wd, z + s * l + c * wd);
                    for o in &near {
                        let (ox, oz) = (px - o.cx, pz - o.cz);
                        let (os, oc) = o.heading.sin_cos();
                        // Strictly inside, with a hair's tolerance for the file's rounding.
                        if (ox * oc + oz * os).abs() < o.half_length - 2e-3
                            && (-ox * os + oz * oc).abs() < o.half_width - 2e-3
                        {
                            return Err(format!(
                                "car at ({x:.2}, {z:.2}) touches an obstacle at ({px:.2}, {pz:.2})"
                            ));
                        }
                    }
                    if let Some(i) = spec.index(px, pz)
                        && off_road[i]
                    {
                        return Err(format!(
                            "car at ({x:.2}, {z:.2}) leaves the road at ({px:.2}, {pz:.2})"
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

/// Heading changes no faster than 1/radius per metre, points at most 0.1 m apart.
fn respects_turning_radius(report: &PlanReport, radius: f64) -> Result<(), String> {
    for w in report.path.windows(2) {
        // Arc length, not the chord: at a change of gear the two points can be close
        // while the car went there and back.
        let ds = w[1].s - w[0].s;
        let chord = (w[1].x - w[0].x).hypot(w[1].z - w[0].z);
        if chord > ds + 1e-3 {
            return Err(format!(
                "points {chord:.4} m apart over {ds:.4} m of path at s = {}",
                w[0].s
            ));
        }
        let dh = ((w[1].heading - w[0].heading + std::f64::consts::PI)
            .rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI)
            .abs();
        if ds > 0.1 + 1e-3 {
            return Err(format!("points {ds:.4} m apart at s = {}", w[0].s));
        }
        // Rounding to 1e-4 in the file allows a little slack.
        if dh > ds / radius + 5e-4 {
            return Err(format!(
                "heading turns {dh:.5} rad over {ds:.4} m at s = {}",
                w[0].s
            ));
        }
        if w[0].curvature.abs() > 1.0 / radius + 1e-4 {
            return Err(format!("curvature {} at s = {}", w[0].curvature, w[0].s));
        }
    }
    Ok(())
}

/// Whether segment a-b passes through the rectangle's interior: separating axes (the
/// rectangle's two and the segment's normal), with the rectangle shrunk a hair so paths
/// along its sides count as outside.
fn segment_hits(a: (f64, f64), b: (f64, f64), r: &OrientedRect) -> bool {
    let r = r.inflated(-1e-6);
    let (mx, mz) = ((a.0 + b.0) / 2.0 - r.cx, (a.1 + b.1) / 2.0 - r.cz);
    let (hx, hz) = ((b.0 - a.0) / 2.0, (b.1 - a.1) / 2.0);
    let (s, c) = r.heading.sin_cos();
    let axes = [(c, s, r.half_length), (-s, c, r.half_width)];
    for &(ax, az, half) in &axes {
        if (mx * ax + mz * az).abs() > half + (hx * ax + hz * az).abs() {
            return false;
        }
    }
    let (nx, nz) = (-hz, hx);
    let extent: f64 = axes
        .iter()
        .map(|&(ax, az, half)| half * (ax * nx + az * nz).abs())
        .sum();
    (mx * nx + mz * nz).abs() <= extent
}

/// The shortest path for a point among rectangles: Dijkstra over the visibility graph of
/// start, goal and the rectangles' corners (pushed out a hair).
fn visibility_optimum(
    start: (f64, f64),
    goal: (f64, f64),
    obstacles: &[OrientedRect],
) -> Option<f64> {
    let mut nodes = vec![start, goal];
    for o in obstacles {
        nodes.extend(o.inflated(1e-4).corners());
    }
    let mut edges: HashMap<usize, Vec<(usize, u64)>> = HashMap::new();
    for i in 0..nodes.len() {
        for j in i + 1..nodes.len() {
            if !obstacles
                .iter()
                .any(|o| segment_hits(nodes[i], nodes[j], o))
            {
                let d = ((nodes[i].0 - nodes[j].0).hypot(nodes[i].1 - nodes[j].1) * 1e6) as u64;
                edges.entry(i).or_default().push((j, d));
                edges.entry(j).or_default().push((i, d));
            }
        }
    }
    pathfinding::prelude::dijkstra(
        &0usize,
        |i| edges.get(i).cloned().unwrap_or_default(),
        |&i| i == 1,
    )
    .map(|(_, c)| c as f64 / 1e6)
}

#[test]
fn synthetic_scenes_are_solved_collision_free_and_near_optimal() {
    let t0 = std::time::Instant::now();
    let cases = cases(104);
    eprintln!(
        "{} scenes composed in {:.1} s",
        cases.len(),
        t0.elapsed().as_secs_f64()
    );
    assert!(cases.len() >= 100, "{} scenes with a command", cases.len());
    let results: Vec<_> = cases
        .par_iter()
        .map(|case| {
            let req = request(
                case.cam.clone(),
                &case.region,
                case.boxes.clone(),
                Some(&case.road),
                Steering::Dubins { radius: 5.0 },
            );
            let car = plan::plan(&req);
            let projection = Projection::new(GridSpec::default(), &case.cam);
            let off_road = plan::off_road_cells(&projection, &case.road);
            let spec = projection.spec;
            // The point robot's free cells: off obstacles by margin + half the car's width.
            let mut blocked = off_road.clone();
            for o in footprints(case, CAR_WIDTH / 2.0) {
                plan::world::mark_rect(&spec, &o, &mut blocked);
            }
            let reachable = car
                .goal
                .as_ref()
                .map(|g| point_reaches(&spec, &blocked, (g.pose.x, g.pose.z)));
            let check = match car.report.status {
                PlanStatus::Solved | PlanStatus::Approximate => {
                    dense_collision_free(&car.report, &footprints(case, 0.0), &spec, &off_road)
                        .and_then(|_| respects_turning_radius(&car.report, 5.0))
                }
                _ => Ok(()),
            };
            // Holonomic, on obstacles only (the visibility graph knows no road cells).
            let hreq = PlanRequest {
                road: None,
                ..request(
                    case.cam.clone(),
                    &case.region,
                    case.boxes.clone(),
                    None,
                    Steering::Holonomic,
                )
            };
            let point = plan::plan(&hreq);
            let ratio = match (&point.report.status, &point.goal, point.report.length_m) {
                (PlanStatus::Solved, Some(g), Some(len)) => visibility_optimum(
                    (0.0, START_Z),
                    (g.pose.x, g.pose.z),
                    &footprints(case, CAR_WIDTH / 2.0),
                )
                .map(|opt| (len / opt.max(1e-9), point.report.iterations > 0)),
                _ => None,
            };
            // A reachable goal left unsolved: its bird's-eye view, for a person to look at.
            if reachable == Some(true) && car.report.status != PlanStatus::Solved {
                let rs = plan::plan(&request(
                    case.cam.clone(),
                    &case.region,
                    case.boxes.clone(),
                    Some(&case.road),
                    Steering::ReedsShepp { radius: 5.0 },
                ));
                eprintln!(
                    "case {}: reeds-shepp {}",
                    case.index,
                    rs.report.status.as_str()
                );
                let dir = std::env::temp_dir().join("regseg-plan-unsolved");
                let _ = std::fs::create_dir_all(&dir);
                let end = car.report.path.last();
                eprintln!(
                    "case {}: {} goal {:?} ({:?}), ends {:.2} m off, heading {:.1} deg off",
                    case.index,
                    car.report.status.as_str(),
                    car.goal
                        .as_ref()
                        .map(|g| (g.pose.x, g.pose.z, g.pose.heading.to_degrees())),
                    car.goal.as_ref().map(|g| g.source),
                    car.report.goal_gap_m.unwrap_or(f64::NAN),
                    end.zip(car.goal.as_ref())
                        .map_or(f64::NAN, |(e, g)| (e.heading - g.pose.heading).to_degrees())
                );
                if let Ok(png) = plan::render::birds_eye(&car) {
                    let _ = std::fs::write(dir.join(format!("case_{}.png", case.index)), png);
                }
            }
            (car.report, reachable, check, ratio, case.index)
        })
        .collect();
    eprintln!("planned and checked in {:.1} s", t0.elapsed().as_secs_f64());
    let mut reachable = 0;
    let mut solved = 0;
    let mut failures = Vec::new();
    let mut by_manoeuvre = Vec::new();
    for (i, (report, reach, check, _, index)) in results.iter().enumerate() {
        if let Err(e) = check {
            failures.push(format!("case {i}: {e}"));
        }
        if *reach == Some(true) {
            reachable += 1;
            solved += (report.status == PlanStatus::Solved) as usize;
        }
        if report.status == PlanStatus::Solved
            && let Some(n) = report.parking_expanded
        {
            by_manoeuvre.push((*index, n));
        }
    }
    eprintln!("solved by the parking manoeuvre (case, poses): {by_manoeuvre:?}");
    let mut ratios: Vec<f64> = results.iter().filter_map(|r| r.3.map(|x| x.0)).collect();
    ratios.sort_by(f64::total_cmp);
    let median = ratios.get(ratios.len() / 2).copied().unwrap_or(f64::NAN);
    // Those where the straight line was blocked and RRT* had to search.
    let mut searched: Vec<f64> = results
        .iter()
        .filter_map(|r| r.3.filter(|x| x.1).map(|x| x.0))
        .collect();
    searched.sort_by(f64::total_cmp);
    eprintln!(
        "holonomic plans that searched: {}, length / optimum median {:.4}, max {:.4}",
        searched.len(),
        searched
            .get(searched.len() / 2)
            .copied()
            .unwrap_or(f64::NAN),
        searched.last().copied().unwrap_or(f64::NAN)
    );
    let statuses: Vec<&str> = results.iter().map(|r| r.0.status.as_str()).collect();
    eprintln!(
        "synthetic plans: {solved} / {reachable} A*-reachable goals solved ({:.1} %); {} holonomic ratios, median {median:.4}, max {:.4}; statuses {:?}",
        100.0 * solved as f64 / reachable as f64,
        ratios.len(),
        ratios.last().copied().unwrap_or(f64::NAN),
        statuses
            .iter()
            .fold(HashMap::<&str, usize>::new(), |mut m, s| {
                *m.entry(s).or_default() += 1;
                m
            })
    );
    assert!(failures.is_empty(), "{failures:#?}");
    assert!(reachable >= 80, "{reachable} reachable goals");
    // Issue 16 asks for 98 %. The goals forward RRT* leaves (gaps between parked cars,
    // strips along the kerb) go to the parking manoeuvre; the two it cannot reach are
    // printed above, their pictures in the temp folder.
    assert!(
        solved as f64 >= 0.98 * reachable as f64,
        "{solved} / {reachable}"
    );
    assert!(ratios.len() >= 50, "{} holonomic plans", ratios.len());
    assert!(median <= 1.05, "median {median}");
}

#[test]
fn the_same_seed_gives_the_same_plan_json_on_one_or_two_threads() {
    let cases = cases(4);
    let run = |threads: usize| -> Vec<String> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            cases
                .par_iter()
                .map(|c| {
                    plan::plan(&request(
                        c.cam.clone(),
                        &c.region,
                        c.boxes.clone(),
                        Some(&c.road),
                        Steering::Dubins { radius: 5.0 },
                    ))
                    .report
                    .to_json()
                })
                .collect()
        })
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one, two);
    assert!(one.iter().all(|j| j.contains("\"seed\": 7")));
}

#[test]
fn bad_input_gives_a_status_not_a_panic() {
    let cam = synth::camera::for_image(320, 180);
    let empty = Mask::new(320, 180);
    let o = plan::plan(&request(
        cam.clone(),
        &empty,
        vec![],
        None,
        Steering::Dubins { radius: 5.0 },
    ));
    assert_eq!(o.report.status, PlanStatus::NoGoal);
    assert!(
        o.report.reason.as_deref().unwrap().contains("no region"),
        "{:?}",
        o.report.reason
    );

    // A region only above the horizon: its centre pixel's ray never meets the ground.
    let mut sky = Mask::new(320, 180);
    for y in 0..40 {
        sky.fill_span(y, 100, 200, true);
    }
    let mut req = request(
        cam.clone(),
        &sky,
        vec![],
        None,
        Steering::Dubins { radius: 5.0 },
    );
    req.goal_mode = GoalMode::ImageCentre;
    let o = plan::plan(&req);
    assert_eq!(o.report.status, PlanStatus::NoGoal);

    // A region on the ground ahead and its centre pixel behind the camera cannot both hold;
    // the image-centre goal for a region straddling the horizon names the horizon.
    let mut straddle = rasterise(&cam, -1.0, 1.0, 8.0, 12.0);
    for y in 0..60 {
        straddle.fill_span(y, 0, 320, true);
    }
    let mut req = request(
        cam.clone(),
        &straddle,
        vec![],
        None,
        Steering::Dubins { radius: 5.0 },
    );
    req.goal_mode = GoalMode::ImageCentre;
    let o = plan::plan(&req);
    assert_eq!(o.report.status, PlanStatus::NoGoal, "{:?}", o.report.reason);
    assert!(o.report.reason.as_deref().unwrap().contains("horizon"));

    // A box where the car stands.
    let ahead = rasterise(&cam, -1.0, 1.0, 10.0, 14.0);
    let on_car = Box3d {
        translation: [0.0, 0.7, 0.5],
        size: [1.8, 4.5, 1.5],
        rotation: [0.5, 0.5, -0.5, 0.5],
    };
    let o = plan::plan(&request(
        cam.clone(),
        &ahead,
        vec![on_car.clone()],
        None,
        Steering::Dubins { radius: 5.0 },
    ));
    assert_eq!(o.report.status, PlanStatus::StartInCollision);

    // A box that is not a box (no rotation) is skipped with a warning; the plan goes on.
    let broken = Box3d {
        rotation: [0.0; 4],
        ..on_car
    };
    let o = plan::plan(&request(
        cam,
        &ahead,
        vec![broken],
        None,
        Steering::Dubins { radius: 5.0 },
    ));
    assert_eq!(o.report.status, PlanStatus::Solved);
    assert!(
        o.report.notes.iter().any(|w| w.contains("box 0")),
        "{:?}",
        o.report.notes
    );
}

#[test]
fn regseg_plan_writes_the_plan_and_both_pictures() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("val");
    let config = synth::SynthConfig {
        scenes: 2,
        seed: 3,
        width: 640,
        height: 360,
        split: synth::Split::Val,
        overlays: false,
        roughness: None,
    };
    synth::generate(&config, &data).unwrap();
    let out = dir.path().join("out");
    let o = crate::common::regseg(&[
        "plan",
        data.to_str().unwrap(),
        "--index",
        "0",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let text = crate::common::ok(&o);
    let j: Value = serde_json::from_str(&text).unwrap();
    assert!(
        ["solved", "approximate"].contains(&j["status"].as_str().unwrap()),
        "{text}"
    );
    assert_eq!(j["confined_to_road"], Value::Bool(true));
    assert_eq!(j["camera"]["camera"]["name"], "synth");
    assert!(j["path"].as_array().unwrap().len() > 10);
    for f in ["plan.json", "plan_image.png", "plan_birdseye.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let again = crate::common::regseg(&["plan", data.to_str().unwrap(), "--index", "0", "--json"]);
    assert_eq!(crate::common::ok(&again), text, "same seed, same plan");

    // A split written before the scenes file existed: the commands' boxes, no road.
    let old = dir.path().join("old");
    synth::generate(&config, &old).unwrap();
    std::fs::remove_file(old.join("val_scenes.json")).unwrap();
    std::fs::remove_dir_all(old.join("road")).unwrap();
    let o = crate::common::regseg(&["plan", old.to_str().unwrap(), "--index", "0", "--json"]);
    let j: Value = serde_json::from_str(&crate::common::ok(&o)).unwrap();
    assert_eq!(j["confined_to_road"], Value::Bool(false));
    assert!(j["obstacles"].as_u64().unwrap() >= 1);

    // Bad input: an index past the end, a mask with no region.
    let past = crate::common::regseg(&["plan", data.to_str().unwrap(), "--index", "999"]);
    assert!(!past.status.success());
    assert!(String::from_utf8_lossy(&past.stderr).contains("no index 999"));
    let blank = dir.path().join("blank.png");
    regseg_core::mask_png::write_png_file(&blank, &Mask::new(640, 360)).unwrap();
    let o = crate::common::regseg(&[
        "plan",
        data.to_str().unwrap(),
        "--index",
        "0",
        "--mask",
        blank.to_str().unwrap(),
        "--json",
    ]);
    let j: Value = serde_json::from_str(&crate::common::ok(&o)).unwrap();
    assert_eq!(j["status"], "no_goal");
}
