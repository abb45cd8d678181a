//! Commands for the six action categories: what each kind of object in a scene allows, the
//! templates that phrase it, and the ground-truth region it means, as rectangles on the road
//! surface (rasterised later by the camera). Then the choice of 2 to 5 per scene.

use super::camera::SceneCamera;
use super::draw::Coverage;
use super::geom::GroundRect;
use super::layout::{Kind, Object, Spot, World};
use super::road::{Road, Side};
use regseg_core::camera::Camera;
use regseg_core::mask::Mask;
use regseg_core::rng::Rng;

pub use regseg_core::category::Category;

/// The six manoeuvres a synthetic command can ask for (every category but `Other`).
pub const CATEGORIES: [Category; 6] = [
    Category::StopPark,
    Category::Follow,
    Category::Turn,
    Category::MaintainCourse,
    Category::GoSlowFast,
    Category::ChangeLanes,
];

/// A command as chosen for a scene: text, category, referred object and region mask.
#[derive(Clone, Debug)]
pub struct Chosen {
    pub category: Category,
    pub object: usize,
    pub text: String,
    pub region: Mask,
}

struct Candidate {
    category: Category,
    object: usize,
    text: String,
    region: Vec<GroundRect>,
}

/// Regions never start nearer than this (the bottom image row is ~4.7 m ahead) ...
const MIN_Z: f64 = 1.0;
/// ... nor end beyond this.
const MAX_Z: f64 = 95.0;
/// Lateral margin inside a lane, so regions stay strictly on the road.
const LANE_INSET: f64 = 0.25;
/// The least share of a region's pixels that no object may cover.
const MIN_OPEN: f64 = 0.3;
/// At most this many commands of one category in a scene.
const PER_CATEGORY: usize = 2;

/// Picks 2 to 5 commands (fewer only when the scene offers fewer): categories as varied as
/// the scene allows, each region non-empty at this image size, and commands about different
/// objects never sharing a region, and each region at least partly in view (a slot wholly
/// behind a van says little). `usable[i]` says whether object i may be referred to.
pub fn choose(
    world: &World,
    cam: &Camera,
    usable: &[bool],
    coverage: &Coverage,
    rng: &mut Rng,
) -> Vec<Chosen> {
    let mut cands = candidates(world, usable, rng);
    rng.shuffle(&mut cands);
    let want = rng.int(2, 5);
    let mut cats = CATEGORIES;
    rng.shuffle(&mut cats);
    // One per category first (in a random category order), then the rest as shuffled.
    let mut order: Vec<usize> = cats
        .iter()
        .filter_map(|c| cands.iter().position(|k| k.category == *c))
        .collect();
    let rest: Vec<usize> = (0..cands.len()).filter(|i| !order.contains(i)).collect();
    order.extend(rest);
    let min_pixels = ((cam.width as u64 * cam.height as u64) / 4000).max(16);
    let mut out: Vec<Chosen> = Vec::new();
    for i in order {
        if out.len() == want {
            break;
        }
        let c = &cands[i];
        let same_cat = out.iter().filter(|o| o.category == c.category).count();
        if same_cat >= PER_CATEGORY || out.iter().any(|o| o.text == c.text) {
            continue;
        }
        let mut mask = Mask::new(cam.width, cam.height);
        cam.fill_ground_rects(&mut mask, &c.region);
        if mask.count_foreground() < min_pixels || coverage.open_share(&mask) < MIN_OPEN {
            continue;
        }
        if out
            .iter()
            .any(|o| o.object != c.object && o.region.as_bytes() == mask.as_bytes())
        {
            continue;
        }
        out.push(Chosen {
            category: c.category,
            object: c.object,
            text: c.text.clone(),
            region: mask,
        });
    }
    out
}

/// Every command the scene supports, one random phrasing each.
fn candidates(world: &World, usable: &[bool], rng: &mut Rng) -> Vec<Candidate> {
    let mut out = Vec::new();
    for (i, o) in world.objects.iter().enumerate() {
        if !usable.get(i).copied().unwrap_or(false) {
            continue;
        }
        let mut cx = Ctx {
            world,
            i,
            o,
            rng: &mut *rng,
            out: &mut out,
        };
        match o.spot {
            Spot::Parked(side) => cx.parked(side),
            Spot::Lane(k) if !world.road.lanes[k].oncoming => cx.moving(k),
            Spot::Sidewalk(side) => cx.on_sidewalk(side),
            _ => {}
        }
        cx.maintain_course();
        cx.turn();
    }
    out
}

struct Ctx<'a, 'r> {
    world: &'a World,
    i: usize,
    o: &'a Object,
    rng: &'r mut Rng,
    out: &'r mut Vec<Candidate>,
}

impl Ctx<'_, '_> {
    fn push(
        &mut self,
        category: Category,
        templates: &[&str],
        args: &[(&str, &str)],
        region: GroundRect,
    ) {
        self.push_rects(category, templates, args, vec![region]);
    }

    fn push_rects(
        &mut self,
        category: Category,
        templates: &[&str],
        args: &[(&str, &str)],
        region: Vec<GroundRect>,
    ) {
        let mut text = (*self.rng.pick(templates)).to_string();
        for (k, v) in args {
            text = text.replace(k, v);
        }
        if self.rng.chance(0.2) {
            text.push('.');
        }
        self.out.push(Candidate {
            category,
            object: self.i,
            text,
            region,
        });
    }

    /// "the red van", "the person in the blue shirt", ...
    fn name(&mut self) -> String {
        let c = self.o.colour.name();
        let r = &mut *self.rng;
        match self.o.kind {
            Kind::Car => format!("{c} {}", r.pick(&["car", "sedan", "car"])),
            Kind::Van => format!("{c} van"),
            Kind::Truck => format!("{c} truck"),
            Kind::Bus => format!("{c} bus"),
            Kind::Pedestrian => r
                .pick(&[
                    "person in the {c} shirt",
                    "pedestrian in {c}",
                    "man in the {c} jacket",
                    "woman in {c}",
                ])
                .replace("{c}", c),
            Kind::Bin => format!("{c} {}", r.pick(&["bin", "trash can", "garbage bin"])),
            Kind::Cone => r.pick(&["traffic cone", "orange cone"]).to_string(),
            Kind::Tree | Kind::StreetLight | Kind::TrafficLight => String::new(),
        }
    }

    /// Where the object is, as a phrase ("parked on the right", "in the left lane").
    fn place(&mut self) -> String {
        let road = &self.world.road;
        match self.o.spot {
            Spot::Parked(s) if self.o.kind == Kind::Cone => format!("on the {}", s.word()),
            Spot::Parked(s) => format!("{}on the {}", self.rng.pick(&["", "parked "]), s.word()),
            Spot::Lane(k) if k == road.ego => self
                .rng
                .pick(&["ahead of us", "in our lane", "in front of us"])
                .to_string(),
            Spot::Lane(k) if road.lanes[k].oncoming => "coming towards us".to_string(),
            Spot::Lane(k) => format!("in the {}", lane_name(road, k, self.rng)),
            Spot::SideRoad(s) => format!("on the side street to the {}", s.word()),
            Spot::Sidewalk(s) => {
                format!("on the {}{}", s.word(), self.rng.pick(&["", " sidewalk"]))
            }
            Spot::Scenery => String::new(),
        }
    }

    /// "the red van" or "the red van on the right".
    fn the(&mut self) -> String {
        let n = self.name();
        if self.rng.chance(0.4) {
            let p = self.place();
            format!("the {n} {p}")
        } else {
            format!("the {n}")
        }
    }

    /// Park behind / in front of a parked vehicle or cone, against the curb.
    fn parked(&mut self, side: Side) {
        let Some(band) = stop_band(&self.world.road, side) else {
            return;
        };
        let (rear, front) = self.o.rear_front_z();
        let dir = if self.o.foot.heading.z >= 0.0 {
            1.0
        } else {
            -1.0
        };
        let len = self.rng.range(5.5, 7.0);
        let behind = slot(self.world, band, rear - dir * 0.8, -dir, len, Some(self.i));
        let ahead = slot(self.world, band, front + dir * 0.8, dir, len, Some(self.i));
        if let Some(r) = behind {
            let t = self.the();
            self.push(
                Category::StopPark,
                &[
                    "park behind {o}",
                    "pull over behind {o}",
                    "find a spot behind {o} and park there",
                    "stop behind {o} and park",
                    "drop me off right behind {o}",
                ],
                &[("{o}", &t)],
                r,
            );
        }
        if let Some(r) = ahead {
            let t = self.the();
            self.push(
                Category::StopPark,
                &[
                    "park in front of {o}",
                    "pull in ahead of {o}",
                    "stop just in front of {o}",
                    "drop me off in front of {o}",
                    "park just past {o}",
                ],
                &[("{o}", &t)],
                r,
            );
        }
    }

    /// A vehicle driving our way in lane `k`: follow it, stop or slow behind it, overtake
    /// it, or change lanes to get behind or around it.
    fn moving(&mut self, k: usize) {
        let road = &self.world.road;
        let (rear, front) = self.o.rear_front_z();
        let band = lane_band(road, k);
        let near = if k == road.ego { MIN_Z } else { 4.0 };
        let back = rear - 1.5 - self.rng.range(10.0, 15.0);
        if let Some(r) = span(
            self.world,
            band,
            rear - 1.5,
            back.max(near),
            Some(self.i),
            3.0,
        ) {
            let t = self.the();
            let n = self.name();
            self.push(
                Category::Follow,
                &[
                    "follow {o}",
                    "follow that {n}",
                    "go after {o}",
                    "stay behind {o}",
                    "keep following {o}",
                    "tail {o}",
                ],
                &[("{o}", &t), ("{n}", &n)],
                r,
            );
        }
        let ego_band = lane_band(road, road.ego);
        if k == road.ego && clear(self.world, ego_band, MIN_Z, rear, Some(self.i)) {
            let t = self.the();
            let stop_at = (rear - 7.5).max(MIN_Z);
            if let Some(r) = span(self.world, ego_band, rear - 1.5, stop_at, Some(self.i), 3.0) {
                self.push(
                    Category::StopPark,
                    &[
                        "stop behind {o}",
                        "come to a stop behind {o}",
                        "halt right behind {o}",
                    ],
                    &[("{o}", &t)],
                    r,
                );
            }
            if rear >= 9.0 {
                self.push(
                    Category::GoSlowFast,
                    &[
                        "slow down behind {o}",
                        "slow down, {o} is braking",
                        "ease off and stay well behind {o}",
                        "drive slowly, {o} is slow",
                    ],
                    &[("{o}", &t)],
                    GroundRect::new(ego_band.0, ego_band.1, MIN_Z, rear - 2.5),
                );
            }
            for side in Side::BOTH {
                let Some(l) = road.neighbour(side) else {
                    continue;
                };
                let lb = lane_band(road, l);
                let lane = lane_name(road, l, self.rng);
                let s = side.word();
                if let Some(r) = span(
                    self.world,
                    lb,
                    (rear - 3.0).max(4.0),
                    front + 8.0,
                    None,
                    0.0,
                )
                .filter(|r| r.z1 >= front + 3.0)
                {
                    self.push(
                        Category::GoSlowFast,
                        &[
                            "speed up and overtake {o}",
                            "accelerate and pass {o} on the {s}",
                            "go faster and get past {o}",
                        ],
                        &[("{o}", &t), ("{s}", s)],
                        r,
                    );
                }
                let far = 6.0 + self.rng.range(18.0, 28.0);
                if let Some(r) = span(self.world, lb, 6.0, far, None, 8.0) {
                    self.push(
                        Category::ChangeLanes,
                        &[
                            "change to the {l} to get around {o}",
                            "switch to the {l}, {o} is too slow",
                            "move over to the {l} and get around {o}",
                        ],
                        &[("{o}", &t), ("{l}", &lane)],
                        r,
                    );
                }
            }
        }
        let adjacent = Side::BOTH.into_iter().any(|s| road.neighbour(s) == Some(k));
        if adjacent {
            let lane = lane_name(road, k, self.rng);
            let n = self.name();
            if let Some(r) = span(
                self.world,
                band,
                rear - 2.0,
                (rear - 16.0).max(4.0),
                Some(self.i),
                4.0,
            ) {
                self.push(
                    Category::ChangeLanes,
                    &[
                        "switch to the {l} behind the {n}",
                        "get into the {l} behind the {n}",
                        "change lanes and get behind the {n}",
                        "move over to the {l}, behind the {n}",
                    ],
                    &[("{l}", &lane), ("{n}", &n)],
                    r,
                );
            }
            if let Some(r) = span(self.world, ego_band, rear, front + 10.0, None, 0.0)
                .filter(|r| r.z1 >= front + 6.0 && clear(self.world, ego_band, MIN_Z, rear, None))
            {
                self.push(
                    Category::GoSlowFast,
                    &[
                        "speed up and pass the {n} in the {l}",
                        "go faster and get ahead of the {n}",
                        "accelerate past the {n} on our {s}",
                    ],
                    &[
                        ("{n}", &n),
                        ("{l}", &lane),
                        ("{s}", side_of(road, k).word()),
                    ],
                    r,
                );
            }
        }
    }

    /// A pedestrian or bin on the sidewalk: stop next to it, or slow down for a pedestrian.
    fn on_sidewalk(&mut self, side: Side) {
        let road = &self.world.road;
        let z = self.o.foot.z;
        if let Some(band) = stop_band(road, side) {
            let len = self.rng.range(5.5, 7.0);
            let fits = [0.0, -2.5, 2.5, -5.0, 5.0].into_iter().find_map(|d| {
                let (a, b) = (z + d - len / 2.0, z + d + len / 2.0);
                (a >= 2.0
                    && !road.in_gap(side, a, b, 1.0)
                    && clear(self.world, band, a - 0.8, b + 0.8, None))
                .then(|| GroundRect::new(band.0, band.1, a, b))
            });
            if let Some(r) = fits {
                let t = self.the();
                let pick_up: &[&str] = if self.o.kind == Kind::Pedestrian {
                    &[
                        "stop next to {o}",
                        "pull over by {o}",
                        "pick up {o}",
                        "let me out next to {o}",
                        "park near {o}",
                    ]
                } else {
                    &["stop next to {o}", "pull over by {o}", "park next to {o}"]
                };
                self.push(Category::StopPark, pick_up, &[("{o}", &t)], r);
            }
        }
        let ego = lane_band(road, road.ego);
        if self.o.kind == Kind::Pedestrian
            && z >= 10.0
            && let Some(r) = span(self.world, ego, MIN_Z, z - 3.0, None, 6.0)
        {
            let t = self.the();
            self.push(
                Category::GoSlowFast,
                &[
                    "slow down, {o} might cross",
                    "slow down for {o}",
                    "drive slowly past {o}",
                ],
                &[("{o}", &t)],
                r,
            );
        }
    }

    /// Carry on in our lane, past anything that is not in it.
    fn maintain_course(&mut self) {
        let road = &self.world.road;
        if self.o.spot == Spot::Lane(road.ego) {
            return;
        }
        let ego = lane_band(road, road.ego);
        let far = self.rng.range(30.0, 55.0);
        let Some(r) = span(self.world, ego, MIN_Z, far, None, 8.0) else {
            return;
        };
        let t = self.the();
        let mut templates = vec![
            "continue straight past {o}",
            "keep going straight, ignore {o}",
            "stay in this lane and pass {o}",
            "go straight on past {o}",
            "keep driving in this lane past {o}",
        ];
        if road.side_roads.iter().any(|s| s.z1 + 2.0 < r.z1) {
            templates.push("continue straight through the intersection past {o}");
        }
        self.push(Category::MaintainCourse, &templates, &[("{o}", &t)], r);
    }

    /// Turn into a side road, named by an object near it (on its corner or in it).
    fn turn(&mut self) {
        let road = &self.world.road;
        for s in road.side_roads.iter().copied() {
            let near_corner = match self.o.spot {
                Spot::SideRoad(side) => side == s.side,
                Spot::Sidewalk(side) | Spot::Parked(side) => {
                    side == s.side && self.o.foot.z > s.z0 - 15.0 && self.o.foot.z < s.z1 + 8.0
                }
                _ => false,
            };
            if !near_corner {
                continue;
            }
            let ego = road.lanes[road.ego];
            let c = road.curb(s.side);
            let reach = self.rng.range(10.0, 16.0);
            // From our lane across the intersection into the side road's outgoing lane: the
            // near half of a road on the right, the far half of one on the left.
            let turn = match s.side {
                Side::Right => {
                    GroundRect::new(ego.x0 + LANE_INSET, c + reach, s.z0 + 0.3, s.mid() - 0.2)
                }
                Side::Left => {
                    GroundRect::new(c - reach, ego.x1 - LANE_INSET, s.mid() + 0.2, s.z1 - 0.3)
                }
            };
            // Plus our lane from a little before the intersection up to where the turn
            // begins (across the near half first for a left turn).
            let (x0, x1) = lane_band(road, road.ego);
            let lead_in = GroundRect::new(x0, x1, (s.z0 - 8.0).max(MIN_Z), turn.z0 + 0.2);
            let t = self.the();
            let templates: &[&str] = if self.o.spot == Spot::SideRoad(s.side) {
                &[
                    "turn {s} into the street where {o} is",
                    "take the {s} turn, towards {o}",
                    "turn {s} at the intersection, {o} is waiting there",
                ]
            } else {
                &[
                    "turn {s} at the intersection near {o}",
                    "take the next {s} by {o}",
                    "turn {s} just after {o}",
                    "make a {s} turn at the crossing after {o}",
                    "turn {s} into the side street next to {o}",
                ]
            };
            let args = [("{o}", t.as_str()), ("{s}", s.side.word())];
            self.push_rects(Category::Turn, templates, &args, vec![lead_in, turn]);
        }
    }
}

/// Which side of our lane lane `k` is on.
fn side_of(road: &Road, k: usize) -> Side {
    if k < road.ego {
        Side::Left
    } else {
        Side::Right
    }
}

/// "left lane", "middle lane", "lane to our right", ... for a lane running our way.
fn lane_name(road: &Road, k: usize, rng: &mut Rng) -> String {
    let ways = road.same_way();
    let pos = ways.iter().position(|&l| l == k).unwrap_or(0);
    let absolute = match (ways.len(), pos) {
        (2, 0) | (3, 0) => Some("left lane"),
        (2, 1) | (3, 2) => Some("right lane"),
        (3, 1) => Some("middle lane"),
        _ => None,
    };
    let s = side_of(road, k).word();
    match absolute {
        Some(a) if rng.chance(0.6) => a.to_string(),
        _ => rng
            .pick(&["lane to our {s}", "next lane on the {s}"])
            .replace("{s}", s),
    }
}

/// Lane `k` across, inset so regions stay strictly inside it.
fn lane_band(road: &Road, k: usize) -> (f64, f64) {
    let l = road.lanes[k];
    (l.x0 + LANE_INSET, l.x1 - LANE_INSET)
}

/// Where a car pulls over on `side`: the parking strip, else the curb half of the outer
/// lane when that lane runs our way.
fn stop_band(road: &Road, side: Side) -> Option<(f64, f64)> {
    if let Some((x0, x1)) = road.strip(side) {
        return Some((x0 + 0.2, x1 - 0.2));
    }
    let outer = match side {
        Side::Left => road.lanes.first()?,
        Side::Right => road.lanes.last()?,
    };
    if outer.oncoming {
        return None;
    }
    Some(match side {
        Side::Left => (outer.x0 + 0.2, outer.x0 + 2.4),
        Side::Right => (outer.x1 - 2.4, outer.x1 - 0.2),
    })
}

/// Footprint z-ranges of objects crossing the band, except `skip`.
fn blockers(world: &World, band: (f64, f64), skip: Option<usize>) -> Vec<(f64, f64)> {
    world
        .objects
        .iter()
        .enumerate()
        .filter(|(i, _)| Some(*i) != skip)
        .map(|(_, o)| o.foot.bounds())
        .filter(|b| b.x0 < band.1 && b.x1 > band.0)
        .map(|b| (b.z0, b.z1))
        .collect()
}

/// Whether `z0..z1` of the band is free of objects (except `skip`).
fn clear(world: &World, band: (f64, f64), z0: f64, z1: f64, skip: Option<usize>) -> bool {
    blockers(world, band, skip)
        .iter()
        .all(|&(a, b)| b <= z0 || a >= z1)
}

/// The band from `from` towards `to` (either direction), cut 1.5 m short of the first
/// object in the way and to MIN_Z..MAX_Z; `None` when an object sits at `from` or what is
/// left is shorter than `min_len`.
fn span(
    world: &World,
    band: (f64, f64),
    from: f64,
    to: f64,
    skip: Option<usize>,
    min_len: f64,
) -> Option<GroundRect> {
    const GAP: f64 = 1.5;
    let mut end = to.clamp(MIN_Z, MAX_Z);
    let from = from.clamp(MIN_Z, MAX_Z);
    for (a, b) in blockers(world, band, skip) {
        if a - GAP < from && from < b + GAP {
            return None;
        }
        if to > from && a > from {
            end = end.min(a - GAP);
        } else if to < from && b < from {
            end = end.max(b + GAP);
        }
    }
    let (z0, z1) = (from.min(end), from.max(end));
    (z1 - z0 >= min_len.max(0.5)).then(|| GroundRect::new(band.0, band.1, z0, z1))
}

/// A parking slot of `len` starting at `edge` and running in `dir` (+1 ahead, -1 back),
/// shortened by whatever is in the way; at least 4.5 m long and reaching 6 m ahead.
fn slot(
    world: &World,
    band: (f64, f64),
    edge: f64,
    dir: f64,
    len: f64,
    skip: Option<usize>,
) -> Option<GroundRect> {
    span(world, band, edge, edge + dir * len, skip, 4.5).filter(|r| r.z1 >= 6.0)
}
