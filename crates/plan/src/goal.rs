//! The goal: where in the region the car should end up, and facing which way.
//!
//! The paper takes "the region centre". On the ground that is the centroid of the largest
//! connected region (weighted by probability for a map). A centroid can fall outside a
//! non-convex region, or hug its edge or an obstacle: then the nearest region cell with
//! room is taken instead. The heading runs along the region's principal axis, pointing
//! away from the start.

use serde::Serialize;

use super::edt;
use super::geometry::Pose;
use super::grid::GroundGrid;
use super::world::World;

/// How far inside the region's edge the goal should be, metres (less for regions too
/// narrow for it: half their widest inner distance).
pub const EDGE_CLEARANCE: f64 = 1.0;
/// A goal has room when the car can also stand this far behind it (metres, straight
/// back along its heading): it can drive in, not only be placed there.
pub const APPROACH_ROOM: f64 = 3.0;
/// The heading follows the region's axis within this radius of the goal (metres), so the
/// arm of an L-shaped region (a side road) sets it, not the whole region.
const LOCAL_AXIS_RADIUS: f64 = 4.0;
/// Below this relative eigenvalue gap the region has no clear axis: the heading is the
/// direction from the start instead.
const ISOTROPIC: f64 = 0.1;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GoalMode {
    /// The ground centroid of the largest region, moved to room if needed.
    RegionCentroid,
    /// The paper's literal reading: the region's centre pixel, back-projected.
    ImageCentre,
}

impl std::str::FromStr for GoalMode {
    type Err = String;
    fn from_str(s: &str) -> Result<GoalMode, String> {
        match s {
            "region-centroid" | "centroid" => Ok(GoalMode::RegionCentroid),
            "image-centre" | "image-center" => Ok(GoalMode::ImageCentre),
            _ => Err(format!(
                "unknown goal {s:?} (expected region-centroid or image-centre)"
            )),
        }
    }
}

/// Where the goal came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GoalSource {
    Centroid,
    /// The centroid had no room; the nearest cell with room.
    Snapped,
    ImageCentre,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Goal {
    pub pose: Pose,
    pub source: GoalSource,
    /// The region's (weighted) ground centroid, (x, z).
    pub centroid: (f64, f64),
    /// Area of the largest connected region, m².
    pub region_area_m2: f64,
}

/// The region's cells, their weights and shape.
struct Region {
    cells: Vec<usize>,
    centroid: (f64, f64),
    /// Direction (radians) of the principal axis, `None` when the region is round.
    axis: Option<f64>,
}

/// Weighted centroid and principal axis of `cells` (those within `radius` of `around`
/// when given); the axis is `None` for a round set.
fn centroid_axis(
    grid: &GroundGrid,
    cells: &[usize],
    around: Option<((f64, f64), f64)>,
) -> Option<((f64, f64), Option<f64>)> {
    let spec = &grid.spec;
    let near =
        |x: f64, z: f64| around.is_none_or(|(c, r)| (x - c.0).powi(2) + (z - c.1).powi(2) <= r * r);
    let (mut sw, mut sx, mut sz) = (0.0, 0.0, 0.0);
    for &i in cells {
        let (x, z) = spec.centre(i);
        if near(x, z) {
            let w = grid.values[i] as f64;
            (sw, sx, sz) = (sw + w, sx + w * x, sz + w * z);
        }
    }
    if sw.is_nan() || sw <= 0.0 {
        return None;
    }
    let (mx, mz) = (sx / sw, sz / sw);
    let (mut cxx, mut czz, mut cxz) = (0.0, 0.0, 0.0);
    for &i in cells {
        let (x, z) = spec.centre(i);
        if near(x, z) {
            let w = grid.values[i] as f64;
            let (dx, dz) = (x - mx, z - mz);
            (cxx, czz, cxz) = (cxx + w * dx * dx, czz + w * dz * dz, cxz + w * dx * dz);
        }
    }
    let (tr, det) = (cxx + czz, cxx * czz - cxz * cxz);
    let gap = (tr * tr / 4.0 - det).max(0.0).sqrt();
    let axis = (tr > 0.0 && 2.0 * gap / tr > ISOTROPIC).then(|| 0.5 * (2.0 * cxz).atan2(cxx - czz));
    Some(((mx, mz), axis))
}

fn largest_region(grid: &GroundGrid, threshold: f32) -> Option<Region> {
    let cells = grid.components(threshold).into_iter().next()?;
    let (centroid, axis) = centroid_axis(grid, &cells, None)?;
    Some(Region {
        cells,
        centroid,
        axis,
    })
}

/// Whether the car fits at `pose` and also straight behind it for [`APPROACH_ROOM`].
fn has_room(world: &World, pose: &Pose) -> bool {
    let (s, c) = pose.heading.sin_cos();
    let steps = (APPROACH_ROOM / 0.5).round() as usize;
    (0..=steps).all(|k| {
        let d = k as f64 * 0.5;
        world.pose_free(&Pose::new(pose.x - c * d, pose.z - s * d, pose.heading))
    })
}

/// The heading at `at`: along `axis`, the way that points away from `start`.
fn heading(axis: Option<f64>, at: (f64, f64), start: &Pose) -> f64 {
    let (dx, dz) = (at.0 - start.x, at.1 - start.z);
    match axis {
        Some(a) if a.cos() * dx + a.sin() * dz >= 0.0 => a,
        Some(a) => a + std::f64::consts::PI,
        None => dz.atan2(dx),
    }
    .rem_euclid(std::f64::consts::TAU)
}

/// Picks the goal, or says why there is none.
pub fn choose_goal(
    grid: &GroundGrid,
    threshold: f32,
    world: &World,
    start: &Pose,
    mode: GoalMode,
    image_centre: Option<(f64, f64)>,
) -> Result<Goal, String> {
    let Some(region) = largest_region(grid, threshold) else {
        return Err(format!(
            "no ground cell of the region reaches {threshold}: the mask has no region on the ground ahead"
        ));
    };
    let spec = &grid.spec;
    let area = region.cells.len() as f64 * spec.cell * spec.cell;
    if mode == GoalMode::ImageCentre {
        let at = image_centre.ok_or_else(|| {
            "the region's centre pixel is at or above the horizon (its ray never meets the ground ahead)".to_string()
        })?;
        let pose = Pose::new(at.0, at.1, heading(region.axis, at, start));
        if !world.pose_free(&pose) {
            return Err(format!(
                "the car does not fit at the region's centre pixel ({:.1}, {:.1}) m",
                at.0, at.1
            ));
        }
        return Ok(Goal {
            pose,
            source: GoalSource::ImageCentre,
            centroid: region.centroid,
            region_area_m2: area,
        });
    }
    let inner = inner_distance(grid, &region.cells);
    let widest = inner.iter().map(|&(_, d)| d).fold(0.0, f64::max);
    let need = EDGE_CLEARANCE.min(widest / 2.0);
    let c = region.centroid;
    let pose_at = |at: (f64, f64)| Pose::new(at.0, at.1, heading(region.axis, at, start));
    // The centroid when it is inside with room; else the nearest cell that is, then the
    // nearest cell the car merely fits in.
    let centroid_ok = spec.index(c.0, c.1).is_some_and(|i| {
        inner
            .binary_search_by_key(&i, |&(j, _)| j)
            .is_ok_and(|k| inner[k].1 >= need)
    });
    let mut chosen =
        (centroid_ok && has_room(world, &pose_at(c))).then_some((c, GoalSource::Centroid));
    if chosen.is_none() {
        let mut candidates: Vec<(f64, usize)> = inner
            .iter()
            .filter(|&&(_, d)| d >= need)
            .map(|&(i, _)| {
                let (x, z) = spec.centre(i);
                ((x - c.0).powi(2) + (z - c.1).powi(2), i)
            })
            .collect();
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let first = |test: &dyn Fn(&Pose) -> bool| {
            candidates
                .iter()
                .map(|&(_, i)| spec.centre(i))
                .find(|&at| test(&pose_at(at)))
        };
        chosen = first(&|p| has_room(world, p))
            .or_else(|| first(&|p| world.pose_free(p)))
            .map(|at| (at, GoalSource::Snapped));
    }
    let Some((at, source)) = chosen else {
        return Err(format!(
            "no cell of the region ({area:.1} m²) has room for the car clear of the obstacles"
        ));
    };
    // The axis of the region around the goal, when the car has room along it too.
    let mut pose = pose_at(at);
    if let Some((_, Some(local))) =
        centroid_axis(grid, &region.cells, Some((at, LOCAL_AXIS_RADIUS)))
    {
        let turned = Pose::new(at.0, at.1, heading(Some(local), at, start));
        let room = has_room(world, &pose);
        if (room && has_room(world, &turned)) || (!room && world.pose_free(&turned)) {
            pose = turned;
        }
    }
    Ok(Goal {
        pose,
        source,
        centroid: c,
        region_area_m2: area,
    })
}

/// For each region cell, metres to the nearest cell outside the region (computed on the
/// region's bounding box with a one-cell border).
fn inner_distance(grid: &GroundGrid, cells: &[usize]) -> Vec<(usize, f64)> {
    let spec = &grid.spec;
    let (mut x0, mut x1, mut z0, mut z1) = (usize::MAX, 0, usize::MAX, 0);
    for &i in cells {
        let (ix, iz) = (i % spec.nx, i / spec.nx);
        (x0, x1, z0, z1) = (x0.min(ix), x1.max(ix), z0.min(iz), z1.max(iz));
    }
    let (bx, bz) = (x1 - x0 + 3, z1 - z0 + 3);
    let mut outside = vec![true; bx * bz];
    let local = |i: usize| (i / spec.nx - z0 + 1) * bx + (i % spec.nx - x0 + 1);
    for &i in cells {
        outside[local(i)] = false;
    }
    let d = edt::distance_to_set(&outside, bx, bz, spec.cell);
    cells.iter().map(|&i| (i, d[local(i)] as f64)).collect()
}
