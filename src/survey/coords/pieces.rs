//! The pieces of the leg network: which stations are joined by legs (one
//! [`Piece`]), which piece is the cave's (*tied*) and which are untied,
//! and, for every station, which piece it is in ([`Pieces`]), so that only
//! positions within one piece are compared, drawn together or checked
//! against each other.
//!
//! It does not find the pieces or place their stations: [`super::adjust_fixed`]
//! (and the plain adjustments built on it) builds them from the legs and
//! fixes; a snapshot names each piece's trips.

use std::collections::BTreeMap;

/// One piece of the network: stations joined by legs to each other and to
/// no station outside it (the tied piece of a cave with fixed points:
/// every such set holding a fixed station).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Piece {
    /// The station it is placed from, at (0, 0, 0) of its frame: the
    /// origin for the cave's piece (in a cave with fixed points: its first
    /// fixed station, at its fix), else its first station (the from-station
    /// of its first leg: where a trip started), or its only one.
    pub root: String,
    /// Its stations, the root first, then in order of first mention.
    pub stations: Vec<String>,
    /// The cave's piece (the origin's, or with fixed points every piece
    /// holding one, see [`super::adjust_fixed`]): its positions are the cave's.
    /// Every other piece is untied: where it lies in the cave is unknown.
    pub tied: bool,
    /// The trips with shots in it, by name in trip order (filled by
    /// [`crate::survey::snapshot::Snapshot`]; the network knows no trips).
    pub trips: Vec<String>,
}

/// The pieces of a network and which piece each station is in.
///
/// The default (no pieces) is one network: every station counts as the
/// cave's, as for hedgehogs built without a snapshot (a synthetic cave,
/// tests).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pieces {
    /// The cave's piece first, then each untied piece.
    pub(super) list: Vec<Piece>,
    /// Station name → index into `list`.
    pub(super) of: BTreeMap<String, usize>,
}

impl Pieces {
    /// Every piece: the cave's first (when the network has stations), then
    /// the untied ones.
    pub fn list(&self) -> &[Piece] {
        &self.list
    }

    /// The piece a station is in (0, the cave's, for a station not in the
    /// network).
    pub fn of(&self, station: &str) -> usize {
        self.of.get(station).copied().unwrap_or(0)
    }

    /// The piece of a station, if the network has it.
    pub fn piece_of(&self, station: &str) -> Option<&Piece> {
        self.of.get(station).and_then(|&i| self.list.get(i))
    }

    /// Whether two stations are in one piece: only then do their positions
    /// relate.
    pub fn same(&self, a: &str, b: &str) -> bool {
        self.of(a) == self.of(b)
    }

    /// Whether a station's position is the cave's (it is in the tied
    /// piece, or not in the network at all).
    pub fn is_tied(&self, station: &str) -> bool {
        self.list.get(self.of(station)).is_none_or(|p| p.tied)
    }

    /// The untied pieces, with their index.
    pub fn untied(&self) -> impl Iterator<Item = (usize, &Piece)> {
        self.list.iter().enumerate().filter(|(_, p)| !p.tied)
    }

    /// Names the trips of each piece: `trips_of(station)` gives the trips
    /// with shots at a station, by name in trip order.
    pub fn name_trips<'a>(&mut self, mut trips_of: impl FnMut(&str) -> Vec<&'a str>) {
        for p in &mut self.list {
            let mut names: Vec<&str> = Vec::new();
            for s in &p.stations {
                for t in trips_of(s) {
                    if !names.contains(&t) {
                        names.push(t);
                    }
                }
            }
            p.trips = names.into_iter().map(str::to_string).collect();
        }
    }
}
