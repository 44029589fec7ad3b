//! The simulated devices' side of the wire, from the documents: the tables
//! the device models ([`crate::device`], [`crate::bric`], [`crate::sap`])
//! read host bytes with and build their packets and records from.
//!
//! Nothing here uses the logger's codecs: the two sides share only bytes,
//! so a misreading of a document on either side shows up as a failing
//! test instead of two codecs agreeing. Each row cites its source with the
//! tags of `firmware-notes/README.md`; `firmware-notes/simulator.md` lists
//! the tables and every place where the logger reads the same bytes
//! differently.
//!
//! - [`distox`]: the DistoX family's commands, packets, memory map and
//!   DistoX-BLE framing (\[AI\], \[ID2\], \[XB\]).
//! - [`bric`]: the BRIC4's records and Last Time (\[BR\]).
//! - [`gatt`]: the BLE families' characteristics, and the framing that
//!   carries their GATT operations over a byte stream (\[HH\]).

pub mod bric;
pub mod distox;
pub mod gatt;
