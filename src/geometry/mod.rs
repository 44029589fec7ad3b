//! Geometry of hedgehogs and turtles: no I/O, no store, no UI.
//!
//! - [`checks`]: the field checks (isolated turtle, survey split, reach,
//!   holes, outliers, sparse).
//! - [`field`]: a trip's turtles kept up to date shot by shot, with the
//!   overlap graph, visibility (extended hedgehogs) and the findings.
//! - [`hedgehog`]: stations with their splays as vectors, and neighbours.
//! - [`hull`]: our incremental convex hull of unit directions, in f64 with
//!   robust predicates.
//! - [`outliers`]: spikes among a station's splays, and splay ends inside
//!   another turtle (PMLS Condition 4).
//! - [`scope`]: the stations a check of one trip looks at (its own, and
//!   the cave's turtles that can meet them).
//! - [`turtle`]: a station's turtle: the hull of its unit splay directions
//!   and the station, put back at the measured lengths.

pub mod checks;
pub mod field;
pub mod hedgehog;
pub mod hull;
pub mod outliers;
pub mod scope;
pub mod turtle;
