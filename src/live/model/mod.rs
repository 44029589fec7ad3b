//! The live view's model: everything `hedgehog live` computes without
//! egui, on the worker's threads.
//!
//! - [`scene`]: what the window draws, published whole by the worker;
//! - [`worker`]: the worker thread and its check thread, publishing scenes;
//! - `load`: a scene read from the station log;
//! - `parts`: each station's part of the scene (its shot table rows,
//!   turtle mesh and drawing data), kept between scenes and made again
//!   only for the stations that changed;
//! - `mesh`: turtle meshes and a station's drawing data;
//! - `pieces`: where each piece of the leg network is drawn (an untied
//!   one beside the cave, never on top of it);
//! - `export`: exports from the window, on their own thread;
//! - [`reconstruct`]: *Reconstruct* from the window, on its own thread;
//! - [`messages`]: the settings, updates and wake call the worker and the
//!   window share.
//!
//! Nothing here draws or touches egui; the view (`super::view`, the
//! panels) reads the scenes it publishes.

pub(crate) mod export;
mod load;
mod mesh;
pub mod messages;
mod parts;
mod pieces;
pub mod reconstruct;
pub mod scene;
pub mod worker;
