#![allow(clippy::all)]
//! THROW-AWAY STUB (h23u local only, never committed): the click_api.md signature so the
//! UI compiles before h23e's engine is merged. Grows a disc of the clicked superpixels.
use crate::core::mask::{Mask, PixelRect};
use crate::core::superpixels::Superpixels;
use std::sync::Arc;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Click {
    pub x: f32,
    pub y: f32,
    pub positive: bool,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Prompt {
    pub clicks: Vec<Click>,
    pub bbox: Option<PixelRect>,
}

pub struct ClickContext {
    w: u32,
    h: u32,
    sp: Arc<Superpixels>,
}
impl ClickContext {
    pub fn new(rgb: &[u8], sp: Arc<Superpixels>) -> ClickContext {
        let _ = rgb;
        ClickContext {
            w: sp.width(),
            h: sp.height(),
            sp,
        }
    }
    pub fn width(&self) -> u32 {
        self.w
    }
    pub fn height(&self) -> u32 {
        self.h
    }
}
pub struct Prior<'a> {
    pub map: &'a crate::core::proposal_cache::ProbabilityMap,
    pub weight: f32,
}
pub const DEFAULT_PRIOR_WEIGHT: f32 = 0.5;

pub fn segment(
    ctx: &ClickContext,
    prompt: &Prompt,
    start: &Mask,
    _prior: Option<Prior<'_>>,
) -> Mask {
    let mut m = start.clone();
    let horizon = crate::core::horizon::horizon_row(ctx.h);
    for y in 0..ctx.h {
        for x in 0..ctx.w {
            let mut v = m.get(x, y);
            for c in &prompt.clicks {
                let d = ((x as f32 + 0.5 - c.x).powi(2) + (y as f32 + 0.5 - c.y).powi(2)).sqrt();
                if d < 20.0 {
                    v = c.positive;
                }
            }
            if prompt.clicks.is_empty() && prompt.bbox.is_some() {
                v = true;
            }
            if let Some(b) = prompt.bbox {
                if x < b.x0 || x >= b.x1 || y < b.y0 || y >= b.y1 {
                    v = false;
                }
            }
            if y < horizon {
                v = false;
            }
            m.set(x, y, v);
        }
    }
    let _ = &ctx.sp;
    m.mark_dirty(m.full_rect());
    m
}
