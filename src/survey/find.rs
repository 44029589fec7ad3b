//! Finding a station by a typed name in a cave of hundreds: the ranked
//! candidates that *Stand at…*, *Rename*, *Move to*, *Join* and *Name next
//! leg* offer in the live view, and the nearest names `hedgehog station`
//! says when a name is not a station of the cave.
//!
//! A [`Finder`] holds the cave's stations as [`Place`]s (name, position,
//! piece of the leg network, whether the trip uses it) and the station the
//! caver stands at. [`Finder::candidates`] matches a typed name
//! case-insensitively, whole name first, then names starting with it, then
//! names holding it; within each, the stations nearest the caver first
//! (with their distance), then the trip's, then the rest of the cave; a
//! name no station has (whatever its case) is offered last as new. A
//! distance is given only between two stations of one piece of the
//! network: the positions of two pieces do not relate, so a station of
//! another piece is listed without one (never a guessed place).
//! [`Finder::nearest_names`] ranks names by how few letters differ, for
//! an error that says what the caver may have meant.
//!
//! Plain computation on names and coordinates: no store, no UI.

use std::cmp::Ordering;

/// How many stations nearest the caver are listed before the trip's.
pub const NEAR: usize = 8;

/// A station of the cave as the finder sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Place {
    /// Its name, as the log has it.
    pub name: String,
    /// Where it is (none: not placed), in its piece's frame.
    pub position: Option<[f64; 3]>,
    /// Its piece of the leg network (two stations' positions relate only
    /// in one piece).
    pub piece: usize,
    /// The trip in view uses it.
    pub in_trip: bool,
}

/// Where a candidate comes in the list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Group {
    /// One of the [`NEAR`] stations nearest the caver (of the caver's
    /// piece).
    Near,
    /// A station of the trip in view.
    Trip,
    /// Another station of the cave.
    Cave,
    /// No station has this name: it would be a new one.
    New,
}

/// How a typed name matches a station's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Match {
    /// The whole name (case aside).
    Whole,
    /// The name starts with it.
    Prefix,
    /// The name holds it.
    Inside,
    /// Nothing was typed: every station.
    Any,
}

/// One station offered for a typed name.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// The station's name (or the new name).
    pub name: String,
    /// How far it is from the caver's station, metres (none: in another
    /// piece of the network, not placed, or no station to measure from).
    pub distance_m: Option<f64>,
    /// Where it comes.
    pub group: Group,
    /// How the typed name matched it.
    pub matched: Match,
}

impl Candidate {
    /// The candidate in words, as a list row says it: "Pf7 · 3.2 m",
    /// "A50 · this trip", "Pf77 · new station".
    pub fn words(&self) -> String {
        match (self.group, self.distance_m) {
            (Group::New, _) => format!("{} · new station", self.name),
            (_, Some(d)) => format!("{} · {d:.1} m", self.name),
            (Group::Trip, None) => format!("{} · this trip", self.name),
            (_, None) => self.name.clone(),
        }
    }
}

/// The cave's stations, ready to be found by name.
#[derive(Debug, Clone, Default)]
pub struct Finder {
    places: Vec<Place>,
    lower: Vec<String>,
    /// Each station's distance from the caver's, where one is known.
    distance: Vec<Option<f64>>,
    /// Which are among the nearest.
    near: Vec<bool>,
}

impl Finder {
    /// A finder of `places`, measuring from the station named `from` (the
    /// trip's current station; none: no distances).
    pub fn new(places: Vec<Place>, from: Option<&str>) -> Finder {
        let at = from.and_then(|f| places.iter().find(|p| p.name == f));
        let distance: Vec<Option<f64>> = places
            .iter()
            .map(|p| {
                let at = at?;
                if at.piece != p.piece || at.name == p.name {
                    return None;
                }
                let (a, b) = (at.position?, p.position?);
                Some((0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt())
            })
            .collect();
        let mut by_distance: Vec<(f64, usize)> = distance
            .iter()
            .enumerate()
            .filter_map(|(i, d)| d.map(|d| (d, i)))
            .collect();
        by_distance.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut near = vec![false; places.len()];
        for &(_, i) in by_distance.iter().take(NEAR) {
            near[i] = true;
        }
        Finder {
            lower: places.iter().map(|p| p.name.to_lowercase()).collect(),
            places,
            distance,
            near,
        }
    }

    /// How many stations it holds.
    pub fn len(&self) -> usize {
        self.places.len()
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.places.is_empty()
    }

    /// The station of exactly this name, if the cave has one.
    pub fn exact(&self, name: &str) -> Option<&Place> {
        self.places.iter().find(|p| p.name == name)
    }

    /// The candidates for `typed` (trimmed), best first, at most `limit`
    /// stations of the cave, then the typed name as a new station when no
    /// station has it (case aside) and something was typed.
    pub fn candidates(&self, typed: &str, limit: usize) -> Vec<Candidate> {
        let typed = typed.trim();
        let want = typed.to_lowercase();
        let mut found: Vec<(Match, Group, usize)> = self
            .lower
            .iter()
            .enumerate()
            .filter_map(|(i, name)| {
                let m = if want.is_empty() {
                    Match::Any
                } else if *name == want {
                    Match::Whole
                } else if name.starts_with(&want) {
                    Match::Prefix
                } else if name.contains(&want) {
                    Match::Inside
                } else {
                    return None;
                };
                Some((m, self.group(i), i))
            })
            .collect();
        found.sort_by(|a, b| {
            (a.0, a.1)
                .cmp(&(b.0, b.1))
                .then_with(|| match (self.distance[a.2], self.distance[b.2]) {
                    (Some(x), Some(y)) if a.1 == Group::Near => x.total_cmp(&y),
                    _ => Ordering::Equal,
                })
                .then_with(|| natural(&self.places[a.2].name, &self.places[b.2].name))
        });
        let whole = found.iter().any(|f| f.0 == Match::Whole);
        let mut out: Vec<Candidate> = found
            .into_iter()
            .take(limit)
            .map(|(matched, group, i)| Candidate {
                name: self.places[i].name.clone(),
                distance_m: self.distance[i],
                group,
                matched,
            })
            .collect();
        if !typed.is_empty() && !whole {
            out.push(Candidate {
                name: typed.to_string(),
                distance_m: None,
                group: Group::New,
                matched: Match::Whole,
            });
        }
        out
    }

    /// The `n` names of the cave nearest `typed` by spelling (fewest
    /// letters added, dropped or changed, case aside; of those, the ones
    /// that begin as it does for longest, then in the order a caver reads
    /// them: `Pf7` before `Pf17`).
    pub fn nearest_names(&self, typed: &str, n: usize) -> Vec<&str> {
        let want: Vec<char> = typed.trim().to_lowercase().chars().collect();
        let shared = |name: &str| {
            want.iter()
                .zip(name.chars())
                .take_while(|(a, b)| *a == b)
                .count()
        };
        let mut ranked: Vec<(usize, std::cmp::Reverse<usize>, usize)> = self
            .lower
            .iter()
            .enumerate()
            .map(|(i, name)| {
                (
                    edit_distance(&want, name),
                    std::cmp::Reverse(shared(name)),
                    i,
                )
            })
            .collect();
        ranked.sort_by(|a, b| {
            (a.0, a.1)
                .cmp(&(b.0, b.1))
                .then_with(|| natural(&self.places[a.2].name, &self.places[b.2].name))
        });
        ranked
            .into_iter()
            .take(n)
            .map(|(_, _, i)| self.places[i].name.as_str())
            .collect()
    }

    fn group(&self, i: usize) -> Group {
        if self.near[i] {
            Group::Near
        } else if self.places[i].in_trip {
            Group::Trip
        } else {
            Group::Cave
        }
    }
}

/// Letters added, dropped or changed to make `b` of `a` (Levenshtein).
fn edit_distance(a: &[char], b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let up = row[j + 1];
            row[j + 1] = (up + 1).min(row[j] + 1).min(diag + usize::from(ca != cb));
            diag = up;
        }
    }
    row[b.len()]
}

/// Names in the order a caver reads them: runs of digits by their number
/// (`Pf7` < `Pf17`), the rest by letter, case aside, then exactly.
pub fn natural(a: &str, b: &str) -> Ordering {
    let (mut x, mut y) = (a.chars().peekable(), b.chars().peekable());
    loop {
        match (x.peek().copied(), y.peek().copied()) {
            (None, None) => return a.cmp(b),
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some(c), Some(d)) if c.is_ascii_digit() && d.is_ascii_digit() => {
                let take = |it: &mut std::iter::Peekable<std::str::Chars<'_>>| {
                    let mut s = String::new();
                    while let Some(c) = it.peek().copied().filter(char::is_ascii_digit) {
                        s.push(c);
                        it.next();
                    }
                    s
                };
                let (m, n) = (take(&mut x), take(&mut y));
                let (m0, n0) = (m.trim_start_matches('0'), n.trim_start_matches('0'));
                let o = m0.len().cmp(&n0.len()).then_with(|| m0.cmp(n0));
                if o != Ordering::Equal {
                    return o;
                }
            }
            (Some(c), Some(d)) => {
                let o = c.to_lowercase().cmp(d.to_lowercase());
                if o != Ordering::Equal {
                    return o;
                }
                x.next();
                y.next();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn place(name: &str, at: Option<[f64; 3]>, piece: usize, in_trip: bool) -> Place {
        Place {
            name: name.into(),
            position: at,
            piece,
            in_trip,
        }
    }

    /// Stations Pf1..Pf30 along the x axis, 1 m apart, in piece 0; the
    /// trip's are Pf20..; B1, B2 an untied piece on top of them.
    fn cave() -> Finder {
        let mut p: Vec<Place> = (1..=30)
            .map(|i| place(&format!("Pf{i}"), Some([i as f64, 0.0, 0.0]), 0, i >= 20))
            .collect();
        p.push(place("B1", Some([10.0, 0.0, 0.0]), 1, false));
        p.push(place("B2", Some([11.0, 0.0, 0.0]), 1, true));
        Finder::new(p, Some("Pf10"))
    }

    #[test]
    fn a_typed_name_offers_its_station_first_then_those_it_starts_then_those_holding_it() {
        let f = cave();
        let c = f.candidates("pf7", 10);
        assert_eq!(c[0].name, "Pf7");
        assert_eq!(c[0].matched, Match::Whole);
        assert_eq!(c[0].distance_m, Some(3.0));
        assert!(c.iter().all(|c| c.group != Group::New), "{c:?}");
        let c = f.candidates("f2", 50);
        let names: Vec<&str> = c.iter().map(|c| c.name.as_str()).collect();
        // No name starts with "f2": every one holds it; the trip's
        // (Pf20..) before the rest's (Pf2), then the new name.
        assert_eq!(names[..2], ["Pf20", "Pf21"]);
        assert!(names.contains(&"Pf2"));
        assert_eq!(c.last().unwrap().group, Group::New);
    }

    #[test]
    fn nothing_typed_lists_the_nearest_with_distances_then_the_trip_then_the_rest() {
        let f = cave();
        let c = f.candidates("", 100);
        let near: Vec<(&str, f64)> = c[..NEAR]
            .iter()
            .map(|c| (c.name.as_str(), c.distance_m.unwrap()))
            .collect();
        assert_eq!(
            near,
            [
                ("Pf9", 1.0),
                ("Pf11", 1.0),
                ("Pf8", 2.0),
                ("Pf12", 2.0),
                ("Pf7", 3.0),
                ("Pf13", 3.0),
                ("Pf6", 4.0),
                ("Pf14", 4.0)
            ]
        );
        assert!(c[..NEAR].iter().all(|c| c.group == Group::Near));
        assert_eq!(c[NEAR].name, "B2");
        assert_eq!(c[NEAR].group, Group::Trip);
        // B2 is of another piece: 1 m from Pf10 as drawn in its own frame,
        // but no distance is said.
        assert_eq!(c[NEAR].distance_m, None);
        assert!(c.iter().all(|c| c.group != Group::New));
        let b1 = c.iter().find(|c| c.name == "B1").unwrap();
        assert_eq!((b1.group, b1.distance_m), (Group::Cave, None));
        // The caver's own station has no distance of its own.
        let here = c.iter().find(|c| c.name == "Pf10").unwrap();
        assert_eq!(here.distance_m, None);
    }

    #[test]
    fn an_unknown_name_is_offered_as_new_and_a_case_slip_is_not() {
        let f = cave();
        let c = f.candidates("Pf77", 10);
        assert_eq!(c.len(), 1);
        assert_eq!(c[0].group, Group::New);
        assert_eq!(c[0].words(), "Pf77 · new station");
        let c = f.candidates("PF7", 10);
        assert_eq!(c[0].name, "Pf7");
        assert!(c.iter().all(|c| c.group != Group::New));
    }

    #[test]
    fn nearest_names_by_spelling_in_reading_order() {
        let f = cave();
        assert_eq!(f.nearest_names("Pf77", 2), ["Pf7", "Pf17"]);
        assert_eq!(f.nearest_names("b3", 1), ["B1"]);
        // An extra digit: the name it began as, not the first in order.
        assert_eq!(f.nearest_names("Pf200", 2), ["Pf20", "Pf2"]);
    }

    #[test]
    fn names_sort_by_their_numbers() {
        let mut v = ["Pf17", "pf7", "Pf7", "A10", "A9", "10v", "10", "1"];
        v.sort_by(|a, b| natural(a, b));
        assert_eq!(v, ["1", "10", "10v", "A9", "A10", "Pf7", "pf7", "Pf17"]);
    }
}
