//! RRT* (Karaman and Frazzoli, 2011) as OMPL's `RRTstar` runs it: goal-biased samples,
//! steering towards them at most `range` metres, the new node's parent chosen among its
//! k nearest neighbours (k = k_rrt log n, k_rrt = 1.1 e (1 + 1/d)) in cost order with
//! lazy collision checks, then those neighbours rewired through it. A fixed iteration
//! budget and a seeded generator make it deterministic. The direct motion is tried first
//! (when free it is the optimum, for Dubins and Reeds-Shepp as for a point); each new node
//! also tries to reach the goal exactly; a node within the goal tolerance (0.25 m and 10
//! degrees by default) counts as there, as OMPL's goal threshold does. Unsolved, the node closest to the goal is returned,
//! marked approximate, as OMPL does.

use rstar::RTree;
use rstar::primitives::GeomWithData;

use super::geometry::Pose;
use super::steer::{GoalTolerance, Motion, Steering};
use super::world::World;
use regseg_core::rng::Rng;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannerConfig {
    pub steering: Steering,
    pub iterations: usize,
    pub seed: u64,
    /// Probability of sampling the goal itself.
    pub goal_bias: f64,
    /// Longest motion added at once, metres; `None`: as OMPL, a fifth of the sampled
    /// area's extent.
    pub range: Option<f64>,
    /// Tries of the shortcut pass on the found path.
    pub shortcut_tries: usize,
    /// Samples come from the box around start and goal grown by this much (metres),
    /// within the grid: most of the grid is far from any path worth taking.
    pub sample_margin: f64,
    /// A node this close to the goal pose has reached it.
    pub goal_tolerance: GoalTolerance,
    /// When a car's RRT* leaves the goal unreached, the parking manoeuvre search
    /// (`parking`, reversing allowed) may expand this many poses; 0: no manoeuvre.
    pub parking_expansions: usize,
}

/// The most RRT* iterations a plan may ask for (25 times the default): each one scans
/// the tree, so the time grows with the square of this.
pub const MAX_ITERATIONS: usize = 50_000;

impl PlannerConfig {
    pub fn new(steering: Steering, seed: u64) -> PlannerConfig {
        PlannerConfig {
            steering,
            iterations: 2000,
            seed,
            goal_bias: 0.05,
            range: None,
            shortcut_tries: 100,
            sample_margin: 10.0,
            goal_tolerance: GoalTolerance::PARKED,
            parking_expansions: 60_000,
        }
    }
}

#[derive(Clone, Debug)]
pub struct Planned {
    /// Reached the goal exactly (else the closest node: approximate).
    pub solved: bool,
    /// The motions from start to the end, in order.
    pub motions: Vec<Motion>,
    pub length: f64,
    /// Iterations run (0 when the direct motion was free).
    pub iterations: usize,
    pub nodes: usize,
    /// Metres left from the path's end to the goal (within the tolerance when solved).
    pub goal_gap: f64,
    /// Poses the parking manoeuvre search expanded, when it ran.
    pub parking_expanded: Option<usize>,
}

struct Node {
    pose: Pose,
    parent: Option<usize>,
    /// The motion from the parent.
    motion: Option<Motion>,
    cost: f64,
    children: Vec<usize>,
}

type Point = GeomWithData<[f64; 2], usize>;

struct Tree {
    nodes: Vec<Node>,
    index: RTree<Point>,
}

impl Tree {
    fn add(&mut self, node: Node) -> usize {
        let id = self.nodes.len();
        self.index
            .insert(Point::new([node.pose.x, node.pose.z], id));
        if let Some(p) = node.parent {
            self.nodes[p].children.push(id);
        }
        self.nodes.push(node);
        id
    }

    /// Up to `k` nodes nearest to `q` by steering distance, ascending, with their motions
    /// to `q`. Euclidean distance bounds the steering distance from below, so candidates
    /// come from the R*-tree in Euclidean order until none can beat the k-th; at most
    /// `scan` are looked at.
    fn nearest(&self, steering: &Steering, q: Pose, k: usize, scan: usize) -> Vec<(usize, Motion)> {
        let mut best: Vec<(f64, usize, Motion)> = Vec::with_capacity(k + 1);
        for (seen, (p, d2)) in self
            .index
            .nearest_neighbor_iter_with_distance_2(&[q.x, q.z])
            .enumerate()
        {
            if seen >= scan || (best.len() == k && d2.sqrt() >= best[k - 1].0) {
                break;
            }
            let from = self.nodes[p.data].pose;
            let Some(m) = steering.connect(from, q) else {
                continue;
            };
            let len = m.length();
            let at = best.partition_point(|b| (b.0, b.1) <= (len, p.data));
            if at < k {
                best.insert(at, (len, p.data, m));
                best.truncate(k);
            }
        }
        best.into_iter().map(|(_, i, m)| (i, m)).collect()
    }

    /// Sets a new parent and pushes the cost change down the subtree.
    fn reparent(&mut self, node: usize, parent: usize, motion: Motion) {
        if let Some(old) = self.nodes[node].parent {
            self.nodes[old].children.retain(|&c| c != node);
        }
        self.nodes[parent].children.push(node);
        let cost = self.nodes[parent].cost + motion.length();
        let n = &mut self.nodes[node];
        n.parent = Some(parent);
        n.motion = Some(motion);
        let delta = cost - n.cost;
        n.cost = cost;
        let mut stack = n.children.clone();
        while let Some(c) = stack.pop() {
            self.nodes[c].cost += delta;
            stack.extend_from_slice(&self.nodes[c].children);
        }
    }

    fn motions_to(&self, mut id: usize) -> Vec<Motion> {
        let mut out = Vec::new();
        while let Some(m) = self.nodes[id].motion {
            out.push(m);
            id = self.nodes[id].parent.unwrap_or(0);
        }
        out.reverse();
        out
    }
}

/// Plans from `start` to `goal`; `start` must be free (the caller says otherwise).
pub fn plan(world: &World, start: Pose, goal: Pose, cfg: &PlannerConfig) -> Planned {
    let steering = cfg.steering;
    if let Some(direct) = steering
        .connect(start, goal)
        .filter(|m| world.motion_free(m))
    {
        let length = direct.length();
        return Planned {
            solved: true,
            motions: vec![direct],
            length,
            iterations: 0,
            nodes: 2,
            goal_gap: 0.0,
            parking_expanded: None,
        };
    }
    let mut rng = Rng::new(cfg.seed);
    let mut tree = Tree {
        nodes: Vec::new(),
        index: RTree::new(),
    };
    tree.add(Node {
        pose: start,
        parent: None,
        motion: None,
        cost: 0.0,
        children: Vec::new(),
    });
    let spec = &world.spec;
    let m = cfg.sample_margin;
    let (xlo, xhi) = (
        (start.x.min(goal.x) - m).max(spec.x0),
        (start.x.max(goal.x) + m).min(spec.x_max()),
    );
    let (zlo, zhi) = (
        start.z.min(goal.z).min(spec.z0),
        (start.z.max(goal.z) + m).min(spec.z_max()),
    );
    let range = cfg.range.unwrap_or(0.2 * (xhi - xlo).hypot(zhi - zlo));
    let k_rrt = 1.1 * std::f64::consts::E * (1.0 + 1.0 / steering.dimension() as f64);
    let mut best_goal: Option<usize> = None;
    let mut closest = (start.distance_to(&goal), 0usize);
    for _ in 0..cfg.iterations {
        let sample = if rng.chance(cfg.goal_bias) {
            goal
        } else {
            Pose::new(
                rng.range(xlo, xhi),
                rng.range(zlo, zhi),
                rng.range(-std::f64::consts::PI, std::f64::consts::PI),
            )
        };
        let n = tree.nodes.len();
        let k = (k_rrt * ((n + 1) as f64).ln()).ceil() as usize;
        let scan = 4 * k + 32;
        let Some((near, to_sample)) = tree.nearest(&steering, sample, 1, scan).pop() else {
            continue;
        };
        let step = if to_sample.length() > range {
            to_sample.truncated(range)
        } else {
            to_sample
        };
        if step.length() < 1e-9 || !world.motion_free(&step) {
            continue;
        }
        let new_pose = if step.length() < to_sample.length() {
            step.end()
        } else {
            sample
        };
        // Choose the parent: neighbours by cost through them, first free motion wins.
        let nbrs = tree.nearest(&steering, new_pose, k, scan);
        let mut through: Vec<(f64, usize, Motion)> = nbrs
            .iter()
            .map(|&(i, m)| (tree.nodes[i].cost + m.length(), i, m))
            .collect();
        through.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let direct_cost = tree.nodes[near].cost + step.length();
        let mut parent = (near, step, direct_cost);
        for &(c, i, m) in &through {
            if c >= parent.2 {
                break;
            }
            if world.motion_free(&m) {
                parent = (i, m, c);
                break;
            }
        }
        let new = tree.add(Node {
            pose: new_pose,
            parent: Some(parent.0),
            motion: Some(parent.1),
            cost: parent.2,
            children: Vec::new(),
        });
        // Rewire the neighbours through the new node where that is cheaper.
        for &(i, _) in &nbrs {
            if i == parent.0 {
                continue;
            }
            let Some(m) = steering.connect(new_pose, tree.nodes[i].pose) else {
                continue;
            };
            if tree.nodes[new].cost + m.length() < tree.nodes[i].cost - 1e-9
                && world.motion_free(&m)
            {
                tree.reparent(i, new, m);
            }
        }
        // Goal: reached by this node, or reachable from it within range.
        if steering.reached(new_pose, goal, cfg.goal_tolerance) {
            if best_goal.is_none_or(|g| tree.nodes[new].cost < tree.nodes[g].cost) {
                best_goal = Some(new);
            }
        } else if let Some(m) = steering.connect(new_pose, goal) {
            let cost = tree.nodes[new].cost + m.length();
            let better = best_goal.is_none_or(|g| cost < tree.nodes[g].cost - 1e-9);
            if better && m.length() <= range && world.motion_free(&m) {
                let g = tree.add(Node {
                    pose: goal,
                    parent: Some(new),
                    motion: Some(m),
                    cost,
                    children: Vec::new(),
                });
                best_goal = Some(g);
            }
        }
        let d = new_pose.distance_to(&goal);
        if d < closest.0 {
            closest = (d, new);
        }
    }
    let nodes = tree.nodes.len();
    // Rewiring may have lowered the cost of goal nodes other than the recorded one.
    let best_goal = (0..nodes)
        .filter(|&i| steering.reached(tree.nodes[i].pose, goal, cfg.goal_tolerance))
        .min_by(|&a, &b| {
            tree.nodes[a]
                .cost
                .total_cmp(&tree.nodes[b].cost)
                .then(a.cmp(&b))
        })
        .or(best_goal);
    let (solved, end) = match best_goal {
        Some(g) => (true, g),
        None => (false, closest.1),
    };
    let motions = shortcut(world, &steering, tree.motions_to(end), cfg);
    Planned {
        solved,
        length: motions.iter().map(Motion::length).sum(),
        goal_gap: tree.nodes[end].pose.distance_to(&goal),
        motions,
        iterations: cfg.iterations,
        nodes,
        parking_expanded: None,
    }
}

/// The seeded shortcut pass: joins two random waypoints directly when that motion is
/// free and shorter than the stretch it replaces.
pub(super) fn shortcut(
    world: &World,
    steering: &Steering,
    mut motions: Vec<Motion>,
    cfg: &PlannerConfig,
) -> Vec<Motion> {
    let mut rng = Rng::new(cfg.seed ^ 0x5DEE_CE66_D1CE_5EED);
    for _ in 0..cfg.shortcut_tries {
        if motions.len() < 2 {
            break;
        }
        let i = rng.below(motions.len() - 1);
        let j = rng.int(i + 2, motions.len());
        let (a, b) = (motions[i].start, motions[j - 1].end());
        let old: f64 = motions[i..j].iter().map(Motion::length).sum();
        if let Some(m) = steering.connect(a, b)
            && m.length() < old - 1e-9
            && world.motion_free(&m)
        {
            motions.splice(i..j, [m]);
        }
    }
    motions
}
