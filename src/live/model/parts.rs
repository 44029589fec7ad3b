//! The scene's parts per station, kept from one scene to the next: each
//! station's shot table rows, its turtle mesh and its drawing data where
//! it is drawn. A part is made again only when its station changed: the
//! model says which ([`CaveModel::station_revision`], new when a shot of
//! the station came or its vector did, and everything after the model was
//! read again, [`CaveModel::build`]); its drawing data also when the
//! station is drawn elsewhere (an untied piece moved as the cave grew).
//! Every other part is shared (`Arc`) with the scenes before, which stay
//! as they were: a scene is never changed once published.
//!
//! A model read again keeps the turtle meshes of the stations whose
//! splays did not change (`super::mesh`'s key). What is made per scene
//! for every station is small: its view, its place in the packed buffers
//! and the bounds. Pure computation: no log, no GL.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

use glam::DVec3;

use super::mesh::{TurtleMesh, placed, splay_key, turtle_mesh};
use super::pieces::{join, station_box};
use super::scene::{
    SceneGeometry, ShotRole, ShotView, StationGeometry, StationShots, StationView, TurtleStatus,
};
use crate::cave::CaveModel;
use crate::store::{ShotRow, StationId};

/// What scenes made anew (the rest they shared with the scene before).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub(super) struct PartsMade {
    /// Station parts made (shot table rows, splays, mesh looked up).
    pub stations: usize,
    /// Turtle meshes made.
    pub meshes: usize,
    /// Stations' drawing data placed where they are drawn.
    pub placed: usize,
    /// Times the unplaced shots' rows were made.
    pub unplaced: usize,
}

/// One station's part.
struct StationPart {
    id: StationId,
    /// The model's revision of the station it was made at.
    revision: u64,
    shots: StationShots,
    /// Its splays (none without a position).
    splays: usize,
    /// The box of the station and its splay ends, relative to it.
    bounds: (DVec3, DVec3),
    /// Its turtle's mesh (a station with enough splays).
    mesh: Option<TurtleMesh>,
    /// Its drawing data and where the station was drawn.
    drawn: Option<(DVec3, Arc<StationGeometry>)>,
}

/// The parts of the last scene, by station name (see the module docs).
#[derive(Default)]
pub(super) struct PartCache {
    /// The model build the parts are of.
    build: u64,
    parts: BTreeMap<String, StationPart>,
    /// The unplaced shots' rows and the model's revision of them.
    unplaced: Option<(u64, StationShots)>,
    made: PartsMade,
}

impl PartCache {
    /// What the scenes made anew since the last call.
    pub(super) fn take_made(&mut self) -> PartsMade {
        std::mem::take(&mut self.made)
    }

    /// Brings every station's part up to date with the model: makes again
    /// those of stations that changed (all of them for a new build),
    /// drops those of stations gone. Stations with fewer than
    /// `min_splays` splays get no turtle.
    pub(super) fn update(&mut self, model: &CaveModel, min_splays: usize) {
        let rows = model.rows();
        let hh = model.hedgehogs();
        let new_build = self.build != model.build();
        self.build = model.build();
        // A model read again: every part is made again, keeping the
        // meshes whose splays are the same.
        let mut before = if new_build {
            std::mem::take(&mut self.parts)
        } else {
            BTreeMap::new()
        };
        let names: BTreeSet<&str> = rows.stations.values().map(String::as_str).collect();
        self.parts.retain(|n, _| names.contains(n.as_str()));
        let stale: BTreeMap<StationId, &String> = rows
            .stations
            .iter()
            .filter(|(id, name)| {
                self.parts
                    .get(*name)
                    .is_none_or(|p| p.id != **id || p.revision != model.station_revision(name))
            })
            .map(|(id, name)| (*id, name))
            .collect();
        let unplaced = new_build
            || self
                .unplaced
                .as_ref()
                .is_none_or(|(r, _)| *r != model.unplaced_revision());
        if stale.is_empty() && !unplaced {
            return;
        }
        let want: BTreeSet<StationId> = stale.keys().copied().collect();
        let (mut lists, unplaced_rows) = shot_lists(&rows.shots, &rows.stations, &want, unplaced);
        if unplaced {
            self.unplaced = Some((
                model.unplaced_revision(),
                StationShots(unplaced_rows.into()),
            ));
            self.made.unplaced += 1;
        }
        for (id, name) in stale {
            let h = hh.stations.get(name);
            let prev = self.parts.remove(name).or_else(|| before.remove(name));
            let mesh = h.filter(|h| h.splays.len() >= min_splays).and_then(|h| {
                let key = splay_key(h);
                match prev.and_then(|p| p.mesh).filter(|m| m.key == key) {
                    Some(m) => Some(m),
                    None => {
                        self.made.meshes += 1;
                        turtle_mesh(h, key)
                    }
                }
            });
            let part = StationPart {
                id,
                revision: model.station_revision(name),
                shots: StationShots(lists.remove(&id).unwrap_or_default().into()),
                splays: h.map_or(0, |h| h.splays.len()),
                bounds: h.map_or((DVec3::ZERO, DVec3::ZERO), station_box),
                mesh,
                drawn: None,
            };
            self.parts.insert(name.clone(), part);
            self.made.stations += 1;
        }
    }

    /// The stations' views (by name) and the drawing data, each station
    /// drawn at its position plus its piece's offset (`offsets`, by piece
    /// index): a part's drawing data is placed anew only when it was made
    /// again or its station is drawn elsewhere.
    pub(super) fn assemble(
        &mut self,
        generation: u64,
        model: &CaveModel,
        offsets: &[DVec3],
    ) -> (Vec<StationView>, SceneGeometry) {
        let hh = model.hedgehogs();
        let trip = &model.snapshot().trip_stations;
        let drawn_at = |name: &str| {
            let h = hh.stations.get(name)?;
            let offset = offsets.get(hh.pieces.of(name)).copied();
            Some(h.position + offset.unwrap_or(DVec3::ZERO))
        };
        let mut g = SceneGeometry {
            generation,
            ..Default::default()
        };
        let (mut all, mut in_trip) = (None, None);
        let (mut vertices, mut points) = (0u32, 0u32);
        let mut views = Vec::with_capacity(self.parts.len());
        for (i, (name, part)) in self.parts.iter_mut().enumerate() {
            let at = drawn_at(name);
            let closed = part.mesh.as_ref().filter(|m| m.closed);
            let view = StationView {
                name: name.clone(),
                id: part.id,
                position: at.map(|p| p.to_array()),
                untied: !hh.pieces.is_tied(name),
                splays: part.splays,
                turtle: closed.is_some(),
                wall: closed.is_some_and(|m| m.wall),
                volume_m3: closed.map_or(0.0, |m| m.volume_m3),
                status: TurtleStatus::Unchecked,
                last_shot: part.shots.first().map_or(0, |s| s.id.0),
                in_trip: trip.contains(name),
            };
            if let (Some(at), Some(h)) = (at, hh.stations.get(name)) {
                let geometry = match &part.drawn {
                    Some((p, geometry)) if *p == at => geometry.clone(),
                    _ => {
                        self.made.placed += 1;
                        let geometry = Arc::new(placed(h, part.mesh.as_ref(), at));
                        part.drawn = Some((at, geometry.clone()));
                        geometry
                    }
                };
                let n = (geometry.splay_points.len() / 3) as u32;
                g.splay_ranges.push((i, points, n));
                points += n;
                if closed.is_some() {
                    let n = (geometry.turtle_vertices.len() / 6) as u32;
                    g.turtle_ranges.push((i, vertices, n));
                    vertices += n;
                }
                g.parts.push((i, geometry));
                let (lo, hi) = (at + part.bounds.0, at + part.bounds.1);
                join(&mut all, lo, hi);
                if view.in_trip {
                    join(&mut in_trip, lo, hi);
                }
            }
            views.push(view);
        }
        for (a, bs) in &hh.legs {
            for b in bs {
                if a < b
                    && let (Some(pa), Some(pb)) = (drawn_at(a), drawn_at(b))
                {
                    for p in [pa, pb] {
                        g.leg_lines
                            .extend_from_slice(&[p.x as f32, p.y as f32, p.z as f32]);
                    }
                }
            }
        }
        g.bounds = all.map(|(lo, hi)| (lo.to_array(), hi.to_array()));
        g.trip_bounds = in_trip.map(|(lo, hi)| (lo.to_array(), hi.to_array()));
        (views, g)
    }

    /// Each placed station's box in its own piece's frame (its position
    /// and splay ends), by piece index.
    pub(super) fn piece_boxes(&self, model: &CaveModel) -> BTreeMap<usize, (DVec3, DVec3)> {
        let hh = model.hedgehogs();
        let mut boxes: BTreeMap<usize, Option<(DVec3, DVec3)>> = BTreeMap::new();
        for (name, h) in &hh.stations {
            let (lo, hi) = self
                .parts
                .get(name)
                .map_or_else(|| station_box(h), |p| p.bounds);
            join(
                boxes.entry(hh.pieces.of(name)).or_default(),
                h.position + lo,
                h.position + hi,
            );
        }
        boxes
            .into_iter()
            .filter_map(|(i, b)| Some((i, b?)))
            .collect()
    }

    /// The shot table: each station's rows (stations with none left out)
    /// and the unplaced ones.
    pub(super) fn shot_table(&self) -> (BTreeMap<String, StationShots>, StationShots) {
        let by = self
            .parts
            .iter()
            .filter(|(_, p)| !p.shots.is_empty())
            .map(|(n, p)| (n.clone(), p.shots.clone()))
            .collect();
        let unplaced = self
            .unplaced
            .as_ref()
            .map(|(_, s)| s.clone())
            .unwrap_or_default();
        (by, unplaced)
    }
}

/// The shot table rows, newest first, of the stations `want` (a shot from
/// it, a leg to it) and, with `unplaced`, of the shots placed at no
/// station.
fn shot_lists(
    rows: &[ShotRow],
    names: &BTreeMap<StationId, String>,
    want: &BTreeSet<StationId>,
    unplaced: bool,
) -> (BTreeMap<StationId, Vec<ShotView>>, Vec<ShotView>) {
    let mut by: BTreeMap<StationId, Vec<ShotView>> = BTreeMap::new();
    let mut none = Vec::new();
    let wanted = |id: Option<StationId>| id.is_some_and(|i| want.contains(&i));
    let placed = |id: Option<StationId>| id.filter(|i| names.contains_key(i));
    for r in rows.iter().rev() {
        let (wf, wt) = (wanted(r.from_station), wanted(r.to_station));
        if !(wf || wt || unplaced) {
            continue;
        }
        let view = |kind| ShotView {
            id: r.id,
            distance_m: r.distance_m,
            azimuth_deg: r.azimuth_deg,
            inclination_deg: r.inclination_deg,
            kind,
            scan_run: r.scan_run,
            suspect: r.suspect,
            deleted: r.deleted,
            backsight: r.backsight,
        };
        let name = |i: StationId| names.get(&i).cloned().unwrap_or_default();
        match (placed(r.from_station), placed(r.to_station)) {
            (Some(f), Some(t)) if f == t => {
                if wf {
                    by.entry(f).or_default().push(view(ShotRole::Zero));
                }
            }
            (Some(f), Some(t)) => {
                if wt {
                    by.entry(t)
                        .or_default()
                        .push(view(ShotRole::LegFrom(name(f))));
                }
                if wf {
                    by.entry(f).or_default().push(view(ShotRole::Leg(name(t))));
                }
            }
            (Some(f), None) => {
                if wf {
                    by.entry(f).or_default().push(view(ShotRole::Splay));
                }
            }
            _ => {
                if unplaced {
                    none.push(view(ShotRole::Splay));
                }
            }
        }
    }
    (by, none)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cave::{Refresh, TripPick};
    use crate::geometry::checks::CheckOptions;
    use crate::geometry::turtle::sphere_directions;
    use crate::live::model::pieces::lay_out;
    use crate::store::{ImportedShot, NewTrip, Store, TripId};

    fn shot(from: &str, to: Option<&str>, d: f64, az: f64, inc: f64) -> ImportedShot {
        ImportedShot {
            from: from.into(),
            to: to.map(String::from),
            distance_m: d,
            azimuth_deg: az,
            inclination_deg: inc,
            ..Default::default()
        }
    }

    /// A splay of `r` metres in each of 40 directions around the station.
    fn sphere(from: &str, r: f64) -> Vec<ImportedShot> {
        sphere_directions(40)
            .into_iter()
            .map(|d| {
                let az = d.x.atan2(d.y).to_degrees().rem_euclid(360.0);
                let inc = d.z.clamp(-1.0, 1.0).asin().to_degrees();
                shot(from, None, r, az, inc)
            })
            .collect()
    }

    /// A log of stations 0 → 1 → 2 (legs of 5 m east) and a lone station
    /// 9 (an untied piece, drawn beside the cave), each with 40 splays.
    fn log(name: &str) -> (Store, std::path::PathBuf, TripId) {
        let dir = std::env::temp_dir().join(format!(
            "hedgehog-scene-parts-{}-{name}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let db = dir.join("log.sqlite");
        let mut store = Store::open(&db).unwrap();
        let trip = store
            .create_trip(&NewTrip {
                name: "day 1".into(),
                ..Default::default()
            })
            .unwrap();
        let mut shots = vec![
            shot("0", Some("1"), 5.0, 90.0, 0.0),
            shot("1", Some("2"), 5.0, 90.0, 0.0),
        ];
        for s in ["0", "1", "2"] {
            shots.extend(sphere(s, 3.0));
        }
        shots.extend(sphere("9", 2.0));
        store.import_shots(trip, "x310", &shots).unwrap();
        (store, db, trip)
    }

    /// What a scene of the model takes from the parts.
    struct Made {
        views: Vec<StationView>,
        geometry: SceneGeometry,
        shots: BTreeMap<String, StationShots>,
        unplaced: StationShots,
    }

    fn make(model: &CaveModel, cache: &mut PartCache) -> Made {
        cache.update(model, CheckOptions::default().min_splays);
        let (offsets, _) = lay_out(model.hedgehogs(), &cache.piece_boxes(model));
        let (views, geometry) = cache.assemble(7, model, &offsets);
        let (shots, unplaced) = cache.shot_table();
        Made {
            views,
            geometry,
            shots,
            unplaced,
        }
    }

    /// The same scene, part by part (not by identity).
    fn assert_same(a: &Made, b: &Made) {
        assert_eq!(a.views, b.views, "the stations");
        assert_eq!(a.shots, b.shots, "the shot table");
        assert_eq!(a.unplaced, b.unplaced);
        let (g, h) = (&a.geometry, &b.geometry);
        let parts = |g: &SceneGeometry| -> Vec<(usize, StationGeometry)> {
            g.parts
                .iter()
                .map(|(i, p)| {
                    let p = StationGeometry {
                        turtle_vertices: p.turtle_vertices.clone(),
                        splay_points: p.splay_points.clone(),
                    };
                    (*i, p)
                })
                .collect()
        };
        assert_eq!(parts(g), parts(h), "the drawing data");
        assert_eq!(g.turtle_ranges, h.turtle_ranges);
        assert_eq!(g.splay_ranges, h.splay_ranges);
        assert_eq!(g.leg_lines, h.leg_lines);
        assert_eq!((g.bounds, g.trip_bounds), (h.bounds, h.trip_bounds));
    }

    /// The stations whose drawing data is not the same `Arc` in both.
    fn placed_anew(a: &Made, b: &Made) -> Vec<String> {
        b.geometry
            .parts
            .iter()
            .filter(|(i, p)| {
                !a.geometry
                    .parts
                    .iter()
                    .any(|(j, q)| j == i && Arc::ptr_eq(p, q))
            })
            .map(|(i, _)| b.views[*i].name.clone())
            .collect()
    }

    #[test]
    fn a_new_splay_makes_again_only_its_stations_part_and_the_scene_equals_one_made_whole() {
        let (mut store, db, trip) = log("splay");
        let mut reader = Store::open_read_only(&db).unwrap();
        let mut model = CaveModel::load(&mut reader, TripPick::Newest, None).unwrap();
        let mut cache = PartCache::default();
        let first = make(&model, &mut cache);
        let made = cache.take_made();
        assert_eq!((made.stations, made.meshes, made.placed), (4, 4, 4));
        assert!(first.views.iter().all(|v| v.turtle), "{:?}", first.views);
        assert!(first.views.iter().any(|v| v.untied), "station 9 is untied");

        // A short splay at 1, inside the cave's box: only 1's part.
        store
            .import_shots(trip, "x310", &[shot("1", None, 1.5, 10.0, 5.0)])
            .unwrap();
        let r = model.refresh(&mut reader).unwrap();
        assert_eq!(
            r,
            Refresh::InPlace {
                shots: 1,
                splays: 1
            }
        );
        let second = make(&model, &mut cache);
        let made = cache.take_made();
        assert_eq!(
            made,
            PartsMade {
                stations: 1,
                meshes: 1,
                placed: 1,
                unplaced: 0
            }
        );
        assert_eq!(placed_anew(&first, &second), ["1"]);
        assert!(Arc::ptr_eq(&first.shots["0"].0, &second.shots["0"].0));
        assert!(!Arc::ptr_eq(&first.shots["1"].0, &second.shots["1"].0));
        assert_eq!(second.shots["1"].len(), first.shots["1"].len() + 1);
        assert_same(&second, &make(&model, &mut PartCache::default()));

        // A long splay east from 2 widens the cave's box: 2's part, and
        // station 9 is drawn further east (placed anew, nothing remade).
        store
            .import_shots(trip, "x310", &[shot("2", None, 30.0, 90.0, 0.0)])
            .unwrap();
        let r = model.refresh(&mut reader).unwrap();
        assert_eq!(
            r,
            Refresh::InPlace {
                shots: 1,
                splays: 1
            }
        );
        let third = make(&model, &mut cache);
        let made = cache.take_made();
        assert_eq!((made.stations, made.meshes, made.placed), (1, 1, 2));
        assert_eq!(placed_anew(&second, &third), ["2", "9"]);
        let nine = |m: &Made| m.views.iter().find(|v| v.name == "9").unwrap().position;
        assert!(nine(&third).unwrap()[0] > nine(&second).unwrap()[0] + 20.0);
        assert_same(&third, &make(&model, &mut PartCache::default()));

        // Nothing changed: nothing made, everything shared.
        assert_eq!(model.refresh(&mut reader).unwrap(), Refresh::Unchanged);
        let fourth = make(&model, &mut cache);
        assert_eq!(cache.take_made(), PartsMade::default());
        assert!(placed_anew(&third, &fourth).is_empty());

        // A model read again makes every part again, keeping the meshes
        // of splays that did not change.
        model.rebuild(&mut reader).unwrap();
        let fifth = make(&model, &mut cache);
        let made = cache.take_made();
        assert_eq!((made.stations, made.meshes), (4, 0));
        assert_same(&fifth, &fourth);
    }
}
