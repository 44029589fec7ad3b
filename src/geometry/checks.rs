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
//! Findings are values with a message a caver understands. The work is
//! done by [`Field`], which also follows a trip shot by shot. No I/O.

use serde::Serialize;

use super::field::Field;
use super::hedgehog::Hedgehogs;
use super::outliers::SpikeRules;

/// Settings.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckOptions {
    /// Stations with at least this many splays get a turtle.
    pub min_splays: usize,
    /// Directions sampled per turtle for overlap estimates.
    pub samples: usize,
    /// An empty cap of directions larger than this many steradians is a
    /// hole (0.5 sr: a cone of about 23° half-angle).
    pub hole_sr: f64,
    /// When a splay is a spike.
    pub spikes: SpikeRules,
    /// A splay end counts as inside another turtle (Condition 4) when it is
    /// deeper than this, metres...
    pub inside_margin_m: f64,
    /// ...and deeper than this share of its distance from that station...
    pub inside_ratio: f64,
    /// ...where that turtle's face is at most this many steradians (a finely
    /// sampled wall, not a guess across a gap).
    pub inside_face_sr: f64,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            min_splays: 20,
            samples: 256,
            hole_sr: 0.5,
            spikes: SpikeRules::default(),
            inside_margin_m: 0.5,
            inside_ratio: 0.25,
            inside_face_sr: 0.01,
        }
    }
}

/// Where to aim from the first station of a finding.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Aim {
    /// Azimuth in degrees from grid north (declination already applied to
    /// positions: subtract it to read it on the device).
    pub azimuth_deg: f64,
    /// Inclination in degrees.
    pub inclination_deg: f64,
}

impl Aim {
    /// The aim along a world direction.
    pub fn along(d: glam::DVec3) -> Aim {
        let h = (d.x * d.x + d.y * d.y).sqrt();
        Aim {
            azimuth_deg: d.x.atan2(d.y).to_degrees().rem_euclid(360.0),
            inclination_deg: d.z.atan2(h).to_degrees(),
        }
    }
}

/// One finding.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Finding {
    /// `isolated`, `split`, `reach`, `hole`, `outlier` or `sparse`.
    pub kind: &'static str,
    /// The stations it concerns.
    pub stations: Vec<String>,
    /// What to tell the surveyor.
    pub message: String,
    /// Where to shoot, from the first station.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub aim: Option<Aim>,
    /// How far the turtle falls short, metres (reach).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shortfall_m: Option<f64>,
    /// The shot concerned (outlier): its id in the trip.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shot: Option<i64>,
    /// That shot's distance reading, metres (outlier).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distance_m: Option<f64>,
}

/// The result for a trip.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CheckReport {
    /// The findings, alarms first.
    pub findings: Vec<Finding>,
    /// Stations with a turtle.
    pub turtles: usize,
    /// Components of the overlap graph.
    pub overlap_components: usize,
    /// Neighbouring turtle pairs and their shared volume, m³.
    pub overlaps: Vec<(String, String, f64)>,
}

/// Runs the checks on a trip's hedgehogs (builds a [`Field`] and asks it
/// for its report; keep the field to follow new shots).
pub fn check(hh: &Hedgehogs, opts: &CheckOptions) -> CheckReport {
    Field::new(hh.clone(), opts.clone()).report()
}
