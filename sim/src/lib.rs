//! `distox-sim`: a simulated DistoX, the device side of the wire.
//!
//! Written from the device documents, not from the logger: it shares only
//! bytes with `distox-protocol` (which its tests play it against), so a
//! misreading of a document on either side fails a test instead of two
//! codecs agreeing. Every behaviour of Hedgehog can be tested without
//! hardware and a user can try the app with no DistoX. It never touches the
//! app's store or UI.
//!
//! - [`wire`]: the document tables: host commands, packets, records, memory
//!   map, each row citing its source (`firmware-notes/simulator.md`).
//! - [`model`]: the simulator's own names for models and firmware.
//! - [`device`]: the device model of the DistoX A3, X310 and DistoX-BLE
//!   (queue, sequence bit, resends, memory map, commands), sans-I/O.
//! - [`flash`]: the device's data store, the flash ring every packet taken
//!   is written to (A3 blocks, X310 segments with hot flags).
//! - [`bric`], [`sap`]: the BRIC4/5, SAP5 and SAP6 devices, each modelled
//!   from its command table in `firmware-notes/`.
//! - [`duplex`]: an in-memory wire with seeded faults and simulated time.
//! - [`record`], [`dxlog`]: recordings, and the `.dxlog` format they are
//!   kept in.
//! - [`scenario`]: what the device measures; [`survey`] plays the survey
//!   files the `survey-files` crate reads (PMLS, TopoDroid, PocketTopo,
//!   Polygon); [`synthetic`] builds a cave with known walls.
//! - [`sensors`]: what the board measures and computes for a shot, the
//!   coefficient block in its memory applied.
//! - [`steel`]: what a shot taken beside a piece of steel reads.
//! - [`surveyor`]: the surveyor's hands: when each shot is taken, in what
//!   order a table is played, what is said at each station.
//! - [`setup`], [`run`], [`transport`]: a simulator built from options,
//!   played in real time on a pseudo-terminal or a TCP listener.

#![warn(missing_docs)]

pub mod bric;
pub mod device;
pub mod duplex;
pub mod dxlog;
pub mod flash;
pub mod model;
pub mod record;
pub mod run;
pub mod sap;
pub mod scenario;
pub mod sensors;
pub mod setup;
pub mod steel;
pub mod survey;
pub mod surveyor;
pub mod synthetic;
pub mod transport;
pub mod wire;

pub use model::{Firmware, Model};
