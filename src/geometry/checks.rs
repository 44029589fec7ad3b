//! The field checks that decide whether a trip can be reconstructed
//! (PMLS Condition 3): every turtle must overlap a neighbouring turtle, and
//! the turtles' overlap graph must be one piece.
//!
//! - **isolated**: a station's turtle shares no volume with any neighbour's
//!   (neighbours: joined by legs, walking through stations without a
//!   turtle). The alarm that matters.
//! - **split**: the overlap graph (turtles joined when they share volume,
//!   neighbours or not) falls into several components; each is listed.
//! - **reach** (guidance, not an alarm: good surveys are full of it): how
//!   far a turtle gets toward a neighbour station, and where to aim.
//! - **hole** (guidance): the largest empty caps of splay directions, with
//!   the direction to aim at.
//! - **sparse**: a station with splays, but too few for a turtle.
//!
//! - **outlier** (a note): a spike, much longer or shorter than the wall
//!   its neighbours describe, or a splay ending deep inside another turtle
//!   (PMLS Condition 4); names the shot and its distance.
//!
//! Findings are values with a message a caver understands
//! ([`super::findings`] words them). The work is done by [`Field`], which
//! also follows a trip shot by shot; this module is the one call that
//! checks a whole trip. No I/O.

use super::field::Field;
use super::hedgehog::Hedgehogs;

pub use super::findings::{Aim, CheckOptions, CheckReport, Finding, FindingKind};

/// Runs the checks on a trip's hedgehogs (builds a [`Field`] and asks it
/// for its report; keep the field to follow new shots).
pub fn check(hh: &Hedgehogs, opts: &CheckOptions) -> CheckReport {
    Field::new(hh.clone(), opts.clone()).report()
}
