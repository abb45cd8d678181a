//! Undo per stroke as tile patches: before a tool writes, the tiles it will touch are
//! copied once; at the end of the stroke the touched tiles' before and after pixels make
//! one patch. Memory grows with what a stroke touched, never with the mask's size.

use std::collections::BTreeMap;

use crate::mask::{Mask, PixelRect};

/// Tile edge in pixels: small enough that a brush stroke copies little, large enough
/// that bookkeeping stays cheap.
const TILE: u32 = 64;

/// One tile's pixels before and after a stroke.
#[derive(Clone, Debug, PartialEq)]
struct TilePatch {
    rect: PixelRect,
    before: Vec<u8>,
    after: Vec<u8>,
}

/// The change one stroke made.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Patch {
    tiles: Vec<TilePatch>,
}

impl Patch {
    pub fn is_empty(&self) -> bool {
        self.tiles.is_empty()
    }
    /// Memory held, in bytes.
    pub fn bytes(&self) -> usize {
        self.tiles
            .iter()
            .map(|t| t.before.len() + t.after.len())
            .sum()
    }
    pub fn undo(&self, mask: &mut Mask) {
        for t in &self.tiles {
            mask.paste_rect(t.rect, &t.before);
        }
    }
    pub fn redo(&self, mask: &mut Mask) {
        for t in &self.tiles {
            mask.paste_rect(t.rect, &t.after);
        }
    }
    /// The rectangle covering every tile.
    pub fn bounds(&self) -> Option<PixelRect> {
        self.tiles.iter().map(|t| t.rect).reduce(|a, b| a.union(&b))
    }
}

/// Collects the tiles a stroke touches, before they change.
#[derive(Default)]
pub struct StrokeRecorder {
    before: BTreeMap<(u32, u32), (PixelRect, Vec<u8>)>,
}

impl StrokeRecorder {
    /// Call before writing into `rect`: copies every tile of it not yet copied.
    pub fn touch(&mut self, mask: &Mask, rect: PixelRect) {
        self.touch_mapped(mask, rect, |v| v);
    }

    /// Like [`StrokeRecorder::touch`], for a tool that marked pixels in place before it
    /// knew its rectangle: `original` maps a stored byte back to what it was.
    pub fn touch_mapped(&mut self, mask: &Mask, rect: PixelRect, original: impl Fn(u8) -> u8) {
        let rect = PixelRect {
            x0: rect.x0.min(mask.width()),
            y0: rect.y0.min(mask.height()),
            x1: rect.x1.min(mask.width()),
            y1: rect.y1.min(mask.height()),
        };
        if rect.is_empty() {
            return;
        }
        for ty in rect.y0 / TILE..=(rect.y1 - 1) / TILE {
            for tx in rect.x0 / TILE..=(rect.x1 - 1) / TILE {
                self.before.entry((tx, ty)).or_insert_with(|| {
                    let tile = PixelRect {
                        x0: tx * TILE,
                        y0: ty * TILE,
                        x1: ((tx + 1) * TILE).min(mask.width()),
                        y1: ((ty + 1) * TILE).min(mask.height()),
                    };
                    let mut pixels = mask.copy_rect(tile);
                    for p in &mut pixels {
                        *p = original(*p);
                    }
                    (tile, pixels)
                });
            }
        }
    }

    /// The patch of the finished stroke; tiles that ended as they began are dropped.
    pub fn finish(self, mask: &Mask) -> Patch {
        let tiles = self
            .before
            .into_values()
            .filter_map(|(rect, before)| {
                let after = mask.copy_rect(rect);
                (after != before).then_some(TilePatch {
                    rect,
                    before,
                    after,
                })
            })
            .collect();
        Patch { tiles }
    }
}

/// Undo and redo stacks of stroke patches, bounded by memory, not by count.
pub struct History {
    undo: Vec<Patch>,
    redo: Vec<Patch>,
    max_bytes: usize,
}

impl History {
    /// Keeps at most `max_bytes` of patches; the oldest go first.
    pub fn new(max_bytes: usize) -> History {
        History {
            undo: Vec::new(),
            redo: Vec::new(),
            max_bytes,
        }
    }

    pub fn push(&mut self, patch: Patch) {
        if patch.is_empty() {
            return;
        }
        self.push_kept(patch);
    }

    /// Pushes `patch` even when it changed no pixel: a step that changed something beside
    /// the mask (a click tool's point, a polygon's vertex) is still one step to undo.
    pub fn push_kept(&mut self, patch: Patch) {
        self.redo.clear();
        self.undo.push(patch);
        while self.undo.len() > 1 && self.bytes() > self.max_bytes {
            self.undo.remove(0);
        }
    }

    pub fn undo(&mut self, mask: &mut Mask) -> bool {
        let Some(p) = self.undo.pop() else {
            return false;
        };
        p.undo(mask);
        self.redo.push(p);
        true
    }

    pub fn redo(&mut self, mask: &mut Mask) -> bool {
        let Some(p) = self.redo.pop() else {
            return false;
        };
        p.redo(mask);
        self.undo.push(p);
        true
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }
    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }
    pub fn len(&self) -> usize {
        self.undo.len()
    }
    pub fn is_empty(&self) -> bool {
        self.undo.is_empty()
    }
    pub fn bytes(&self) -> usize {
        self.undo.iter().chain(&self.redo).map(Patch::bytes).sum()
    }
}
