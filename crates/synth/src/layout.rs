//! Scene layout on the ground plane: the objects on and beside the road (moving and parked
//! vehicles, pedestrians, bins, cones, trees, lights) and the building walls along it.

use super::geom::{Block, Footprint, GroundRect, Heading};
use super::road::{ROAD_FAR, Road, SIDE_FAR, Side, build_road, sidewalk_x};
use regseg_core::rng::Rng;

/// The named colours commands use (vehicle paint, a pedestrian's top, a bin).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Colour {
    White,
    Black,
    Silver,
    Red,
    Blue,
    Yellow,
    Green,
}

impl Colour {
    pub const ALL: [Colour; 7] = [
        Colour::White,
        Colour::Black,
        Colour::Silver,
        Colour::Red,
        Colour::Blue,
        Colour::Yellow,
        Colour::Green,
    ];
    pub fn name(self) -> &'static str {
        match self {
            Colour::White => "white",
            Colour::Black => "black",
            Colour::Silver => "silver",
            Colour::Red => "red",
            Colour::Blue => "blue",
            Colour::Yellow => "yellow",
            Colour::Green => "green",
        }
    }
    pub fn rgb(self) -> [u8; 3] {
        match self {
            Colour::White => [232, 232, 228],
            Colour::Black => [28, 29, 32],
            Colour::Silver => [160, 164, 170],
            Colour::Red => [172, 26, 30],
            Colour::Blue => [28, 62, 156],
            Colour::Yellow => [228, 186, 32],
            Colour::Green => [34, 112, 52],
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Car,
    Van,
    Truck,
    Bus,
    Pedestrian,
    Bin,
    Cone,
    Tree,
    StreetLight,
    TrafficLight,
}

impl Kind {
    /// A plain name, for the scene files.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Car => "car",
            Kind::Van => "van",
            Kind::Truck => "truck",
            Kind::Bus => "bus",
            Kind::Pedestrian => "pedestrian",
            Kind::Bin => "bin",
            Kind::Cone => "cone",
            Kind::Tree => "tree",
            Kind::StreetLight => "street_light",
            Kind::TrafficLight => "traffic_light",
        }
    }
    /// The nuScenes class Talk2Car records use; `None` for scenery nuScenes does not
    /// annotate (so commands never refer to it). nuScenes has no van class: vans are cars.
    pub fn obj_name(self) -> Option<&'static str> {
        match self {
            Kind::Car | Kind::Van => Some("vehicle.car"),
            Kind::Truck => Some("vehicle.truck"),
            Kind::Bus => Some("vehicle.bus.rigid"),
            Kind::Pedestrian => Some("human.pedestrian.adult"),
            Kind::Bin => Some("movable_object.pushable_pullable"),
            Kind::Cone => Some("movable_object.trafficcone"),
            Kind::Tree | Kind::StreetLight | Kind::TrafficLight => None,
        }
    }
    pub fn is_vehicle(self) -> bool {
        matches!(self, Kind::Car | Kind::Van | Kind::Truck | Kind::Bus)
    }
}

/// Where an object stands, which decides what commands can say about it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spot {
    Lane(usize),
    Parked(Side),
    Sidewalk(Side),
    SideRoad(Side),
    Scenery,
}

#[derive(Clone, Debug)]
pub struct Object {
    pub kind: Kind,
    pub spot: Spot,
    pub foot: Footprint,
    pub height: f64,
    /// Paint for vehicles, the top for pedestrians, the body for bins; unused otherwise.
    pub colour: Colour,
    /// Random bits the painter uses for small style choices, so drawing needs no RNG.
    pub variant: u64,
}

impl Object {
    /// The 3-D box the records report (and the 2-D box is projected from).
    pub fn block(&self) -> Block {
        Block::new(self.foot, 0.0, self.height)
    }
    /// Rear and front ends along z (rear = the end the heading points away from).
    pub fn rear_front_z(&self) -> (f64, f64) {
        let b = self.foot.bounds();
        if self.foot.heading.z >= 0.0 {
            (b.z0, b.z1)
        } else {
            (b.z1, b.z0)
        }
    }
}

/// A vertical wall between two ground points (a building facade), drawn with windows.
#[derive(Clone, Copy, Debug)]
pub struct Wall {
    pub a: (f64, f64),
    pub b: (f64, f64),
    pub height: f64,
    pub rgb: [u8; 3],
    pub variant: u64,
}

#[derive(Clone, Debug)]
pub struct World {
    pub road: Road,
    pub objects: Vec<Object>,
    pub walls: Vec<Wall>,
    pub night: bool,
    /// Buildings along the street; otherwise grass and trees.
    pub urban: bool,
    pub overcast: bool,
}

const FACADES: [[u8; 3]; 7] = [
    [196, 178, 150],
    [150, 78, 60],
    [170, 170, 172],
    [214, 204, 182],
    [120, 96, 80],
    [128, 140, 152],
    [186, 160, 128],
];

/// Lays out one scene.
pub fn build(rng: &mut Rng) -> World {
    let road = build_road(rng);
    let mut w = World {
        road,
        objects: Vec::new(),
        walls: Vec::new(),
        night: rng.chance(0.3),
        urban: rng.chance(0.7),
        overcast: rng.chance(0.3),
    };
    place_traffic(&mut w, rng);
    place_parked(&mut w, rng);
    place_sidewalk_objects(&mut w, rng);
    place_scenery(&mut w, rng);
    if w.urban {
        build_walls(&mut w, rng);
    }
    w
}

/// (width, length, height) of a vehicle kind, with some spread.
fn vehicle_size(kind: Kind, rng: &mut Rng) -> (f64, f64, f64) {
    match kind {
        Kind::Van => (
            rng.range(1.95, 2.05),
            rng.range(4.9, 5.4),
            rng.range(1.9, 2.3),
        ),
        Kind::Truck => (
            rng.range(2.4, 2.55),
            rng.range(6.5, 9.0),
            rng.range(3.0, 3.6),
        ),
        Kind::Bus => (2.55, rng.range(10.5, 12.2), rng.range(3.0, 3.3)),
        _ => (
            rng.range(1.75, 1.9),
            rng.range(4.3, 4.8),
            rng.range(1.45, 1.6),
        ),
    }
}

fn vehicle_kind(rng: &mut Rng, weights: &[f64; 4]) -> Kind {
    [Kind::Car, Kind::Van, Kind::Truck, Kind::Bus][rng.weighted(weights)]
}

impl World {
    /// Whether `rect` (grown by `margin`) is clear of every object's footprint.
    fn is_free(&self, rect: &GroundRect, margin: f64) -> bool {
        let r = rect.grown(margin);
        self.objects.iter().all(|o| !o.foot.bounds().overlaps(&r))
    }

    /// A colour no object of the same kind has yet, so "the red van" names one object.
    fn fresh_colour(&self, kind: Kind, rng: &mut Rng) -> Option<Colour> {
        let free: Vec<Colour> = Colour::ALL
            .into_iter()
            .filter(|c| {
                !self
                    .objects
                    .iter()
                    .any(|o| o.kind == kind && o.colour == *c)
            })
            .collect();
        (!free.is_empty()).then(|| *rng.pick(&free))
    }

    /// Adds the object when its footprint is clear by `margin`; reports whether it did.
    fn try_add(&mut self, o: Object, margin: f64) -> bool {
        let ok = self.is_free(&o.foot.bounds(), margin);
        if ok {
            self.objects.push(o);
        }
        ok
    }

    /// A vehicle centred across at `x` with its rear end at z = `rear` (along its heading).
    fn add_vehicle(
        &mut self,
        rng: &mut Rng,
        kind: Kind,
        spot: Spot,
        (x, rear): (f64, f64),
        heading: Heading,
        margin: f64,
    ) -> Option<(f64, f64)> {
        let colour = self.fresh_colour(kind, rng)?;
        let (width, length, height) = vehicle_size(kind, rng);
        let z = rear + heading.z * length / 2.0;
        let o = Object {
            kind,
            spot,
            foot: Footprint {
                x,
                z,
                heading,
                length,
                width,
            },
            height,
            colour,
            variant: rng.next_u64(),
        };
        let (r, f) = o.rear_front_z();
        self.try_add(o, margin).then_some((r, f))
    }
}

/// Moving vehicles: usually one ahead in our lane, others in the other lanes and side roads.
fn place_traffic(w: &mut World, rng: &mut Rng) {
    let road = w.road.clone();
    let ego = road.lanes[road.ego];
    if rng.chance(0.8) {
        let kind = vehicle_kind(rng, &[0.55, 0.15, 0.15, 0.15]);
        let h = Heading::FORWARD.tilted(rng.range(-0.01, 0.01));
        let rear = rng.range(9.0, 40.0);
        let placed = w.add_vehicle(
            rng,
            kind,
            Spot::Lane(road.ego),
            (ego.centre(), rear),
            h,
            1.0,
        );
        if let (Some((_, front)), true) = (placed, rng.chance(0.3)) {
            let kind = vehicle_kind(rng, &[0.6, 0.15, 0.15, 0.1]);
            let rear = front + rng.range(6.0, 20.0);
            w.add_vehicle(
                rng,
                kind,
                Spot::Lane(road.ego),
                (ego.centre(), rear),
                h,
                1.0,
            );
        }
    }
    for (i, lane) in road.lanes.iter().enumerate() {
        if i == road.ego {
            continue;
        }
        for _ in 0..rng.int(0, 2) {
            let kind = vehicle_kind(rng, &[0.55, 0.15, 0.15, 0.15]);
            let x = lane.centre() + rng.range(-0.2, 0.2);
            let (h, rear) = if lane.oncoming {
                let h = Heading::BACKWARD.tilted(rng.range(-0.01, 0.01));
                (h, rng.range(14.0, 80.0))
            } else {
                let h = Heading::FORWARD.tilted(rng.range(-0.015, 0.015));
                (h, rng.range(6.0, 70.0))
            };
            w.add_vehicle(rng, kind, Spot::Lane(i), (x, rear), h, 1.5);
        }
    }
    for s in road.side_roads.clone() {
        if !rng.chance(0.55) {
            continue;
        }
        // Right-hand traffic: the lane coming towards the main road is the far half of a
        // road on the right and the near half of one on the left.
        let (z, heading) = match s.side {
            Side::Right => ((s.mid() + s.z1) / 2.0, Heading::LEFT),
            Side::Left => ((s.z0 + s.mid()) / 2.0, Heading::RIGHT),
        };
        let kind = vehicle_kind(rng, &[0.6, 0.2, 0.2, 0.0]);
        let out = rng.range(4.0, 22.0);
        let rear = road.curb(s.side) + s.side.sign() * out;
        let Some(colour) = w.fresh_colour(kind, rng) else {
            continue;
        };
        let (width, length, height) = vehicle_size(kind, rng);
        let x = rear + s.side.sign() * length / 2.0;
        let o = Object {
            kind,
            spot: Spot::SideRoad(s.side),
            foot: Footprint {
                x,
                z,
                heading,
                length,
                width,
            },
            height,
            colour,
            variant: rng.next_u64(),
        };
        w.try_add(o, 1.0);
    }
}

/// Parked vehicles along the parking strips, with gaps left to park in, and sometimes a cone.
fn place_parked(w: &mut World, rng: &mut Rng) {
    let road = w.road.clone();
    for side in Side::BOTH {
        let Some((x0, x1)) = road.strip(side) else {
            continue;
        };
        let oncoming_side = side == Side::Left && road.lanes[0].oncoming;
        let mut z = rng.range(2.0, 8.0);
        while z < 70.0 {
            if !rng.chance(0.6) {
                z += rng.range(5.0, 11.0);
                continue;
            }
            let kind = vehicle_kind(rng, &[0.6, 0.25, 0.15, 0.0]);
            let (width, length, _) = vehicle_size(kind, rng);
            if road.in_gap(side, z, z + length, 1.0) {
                z = road.side_road(side).map_or(z, |s| s.z1) + rng.range(1.0, 3.0);
                continue;
            }
            // Against the curb, with 0.25 m to spare.
            let x = match side {
                Side::Left => x0 + 0.25 + width / 2.0,
                Side::Right => x1 - 0.25 - width / 2.0,
            };
            let (heading, rear) = if oncoming_side {
                (Heading::BACKWARD.tilted(rng.range(-0.01, 0.01)), z + length)
            } else {
                (Heading::FORWARD.tilted(rng.range(-0.01, 0.01)), z)
            };
            w.add_vehicle(rng, kind, Spot::Parked(side), (x, rear), heading, 0.4);
            z += length + rng.range(0.8, 2.5);
        }
        if rng.chance(0.25) {
            for _ in 0..6 {
                let z = rng.range(7.0, 40.0);
                let cone = Object {
                    kind: Kind::Cone,
                    spot: Spot::Parked(side),
                    foot: Footprint {
                        x: (x0 + x1) / 2.0,
                        z,
                        heading: Heading::FORWARD,
                        length: 0.36,
                        width: 0.36,
                    },
                    height: 0.72,
                    colour: Colour::White,
                    variant: rng.next_u64(),
                };
                if !w.objects.iter().any(|o| o.kind == Kind::Cone)
                    && !road.in_gap(side, z, z, 2.0)
                    && w.try_add(cone, 2.0)
                {
                    break;
                }
            }
        }
    }
}

/// Pedestrians and bins on the sidewalks, one pedestrian often at an intersection corner.
fn place_sidewalk_objects(w: &mut World, rng: &mut Rng) {
    let road = w.road.clone();
    let sw = road.sidewalk;
    let mut spots: Vec<(Side, f64, f64, Kind)> = Vec::new();
    if let (Some(s), true) = (road.side_roads.first(), rng.chance(0.7)) {
        let z = if rng.chance(0.6) {
            s.z0 - rng.range(0.7, 2.0)
        } else {
            s.z1 + rng.range(0.7, 2.0)
        };
        spots.push((s.side, rng.range(0.6, sw - 0.5), z, Kind::Pedestrian));
    }
    for _ in 0..rng.int(1, 4) {
        let side = *rng.pick(&Side::BOTH);
        spots.push((
            side,
            rng.range(0.6, sw - 0.4),
            rng.range(5.0, 50.0),
            Kind::Pedestrian,
        ));
    }
    for _ in 0..rng.int(0, 2) {
        let side = *rng.pick(&Side::BOTH);
        spots.push((side, 0.55, rng.range(5.0, 45.0), Kind::Bin));
    }
    for (side, out, z, kind) in spots {
        if road.in_gap(side, z, z, 0.5) {
            continue;
        }
        let Some(colour) = w.fresh_colour(kind, rng) else {
            continue;
        };
        let (width, length, height, heading) = match kind {
            Kind::Pedestrian => {
                let h = *rng.pick(&[
                    Heading::FORWARD,
                    Heading::BACKWARD,
                    Heading::LEFT,
                    Heading::RIGHT,
                ]);
                (
                    rng.range(0.5, 0.65),
                    rng.range(0.45, 0.6),
                    rng.range(1.55, 1.9),
                    h,
                )
            }
            _ => (0.58, 0.72, 1.05, Heading::FORWARD),
        };
        let o = Object {
            kind,
            spot: Spot::Sidewalk(side),
            foot: Footprint {
                x: sidewalk_x(&road, side, out),
                z,
                heading,
                length,
                width,
            },
            height,
            colour,
            variant: rng.next_u64(),
        };
        w.try_add(o, 0.3);
    }
}

/// Trees, street lights and traffic lights: never referred to, but they make the street.
fn place_scenery(w: &mut World, rng: &mut Rng) {
    let road = w.road.clone();
    let scenery = |kind, x, z, size: f64, height, variant| Object {
        kind,
        spot: Spot::Scenery,
        foot: Footprint {
            x,
            z,
            heading: Heading::FORWARD,
            length: size,
            width: size,
        },
        height,
        colour: Colour::Green,
        variant,
    };
    for side in Side::BOTH {
        if rng.chance(if w.urban { 0.6 } else { 0.9 }) {
            let out = if w.urban {
                1.0
            } else {
                road.sidewalk + rng.range(1.5, 4.0)
            };
            let mut z = rng.range(2.0, 10.0);
            while z < 100.0 {
                if !road.in_gap(side, z, z, road.sidewalk + 1.0) {
                    let x = sidewalk_x(&road, side, out);
                    let t = scenery(Kind::Tree, x, z, 0.35, rng.range(5.0, 9.0), rng.next_u64());
                    w.try_add(t, 0.4);
                }
                z += rng.range(9.0, 16.0);
            }
        }
        if rng.chance(0.6) {
            let mut z = rng.range(4.0, 20.0);
            while z < 110.0 {
                if !road.in_gap(side, z, z, 1.0) {
                    let x = sidewalk_x(&road, side, 0.35);
                    let l = scenery(Kind::StreetLight, x, z, 0.2, rng.range(7.0, 8.5), 0);
                    w.try_add(l, 0.3);
                }
                z += rng.range(22.0, 32.0);
            }
        }
    }
    if let (Some(s), true) = (road.side_roads.first(), rng.chance(0.75)) {
        for side in Side::BOTH {
            let x = sidewalk_x(&road, side, 0.5);
            let t = scenery(Kind::TrafficLight, x, s.z0 - 0.8, 0.2, 3.4, rng.next_u64());
            w.try_add(t, 0.2);
        }
    }
    if !w.urban {
        // A tree line far ahead closes the view.
        let mut x = -90.0;
        while x < 90.0 {
            let z = rng.range(100.0, 140.0);
            let t = scenery(Kind::Tree, x, z, 0.6, rng.range(9.0, 16.0), rng.next_u64());
            w.objects.push(t);
            x += rng.range(5.0, 9.0);
        }
    }
}

/// Facades along the building line on both sides, broken by side roads, plus a skyline
/// behind the end of the street.
fn build_walls(w: &mut World, rng: &mut Rng) {
    let road = w.road.clone();
    for side in Side::BOTH {
        let xb = sidewalk_x(&road, side, road.sidewalk);
        let gap = road.side_road(side);
        let mut z = -2.0;
        while z < ROAD_FAR + 5.0 {
            let len = rng.range(8.0, 28.0);
            let height = rng.range(7.0, 24.0);
            let rgb = *rng.pick(&FACADES);
            let variant = rng.next_u64();
            let mut end = z + len;
            if let Some(s) = gap {
                let (g0, g1) = (s.z0 - road.sidewalk, s.z1 + road.sidewalk);
                if end > g0 && z < g1 {
                    if z < g0 {
                        end = g0;
                    } else {
                        // The far corner building also faces the side road.
                        let far = xb + side.sign() * (SIDE_FAR - road.sidewalk);
                        w.walls.push(Wall {
                            a: (xb, g1),
                            b: (far, g1),
                            height,
                            rgb,
                            variant,
                        });
                        w.walls.push(Wall {
                            a: (far + side.sign() * road.sidewalk, g0 - 10.0),
                            b: (far + side.sign() * road.sidewalk, g1 + 10.0),
                            height: rng.range(8.0, 20.0),
                            rgb: *rng.pick(&FACADES),
                            variant: rng.next_u64(),
                        });
                        z = g1;
                        continue;
                    }
                }
            }
            w.walls.push(Wall {
                a: (xb, z),
                b: (xb, end),
                height,
                rgb,
                variant,
            });
            z = end;
        }
    }
    let mut x = -120.0;
    while x < 120.0 {
        let len = rng.range(10.0, 30.0);
        let grey = rng.range(120.0, 170.0) as u8;
        w.walls.push(Wall {
            a: (x, ROAD_FAR + 8.0),
            b: (x + len, ROAD_FAR + 8.0),
            height: rng.range(10.0, 40.0),
            rgb: [grey, grey, grey.saturating_add(8)],
            variant: rng.next_u64(),
        });
        x += len;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn objects_never_overlap_and_vehicles_stay_on_the_road() {
        for seed in 0..200 {
            let w = build(&mut Rng::new(seed));
            let surface = w.road.surface();
            for (i, a) in w.objects.iter().enumerate() {
                for b in &w.objects[i + 1..] {
                    assert!(
                        !a.foot.bounds().overlaps(&b.foot.bounds()),
                        "seed {seed}: {a:?} overlaps {b:?}"
                    );
                }
                if a.kind.is_vehicle() {
                    let fb = a.foot.bounds();
                    assert!(
                        surface.iter().any(|s| {
                            fb.x0 >= s.x0 && fb.x1 <= s.x1 && fb.z0 >= s.z0 && fb.z1 <= s.z1
                        }),
                        "seed {seed}: {a:?} off the road"
                    );
                }
            }
        }
    }

    #[test]
    fn colours_name_one_object_per_kind() {
        for seed in 0..100 {
            let w = build(&mut Rng::new(seed));
            for (i, a) in w.objects.iter().enumerate() {
                if a.kind.obj_name().is_none() || a.kind == Kind::Cone {
                    continue;
                }
                for b in &w.objects[i + 1..] {
                    assert!(!(a.kind == b.kind && a.colour == b.colour), "seed {seed}");
                }
            }
        }
    }
}
