//! A binary mask at an image's full resolution, laid out for painting.
//!
//! One byte per pixel (0 or 1), row-major: a brush dab writes bytes directly, no bit
//! twiddling, and a dirty rectangle records which pixels changed since the last
//! `take_dirty`, so the UI uploads and undo stores only that part.

use serde::{Deserialize, Serialize};

/// An axis-aligned pixel rectangle, `x0..x1` by `y0..y1` (end exclusive).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PixelRect {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl PixelRect {
    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }
    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }
    pub fn is_empty(&self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }
    /// The smallest rectangle holding both.
    pub fn union(&self, other: &PixelRect) -> PixelRect {
        if self.is_empty() {
            return *other;
        }
        if other.is_empty() {
            return *self;
        }
        PixelRect {
            x0: self.x0.min(other.x0),
            y0: self.y0.min(other.y0),
            x1: self.x1.max(other.x1),
            y1: self.y1.max(other.y1),
        }
    }
}

/// A binary mask: `width * height` bytes, each 0 (background) or 1 (navigable).
#[derive(Clone, PartialEq, Eq)]
pub struct Mask {
    width: u32,
    height: u32,
    data: Vec<u8>,
    dirty: Option<PixelRect>,
}

impl std::fmt::Debug for Mask {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mask")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("foreground", &self.count_foreground())
            .field("dirty", &self.dirty)
            .finish()
    }
}

impl Mask {
    /// An empty (all background) mask.
    pub fn new(width: u32, height: u32) -> Mask {
        Mask {
            width,
            height,
            data: vec![0; width as usize * height as usize],
            dirty: None,
        }
    }

    /// Builds a mask from row-major bytes; any value > 0 counts as foreground.
    /// Returns `None` when the length does not match `width * height`.
    pub fn from_bytes(width: u32, height: u32, bytes: &[u8]) -> Option<Mask> {
        if bytes.len() != width as usize * height as usize {
            return None;
        }
        Some(Mask {
            width,
            height,
            data: bytes.iter().map(|&b| (b > 0) as u8).collect(),
            dirty: None,
        })
    }

    /// Takes ownership of row-major 0/1 bytes without copying; values > 1 are normalised.
    pub fn from_vec(width: u32, height: u32, mut data: Vec<u8>) -> Option<Mask> {
        if data.len() != width as usize * height as usize {
            return None;
        }
        for b in &mut data {
            *b = (*b > 0) as u8;
        }
        Some(Mask {
            width,
            height,
            data,
            dirty: None,
        })
    }

    pub fn width(&self) -> u32 {
        self.width
    }
    pub fn height(&self) -> u32 {
        self.height
    }
    /// Row-major 0/1 bytes.
    pub fn as_bytes(&self) -> &[u8] {
        &self.data
    }
    /// Row `y` as 0/1 bytes.
    pub fn row(&self, y: u32) -> &[u8] {
        let w = self.width as usize;
        &self.data[y as usize * w..(y as usize + 1) * w]
    }

    pub fn get(&self, x: u32, y: u32) -> bool {
        self.data[y as usize * self.width as usize + x as usize] != 0
    }

    /// Sets one pixel and grows the dirty rectangle. Out-of-bounds writes are ignored,
    /// so brushes can run off the edge.
    pub fn set(&mut self, x: u32, y: u32, value: bool) {
        if x >= self.width || y >= self.height {
            return;
        }
        self.data[y as usize * self.width as usize + x as usize] = value as u8;
        self.mark_dirty(PixelRect {
            x0: x,
            y0: y,
            x1: x + 1,
            y1: y + 1,
        });
    }

    /// Mutable access to row `y` for tools that fill spans; the caller marks what it
    /// changed with [`Mask::mark_dirty`].
    pub fn row_mut(&mut self, y: u32) -> &mut [u8] {
        let w = self.width as usize;
        &mut self.data[y as usize * w..(y as usize + 1) * w]
    }

    /// Sets `x0..x1` of row `y` (clamped to the mask) and marks it dirty.
    pub fn fill_span(&mut self, y: u32, x0: u32, x1: u32, value: bool) {
        if y >= self.height {
            return;
        }
        let x1 = x1.min(self.width);
        if x0 >= x1 {
            return;
        }
        self.row_mut(y)[x0 as usize..x1 as usize].fill(value as u8);
        self.mark_dirty(PixelRect {
            x0,
            y0: y,
            x1,
            y1: y + 1,
        });
    }

    /// Records that `rect` (clamped to the mask) changed.
    pub fn mark_dirty(&mut self, rect: PixelRect) {
        let rect = PixelRect {
            x0: rect.x0.min(self.width),
            y0: rect.y0.min(self.height),
            x1: rect.x1.min(self.width),
            y1: rect.y1.min(self.height),
        };
        if rect.is_empty() {
            return;
        }
        self.dirty = Some(match self.dirty {
            Some(d) => d.union(&rect),
            None => rect,
        });
    }

    /// The rectangle changed since the last call, and resets it.
    pub fn take_dirty(&mut self) -> Option<PixelRect> {
        self.dirty.take()
    }
    pub fn dirty(&self) -> Option<PixelRect> {
        self.dirty
    }

    /// Sets every pixel; marks the whole mask dirty.
    pub fn fill(&mut self, value: bool) {
        self.data.fill(value as u8);
        self.mark_dirty(self.full_rect());
    }

    pub fn full_rect(&self) -> PixelRect {
        PixelRect {
            x0: 0,
            y0: 0,
            x1: self.width,
            y1: self.height,
        }
    }

    /// Copies the pixels of `rect` out (row-major), e.g. for an undo patch.
    pub fn copy_rect(&self, rect: PixelRect) -> Vec<u8> {
        let mut out = Vec::with_capacity(rect.width() as usize * rect.height() as usize);
        for y in rect.y0..rect.y1 {
            out.extend_from_slice(&self.row(y)[rect.x0 as usize..rect.x1 as usize]);
        }
        out
    }

    /// Writes pixels previously taken with [`Mask::copy_rect`] back; marks them dirty.
    pub fn paste_rect(&mut self, rect: PixelRect, pixels: &[u8]) {
        let w = rect.width() as usize;
        debug_assert_eq!(pixels.len(), w * rect.height() as usize);
        for (i, y) in (rect.y0..rect.y1).enumerate() {
            self.row_mut(y)[rect.x0 as usize..rect.x1 as usize]
                .copy_from_slice(&pixels[i * w..(i + 1) * w]);
        }
        self.mark_dirty(rect);
    }

    pub fn count_foreground(&self) -> u64 {
        self.data.iter().map(|&b| b as u64).sum()
    }

    /// Intersection and union pixel counts with another mask of the same size.
    pub fn intersection_union(&self, other: &Mask) -> Option<(u64, u64)> {
        if self.width != other.width || self.height != other.height {
            return None;
        }
        let (mut inter, mut uni) = (0u64, 0u64);
        for (a, b) in self.data.iter().zip(&other.data) {
            inter += (a & b) as u64;
            uni += (a | b) as u64;
        }
        Some((inter, uni))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_grows_dirty_rect_and_take_resets_it() {
        let mut m = Mask::new(10, 8);
        assert_eq!(m.take_dirty(), None);
        m.set(2, 3, true);
        m.set(7, 1, true);
        assert_eq!(
            m.take_dirty(),
            Some(PixelRect {
                x0: 2,
                y0: 1,
                x1: 8,
                y1: 4
            })
        );
        assert_eq!(m.take_dirty(), None);
        assert!(m.get(2, 3) && m.get(7, 1) && !m.get(0, 0));
    }

    #[test]
    fn out_of_bounds_writes_are_ignored() {
        let mut m = Mask::new(4, 4);
        m.set(4, 0, true);
        m.fill_span(1, 2, 100, true);
        assert_eq!(m.count_foreground(), 2);
        assert_eq!(
            m.take_dirty(),
            Some(PixelRect {
                x0: 2,
                y0: 1,
                x1: 4,
                y1: 2
            })
        );
    }

    #[test]
    fn copy_and_paste_rect_restore_pixels() {
        let mut m = Mask::new(6, 5);
        m.fill_span(2, 0, 6, true);
        let r = PixelRect {
            x0: 1,
            y0: 1,
            x1: 4,
            y1: 4,
        };
        let before = m.copy_rect(r);
        m.fill(false);
        m.paste_rect(r, &before);
        assert_eq!(m.count_foreground(), 3);
        assert!(m.get(1, 2) && m.get(3, 2) && !m.get(0, 2));
    }

    #[test]
    fn from_bytes_treats_any_positive_value_as_foreground() {
        let m = Mask::from_bytes(3, 1, &[0, 255, 7]).unwrap();
        assert_eq!(m.as_bytes(), &[0, 1, 1]);
        assert!(Mask::from_bytes(3, 2, &[0; 5]).is_none());
    }
}
