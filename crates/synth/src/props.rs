//! Objects painted as projected boxes with decals: vehicles (car, van, truck, bus),
//! pedestrians, bins, cones, trees, street lights and traffic lights, each grounded by a
//! shadow. Moving vehicles have their lights on at night; parked ones do not.

use super::camera::SceneCamera;
use super::geom::{Block, Footprint, Heading};
use super::layout::{Kind, Object, Spot, World};
use super::painter::{Decal, DecalShape, On, Painter, scale};
use regseg_core::rng::Rng;

const TYRE: [u8; 3] = [24, 24, 26];
const TAIL: [u8; 3] = [160, 22, 22];
const TAIL_GLOW: [u8; 3] = [255, 46, 32];
const HEAD: [u8; 3] = [226, 226, 212];
const HEAD_GLOW: [u8; 3] = [255, 246, 214];
const LAMP_GLOW: [u8; 3] = [255, 212, 146];

pub fn object(p: &mut Painter, world: &World, o: &Object) {
    match o.kind {
        k if k.is_vehicle() => vehicle(p, o),
        Kind::Pedestrian => pedestrian(p, o),
        Kind::Bin => bin(p, o),
        Kind::Cone => cone(p, o),
        Kind::Tree => tree(p, o),
        Kind::StreetLight => street_light(p, o, towards_road(world, o)),
        _ => traffic_light(p, o),
    }
}

/// +1 when the road lies to the right of the object, -1 when to the left.
fn towards_road(world: &World, o: &Object) -> f64 {
    let mid = (world.road.left_curb + world.road.right_curb) / 2.0;
    if o.foot.x > mid { -1.0 } else { 1.0 }
}

fn shadow(p: &mut Painter, f: &Footprint, grow: f64) {
    let corners = f
        .scaled(1.0 + grow / f.length, 1.0 + grow / f.width)
        .corners();
    let poly: Vec<_> = corners
        .iter()
        .map(|&(x, z)| p.cam.ground(x, z, 0.01))
        .collect();
    let pts = p.cam.project_polygon(&poly);
    let alpha = if p.night { 0.3 } else { 0.5 };
    p.fill(&pts, [0, 0, 0], alpha, false);
}

fn glass(p: &Painter) -> [u8; 3] {
    if p.night { [12, 14, 18] } else { [50, 64, 80] }
}

/// A pair of lights mirrored across a face, glowing at night when `glow` is given.
fn pair(on: On, u: (f64, f64), v: (f64, f64), rgb: [u8; 3], glow: Option<[u8; 3]>) -> [Decal; 2] {
    let d = Decal {
        glow,
        ..Decal::quad(on, u, v, rgb)
    };
    [
        d,
        Decal {
            u: (1.0 - u.1, 1.0 - u.0),
            ..d
        },
    ]
}

fn wheel(u: f64, v: f64, radius: f64) -> Decal {
    Decal {
        shape: DecalShape::Disc(radius),
        ..Decal::quad(On::Sides, (u, u), (v, v), TYRE)
    }
}

fn vehicle(p: &mut Painter, o: &Object) {
    let (f, h, l) = (o.foot, o.height, o.foot.length);
    let paint = o.colour.rgb();
    let moving = matches!(o.spot, Spot::Lane(_) | Spot::SideRoad(_));
    let (tail, head) = (moving.then_some(TAIL_GLOW), moving.then_some(HEAD_GLOW));
    let g = glass(p);
    shadow(p, &f, 0.25);
    let clearance = match o.kind {
        Kind::Car => 0.22,
        Kind::Van => 0.3,
        _ => 0.4,
    };
    p.block(
        &Block::new(f.scaled(0.94, 0.9), 0.02, clearance + 0.08),
        TYRE,
        &[],
    );
    match o.kind {
        Kind::Car => {
            let top = h * 0.56;
            let r = 0.32;
            let wv = (r - clearance) / (top - clearance);
            let mut body = vec![
                wheel(0.18, wv, r),
                wheel(0.82, wv, r),
                Decal::quad(On::Rear, (0.38, 0.62), (0.18, 0.42), [196, 196, 186]),
                Decal::quad(On::Front, (0.3, 0.7), (0.28, 0.55), [40, 40, 44]),
            ];
            body.extend(pair(On::Rear, (0.05, 0.21), (0.5, 0.8), TAIL, tail));
            body.extend(pair(On::Front, (0.05, 0.22), (0.5, 0.76), HEAD, head));
            p.block(&Block::new(f, clearance, top), paint, &body);
            let cabin = [
                Decal::quad(On::Rear, (0.08, 0.92), (0.1, 0.9), g),
                Decal::quad(On::Front, (0.08, 0.92), (0.1, 0.9), g),
                Decal::quad(On::Sides, (0.06, 0.47), (0.12, 0.86), g),
                Decal::quad(On::Sides, (0.53, 0.94), (0.12, 0.86), g),
            ];
            let cab = f.scaled(0.52, 0.86).shifted(-0.05 * l);
            p.block(&Block::new(cab, top, h), paint, &cabin);
        }
        Kind::Van => {
            let r = 0.36;
            let wv = (r - clearance) / (h - clearance);
            let mut d = vec![
                wheel(0.17, wv, r),
                wheel(0.83, wv, r),
                Decal::quad(On::Rear, (0.08, 0.92), (0.56, 0.9), g),
                Decal::quad(On::Front, (0.06, 0.94), (0.52, 0.92), g),
                Decal::quad(On::Sides, (0.05, 0.95), (0.6, 0.9), g),
            ];
            d.extend(pair(On::Rear, (0.03, 0.12), (0.25, 0.52), TAIL, tail));
            d.extend(pair(On::Front, (0.05, 0.2), (0.18, 0.3), HEAD, head));
            p.block(&Block::new(f, clearance, h), paint, &d);
        }
        Kind::Truck => {
            let cab_len = 2.3;
            let cab = Footprint {
                length: cab_len,
                ..f.shifted((l - cab_len) / 2.0)
            };
            let cargo_len = l - cab_len - 0.2;
            let cargo = Footprint {
                length: cargo_len,
                ..f.shifted(-(l - cargo_len) / 2.0)
            };
            let (cab_top, r) = (h * 0.8, 0.48);
            let mut cab_d = vec![
                wheel(0.5, (r - clearance) / (cab_top - clearance), r),
                Decal::quad(On::Front, (0.06, 0.94), (0.55, 0.92), g),
                Decal::quad(On::Sides, (0.15, 0.85), (0.55, 0.9), g),
            ];
            cab_d.extend(pair(On::Front, (0.05, 0.2), (0.1, 0.22), HEAD, head));
            let cargo_bottom = 0.7;
            let wv = (r - cargo_bottom) / (h - cargo_bottom);
            let mut cargo_d = vec![
                wheel(0.14, wv, r),
                wheel(0.86, wv, r),
                Decal::quad(On::Rear, (0.495, 0.505), (0.03, 0.97), [40, 40, 40]),
            ];
            cargo_d.extend(pair(On::Rear, (0.03, 0.12), (0.03, 0.12), TAIL, tail));
            let box_rgb = scale(paint, 0.95);
            let parts = [
                (Block::new(cab, clearance, cab_top), paint, cab_d),
                (Block::new(cargo, cargo_bottom, h), box_rgb, cargo_d),
            ];
            let far_first = cab.distance() < cargo.distance();
            let order = if far_first { [1, 0] } else { [0, 1] };
            for i in order {
                let (b, rgb, d) = &parts[i];
                p.block(b, *rgb, d);
            }
        }
        _ => {
            let r = 0.5;
            let wv = (r - clearance) / (h - clearance);
            let mut d = vec![
                wheel(0.16, wv, r),
                wheel(0.8, wv, r),
                Decal::quad(On::Sides, (0.03, 0.97), (0.5, 0.88), g),
                Decal::quad(On::Rear, (0.1, 0.9), (0.6, 0.9), g),
                Decal::quad(On::Front, (0.04, 0.96), (0.4, 0.93), g),
            ];
            d.extend(pair(On::Rear, (0.04, 0.14), (0.1, 0.28), TAIL, tail));
            d.extend(pair(On::Front, (0.06, 0.2), (0.08, 0.18), HEAD, head));
            p.block(&Block::new(f, clearance, h), paint, &d);
        }
    }
    if p.night && moving {
        // Light cast on the road ahead of an oncoming or crossing car's headlamps.
        let front = f.shifted(l / 2.0 + 2.5);
        let c = p.cam.ground(front.x, front.z, 0.0);
        if c.z > 1.0 {
            p.glow(c, 2.2, HEAD_GLOW, 0.18);
        }
    }
}

fn pedestrian(p: &mut Painter, o: &Object) {
    let (f, h) = (o.foot, o.height);
    let mut r = Rng::new(o.variant);
    let trousers = *r.pick(&[[40, 44, 62], [30, 30, 32], [92, 92, 98], [70, 56, 42]]);
    let skin = *r.pick(&[[224, 184, 152], [192, 142, 106], [122, 86, 62]]);
    let hair = *r.pick(&[[30, 24, 20], [90, 64, 40], [60, 60, 60]]);
    shadow(p, &f, 0.25);
    p.block(
        &Block::new(f.scaled(0.6, 0.55), 0.0, 0.47 * h),
        trousers,
        &[],
    );
    p.block(
        &Block::new(f.scaled(0.7, 0.9), 0.47 * h, 0.82 * h),
        o.colour.rgb(),
        &[],
    );
    let head = p.cam.ground(f.x, f.z, 0.9 * h);
    p.disc(head, 0.07 * h, skin);
    let crown = p.cam.ground(f.x, f.z, 0.935 * h);
    p.disc(crown, 0.05 * h, hair);
}

fn bin(p: &mut Painter, o: &Object) {
    let (f, h) = (o.foot, o.height);
    shadow(p, &f, 0.1);
    let rgb = o.colour.rgb();
    p.block(&Block::new(f.scaled(0.92, 0.92), 0.0, 0.9 * h), rgb, &[]);
    p.block(&Block::new(f, 0.9 * h, h), scale(rgb, 0.8), &[]);
}

fn cone(p: &mut Painter, o: &Object) {
    let (f, h) = (o.foot, o.height);
    p.block(&Block::new(f, 0.0, 0.04), [30, 30, 30], &[]);
    let base = p.cam.ground(f.x, f.z, 0.04);
    let tip = p.cam.ground(f.x, f.z, h);
    let (bx, by) = p.cam.project(base);
    let (tx, ty) = p.cam.project(tip);
    let hw = p.cam.scale_at(f.z) * 0.16;
    let at = |t: f64| (bx + (tx - bx) * t, by + (ty - by) * t, hw * (1.0 - t));
    p.fill(
        &[(bx - hw, by), (bx + hw, by), (tx, ty)],
        [240, 108, 20],
        1.0,
        false,
    );
    let ((x0, y0, w0), (x1, y1, w1)) = (at(0.45), at(0.62));
    p.fill(
        &[(x0 - w0, y0), (x0 + w0, y0), (x1 + w1, y1), (x1 - w1, y1)],
        [236, 236, 236],
        1.0,
        false,
    );
}

fn tree(p: &mut Painter, o: &Object) {
    let (f, h) = (o.foot, o.height);
    let mut r = Rng::new(o.variant);
    shadow(p, &f, 0.6);
    p.block(&Block::new(f, 0.0, 0.55 * h), [92, 66, 42], &[]);
    let radius = 0.27 * h;
    let greens = [[44, 88, 38], [60, 110, 46], [78, 128, 56]];
    for green in greens {
        let (dx, dy) = (r.range(-0.3, 0.3) * radius, r.range(-0.25, 0.2) * radius);
        let c = p.cam.ground(f.x + dx, f.z, 0.7 * h + dy);
        p.disc(c, radius * r.range(0.7, 1.0), green);
    }
}

fn street_light(p: &mut Painter, o: &Object, towards: f64) {
    let (f, h) = (o.foot, o.height);
    let grey = [108, 110, 114];
    p.block(&Block::new(f, 0.0, h), grey, &[]);
    let along = |x: f64, length: f64, width: f64| Footprint {
        x: f.x + towards * x,
        z: f.z,
        heading: Heading::RIGHT,
        length,
        width,
    };
    p.block(&Block::new(along(0.9, 1.8, 0.1), h - 0.12, h), grey, &[]);
    let lamp = Block::new(along(1.7, 0.55, 0.28), h - 0.3, h - 0.1);
    let lamp_rgb = if p.night { LAMP_GLOW } else { [200, 200, 190] };
    p.block(&lamp, lamp_rgb, &[]);
    if p.night {
        let c = p.cam.ground(f.x + towards * 1.7, f.z, h - 0.32);
        p.glow(c, 1.1, LAMP_GLOW, 0.7);
    }
}

/// Warm pools of light on the road under the street lights (painted before objects).
pub fn street_light_pools(p: &mut Painter, world: &World) {
    for o in world.objects.iter().filter(|o| o.kind == Kind::StreetLight) {
        let (x, z) = (o.foot.x + towards_road(world, o) * 1.7, o.foot.z);
        if z < 4.0 {
            continue;
        }
        let (cx, near) = p.cam.project(p.cam.ground(x, z - 3.5, 0.0));
        let (_, far) = p.cam.project(p.cam.ground(x, z + 3.5, 0.0));
        let rx = p.cam.scale_at(z) * 4.5;
        let ry = (near - far) / 2.0;
        p.radial(cx, (near + far) / 2.0, rx, ry / rx, LAMP_GLOW, 0.3);
    }
}

fn traffic_light(p: &mut Painter, o: &Object) {
    let (f, h) = (o.foot, o.height);
    p.block(&Block::new(f, 0.0, h - 0.9), [58, 60, 64], &[]);
    let housing = Footprint {
        length: 0.3,
        width: 0.36,
        ..f
    };
    let lit = (o.variant % 3) as usize;
    let lamps = [[40, 200, 90], [250, 170, 30], [235, 40, 30]];
    let decals: Vec<Decal> = lamps
        .iter()
        .enumerate()
        .map(|(i, &rgb)| {
            let v = 0.2 + 0.3 * i as f64;
            let d = Decal {
                shape: DecalShape::Disc(0.11),
                ..Decal::quad(On::Rear, (0.5, 0.5), (v, v), scale(rgb, 0.25))
            };
            if i == lit {
                Decal {
                    rgb,
                    glow: Some(rgb),
                    ..d
                }
            } else {
                d
            }
        })
        .collect();
    p.block(&Block::new(housing, h - 1.0, h), [34, 34, 36], &decals);
}
