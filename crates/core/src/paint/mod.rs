//! Painting tools as pure functions over a [`Mask`](crate::mask::Mask): each writes
//! through the mask's dirty-rect bookkeeping and tells a [`undo::StrokeRecorder`] what it
//! is about to change, so undo is per stroke and the UI uploads only the dirty rectangle.

pub mod brush;
pub mod fill;
pub mod lasso;
pub mod superpixel;
pub mod undo;

#[cfg(test)]
mod tests;
