//! The simulator's synthetic cave as the app's plain data, for the tests
//! and benchmarks that check the geometry against its known walls: its
//! hedgehogs at the true station positions, and its shots as rows to
//! import. Shared by the tests and, through `#[path]`, `benches/`. The
//! app's library knows nothing of the simulator; this is where the two
//! meet.
#![allow(dead_code)]

use std::collections::BTreeMap;

use distox_sim::scenario::ScenarioShot;
use distox_sim::synthetic::SyntheticCave;
use glam::DVec3;
use hedgehog::geometry::hedgehog::{Hedgehog, Hedgehogs, MIN_SPLAY_M, SplayVector};
use hedgehog::ids::ShotRowId;
use hedgehog::store::ImportedShot;
use hedgehog::survey::coords::reading_vector;

/// The hedgehogs of a synthetic cave at its true station positions (no
/// declination; splays under [`MIN_SPLAY_M`] left out, as PMLS leaves
/// them). Each splay's shot id is its index in `cave.shots`, so findings
/// can be scored against the simulator's ground truth. A splay from a
/// station the cave does not list is left out.
pub fn hedgehogs(cave: &SyntheticCave) -> Hedgehogs {
    let mut splays: BTreeMap<&str, Vec<SplayVector>> = BTreeMap::new();
    let mut legs = Vec::new();
    for (i, s) in cave.shots.iter().enumerate() {
        match &s.to {
            None if s.distance_m >= MIN_SPLAY_M => {
                let v = reading_vector(s.distance_m, s.azimuth_deg, s.inclination_deg, 0.0);
                splays
                    .entry(s.from.as_str())
                    .or_default()
                    .push(SplayVector {
                        shot: ShotRowId(i as i64),
                        vector: DVec3::from_array(v),
                    });
            }
            None => {}
            Some(to) => legs.push((s.from.clone(), to.clone())),
        }
    }
    let stations = cave.stations.iter().map(|st| Hedgehog {
        station: st.name.clone(),
        position: DVec3::from_array(st.position),
        splays: splays.get(st.name.as_str()).cloned().unwrap_or_default(),
        zero_shot: None,
    });
    Hedgehogs::from_stations(stations, legs)
}

/// The cave's shots as another program's file would give them, in order:
/// the readings, no raw record, comment or roll.
pub fn imported_shots(cave: &SyntheticCave) -> Vec<ImportedShot> {
    cave.shots.iter().map(imported_shot).collect()
}

/// One simulated shot as another program's file would give it.
pub fn imported_shot(s: &ScenarioShot) -> ImportedShot {
    ImportedShot {
        from: s.from.clone(),
        to: s.to.clone(),
        distance_m: s.distance_m,
        azimuth_deg: s.azimuth_deg,
        inclination_deg: s.inclination_deg,
        ..Default::default()
    }
}
