//! The survey model: legs and splays, stations, coordinates.
//!
//! - [`legs`]: which shots are legs, decided as they arrive.
//! - [`coords`]: station coordinates from the leg network, loops closed by
//!   least squares, and the pieces of the network (the cave's, tied, and
//!   the untied ones, whose place in the cave is unknown).
//! - [`snapshot`]: the whole cave as the model sees it, built from the
//!   rows the store reads (`crate::store::CaveRows`).
//! - [`find`]: a station found by a typed name: ranked candidates (the
//!   nearest first, by coordinates within one piece of the network) and
//!   the nearest names by spelling.
//! - [`magnetic`]: shots read in a disturbed magnetic field (their |M|
//!   or dip off the trip's other shots).
//! - [`pmls`]: how PMLS places the stations of its input (in file order,
//!   no loop closed), for the PMLS export and the checks.
//!
//! No I/O here: the daemon feeds shots in and stores the decisions; the
//! store reads the cave, and `crate::cave` keeps a snapshot current.

pub mod coords;
pub mod find;
pub mod legs;
pub mod magnetic;
pub mod pmls;
pub mod snapshot;
