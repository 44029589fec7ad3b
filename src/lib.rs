//! Hedgehog: a field logger for cave surveyors.
//!
//! The application crate: command-line tools now, and (in later work) the
//! daemon, the station log, the survey model, the turtles and the live view.
//! The wire protocol lives in the `distox-protocol` crate; the simulated
//! device in `distox-sim`.

#![warn(missing_docs)]

pub mod daemon;
pub mod decode;
pub mod export;
pub mod geometry;
pub mod import;
pub mod live;
pub mod store;
pub mod survey;
pub mod transport;
