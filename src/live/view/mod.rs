//! The live view's 3D view: [`view3d`] its input and labels, [`camera`]
//! its camera, `render` its glow renderer, [`labels`] the label layout,
//! `frame` what a frame draws besides the scene (colours, arrows, the
//! frame's input), which `view3d` and `render` share.
//! They draw the model's scenes (`super::model::scene`) and change nothing
//! in them.

pub mod camera;
mod frame;
pub mod labels;
mod render;
pub mod view3d;
