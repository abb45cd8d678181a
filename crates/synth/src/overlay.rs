//! A picture for people checking the generator: the region tinted green over the scene,
//! its outline solid, and the referred object's 2-D box in cyan.

use super::{Scene, SceneCommand};

const REGION: [u8; 3] = [0, 230, 90];
const BOX: [u8; 3] = [0, 220, 255];

/// RGB bytes of the scene with one command's region and referred box drawn on it.
pub fn overlay(scene: &Scene, cmd: &SceneCommand) -> Vec<u8> {
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let mut out = scene.rgb.clone();
    let m = &cmd.region;
    let inside = |x: usize, y: usize| m.get(x as u32, y as u32);
    for y in 0..h {
        for x in 0..w {
            if !inside(x, y) {
                continue;
            }
            let edge = x == 0
                || y == 0
                || x + 1 == w
                || y + 1 == h
                || !inside(x - 1, y)
                || !inside(x + 1, y)
                || !inside(x, y - 1)
                || !inside(x, y + 1);
            let px = &mut out[(y * w + x) * 3..(y * w + x) * 3 + 3];
            for (c, t) in px.iter_mut().zip(REGION) {
                *c = if edge {
                    t
                } else {
                    ((*c as u16 * 11 + t as u16 * 9) / 20) as u8
                };
            }
        }
    }
    let [bx, by, bw, bh] = cmd.object.box_2d.map(|v| v as usize);
    let t = (w / 800).max(1);
    let mut put = |x: usize, y: usize| {
        if x < w && y < h {
            out[(y * w + x) * 3..(y * w + x) * 3 + 3].copy_from_slice(&BOX);
        }
    };
    for k in 0..t {
        for x in bx..bx + bw {
            put(x, by + k);
            put(x, (by + bh).saturating_sub(1 + k));
        }
        for y in by..by + bh {
            put(bx + k, y);
            put((bx + bw).saturating_sub(1 + k), y);
        }
    }
    out
}
