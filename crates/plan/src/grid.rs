//! The ground grid: 0.1 m cells over X in [-25, 25] m, Z in [0.5, 60] m, filled by
//! projecting each cell's centre into the image and reading the map there. Sampling cell
//! centres (not splatting pixels) leaves no holes at any range; cells whose centre falls
//! outside the image are unknown.

use regseg_core::camera::Camera;
use regseg_core::mask::Mask;

pub const CELL: f64 = 0.1;
pub const X_RANGE: (f64, f64) = (-25.0, 25.0);
pub const Z_RANGE: (f64, f64) = (0.5, 60.0);

/// Where a cell's centre lands in the image.
const BELOW_IMAGE: u32 = u32::MAX;
const OUTSIDE: u32 = u32::MAX - 1;

/// The grid's geometry: cell (ix, iz) has its centre at
/// (x0 + (ix + 0.5) cell, z0 + (iz + 0.5) cell); cells are stored row by row of z.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridSpec {
    pub x0: f64,
    pub z0: f64,
    pub cell: f64,
    pub nx: usize,
    pub nz: usize,
}

impl Default for GridSpec {
    fn default() -> GridSpec {
        GridSpec {
            x0: X_RANGE.0,
            z0: Z_RANGE.0,
            cell: CELL,
            nx: ((X_RANGE.1 - X_RANGE.0) / CELL).round() as usize,
            nz: ((Z_RANGE.1 - Z_RANGE.0) / CELL).round() as usize,
        }
    }
}

impl GridSpec {
    pub fn len(&self) -> usize {
        self.nx * self.nz
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn centre(&self, i: usize) -> (f64, f64) {
        let (ix, iz) = (i % self.nx, i / self.nx);
        (
            self.x0 + (ix as f64 + 0.5) * self.cell,
            self.z0 + (iz as f64 + 0.5) * self.cell,
        )
    }
    /// The cell holding the point, `None` outside the grid.
    pub fn index(&self, x: f64, z: f64) -> Option<usize> {
        let fx = (x - self.x0) / self.cell;
        let fz = (z - self.z0) / self.cell;
        if !(fx >= 0.0 && fz >= 0.0) {
            return None;
        }
        let (ix, iz) = (fx as usize, fz as usize);
        (ix < self.nx && iz < self.nz).then(|| iz * self.nx + ix)
    }
    pub fn x_max(&self) -> f64 {
        self.x0 + self.nx as f64 * self.cell
    }
    pub fn z_max(&self) -> f64 {
        self.z0 + self.nz as f64 * self.cell
    }
}

/// Which pixel each cell reads: computed once per camera, reused for every map of that
/// image (region, road).
#[derive(Clone, Debug)]
pub struct Projection {
    pub spec: GridSpec,
    width: u32,
    pixel: Vec<u32>,
}

impl Projection {
    pub fn new(spec: GridSpec, cam: &Camera) -> Projection {
        let proj = cam.ground_projector();
        let (w, h) = (cam.width as f64, cam.height as f64);
        // The blind strip: nearer than the bottom row's ground line, and no wider than it.
        let blind = match (cam.pixel_to_ground(0.0, h), cam.pixel_to_ground(w, h)) {
            (Some(l), Some(r)) => (l.0.min(r.0), l.0.max(r.0)),
            _ => (0.0, -1.0),
        };
        let mut pixel = Vec::with_capacity(spec.len());
        for iz in 0..spec.nz {
            let z = spec.z0 + (iz as f64 + 0.5) * spec.cell;
            for ix in 0..spec.nx {
                let x = spec.x0 + (ix as f64 + 0.5) * spec.cell;
                pixel.push(match proj.project(x, z) {
                    Some((u, v)) if u >= 0.0 && u < w && v >= 0.0 && v < h => {
                        v as u32 * cam.width + u as u32
                    }
                    Some((_, v)) if v >= h && x >= blind.0 && x <= blind.1 => BELOW_IMAGE,
                    _ => OUTSIDE,
                });
            }
        }
        Projection {
            spec,
            width: cam.width,
            pixel,
        }
    }

    /// Whether cell `i` is seen in the image.
    pub fn known(&self, i: usize) -> bool {
        self.pixel[i] < OUTSIDE
    }

    /// Whether cell `i` lies in the strip just ahead of the car that the image's bottom
    /// edge cuts off (seen by no pixel, but straight in front of the bonnet): nearer than
    /// the bottom row's ground line and within its width.
    pub fn below_image(&self, i: usize) -> bool {
        self.pixel[i] == BELOW_IMAGE
    }

    /// The pixel (x, y) cell `i` reads, if seen.
    pub fn pixel(&self, i: usize) -> Option<(u32, u32)> {
        let p = self.pixel[i];
        (p < OUTSIDE).then(|| (p % self.width, p / self.width))
    }

    /// A grid of a mask's values (0 or 1; unknown cells NaN).
    pub fn sample_mask(&self, mask: &Mask) -> GroundGrid {
        let bytes = mask.as_bytes();
        self.sample(|p| {
            bytes
                .get(p as usize)
                .map_or(f32::NAN, |&b| (b != 0) as u8 as f32)
        })
    }

    /// A grid of a probability map's values (row-major, the image's size).
    pub fn sample_map(&self, map: &[f32]) -> GroundGrid {
        self.sample(|p| map.get(p as usize).copied().unwrap_or(f32::NAN))
    }

    fn sample(&self, read: impl Fn(u32) -> f32) -> GroundGrid {
        let values = self
            .pixel
            .iter()
            .map(|&p| if p < OUTSIDE { read(p) } else { f32::NAN })
            .collect();
        GroundGrid {
            spec: self.spec,
            values,
        }
    }
}

/// One value per cell: a probability (a mask gives 0 or 1), NaN where unknown.
#[derive(Clone, Debug)]
pub struct GroundGrid {
    pub spec: GridSpec,
    pub values: Vec<f32>,
}

impl GroundGrid {
    /// The 4-connected components of cells at or above `threshold`, largest first (ties by
    /// first cell), each as its cell indices in ascending order.
    pub fn components(&self, threshold: f32) -> Vec<Vec<usize>> {
        let on: Vec<u8> = self
            .values
            .iter()
            .map(|&v| u8::from(v >= threshold))
            .collect();
        let mut out = regseg_core::pieces::pieces(&on, self.spec.nx);
        out.sort_by(|a, b| b.len().cmp(&a.len()).then(a[0].cmp(&b[0])));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calibration::talk2car_a;

    #[test]
    fn the_grid_has_the_issue_s_extent() {
        let s = GridSpec::default();
        assert_eq!((s.nx, s.nz), (500, 595));
        assert_eq!(s.index(-25.0, 0.5), Some(0));
        assert_eq!(s.index(24.99, 59.99), Some(s.len() - 1));
        assert_eq!(s.index(25.0, 10.0), None);
        let (x, z) = s.centre(s.index(1.23, 7.89).unwrap());
        assert!((x - 1.25).abs() < 1e-9 && (z - 7.85).abs() < 1e-9);
    }

    #[test]
    fn near_cells_are_below_the_image_and_far_side_cells_outside() {
        let p = Projection::new(GridSpec::default(), &talk2car_a());
        let s = p.spec;
        assert!(p.below_image(s.index(0.0, 1.0).unwrap()));
        assert!(p.known(s.index(0.0, 10.0).unwrap()));
        assert!(
            !p.known(s.index(-24.0, 5.0).unwrap()) && !p.below_image(s.index(-24.0, 5.0).unwrap())
        );
    }

    #[test]
    fn components_are_four_connected_and_largest_first() {
        let spec = GridSpec {
            x0: 0.0,
            z0: 0.0,
            cell: 1.0,
            nx: 4,
            nz: 3,
        };
        #[rustfmt::skip]
        let values = vec![
            1.0, 0.0, 1.0, 1.0,
            0.0, 1.0, 0.0, 1.0,
            0.0, 0.0, f32::NAN, 1.0,
        ];
        let g = GroundGrid { spec, values };
        let c = g.components(0.5);
        assert_eq!(c, vec![vec![2, 3, 7, 11], vec![0], vec![5]]);
    }
}
