//! Hedgehog: a field logger for cave surveyors.
//!
//! The application crate: the transports and the daemon that talk to the
//! device (with its placement stage, which decides legs and splays on the
//! store thread), the logging `session` that runs them (with a simulated
//! device when a command asks: `sim_device`, the one library module that
//! knows the simulator), the station log (`store`, its row ids in `ids`),
//! the survey model, the geometry of hedgehogs and turtles, the cave model
//! kept current from the log (`cave`), the live view, the exports and
//! imports, `reconstruction` (one run of the PMLS reconstruction, for
//! `hedgehog reconstruct` and the live view), `recovery` (the shots a
//! device kept in its memory folded into a trip), and `decode` (`hedgehog
//! decode`'s packets as JSON).
//! `ARCHITECTURE.md` maps them. The wire protocol lives in the
//! `distox-protocol` crate; the readers of other programs' survey files in
//! `survey-files`; the simulated device in `distox-sim`.

#![warn(missing_docs)]

pub mod calibration;
pub mod cave;
pub mod daemon;
pub mod decode;
pub mod export;
pub mod geometry;
pub mod ids;
pub mod import;
pub mod live;
pub mod reconstruction;
pub mod recovery;
pub mod session;
pub mod sim_device;
pub mod store;
pub mod survey;
pub mod transport;
