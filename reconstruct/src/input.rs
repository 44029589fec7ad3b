//! What a reconstruction reads: per station its position and its turtle
//! (vertices in world coordinates, the splay end points, and triangles
//! counter-clockwise seen from outside), and the splay points whose
//! positions the model must honour, each with the station it was shot
//! from. Plain values; [`Input::check`] says what is unusable and where.
//! Building turtles, extending hedgehogs and finding outliers are the
//! caller's (the app's `geometry`); this crate trusts a turtle to be
//! star-shaped around its station.

use glam::DVec3;

use crate::ReconstructError;

/// One station's turtle.
#[derive(Debug, Clone, PartialEq)]
pub struct StationTurtle {
    /// The station, world coordinates (m).
    pub position: DVec3,
    /// The turtle's vertices, world coordinates (m): the splay end points
    /// (and, for a wall station, the station itself).
    pub vertices: Vec<DVec3>,
    /// The turtle's faces, counter-clockwise seen from outside, indices
    /// into `vertices`.
    pub triangles: Vec<[u32; 3]>,
}

/// A splay point the model should pass through.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplayPoint {
    /// Index into [`Input::stations`] of the station it was shot from.
    pub station: usize,
    /// Where it hit the wall, world coordinates (m).
    pub point: DVec3,
}

/// Everything a reconstruction reads.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Input {
    /// The stations with their turtles.
    pub stations: Vec<StationTurtle>,
    /// The splay points to honour.
    pub splays: Vec<SplayPoint>,
}

fn finite(p: DVec3) -> bool {
    p.is_finite()
}

impl Input {
    /// Checks the input: finite coordinates, triangle indices in range,
    /// splays naming a station, and at least one station with a face.
    pub fn check(&self) -> Result<(), ReconstructError> {
        let mut faces = 0usize;
        for (i, s) in self.stations.iter().enumerate() {
            let bad = |what: String| ReconstructError::BadStation { station: i, what };
            if !finite(s.position) {
                return Err(bad(format!("position {} is not finite", s.position)));
            }
            if let Some(k) = s.vertices.iter().position(|v| !finite(*v)) {
                return Err(bad(format!("turtle vertex {k} is not finite")));
            }
            for (k, t) in s.triangles.iter().enumerate() {
                if let Some(&v) = t.iter().find(|&&v| v as usize >= s.vertices.len()) {
                    return Err(bad(format!(
                        "triangle {k} names vertex {v} of {}",
                        s.vertices.len()
                    )));
                }
            }
            faces += s.triangles.len();
        }
        if faces == 0 {
            return Err(ReconstructError::NoStation);
        }
        for (i, sp) in self.splays.iter().enumerate() {
            if sp.station >= self.stations.len() {
                return Err(ReconstructError::BadSplay {
                    splay: i,
                    what: format!("names station {} of {}", sp.station, self.stations.len()),
                });
            }
            if !finite(sp.point) {
                return Err(ReconstructError::BadSplay {
                    splay: i,
                    what: format!("point {} is not finite", sp.point),
                });
            }
        }
        Ok(())
    }
}
