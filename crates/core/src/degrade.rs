//! Degraded copies of a mask, for review traps (docs/workflow.md, "Gold samples, traps
//! and assignments"): shifted, eroded, dilated, holed, moved to the wrong lane. Pure
//! functions over a [`Mask`]; a kind is written as `name[:n]` (`shift:40`, `erode:8`).

use super::mask::Mask;

/// One degradation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Degrade {
    /// Moved right by `dx` and down by `dy` pixels (negative: left, up); what leaves the
    /// image is lost.
    Shift { dx: i32, dy: i32 },
    /// Every pixel within `r` (Chebyshev distance) of the background removed.
    Erode(u32),
    /// Every pixel within `r` of the region added.
    Dilate(u32),
    /// A disc of radius `r` cut out at the region's centroid.
    Hole(u32),
    /// Mirrored about the image's vertical centre line: the other side of the road.
    WrongLane,
}

/// The kinds `parse` knows, for messages.
pub const KINDS: &str = "shift:DX[,DY], erode:R, dilate:R, hole:R, wrong_lane";

fn number<T: std::str::FromStr>(kind: &str, s: Option<&str>) -> Result<T, String> {
    s.ok_or_else(|| format!("{kind:?} needs a number of pixels ({KINDS})"))?
        .trim()
        .parse()
        .map_err(|_| format!("{kind:?}: not a number of pixels ({KINDS})"))
}

impl Degrade {
    /// Parses `shift:40`, `shift:-20,5`, `erode:8`, `dilate:8`, `hole:30`, `wrong_lane`.
    pub fn parse(kind: &str) -> Result<Degrade, String> {
        let (name, arg) = match kind.split_once(':') {
            Some((n, a)) => (n, Some(a)),
            None => (kind, None),
        };
        let d = match name.trim() {
            "shift" => {
                let arg = arg.unwrap_or("");
                let (dx, dy) = arg.split_once(',').unwrap_or((arg, "0"));
                Degrade::Shift {
                    dx: number(kind, Some(dx))?,
                    dy: number(kind, Some(dy))?,
                }
            }
            "erode" => Degrade::Erode(number(kind, arg)?),
            "dilate" => Degrade::Dilate(number(kind, arg)?),
            "hole" => Degrade::Hole(number(kind, arg)?),
            "wrong_lane" | "wrong-lane" if arg.is_none() => Degrade::WrongLane,
            _ => return Err(format!("unknown trap kind {kind:?}; kinds: {KINDS}")),
        };
        let r = match d {
            Degrade::Erode(r) | Degrade::Dilate(r) | Degrade::Hole(r) => r,
            _ => 1,
        };
        if r == 0 || r > 4096 {
            return Err(format!("{kind:?}: the radius must be 1 to 4096 pixels"));
        }
        Ok(d)
    }

    /// The kind as `parse` reads it (the name a trap records).
    pub fn name(&self) -> String {
        match self {
            Degrade::Shift { dx, dy: 0 } => format!("shift:{dx}"),
            Degrade::Shift { dx, dy } => format!("shift:{dx},{dy}"),
            Degrade::Erode(r) => format!("erode:{r}"),
            Degrade::Dilate(r) => format!("dilate:{r}"),
            Degrade::Hole(r) => format!("hole:{r}"),
            Degrade::WrongLane => "wrong_lane".into(),
        }
    }

    pub fn apply(&self, m: &Mask) -> Mask {
        match *self {
            Degrade::Shift { dx, dy } => shift(m, dx, dy),
            Degrade::Erode(r) => morph(m, r, false),
            Degrade::Dilate(r) => morph(m, r, true),
            Degrade::Hole(r) => hole(m, r),
            Degrade::WrongLane => mirror(m),
        }
    }
}

/// Applies the kinds in order.
pub fn apply_all(m: &Mask, kinds: &[Degrade]) -> Mask {
    kinds.iter().fold(m.clone(), |acc, d| d.apply(&acc))
}

fn shift(m: &Mask, dx: i32, dy: i32) -> Mask {
    let (w, h) = (m.width() as i64, m.height() as i64);
    let mut out = Mask::new(m.width(), m.height());
    for y in 0..h {
        for x in 0..w {
            let (sx, sy) = (x - dx as i64, y - dy as i64);
            if sx >= 0 && sy >= 0 && sx < w && sy < h && m.get(sx as u32, sy as u32) {
                out.set(x as u32, y as u32, true);
            }
        }
    }
    out
}

/// Separable square (Chebyshev) dilation of the foreground (`grow`) or of the
/// background (erosion), by running counts along rows then columns.
fn morph(m: &Mask, r: u32, grow: bool) -> Mask {
    let (w, h) = (m.width() as usize, m.height() as usize);
    // Work on "is the value we grow": foreground for dilation, background for erosion.
    let src: Vec<bool> = m.as_bytes().iter().map(|&b| (b != 0) == grow).collect();
    let r = r as usize;
    let pass = |line: &[bool]| -> Vec<bool> {
        let n = line.len();
        let mut prefix = vec![0usize; n + 1];
        for i in 0..n {
            prefix[i + 1] = prefix[i] + line[i] as usize;
        }
        (0..n)
            .map(|i| prefix[(i + r + 1).min(n)] - prefix[i.saturating_sub(r)] > 0)
            .collect()
    };
    let mut rows = vec![false; w * h];
    for y in 0..h {
        rows[y * w..(y + 1) * w].copy_from_slice(&pass(&src[y * w..(y + 1) * w]));
    }
    let mut out = Mask::new(m.width(), m.height());
    for x in 0..w {
        let col: Vec<bool> = (0..h).map(|y| rows[y * w + x]).collect();
        for (y, v) in pass(&col).into_iter().enumerate() {
            out.set(x as u32, y as u32, v == grow);
        }
    }
    out
}

/// The region's centroid (mean pixel position), if it has pixels.
pub fn centroid(m: &Mask) -> Option<(f64, f64)> {
    let (mut sx, mut sy, mut n) = (0f64, 0f64, 0u64);
    for y in 0..m.height() {
        for (x, &b) in m.row(y).iter().enumerate() {
            if b != 0 {
                sx += x as f64;
                sy += y as f64;
                n += 1;
            }
        }
    }
    (n > 0).then(|| (sx / n as f64, sy / n as f64))
}

fn hole(m: &Mask, r: u32) -> Mask {
    let mut out = m.clone();
    let Some((cx, cy)) = centroid(m) else {
        return out;
    };
    let r2 = (r as f64) * (r as f64);
    for y in 0..m.height() {
        for x in 0..m.width() {
            let (ddx, ddy) = (x as f64 - cx, y as f64 - cy);
            if ddx * ddx + ddy * ddy <= r2 {
                out.set(x, y, false);
            }
        }
    }
    out
}

fn mirror(m: &Mask) -> Mask {
    let w = m.width();
    let mut out = Mask::new(w, m.height());
    for y in 0..m.height() {
        for x in 0..w {
            if m.get(x, y) {
                out.set(w - 1 - x, y, true);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Mask {
        let mut m = Mask::new(20, 10);
        for y in 2..6 {
            for x in 3..9 {
                m.set(x, y, true);
            }
        }
        m
    }

    #[test]
    fn kinds_parse_and_name_themselves() {
        for k in [
            "shift:40",
            "shift:-3,2",
            "erode:8",
            "dilate:1",
            "hole:5",
            "wrong_lane",
        ] {
            assert_eq!(Degrade::parse(k).unwrap().name(), k);
        }
        assert_eq!(Degrade::parse("wrong-lane").unwrap(), Degrade::WrongLane);
        for bad in ["shift", "erode:0", "blur:3", "hole:x", "wrong_lane:2"] {
            assert!(Degrade::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn each_kind_does_what_it_says() {
        let m = square();
        assert_eq!(m.count_foreground(), 24);
        let s = Degrade::Shift { dx: 2, dy: 1 }.apply(&m);
        assert!(s.get(5, 3) && !s.get(3, 2) && s.get(10, 6));
        assert_eq!(Degrade::Erode(1).apply(&m).count_foreground(), 8);
        assert_eq!(Degrade::Dilate(1).apply(&m).count_foreground(), 48);
        let w = Degrade::WrongLane.apply(&m);
        assert!(w.get(19 - 3, 2) && !w.get(3, 2));
        assert_eq!(centroid(&m), Some((5.5, 3.5)));
        let h = Degrade::Hole(1).apply(&m);
        assert!(h.count_foreground() < 24 && !h.get(5, 3));
        let both = apply_all(&m, &[Degrade::Dilate(1), Degrade::Erode(1)]);
        assert_eq!(both.count_foreground(), 24);
    }
}
