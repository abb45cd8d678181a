//! The parking manoeuvre: Hybrid A* (Dolgov, Thrun, Montemerlo and Diebel, 2008), which
//! the forward-only RRT* hands over to when it leaves a goal unreached. Gaps between
//! parked cars and strips along the kerb are narrow passages a sampler rarely threads;
//! a car gets in by reversing and shuffling. The search expands short arcs, forward and
//! in reverse, at seven curvatures up to the turning radius, keeps the cheapest pose per
//! (x, z, heading) cell, orders by cost plus a heuristic (the larger of the obstacle-free
//! Reeds-Shepp length and the car centre's shortest way round the obstacles on a grid),
//! and tries Reeds-Shepp shots to the goal (at one, two and four times the turning
//! radius) from each pose it expands near the goal. No
//! randomness: the same world gives the same path.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::geometry::{Pose, wrap_angle};
use super::rrt_star::{self, Planned, PlannerConfig};
use super::steer::{GoalTolerance, Motion, Steering};
use super::world::{CAR_WIDTH, START_Z, World};

/// Arc length of one expansion, metres.
const STEP: f64 = 0.5;
/// Cell size of the closed set, metres, and its heading bins.
const CELL: f64 = 0.2;
const HEADING_BINS: usize = 72;
/// Costs beyond distance: reversing is slower, and every change of gear is a stop.
const REVERSE_FACTOR: f64 = 1.5;
const GEAR_CHANGE: f64 = 2.0;
/// Weights on the heuristic of the two passes (above 1: a path sooner, not the shortest).
const GREEDY_WEIGHT: f64 = 3.0;
const CAREFUL_WEIGHT: f64 = 1.2;
/// Reeds-Shepp shots are tried from every pose whose heuristic is within SHOT_NEAR
/// (metres), from every fourth within SHOT_RANGE, from every twentieth beyond, at these
/// multiples of the turning radius.
const SHOT_NEAR: f64 = 5.0;
const SHOT_RANGE: f64 = 15.0;
const SHOT_RADII: [f64; 3] = [1.0, 2.0, 4.0];
/// Beyond this (metres round the obstacles) the heuristic is that distance alone.
const RS_HEURISTIC_RANGE: f64 = 10.0;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParkingConfig {
    pub radius: f64,
    /// Poses expanded at most (the budget).
    pub expansions: usize,
    /// Samples and heuristic come from the box around start and goal grown by this.
    pub margin: f64,
    /// A pose this close to the goal has reached it (as in RRT*).
    pub tolerance: GoalTolerance,
}

impl ParkingConfig {
    /// What [`or_manoeuvre`] runs after RRT*'s defaults with a `radius` m turning radius.
    pub fn new(radius: f64) -> ParkingConfig {
        ParkingConfig::after(&PlannerConfig::new(Steering::Dubins { radius }, 0), radius)
    }

    /// The manoeuvre's settings that follow RRT*'s: its budget, area margin and goal
    /// tolerance.
    fn after(cfg: &PlannerConfig, radius: f64) -> ParkingConfig {
        ParkingConfig {
            radius,
            expansions: cfg.parking_expansions,
            margin: cfg.sample_margin,
            tolerance: cfg.goal_tolerance,
        }
    }
}

/// A found manoeuvre: the motions from start to goal, and how many poses it expanded.
#[derive(Clone, Debug)]
pub struct Manoeuvre {
    pub motions: Vec<Motion>,
    pub expanded: usize,
}

/// The search area: a box in metres cut into cells.
struct Area {
    x0: f64,
    z0: f64,
    nx: usize,
    nz: usize,
}

impl Area {
    fn cell(&self, x: f64, z: f64) -> Option<(usize, usize)> {
        let (fx, fz) = ((x - self.x0) / CELL, (z - self.z0) / CELL);
        (fx >= 0.0 && fz >= 0.0 && (fx as usize) < self.nx && (fz as usize) < self.nz)
            .then_some((fx as usize, fz as usize))
    }
}

struct Node {
    pose: Pose,
    parent: usize,
    motion: Option<Motion>,
    g: f64,
    reverse: bool,
}

#[derive(PartialEq)]
struct Open {
    f: f64,
    id: usize,
}
impl Eq for Open {}
impl Ord for Open {
    fn cmp(&self, o: &Self) -> Ordering {
        // Smallest f first; ties by insertion order, so the search is deterministic.
        o.f.total_cmp(&self.f).then(o.id.cmp(&self.id))
    }
}
impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// Searches for a manoeuvre from `start` to `goal`; `None` when the budget runs out.
/// Greedy first (a high weight on the heuristic finds most manoeuvres in a few hundred
/// poses), then, with the rest of the budget, nearly optimal (it finds those the greedy
/// pass leads into a dead end).
pub fn plan(world: &World, start: Pose, goal: Pose, cfg: &ParkingConfig) -> Option<Manoeuvre> {
    let spec = &world.spec;
    let m = cfg.margin;
    let x0 = (start.x.min(goal.x) - m).max(spec.x0);
    let x1 = (start.x.max(goal.x) + m).min(spec.x_max());
    let z0 = start.z.min(goal.z).min(START_Z) - CELL;
    let z1 = (start.z.max(goal.z) + m).min(spec.z_max());
    let area = Area {
        x0,
        z0,
        nx: ((x1 - x0) / CELL).ceil().max(1.0) as usize,
        nz: ((z1 - z0) / CELL).ceil().max(1.0) as usize,
    };
    let search = Search {
        ways: centre_distances(world, &area, goal),
        area,
        world,
        goal,
        cfg,
    };
    let greedy = cfg.expansions / 3;
    match search.run(start, GREEDY_WEIGHT, greedy) {
        Ok(found) => Some(found),
        Err(spent) => search
            .run(start, CAREFUL_WEIGHT, cfg.expansions - greedy)
            .map(|found| Manoeuvre {
                expanded: found.expanded + spent,
                ..found
            })
            .ok(),
    }
}

/// What every pass of the search shares.
struct Search<'a> {
    area: Area,
    ways: Vec<f64>,
    world: &'a World,
    goal: Pose,
    cfg: &'a ParkingConfig,
}

impl Search<'_> {
    fn steering(&self) -> Steering {
        Steering::ReedsShepp {
            radius: self.cfg.radius,
        }
    }

    fn h(&self, p: &Pose) -> f64 {
        let round = self
            .area
            .cell(p.x, p.z)
            .map_or(f64::INFINITY, |(ix, iz)| self.ways[iz * self.area.nx + ix]);
        // The Reeds-Shepp length (dozens of words) is worth its cost only near the goal,
        // where the heading still to turn dominates.
        if round.is_finite() && round > RS_HEURISTIC_RANGE {
            return round;
        }
        let free = self.steering().distance(*p, self.goal);
        if round.is_finite() {
            free.max(round)
        } else {
            free
        }
    }

    fn bin(&self, p: &Pose) -> Option<usize> {
        let (ix, iz) = self.area.cell(p.x, p.z)?;
        let a = wrap_angle(p.heading).rem_euclid(std::f64::consts::TAU);
        let ih = ((a / std::f64::consts::TAU * HEADING_BINS as f64) as usize) % HEADING_BINS;
        Some((iz * self.area.nx + ix) * HEADING_BINS + ih)
    }

    /// A free Reeds-Shepp motion to the goal from `p`, full lock first, then gentler:
    /// beside a kerb the front corner of a car at full lock swings out further than the
    /// room there is.
    fn shot(&self, p: Pose) -> Option<Motion> {
        SHOT_RADII
            .iter()
            .filter_map(|f| {
                Steering::ReedsShepp {
                    radius: self.cfg.radius * f,
                }
                .connect(p, self.goal)
            })
            .find(|m| self.world.motion_free(m))
    }

    /// One weighted A* pass; `Err` with the poses expanded when the budget runs out.
    fn run(&self, start: Pose, weight: f64, budget: usize) -> Result<Manoeuvre, usize> {
        let (world, goal, cfg) = (self.world, self.goal, self.cfg);
        let mut best = vec![f64::INFINITY; self.area.nx * self.area.nz * HEADING_BINS];
        let mut nodes = vec![Node {
            pose: start,
            parent: 0,
            motion: None,
            g: 0.0,
            reverse: false,
        }];
        let mut open = BinaryHeap::new();
        open.push(Open {
            f: self.h(&start),
            id: 0,
        });
        let k = 1.0 / cfg.radius;
        let curvatures = [-k, -k / 2.0, -k / 4.0, 0.0, k / 4.0, k / 2.0, k];
        let mut expanded = 0usize;
        while let Some(Open { id, .. }) = open.pop() {
            let (pose, g, reverse) = (nodes[id].pose, nodes[id].g, nodes[id].reverse);
            let Some(b) = self.bin(&pose) else { continue };
            if id != 0 && g > best[b] + 1e-9 {
                continue;
            }
            if expanded >= budget {
                break;
            }
            expanded += 1;
            let here = self.h(&pose);
            let end = if self.steering().reached(pose, goal, cfg.tolerance) {
                Some(None)
            } else if here <= SHOT_NEAR
                || (here <= SHOT_RANGE && expanded.is_multiple_of(4))
                || expanded.is_multiple_of(20)
            {
                self.shot(pose).map(Some)
            } else {
                None
            };
            if let Some(shot) = end {
                let mut motions: Vec<Motion> = shot.into_iter().collect();
                let mut at = id;
                while let Some(m) = nodes[at].motion {
                    motions.push(m);
                    at = nodes[at].parent;
                }
                motions.reverse();
                return Ok(Manoeuvre { motions, expanded });
            }
            for back in [false, true] {
                for &c in &curvatures {
                    let mut motion = Motion::empty(pose);
                    motion.push(c, if back { -STEP } else { STEP });
                    let end = motion.end();
                    let Some(nb) = self.bin(&end) else { continue };
                    let cost = STEP * if back { REVERSE_FACTOR } else { 1.0 }
                        + if back != reverse && id != 0 {
                            GEAR_CHANGE
                        } else {
                            0.0
                        };
                    let ng = g + cost;
                    if ng >= best[nb] || !world.motion_free(&motion) {
                        continue;
                    }
                    best[nb] = ng;
                    nodes.push(Node {
                        pose: end,
                        parent: id,
                        motion: Some(motion),
                        g: ng,
                        reverse: back,
                    });
                    open.push(Open {
                        f: ng + weight * self.h(&end),
                        id: nodes.len() - 1,
                    });
                }
            }
        }
        Err(expanded)
    }
}

/// The car centre's shortest way to the goal round the obstacles, per cell of the area:
/// 8-connected Dijkstra over the cells where a disc of half the car's width fits (the
/// car's rectangle holds that disc whatever its heading). Infinite where none leads.
fn centre_distances(world: &World, area: &Area, goal: Pose) -> Vec<f64> {
    let n = area.nx * area.nz;
    // The coarse cells sample the clearance map off the narrowest corridors' centre
    // lines: a little slack keeps such corridors open.
    let need = CAR_WIDTH / 2.0 - CELL;
    let centre = |i: usize| {
        (
            area.x0 + ((i % area.nx) as f64 + 0.5) * CELL,
            area.z0 + ((i / area.nx) as f64 + 0.5) * CELL,
        )
    };
    let open: Vec<bool> = (0..n)
        .map(|i| {
            let (x, z) = centre(i);
            // Behind the grid's near edge (where the car starts) the clearance map has
            // nothing: count it open.
            world.clearance_at(x, z).is_none_or(|c| c >= need)
        })
        .collect();
    let mut dist = vec![f64::INFINITY; n];
    let Some((gx, gz)) = area.cell(goal.x, goal.z) else {
        return dist;
    };
    let g = gz * area.nx + gx;
    dist[g] = 0.0;
    let mut heap = BinaryHeap::new();
    heap.push(Open { f: 0.0, id: g });
    let diag = CELL * std::f64::consts::SQRT_2;
    while let Some(Open { f, id }) = heap.pop() {
        if f > dist[id] {
            continue;
        }
        let (x, z) = ((id % area.nx) as i64, (id / area.nx) as i64);
        for (dx, dz, len) in [
            (1, 0, CELL),
            (-1, 0, CELL),
            (0, 1, CELL),
            (0, -1, CELL),
            (1, 1, diag),
            (1, -1, diag),
            (-1, 1, diag),
            (-1, -1, diag),
        ] {
            let (a, b) = (x + dx, z + dz);
            if a < 0 || b < 0 || a >= area.nx as i64 || b >= area.nz as i64 {
                continue;
            }
            let j = b as usize * area.nx + a as usize;
            if open[j] && f + len < dist[j] {
                dist[j] = f + len;
                heap.push(Open { f: f + len, id: j });
            }
        }
    }
    dist
}

/// RRT*'s plan, or, where it left the goal unreached and the robot is a car, the parking
/// manoeuvre when one is found within the budget (shortened by the same seeded pass).
pub fn or_manoeuvre(
    world: &World,
    start: Pose,
    goal: Pose,
    cfg: &PlannerConfig,
    planned: Planned,
) -> Planned {
    let Some(radius) = cfg.steering.radius() else {
        return planned;
    };
    if planned.solved || cfg.parking_expansions == 0 {
        return planned;
    }
    let pc = ParkingConfig::after(cfg, radius);
    match plan(world, start, goal, &pc) {
        Some(found) => {
            let rs = Steering::ReedsShepp { radius };
            let motions = rrt_star::shortcut(world, &rs, found.motions, cfg);
            Planned {
                solved: true,
                length: motions.iter().map(Motion::length).sum(),
                goal_gap: motions.last().map_or(0.0, |m| m.end().distance_to(&goal)),
                motions,
                parking_expanded: Some(found.expanded),
                ..planned
            }
        }
        None => Planned {
            parking_expanded: Some(pc.expansions),
            ..planned
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::OrientedRect;
    use crate::grid::GridSpec;
    use crate::world::{Robot, START_Z};
    use std::f64::consts::FRAC_PI_2;

    /// A road from x = -6 to the kerb at x = 3.2, two cars parked at the kerb with `gap`
    /// metres between their (inflated) bumpers, and a goal in the middle of the gap.
    fn kerb(gap: f64) -> (World, Pose, Pose) {
        let spec = GridSpec::default();
        let off = (0..spec.len())
            .map(|i| {
                let x = spec.centre(i).0;
                !(-6.0..=3.2).contains(&x)
            })
            .collect();
        let x = 3.2 - 0.95 - 0.3 - 0.1;
        let rear = 12.0;
        let front = rear + 4.8 + 0.6 + gap;
        let parked = |z: f64| OrientedRect::new(x, z, FRAC_PI_2, 2.4, 0.95).inflated(0.3);
        let world = World::new(
            spec,
            Robot::Car,
            vec![parked(rear), parked(front)],
            Some(off),
        );
        let goal = Pose::new(x, (rear + front) / 2.0, FRAC_PI_2);
        (world, Pose::new(0.0, START_Z, FRAC_PI_2), goal)
    }

    fn run(world: &World, start: Pose, goal: Pose) -> Option<Manoeuvre> {
        plan(world, start, goal, &ParkingConfig::new(5.0))
    }

    #[test]
    fn a_gap_at_the_kerb_is_reached_by_reversing_into_it() {
        // 7 m between the bumpers' margins (7.6 m between the bumpers, 1.6 car lengths).
        let (world, start, goal) = kerb(7.0);
        assert!(world.pose_free(&goal));
        let forward = rrt_star::plan(
            &world,
            start,
            goal,
            &PlannerConfig::new(Steering::Dubins { radius: 5.0 }, 0),
        );
        assert!(
            !forward.solved,
            "forward RRT* should not get into a 7 m gap"
        );
        let found = run(&world, start, goal).expect("a manoeuvre into the gap");
        let end = found.motions.last().expect("motions").end();
        assert!(end.distance_to(&goal) <= 0.25, "ends at {end:?}");
        assert!(found.motions.iter().all(|m| world.motion_free(m)));
        let reverses = found
            .motions
            .iter()
            .flat_map(|m| m.segments().to_vec())
            .any(|s| s.1 < 0.0);
        assert!(reverses, "a car gets into that gap only by reversing");
        // No randomness: the same world gives the same manoeuvre.
        let again = run(&world, start, goal).expect("again");
        assert_eq!(again.motions, found.motions);
        assert_eq!(again.expanded, found.expanded);
    }

    #[test]
    fn a_gap_little_longer_than_the_car_ends_the_search_at_its_budget() {
        // 5.5 m between the margins: the car stands there, but 0.5 m arcs at 5 m radius
        // do not get it in (6.5 m neither; 7 m does).
        let (world, start, goal) = kerb(5.5);
        assert!(world.pose_free(&goal));
        let cfg = ParkingConfig {
            expansions: 3_000,
            ..ParkingConfig::new(5.0)
        };
        assert!(plan(&world, start, goal, &cfg).is_none());
    }
}
