//! The row ids of the station log, as plain values: a trip, a device, a
//! connection session, a shot, a station. The store gives them out; the
//! survey model, the geometry, the exports and the live view carry them to
//! say which row a value came from, without depending on the store.
//!
//! An id says nothing about whether its row still exists; only the store
//! can answer that.

/// A trip's row id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TripId(pub i64);

/// A device's row id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct DeviceId(pub i64);

/// A connection session's row id.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SessionId(pub i64);

/// A shot's row id. Shots are numbered in the order they were stored; the
/// default, 0, comes before every stored shot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct ShotRowId(pub i64);

/// A station's row id (a station belongs to the cave, not to a trip).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct StationId(pub i64);
