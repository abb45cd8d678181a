//! The street's ground plan: lanes (ours and oncoming), parking strips, curbs, sidewalks
//! and an optional intersection with side roads. Right-hand traffic; the ego car sits at
//! x = 0 in the centre of its lane.

use super::geom::GroundRect;
use regseg_core::rng::Rng;

/// Where the modelled street ends ahead (metres).
pub const ROAD_FAR: f64 = 150.0;
/// How far a side road runs out from the main road's curb.
pub const SIDE_FAR: f64 = 80.0;
pub const CURB_HEIGHT: f64 = 0.15;
/// Side roads overlap the main carriageway by this much so the road surface has no seam.
const SIDE_OVERLAP: f64 = 1.0;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Left,
    Right,
}

impl Side {
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];
    /// -1 on the left, +1 on the right: multiply an outward distance by it to get x.
    pub fn sign(self) -> f64 {
        match self {
            Side::Left => -1.0,
            Side::Right => 1.0,
        }
    }
    pub fn word(self) -> &'static str {
        match self {
            Side::Left => "left",
            Side::Right => "right",
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub struct Lane {
    pub x0: f64,
    pub x1: f64,
    pub oncoming: bool,
}

impl Lane {
    pub fn centre(&self) -> f64 {
        (self.x0 + self.x1) / 2.0
    }
}

/// A side road leaving the main road between `z0` and `z1`.
#[derive(Clone, Copy, Debug)]
pub struct SideRoad {
    pub side: Side,
    pub z0: f64,
    pub z1: f64,
}

impl SideRoad {
    pub fn mid(&self) -> f64 {
        (self.z0 + self.z1) / 2.0
    }
}

#[derive(Clone, Debug)]
pub struct Road {
    /// Left to right.
    pub lanes: Vec<Lane>,
    /// Index of the lane the ego car drives in.
    pub ego: usize,
    /// Parking strips between the outer lane and the curb, `[left, right]`, as (x0, x1).
    pub parking: [Option<(f64, f64)>; 2],
    pub left_curb: f64,
    pub right_curb: f64,
    pub sidewalk: f64,
    pub side_roads: Vec<SideRoad>,
    /// Where the dashed lines start their 9 m period, so dashes differ between scenes.
    pub dash_phase: f64,
    /// A zebra crossing before the intersection.
    pub crosswalk: bool,
}

impl Road {
    pub fn curb(&self, side: Side) -> f64 {
        match side {
            Side::Left => self.left_curb,
            Side::Right => self.right_curb,
        }
    }
    pub fn strip(&self, side: Side) -> Option<(f64, f64)> {
        self.parking[(side == Side::Right) as usize]
    }
    pub fn side_road(&self, side: Side) -> Option<&SideRoad> {
        self.side_roads.iter().find(|s| s.side == side)
    }
    /// The lane next to ours on `side`, when it runs in our direction.
    pub fn neighbour(&self, side: Side) -> Option<usize> {
        let i = match side {
            Side::Left => self.ego.checked_sub(1)?,
            Side::Right => self.ego + 1,
        };
        self.lanes.get(i).filter(|l| !l.oncoming).map(|_| i)
    }
    /// Lanes running our way, left to right.
    pub fn same_way(&self) -> Vec<usize> {
        (0..self.lanes.len())
            .filter(|&i| !self.lanes[i].oncoming)
            .collect()
    }
    /// The drivable surface (carriageway and side roads) as ground rectangles.
    pub fn surface(&self) -> Vec<GroundRect> {
        let mut out = vec![GroundRect::new(
            self.left_curb,
            self.right_curb,
            0.0,
            ROAD_FAR,
        )];
        for s in &self.side_roads {
            let c = self.curb(s.side);
            let (a, b) = (
                c - s.side.sign() * SIDE_OVERLAP,
                c + s.side.sign() * SIDE_FAR,
            );
            out.push(GroundRect::new(a.min(b), a.max(b), s.z0, s.z1));
        }
        out
    }
    /// Whether `z0..z1` (plus `margin`) touches the intersection's opening on `side`.
    pub fn in_gap(&self, side: Side, z0: f64, z1: f64, margin: f64) -> bool {
        self.side_road(side)
            .is_some_and(|s| z1 > s.z0 - margin && z0 < s.z1 + margin)
    }
}

/// Draws a street: 2 to 4 lanes, sometimes two-way, parking strips, maybe an intersection.
pub fn build_road(rng: &mut Rng) -> Road {
    let n = rng.int(2, 4);
    let lw = rng.range(3.0, 3.6);
    let oncoming = match (rng.chance(0.55), n) {
        (false, _) => 0,
        (true, 4) => 2,
        (true, _) => 1,
    };
    let ego = rng.int(oncoming, n - 1);
    let lanes: Vec<Lane> = (0..n)
        .map(|i| {
            let x0 = (i as f64 - ego as f64) * lw - lw / 2.0;
            Lane {
                x0,
                x1: x0 + lw,
                oncoming: i < oncoming,
            }
        })
        .collect();
    let left_w = rng
        .chance(if oncoming > 0 { 0.35 } else { 0.5 })
        .then(|| rng.range(2.2, 2.6));
    let right_w = rng.chance(0.75).then(|| rng.range(2.2, 2.6));
    let (inner_l, inner_r) = (lanes[0].x0, lanes[n - 1].x1);
    let left_curb = inner_l - left_w.unwrap_or(0.0);
    let right_curb = inner_r + right_w.unwrap_or(0.0);
    let mut side_roads = Vec::new();
    if rng.chance(0.45) {
        let (mid, width) = (rng.range(14.0, 32.0), rng.range(7.0, 9.0));
        let sides: &[Side] = match rng.weighted(&[0.35, 0.35, 0.3]) {
            0 => &[Side::Left],
            1 => &[Side::Right],
            _ => &Side::BOTH,
        };
        for &side in sides {
            side_roads.push(SideRoad {
                side,
                z0: mid - width / 2.0,
                z1: mid + width / 2.0,
            });
        }
    }
    Road {
        parking: [
            left_w.map(|_| (left_curb, inner_l)),
            right_w.map(|_| (inner_r, right_curb)),
        ],
        lanes,
        ego,
        left_curb,
        right_curb,
        sidewalk: rng.range(2.5, 4.5),
        crosswalk: !side_roads.is_empty() && rng.chance(0.6),
        side_roads,
        dash_phase: rng.range(0.0, 9.0),
    }
}

/// A point on the sidewalk of `side`, `out` metres from the curb.
pub fn sidewalk_x(road: &Road, side: Side, out: f64) -> f64 {
    road.curb(side) + side.sign() * out
}
