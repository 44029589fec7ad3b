//! Geometry of hedgehogs and turtles: no I/O, no store, no UI.
//!
//! - `buckets`: items put in the order of small integer keys (a
//!   counting sort).
//! - [`checks`]: the field checks (isolated turtle, survey split, untied
//!   piece, reach, holes, outliers, sparse), each piece of the leg network
//!   checked alone.
//! - [`field`]: one piece's turtles kept up to date shot by shot; decides
//!   the findings from the parts below.
//! - [`findings`]: the finding values, the check settings, and the words
//!   of each finding.
//! - [`hedgehog`]: stations with their splays as vectors, and neighbours.
//! - [`hull`]: our incremental convex hull of unit directions, in f64 with
//!   robust predicates.
//! - `overlap`: the overlap graph (which turtles share volume) and its
//!   pieces.
//! - [`outliers`]: spikes among a station's splays, and splay ends inside
//!   another turtle (PMLS Condition 4).
//! - `parallel`: mapping over a slice on all cores.
//! - [`reconstruction`]: one piece's extended turtles and splay points
//!   as the `reconstruct` crate's input.
//! - [`scope`]: the stations a check of one trip looks at (its own, and
//!   the cave's turtles that can meet them).
//! - [`solid`]: a turtle ready for point and segment queries, and the
//!   exact segment maths.
//! - [`turtle`]: a station's turtle: the hull of its unit splay directions
//!   and the station, put back at the measured lengths.
//! - [`visibility`]: visible in PMLS's meaning, and the extended
//!   hedgehogs.
//!
//! The arrows: `checks` → `field` → `solid`, `overlap`, `visibility`,
//! `findings` → `turtle` → `hull`; nothing below `field` knows it.

mod buckets;
pub mod checks;
pub mod field;
pub mod findings;
pub mod hedgehog;
pub mod hull;
pub mod outliers;
mod overlap;
mod parallel;
pub mod reconstruction;
pub mod scope;
pub mod solid;
pub mod turtle;
pub mod visibility;
