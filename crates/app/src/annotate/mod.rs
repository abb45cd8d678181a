//! The annotate view's parts, each a view over core state: the editing session (mask,
//! strokes, undo), the tools, the click tool's workers, the lasso's editable polygon, the
//! overlay and outline textures, zoom and pan, the canvas and its coordinate mapping, and
//! the view that puts them together.

pub mod canvas;
pub mod click_tool;
pub mod coords;
pub mod outline;
pub mod overlay_texture;
pub mod polygon_edit;
pub mod session;
pub mod tools;
pub mod view;
pub mod viewport;
