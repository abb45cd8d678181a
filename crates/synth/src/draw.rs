//! The street itself (sky, ground, sidewalks, road, curbs, markings, facades), painted with
//! the `painter`'s primitives; objects are painted by `props`, far to near.

use super::camera::SceneCamera;
use super::geom::{Block, Face, FaceQuad, GroundRect, Vec3};
use super::layout::{Kind, Wall, World};
use super::props;
use super::road::{CURB_HEIGHT, ROAD_FAR, SIDE_FAR, Side};
use regseg_core::camera::Camera;
use regseg_core::mask::Mask;
use regseg_core::rng::Rng;

use super::painter::{Painter, scale};

const ASPHALT: [u8; 3] = [88, 90, 94];
const SIDEWALK: [u8; 3] = [168, 165, 158];
const CURB: [u8; 3] = [196, 194, 188];
const GRASS: [u8; 3] = [86, 122, 58];
const MARK_WHITE: [u8; 3] = [236, 236, 230];
const MARK_YELLOW: [u8; 3] = [228, 184, 40];

/// Paints the whole scene and returns RGB bytes; `None` only for a zero-sized image.
pub fn paint(world: &World, cam: &Camera) -> Option<Vec<u8>> {
    let mut p = Painter::new(cam, world.night, world.overcast)?;
    sky_and_ground(&mut p, world);
    street(&mut p, world);
    markings(&mut p, world);
    if world.night {
        props::street_light_pools(&mut p, world);
    }
    let mut walls: Vec<&Wall> = world.walls.iter().collect();
    walls.sort_by(|a, b| wall_distance(b).total_cmp(&wall_distance(a)));
    for w in walls {
        wall(&mut p, w);
    }
    for i in painter_order(world) {
        props::object(&mut p, world, &world.objects[i]);
    }
    Some(p.into_rgb())
}

/// Object indices far to near: the order they are painted (and occlude each other) in.
pub fn painter_order(world: &World) -> Vec<usize> {
    let mut order: Vec<usize> = (0..world.objects.len()).collect();
    let d: Vec<f64> = world.objects.iter().map(|o| o.foot.distance()).collect();
    order.sort_by(|&a, &b| d[b].total_cmp(&d[a]).then(a.cmp(&b)));
    order
}

fn sky_and_ground(p: &mut Painter, world: &World) {
    let (h, horizon) = (p.cam.height as f64, p.cam.cy);
    let (top, low) = match (world.night, world.overcast) {
        (true, _) => ([20, 26, 60], [70, 74, 100]),
        (false, true) => ([150, 158, 170], [206, 210, 214]),
        (false, false) => ([92, 146, 212], [196, 216, 236]),
    };
    p.vertical_gradient(0.0, horizon + 1.0, top, low);
    let far = if world.urban { SIDEWALK } else { GRASS };
    p.vertical_gradient(horizon, h, scale(far, 1.05), scale(far, 0.92));
}

fn street(p: &mut Painter, world: &World) {
    let road = &world.road;
    let sw = road.sidewalk;
    let raised = CURB_HEIGHT;
    for side in Side::BOTH {
        let c = road.curb(side);
        let x_out = c + side.sign() * sw;
        let (x0, x1) = (c.min(x_out), c.max(x_out));
        let spans: Vec<(f64, f64)> = match road.side_road(side) {
            Some(s) => vec![(-1.0, s.z0), (s.z1, ROAD_FAR)],
            None => vec![(-1.0, ROAD_FAR)],
        };
        for &(z0, z1) in &spans {
            p.ground(&GroundRect::new(x0, x1, z0, z1), raised, SIDEWALK);
        }
        if let Some(s) = road.side_road(side) {
            let far = c + side.sign() * SIDE_FAR;
            let (a, b) = (c.min(far), c.max(far));
            p.ground(&GroundRect::new(a, b, s.z0 - sw, s.z0), raised, SIDEWALK);
            p.ground(&GroundRect::new(a, b, s.z1, s.z1 + sw), raised, SIDEWALK);
        }
    }
    let surface = road.surface();
    for r in &surface {
        p.ground(r, 0.0, ASPHALT);
    }
    // Curb faces the camera sees: along the main road, and the far side of each side road.
    for side in Side::BOTH {
        let c = road.curb(side);
        let spans: Vec<(f64, f64)> = match road.side_road(side) {
            Some(s) => vec![(-1.0, s.z0), (s.z1, ROAD_FAR)],
            None => vec![(-1.0, ROAD_FAR)],
        };
        for (z0, z1) in spans {
            let g = |z, lift| p.cam.ground(c, z, lift);
            let quad = [g(z0, 0.0), g(z1, 0.0), g(z1, raised), g(z0, raised)];
            p.fill_3d(&quad, CURB, 1.0);
        }
        if let Some(s) = road.side_road(side) {
            let far = c + side.sign() * SIDE_FAR;
            let g = |x, lift| p.cam.ground(x, s.z1, lift);
            let quad = [g(c, 0.0), g(far, 0.0), g(far, raised), g(c, raised)];
            p.fill_3d(&quad, CURB, 1.0);
        }
    }
}

/// Dashes of `len` every 9 m along z, skipping the intersection box.
fn dashes(p: &mut Painter, world: &World, x: f64, width: f64, len: f64, rgb: [u8; 3]) {
    let mut z = world.road.dash_phase - 9.0;
    while z < 110.0 {
        if !in_box(world, z, z + len) {
            let r = GroundRect::new(x - width / 2.0, x + width / 2.0, z.max(0.6), z + len);
            if r.z1 > r.z0 {
                p.ground(&r, 0.0, rgb);
            }
        }
        z += 9.0;
    }
}

/// A solid line along z from near to far, broken across the intersection box.
fn solid(p: &mut Painter, world: &World, x: f64, width: f64, rgb: [u8; 3], side: Option<Side>) {
    let boxed: Vec<(f64, f64)> = world
        .road
        .side_roads
        .iter()
        .filter(|s| side.is_none_or(|sd| sd == s.side))
        .map(|s| (s.z0, s.z1))
        .collect();
    let spans = match boxed.first() {
        Some(&(z0, z1)) => vec![(0.6, z0), (z1, 110.0)],
        None => vec![(0.6, 110.0)],
    };
    for (z0, z1) in spans {
        p.ground(
            &GroundRect::new(x - width / 2.0, x + width / 2.0, z0, z1),
            0.0,
            rgb,
        );
    }
}

fn in_box(world: &World, z0: f64, z1: f64) -> bool {
    world.road.side_roads.iter().any(|s| z1 > s.z0 && z0 < s.z1)
}

fn markings(p: &mut Painter, world: &World) {
    let road = &world.road;
    for pair in road.lanes.windows(2) {
        let x = pair[0].x1;
        if pair[0].oncoming == pair[1].oncoming {
            dashes(p, world, x, 0.15, 3.0, MARK_WHITE);
        } else {
            solid(p, world, x - 0.11, 0.12, MARK_YELLOW, None);
            solid(p, world, x + 0.11, 0.12, MARK_YELLOW, None);
        }
    }
    for side in Side::BOTH {
        if let Some((x0, x1)) = road.strip(side) {
            let x = if side == Side::Left { x1 } else { x0 };
            solid(p, world, x, 0.12, MARK_WHITE, Some(side));
        }
    }
    let Some(first) = road.side_roads.first() else {
        return;
    };
    let (lc, rc) = (road.left_curb, road.right_curb);
    let ways = road.same_way();
    if let (Some(&a), Some(&b)) = (ways.first(), ways.last()) {
        let (x0, x1) = (road.lanes[a].x0, road.lanes[b].x1);
        let z = first.z0 - if road.crosswalk { 5.2 } else { 1.5 };
        p.ground(&GroundRect::new(x0, x1, z - 0.45, z), 0.0, MARK_WHITE);
    }
    if road.crosswalk {
        let mut x = lc + 0.3;
        while x + 0.5 < rc {
            p.ground(
                &GroundRect::new(x, x + 0.5, first.z0 - 4.2, first.z0 - 1.0),
                0.0,
                MARK_WHITE,
            );
            x += 1.1;
        }
    }
    for s in &road.side_roads {
        let c = road.curb(s.side);
        let mut out = 3.0;
        while out < SIDE_FAR - 3.0 {
            let (a, b) = (c + s.side.sign() * out, c + s.side.sign() * (out + 3.0));
            let r = GroundRect::new(a.min(b), a.max(b), s.mid() - 0.07, s.mid() + 0.07);
            p.ground(&r, 0.0, MARK_WHITE);
            out += 9.0;
        }
    }
}

fn wall_distance(w: &Wall) -> f64 {
    // Nearest point of the segment to the camera, on the ground.
    let (ax, az, bx, bz) = (w.a.0, w.a.1, w.b.0, w.b.1);
    let (dx, dz) = (bx - ax, bz - az);
    let t = (-(ax * dx + az * dz) / (dx * dx + dz * dz)).clamp(0.0, 1.0);
    let (x, z) = (ax + dx * t, az + dz * t);
    (x * x + z * z).sqrt()
}

/// A facade with rows of windows (lit at random at night).
fn wall(p: &mut Painter, w: &Wall) {
    let g = |(x, z): (f64, f64), lift| p.cam.ground(x, z, lift);
    let face = FaceQuad {
        face: Face::Rear,
        quad: [g(w.a, 0.0), g(w.b, 0.0), g(w.b, w.height), g(w.a, w.height)],
        normal: Vec3::new(0.0, 0.0, 0.0),
    };
    // Facades along the street are seen at a grazing angle: darker than those facing us.
    let along = (w.b.0 - w.a.0).abs() < (w.b.1 - w.a.1).abs();
    let shade = if along { 0.86 } else { 1.0 };
    let pts = p.cam.project_polygon(&face.quad);
    p.fill(&pts, scale(w.rgb, shade), 1.0, false);
    if wall_distance(w) > 90.0 {
        return;
    }
    let (dx, dz) = (w.b.0 - w.a.0, w.b.1 - w.a.1);
    let len = (dx * dx + dz * dz).sqrt();
    let (cols, floors) = (
        (len / 3.0).floor() as usize,
        ((w.height - 1.0) / 3.2) as usize,
    );
    let glass = if p.night { [22, 24, 30] } else { [64, 78, 94] };
    let mut lit = Rng::new(w.variant);
    for f in 0..floors {
        let (v0, v1) = (
            (1.0 + f as f64 * 3.2) / w.height,
            (2.6 + f as f64 * 3.2) / w.height,
        );
        for c in 0..cols {
            let (u0, u1) = ((0.85 + c as f64 * 3.0) / len, (2.15 + c as f64 * 3.0) / len);
            let quad = [
                face.at(u0, v0),
                face.at(u1, v0),
                face.at(u1, v1),
                face.at(u0, v1),
            ];
            let pts = p.cam.project_polygon(&quad);
            if p.night && lit.chance(0.4) {
                p.fill(&pts, [255, 214, 140], 0.9, true);
            } else {
                p.fill(&pts, scale(glass, shade), 1.0, false);
            }
        }
    }
}

/// Which object's 2-D box is in front at each cell of a coarse grid, boxes painted in
/// painter's order. Boxes over-cover silhouettes, so what it says errs towards "hidden".
/// Poles and lights are too thin to hide anything and are left out.
pub struct Coverage {
    cell: u32,
    gw: u32,
    gh: u32,
    owner: Vec<usize>,
    /// Grid cells of each object's box.
    cells: Vec<Vec<usize>>,
}

impl Coverage {
    pub fn new(world: &World, cam: &Camera) -> Coverage {
        let cell = (cam.width / 200).max(2);
        let (gw, gh) = (cam.width.div_ceil(cell), cam.height.div_ceil(cell));
        let mut owner = vec![usize::MAX; gw as usize * gh as usize];
        let mut cells: Vec<Vec<usize>> = vec![Vec::new(); world.objects.len()];
        for i in painter_order(world) {
            let o = &world.objects[i];
            let block = match o.kind {
                Kind::StreetLight | Kind::TrafficLight => continue,
                // The crown is what hides things behind a tree.
                Kind::Tree => {
                    let d = 0.54 * o.height;
                    let crown = o.foot.scaled(d / o.foot.length, d / o.foot.width);
                    Block::new(crown, 0.0, o.height)
                }
                _ => o.block(),
            };
            let Some([x, y, w, h]) = cam.box_2d(&block.corners(cam.height_m)) else {
                continue;
            };
            for cy in y / cell..(y + h).div_ceil(cell).min(gh) {
                for cx in x / cell..(x + w).div_ceil(cell).min(gw) {
                    let k = (cy * gw + cx) as usize;
                    owner[k] = i;
                    cells[i].push(k);
                }
            }
        }
        Coverage {
            cell,
            gw,
            gh,
            owner,
            cells,
        }
    }

    /// The share of each object's box not hidden by nearer objects.
    pub fn visible_fractions(&self) -> Vec<f64> {
        self.cells
            .iter()
            .enumerate()
            .map(|(i, ks)| {
                let mine = ks.iter().filter(|&&k| self.owner[k] == i).count();
                if ks.is_empty() {
                    0.0
                } else {
                    mine as f64 / ks.len() as f64
                }
            })
            .collect()
    }

    /// The share of a mask's pixels that no object's box covers (1 for an empty mask).
    pub fn open_share(&self, mask: &Mask) -> f64 {
        let Some(r) = mask.dirty() else {
            return 1.0;
        };
        let (mut all, mut open) = (0u64, 0u64);
        for y in r.y0..r.y1 {
            let row = mask.row(y);
            let gy = (y / self.cell).min(self.gh - 1);
            for x in r.x0..r.x1 {
                if row[x as usize] != 0 {
                    all += 1;
                    let k = (gy * self.gw + (x / self.cell).min(self.gw - 1)) as usize;
                    open += (self.owner[k] == usize::MAX) as u64;
                }
            }
        }
        if all == 0 {
            1.0
        } else {
            open as f64 / all as f64
        }
    }
}
