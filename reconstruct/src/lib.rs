//! `reconstruct`: the Poor Man's Laser Scanner's surface reconstruction
//! (PMLS, "The Proposed Method" through "Optimization"), with no I/O.
#![warn(missing_docs)]

pub mod error;
pub mod grid;
pub mod input;
pub mod mesh;
pub mod progress;
pub mod surface;
pub mod voxelise;

pub use error::ReconstructError;
pub use input::{Input, SplayPoint, StationTurtle};
pub use mesh::{Mesh, SurfaceFault};
pub use progress::{Callback, Flow, Progress, Stage};
pub mod constraints;
pub mod laplacian;
pub mod nearest;
pub mod solver;
