//! The field model of a trip: every station's turtle, kept up to date shot
//! by shot, with what the checks and the visibility queries need.
//!
//! [`Field`] owns the hedgehogs and, for each station with enough splays, a
//! [`Solid`] (its turtle with the structures for point and segment
//! queries). A new splay ([`Field::add_splay`]) updates its station's
//! turtle without rebuilding it, rebuilds only that station's solid,
//! refreshes the overlaps of that turtle with the turtles it can touch, and
//! answers for the station and its neighbours: the findings, and from which
//! other stations the new splay's end is visible. [`Field::report`] gives
//! the findings for the whole trip; [`Field::extended`] the extended
//! hedgehogs.
//!
//! This module decides *whether* there is a finding and keeps the parts
//! together; the parts live beside it: [`super::solid`] (one turtle's
//! queries and the segment maths), `overlap` (the overlap graph),
//! [`super::visibility`] (visible in PMLS's meaning, extended hedgehogs)
//! and [`super::findings`] (the finding values and their words). No I/O; no
//! drawing.
//!
//! A field relates every turtle it holds (overlaps, splays inside another
//! turtle, sight lines): it is the field of one piece of the leg network.
//! Hedgehogs of several pieces (a trip not tied to the cave) are checked
//! with [`super::checks::PieceChecks`], one field per piece.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::{Mutex, PoisonError};

use glam::DVec3;

use super::findings::{self, Aim, CheckOptions, CheckReport, Finding};
use super::hedgehog::{Hedgehog, Hedgehogs, SplayVector};
use super::outliers::{Inside, OutlierMemo, Spike, inside_other_turtles_with, spikes_with};
use super::overlap::{OverlapGraph, share_volume};
use super::parallel::parallel_map;
use super::turtle::{Locator, Turtle, overlap_volume};
use super::visibility::{self, position_of};
use crate::ids::ShotRowId;

pub use super::solid::Solid;
pub use super::visibility::{Extended, Extension};

/// What one new splay changed.
#[derive(Debug, Clone, PartialEq)]
pub struct ShotUpdate {
    /// The station's turtle changed shape (or was made).
    pub turtle_changed: bool,
    /// The findings for the station and its neighbours, as they now stand.
    pub findings: Vec<Finding>,
    /// Other stations the new splay's end is visible from (its extended
    /// hedgehogs).
    pub visible_from: Vec<String>,
}

/// The field model of one trip. See the module docs.
#[derive(Debug, Clone)]
pub struct Field {
    opts: CheckOptions,
    hh: Hedgehogs,
    solids: BTreeMap<String, Solid>,
    /// Which turtle pairs share volume.
    graph: OverlapGraph,
    /// The graph's components, as [`Field::components`] gives them.
    parts: Vec<Vec<String>>,
    /// Per solid: its version, new whenever it is rebuilt.
    versions: BTreeMap<String, u64>,
    /// The last version given out.
    last_version: u64,
    /// Per station with a turtle: what its outlier checks keep between
    /// shots.
    memos: BTreeMap<String, Memo>,
}

/// One station's [`OutlierMemo`], behind a lock so that the queries on a
/// shared field (the report, on all cores, a station each) keep what they
/// work out.
#[derive(Debug, Default)]
struct Memo(Mutex<OutlierMemo>);

impl Memo {
    fn lock(&self) -> std::sync::MutexGuard<'_, OutlierMemo> {
        self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

impl Clone for Memo {
    fn clone(&self) -> Memo {
        Memo(Mutex::new(self.lock().clone()))
    }
}

impl Field {
    /// Builds every turtle of the hedgehogs (on all cores).
    pub fn new(hh: Hedgehogs, opts: CheckOptions) -> Field {
        let eligible: Vec<&Hedgehog> = hh
            .stations
            .values()
            .filter(|h| h.splays.len() >= opts.min_splays.max(3))
            .collect();
        let solids = parallel_map(&eligible, |h| {
            Turtle::new(h)
                .ok()
                .filter(Turtle::is_closed)
                .map(|t| (h.station.clone(), Solid::new(t)))
        });
        let mut field = Field {
            solids: solids.into_iter().flatten().collect(),
            hh,
            opts,
            graph: OverlapGraph::default(),
            parts: Vec::new(),
            versions: BTreeMap::new(),
            last_version: 0,
            memos: BTreeMap::new(),
        };
        let names: Vec<String> = field.solids.keys().cloned().collect();
        for n in &names {
            field.new_version(n);
        }
        // The pairs of neighbouring turtles, on all cores; then whatever
        // else the overlap graph needs.
        let pairs: Vec<(String, String)> = field.neighbour_pairs();
        let shared = parallel_map(&pairs, |(a, b)| {
            share_volume(&field.solids, field.opts.samples, a, b)
        });
        field.graph = OverlapGraph::from_tested(pairs.into_iter().zip(shared));
        field.complete_graph_with(field.neighbour_pairs());
        field.count_parts();
        // Each station's outlier memo, on all cores (the results are
        // dropped: the memos keep what the next shot and the report need).
        parallel_map(&names, |n| field.outliers(n));
        field
    }

    /// Gives station `name`'s solid a new version (it was just built), and
    /// the station a memo if it has none.
    fn new_version(&mut self, name: &str) {
        self.last_version += 1;
        self.versions.insert(name.to_string(), self.last_version);
        self.memos.entry(name.to_string()).or_default();
    }

    /// Neighbouring turtle pairs (joined by legs, through stations without
    /// a turtle), in name order.
    fn neighbour_pairs(&self) -> Vec<(String, String)> {
        let mut out = Vec::new();
        for a in self.solids.keys() {
            for b in self.turtle_neighbours(a) {
                if *a < b {
                    out.push((a.clone(), b));
                }
            }
        }
        out
    }

    /// Tests what the overlap graph needs, given the neighbouring pairs
    /// that may be untested (the others are known).
    fn complete_graph_with(&mut self, pairs: Vec<(String, String)>) {
        self.graph.complete(&self.solids, self.opts.samples, pairs);
    }

    /// The settings.
    pub fn options(&self) -> &CheckOptions {
        &self.opts
    }

    /// The hedgehogs.
    pub fn hedgehogs(&self) -> &Hedgehogs {
        &self.hh
    }

    /// A station's turtle and its query structures.
    pub fn solid(&self, station: &str) -> Option<&Solid> {
        self.solids.get(station)
    }

    /// Every station with a turtle.
    pub fn solids(&self) -> impl Iterator<Item = (&str, &Solid)> {
        self.solids.iter().map(|(k, v)| (k.as_str(), v))
    }

    /// Whether two stations' turtles share volume.
    pub fn touch(&self, a: &str, b: &str) -> bool {
        self.graph.touch(a, b)
    }

    /// The turtles whose balls meet station `name`'s, in name order, and
    /// their versions.
    fn near(&self, name: &str) -> (Vec<(&Turtle, &Locator)>, Vec<u64>) {
        let Some(me) = self.solids.get(name) else {
            return (Vec::new(), Vec::new());
        };
        self.solids
            .iter()
            .filter(|(n, s)| {
                n.as_str() != name && s.position().distance(me.position()) <= s.reach + me.reach
            })
            .map(|(n, s)| {
                let version = self.versions.get(n).copied().unwrap_or(0);
                ((&s.turtle, &s.locator), version)
            })
            .unzip()
    }

    /// Adds one splay to a station (a new station is made at `position` if
    /// the station is not known yet) and answers for that station.
    pub fn add_splay(&mut self, station: &str, position: DVec3, splay: SplayVector) -> ShotUpdate {
        let h = self
            .hh
            .stations
            .entry(station.to_string())
            .or_insert_with(|| Hedgehog {
                station: station.to_string(),
                position,
                splays: Vec::new(),
                zero_shot: None,
            });
        h.splays.push(splay);
        let enough = h.splays.len() >= self.opts.min_splays.max(3);
        let mut changed = false;
        if enough {
            let rebuilt = match self.solids.get_mut(station) {
                Some(solid) => {
                    let t = &mut solid.turtle;
                    // Whether the hull is as it was (a direction shot
                    // before): then only a longer reading changes it.
                    let mut same_hull = false;
                    match t.add_splay(splay) {
                        Ok(super::hull::Insertion::Vertex(_)) => changed = true,
                        Ok(super::hull::Insertion::Duplicate(_)) => same_hull = true,
                        Ok(_) => {}
                        Err(_) => {
                            // Rebuild from scratch (a degenerate insertion).
                            if let Ok(fresh) = Turtle::new(h) {
                                *t = fresh;
                            }
                            changed = true;
                        }
                    }
                    // A longer duplicate moves its vertex out too.
                    changed |= t.splay_vertices().last().is_some_and(|&(_, p)| {
                        (t.world_vertex(p) - t.position).length() == splay.vector.length()
                    });
                    // A turtle of the same shape and points keeps its solid.
                    (changed || !same_hull)
                        .then(|| self.solids.remove(station))
                        .flatten()
                        .map(|s| s.turtle)
                }
                None => {
                    changed = true;
                    Turtle::new(h).ok().filter(Turtle::is_closed)
                }
            };
            if let Some(t) = rebuilt {
                self.solids.insert(station.to_string(), Solid::new(t));
                self.new_version(station);
            }
        }
        if changed {
            self.refresh_pairs(station);
        }
        let end = position_of(&self.hh, station) + splay.vector;
        ShotUpdate {
            turtle_changed: changed,
            findings: self.station_findings(station),
            visible_from: self.visible_from(station, end),
        }
    }

    /// Forgets what was known of `station`'s turtle's overlaps, tests
    /// again what the overlap graph needs, and counts the pieces again if
    /// the graph changed.
    fn refresh_pairs(&mut self, station: &str) {
        // Only this station's pairs are forgotten; the neighbour relation
        // is symmetric, so they are its own neighbours.
        let pairs = self
            .turtle_neighbours(station)
            .into_iter()
            .map(|n| OverlapGraph::key(station, &n))
            .collect();
        let samples = self.opts.samples;
        if self.graph.refresh(&self.solids, samples, station, pairs) {
            self.count_parts();
        }
    }

    /// Works out the pieces the turtles fall into (after the graph
    /// changed).
    fn count_parts(&mut self) {
        let names: Vec<String> = self.solids.keys().cloned().collect();
        self.parts = self.graph.components(&names);
    }

    /// Whether the segment between two world points stays inside the union
    /// of the turtles.
    pub fn inside_union(&self, a: DVec3, b: DVec3) -> bool {
        visibility::inside_union(&self.solids, a, b)
    }

    /// The stations other than `owner` from which world point `end` is
    /// visible: among the stations whose turtles can touch `owner`'s, those
    /// whose own shots reach that far (`end` within their turtle's ball),
    /// where the segment to `end` stays in the union of the turtles.
    pub fn visible_from(&self, owner: &str, end: DVec3) -> Vec<String> {
        visibility::visible_from(&self.solids, &self.hh, owner, end)
    }

    /// The extended hedgehogs: every splay of every station with a turtle,
    /// and the other stations it is visible from (on all cores).
    pub fn extended(&self) -> Extended {
        visibility::extended(&self.solids, &self.hh)
    }

    /// The components of the overlap graph (turtles joined when they share
    /// volume), each sorted, in name order.
    pub fn components(&self) -> Vec<Vec<String>> {
        self.parts.clone()
    }

    /// Neighbours of a station that have turtles.
    fn turtle_neighbours(&self, name: &str) -> Vec<String> {
        self.hh
            .neighbours(name, self.opts.min_splays)
            .into_iter()
            .filter(|n| self.solids.contains_key(n))
            .collect()
    }

    fn isolated_finding(&self, name: &str) -> Option<Finding> {
        let me = self.solids.get(name)?;
        let neighbours = self.turtle_neighbours(name);
        if neighbours.is_empty() || neighbours.iter().any(|n| self.touch(name, n)) {
            return None;
        }
        let aim = neighbours
            .first()
            .and_then(|n| self.solids.get(n))
            .map(|n| Aim::along(n.position() - me.position()));
        Some(findings::isolated(name, &neighbours, aim))
    }

    fn split_finding(&self) -> Option<Finding> {
        (self.parts.len() >= 2).then(|| findings::split(&self.parts))
    }

    fn reach_findings(&self, name: &str) -> Vec<Finding> {
        let Some(me) = self.solids.get(name) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for nb in self.hh.neighbours(name, self.opts.min_splays) {
            let Some(other) = self.hh.stations.get(&nb) else {
                continue;
            };
            let to = other.position - me.position();
            let dist = to.length();
            if dist == 0.0 {
                continue;
            }
            let reach = me.locator.radius(to / dist);
            if reach < dist {
                out.push(findings::reach(name, &nb, reach, dist, Aim::along(to)));
            }
        }
        out
    }

    fn hole_findings(&self, name: &str) -> Vec<Finding> {
        let Some(me) = self.solids.get(name) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for (sr, dir) in me.turtle.empty_caps(3) {
            if sr < self.opts.hole_sr {
                break;
            }
            out.push(findings::hole(name, sr, Aim::along(dir)));
        }
        out
    }

    /// Station `name`'s spikes and splays inside other turtles, as its
    /// memo keeps them (brought up to date).
    fn outliers(&self, name: &str) -> (Vec<Spike>, Vec<Inside>) {
        let (Some(me), Some(h)) = (self.solids.get(name), self.hh.stations.get(name)) else {
            return (Vec::new(), Vec::new());
        };
        let (near, versions) = self.near(name);
        let o = &self.opts;
        let limits = (o.inside_margin_m, o.inside_ratio, o.inside_face_sr);
        let mut fresh = OutlierMemo::default();
        let mut kept = self.memos.get(name).map(Memo::lock);
        let memo = kept.as_deref_mut().unwrap_or(&mut fresh);
        let spikes = spikes_with(h, &me.turtle, &near, &o.spikes, memo);
        let inside = inside_other_turtles_with(h, &near, &versions, limits, memo);
        (spikes, inside)
    }

    fn outlier_findings(&self, name: &str) -> Vec<Finding> {
        let Some(h) = self.hh.stations.get(name) else {
            return Vec::new();
        };
        let (spikes, inside) = self.outliers(name);
        let mut out = Vec::new();
        let mut named = BTreeSet::new();
        let aim_of = |shot: ShotRowId| {
            h.splays
                .iter()
                .find(|x| x.shot == shot)
                .map(|x| Aim::along(x.vector))
        };
        for s in spikes {
            named.insert(s.shot);
            out.push(findings::spike(name, &s, aim_of(s.shot)));
        }
        for s in inside {
            if named.contains(&s.shot) {
                continue;
            }
            out.push(findings::inside(name, &s, aim_of(s.shot)));
        }
        out
    }

    fn sparse_finding(&self, name: &str) -> Option<Finding> {
        let h = self.hh.stations.get(name)?;
        let n = h.splays.len();
        if n == 0 || self.solids.contains_key(name) {
            return None;
        }
        Some(findings::sparse(name, n, self.opts.min_splays))
    }

    /// The findings for one station and its neighbours: whether the station
    /// or a neighbour is isolated, whether the trip is split, and the
    /// station's reach, holes, outliers and sparseness. Alarms first.
    pub fn station_findings(&self, name: &str) -> Vec<Finding> {
        let mut out = Vec::new();
        let mut around = vec![name.to_string()];
        around.extend(self.hh.neighbours(name, self.opts.min_splays));
        for s in &around {
            out.extend(self.isolated_finding(s));
        }
        out.extend(self.split_finding());
        out.extend(self.reach_findings(name));
        out.extend(self.hole_findings(name));
        out.extend(self.outlier_findings(name));
        out.extend(self.sparse_finding(name));
        out
    }

    /// The findings for the whole trip: alarms (isolated, split), then
    /// guidance (reach, hole), then notes (outlier, sparse).
    pub fn report(&self) -> CheckReport {
        let names: Vec<&str> = self.solids.keys().map(String::as_str).collect();
        let mut findings: Vec<Finding> = names
            .iter()
            .filter_map(|n| self.isolated_finding(n))
            .collect();
        findings.extend(self.split_finding());
        let per_station = parallel_map(&names, |n| {
            let mut v = self.reach_findings(n);
            v.extend(self.hole_findings(n));
            (v, self.outlier_findings(n))
        });
        let (guidance, notes): (Vec<_>, Vec<_>) = per_station.into_iter().unzip();
        findings.extend(guidance.into_iter().flatten());
        findings.extend(notes.into_iter().flatten());
        findings.extend(
            self.hh
                .stations
                .keys()
                .filter_map(|n| self.sparse_finding(n)),
        );
        // Neighbouring turtle pairs and their shared volume (on all cores).
        let samples = self.opts.samples.max(16);
        let pairs: Vec<(&str, String)> = names
            .iter()
            .flat_map(|a| {
                self.turtle_neighbours(a)
                    .into_iter()
                    .filter(move |b| *a < b.as_str())
                    .map(move |b| (*a, b))
            })
            .collect();
        let volumes = parallel_map(&pairs, |(a, b)| {
            let (x, y) = (&self.solids[*a], &self.solids[b]);
            if self.touch(a, b) {
                overlap_volume(&x.turtle, &x.locator, &y.turtle, &y.locator, samples).max(
                    overlap_volume(&y.turtle, &y.locator, &x.turtle, &x.locator, samples),
                )
            } else {
                0.0
            }
        });
        let overlaps_list: Vec<(String, String, f64)> = pairs
            .into_iter()
            .zip(volumes)
            .map(|((a, b), v)| (a.to_string(), b, v))
            .collect();
        CheckReport {
            findings,
            turtles: self.solids.len(),
            overlap_components: self.parts.len(),
            pieces: 1,
            overlaps: overlaps_list,
        }
    }
}
