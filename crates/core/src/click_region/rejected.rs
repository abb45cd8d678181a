//! A "not region" click on a piece of a start the clicks reshape (`Start::reshapes`: the
//! model's proposal as taken, or the tool's answer to the earlier clicks; not a painted
//! mask) that holds no "region" click rejects that piece whole: the proposal put the
//! region in the wrong place, as a SAM tool's negative click drops the mask it lands on.
//! Chipping at it a click at a time left most of it standing (docs/click_region.md).
//! The map's prior then counts only over the pieces that stand (`Terms::prior_in_start`):
//! the map proposed the rejected ones, and it said "not region" where the annotator now
//! clicks; on a photo the shipped model's map is near 0 all over the road, and its prior
//! held a click's region there to a few pixels.

use super::Prompt;
use crate::mask::Mask;
use crate::pieces::{NO_PIECE, labels};

/// `start` less its 4-connected pieces that a negative click lies in and no positive
/// one does; None when there is none (the start stands as it is).
pub(super) fn rejected(start: &Mask, prompt: &Prompt) -> Option<Mask> {
    let (w, h) = (start.width() as usize, start.height() as usize);
    let at = |x: f32, y: f32| -> Option<usize> {
        (x >= 0.0 && y >= 0.0 && (x as usize) < w && (y as usize) < h)
            .then(|| y as usize * w + x as usize)
    };
    if !prompt
        .clicks
        .iter()
        .any(|c| !c.positive && at(c.x, c.y).is_some_and(|p| start.as_bytes()[p] != 0))
    {
        return None;
    }
    let (label, sizes) = labels(start.as_bytes(), w);
    let mut kept = vec![false; sizes.len()];
    let mut rejected = vec![false; sizes.len()];
    for c in &prompt.clicks {
        let Some(l) = at(c.x, c.y).map(|p| label[p]).filter(|&l| l != NO_PIECE) else {
            continue;
        };
        if c.positive {
            kept[l as usize] = true;
        } else {
            rejected[l as usize] = true;
        }
    }
    let drop: Vec<bool> = rejected.iter().zip(&kept).map(|(&r, &k)| r && !k).collect();
    if !drop.iter().any(|&d| d) {
        return None;
    }
    let kept: Vec<u8> = label
        .iter()
        .map(|&l| u8::from(l != NO_PIECE && !drop[l as usize]))
        .collect();
    Mask::from_vec(start.width(), start.height(), kept)
}
