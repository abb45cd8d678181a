//! The annotate view's parts, each a view over core state: the editing session (mask,
//! strokes, undo), the tools, the overlay texture, the canvas and its coordinate mapping.

pub mod canvas;
pub mod coords;
pub mod overlay_texture;
pub mod session;
pub mod tools;
