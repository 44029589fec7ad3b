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
//! - [`memory`]: the device's data store read back (A3 blocks, X310
//!   segments), its packets oldest first.
//! - [`framing`]: whole BLE messages over a byte stream (TCP to a simulator).
//! - [`model`], [`firmware`], [`coefficients`], [`shot`]: the shared types.
//!
//! Where the manufacturers' documents and other software disagree, the
//! documents win; `firmware-notes/` records each disagreement.
//!
//! The loop a host runs around a [`Link`] (the daemon's, without its I/O):
//! bytes in, the shot stored, and only then the ack out.
//!
//! ```
//! use std::time::Instant;
//! use distox_protocol::{DeviceModel, Event, Link, LinkConfig};
//!
//! let model = DeviceModel::A3;
//! let mut link = Link::new(model, LinkConfig::for_model(model));
//! // What the serial port gave: one measurement packet.
//! link.handle_bytes(Instant::now(), &[0x01, 0xe1, 0x07, 0xa2, 0x32, 0x3a, 0x03, 0xfb]);
//! let mut stored = Vec::new();
//! while let Some(event) = link.poll_event() {
//!     if let Event::Shot { token, shot, .. } = event {
//!         // Commit the shot to storage first (here: a Vec) ...
//!         stored.push(shot.raw.clone());
//!         // ... then release its ack.
//!         link.confirm(token).unwrap();
//!     }
//! }
//! // Bytes to write to the device: the ack of the stored packet.
//! let out: Vec<u8> = std::iter::from_fn(|| link.poll_transmit())
//!     .flat_map(|t| t.bytes)
//!     .collect();
//! assert_eq!(stored.len(), 1);
//! assert_eq!(out, [0x55]);
//! // Then wait until `link.poll_timeout()` and call `link.handle_timeout(now)`.
//! ```

#![warn(missing_docs)]

pub mod ble;
pub mod coefficients;
pub mod command;
pub mod connect;
pub mod firmware;
pub mod framing;
pub mod link;
pub mod memory;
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
