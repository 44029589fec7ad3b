//! `distox-protocol`: the wire format of the DistoX family and its BLE
//! successors, with no I/O.
//!
//! Bytes and the current time go in; events and bytes to send come out.
//! Nothing in this crate opens a port, spawns a thread, reads a clock or
//! touches storage: the daemon and the simulator bring those.
//!
//! - [`packet`]: the classic 8-byte packets, `encode`/`decode` each.
//! - [`command`]: host commands typed with their expected reply.
//! - [`ops`]: firmware/hardware version, serial number, status word,
//!   calibration coefficients, as sequences of memory commands.
//! - [`link`]: the state machine: ack only after storage, dedupe of
//!   resends, X310 measurement + vector joining, reply matching, retries.
//! - [`ble`]: DistoX-BLE, SAP5, SAP6/DiscoX and BRIC4/5 framings, GATT UUIDs.
//! - [`connect`]: the steps from an open link to flowing shots, per family.
//! - [`scan`]: scan runs marked by the host, and trigger-driven scans.
//! - [`model`], [`firmware`], [`coefficients`], [`shot`]: the shared types.
//!
//! Where the manufacturers' documents and other software disagree, the
//! documents win; `firmware-notes/` records each disagreement.

pub mod ble;
pub mod coefficients;
pub mod command;
pub mod connect;
pub mod firmware;
pub mod link;
pub mod model;
pub mod ops;
pub mod packet;
pub mod scan;
pub mod shot;

pub use command::Command;
pub use firmware::Firmware;
pub use link::{AckToken, DedupeState, Event, Link, LinkConfig, ShotId, Transmit};
pub use model::DeviceModel;
pub use shot::{Reading, Shot, Suspect};
