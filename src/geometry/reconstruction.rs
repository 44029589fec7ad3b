//! What the `reconstruct` crate reads, from one piece's field: each
//! station's *extended* turtle (its own splays and the splay ends of other
//! stations visible from it, PMLS's extended hedgehog, as a turtle) and
//! the splay points to honour (each splay once, from its own station),
//! leaving out the splays the checks call outliers and the stations with
//! too few splays of their own (as PMLS does) or whose turtle encloses no
//! volume. No I/O; it reconstructs nothing itself.

use std::collections::BTreeSet;

use reconstruct::{Input, SplayPoint, StationTurtle};

use super::field::Field;
use super::hedgehog::{Hedgehog, SplayVector};
use super::turtle::Turtle;
use crate::ids::ShotRowId;

/// Why a station gives no turtle to the reconstruction.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum LeftOut {
    /// Fewer of its own splays (outliers left out) than the checks' minimum.
    Sparse {
        /// The station.
        station: String,
        /// Its splays.
        splays: usize,
    },
    /// Its turtle encloses no volume.
    Flat {
        /// The station.
        station: String,
    },
}

/// The reconstruction's input, with what each part of it is.
#[derive(Debug, Clone, Default)]
pub struct Reconstruction {
    /// What the crate reads.
    pub input: Input,
    /// Per input station: its name.
    pub stations: Vec<String>,
    /// Per input splay point: its shot.
    pub shots: Vec<ShotRowId>,
    /// The stations left out, and why.
    pub left_out: Vec<LeftOut>,
    /// The outliers left out (shots of stations in scope).
    pub outliers: Vec<ShotRowId>,
    /// Splay ends added to other stations' turtles (extended hedgehogs).
    pub extended: usize,
}

/// The input of the stations of `field` in `scope`, without the
/// `outliers`; stations with fewer than `min_splays` of their own are
/// left out.
pub fn reconstruction_input(
    field: &Field,
    scope: &BTreeSet<String>,
    outliers: &BTreeSet<ShotRowId>,
    min_splays: usize,
) -> Reconstruction {
    let extended = field.extended().by_station();
    let mut out = Reconstruction::default();
    for (name, h) in &field.hedgehogs().stations {
        if !scope.contains(name) || h.splays.is_empty() {
            continue;
        }
        let own: Vec<SplayVector> = h
            .splays
            .iter()
            .filter(|s| !outliers.contains(&s.shot))
            .copied()
            .collect();
        out.outliers.extend(
            h.splays
                .iter()
                .filter(|s| outliers.contains(&s.shot))
                .map(|s| s.shot),
        );
        if own.len() < min_splays {
            out.left_out.push(LeftOut::Sparse {
                station: name.clone(),
                splays: own.len(),
            });
            continue;
        }
        let mut splays = own.clone();
        for (shot, end) in extended.get(name).into_iter().flatten() {
            if !outliers.contains(shot) {
                splays.push(SplayVector {
                    shot: *shot,
                    vector: *end - h.position,
                });
                out.extended += 1;
            }
        }
        let ext = Hedgehog {
            splays,
            ..h.clone()
        };
        let turtle = match Turtle::new(&ext) {
            Ok(t) if t.is_closed() => t,
            _ => {
                out.left_out.push(LeftOut::Flat {
                    station: name.clone(),
                });
                continue;
            }
        };
        let (vertices, faces) = turtle.mesh();
        let station = out.input.stations.len();
        out.input.stations.push(StationTurtle {
            position: h.position,
            vertices,
            triangles: faces.iter().map(|f| f.map(|i| i as u32)).collect(),
        });
        out.stations.push(name.clone());
        for s in &own {
            out.input.splays.push(SplayPoint {
                station,
                point: h.position + s.vector,
            });
            out.shots.push(s.shot);
        }
    }
    out
}
