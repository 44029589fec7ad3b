//! Turtles on the PMLS team's own ferenc survey (`testdata/`):
//! every turtle of a station with at least 20 splays is a closed 2-manifold
//! with positive volume, and the wall stations are the ones the issue
//! counted (15 of 38).

mod testdata_support;

use testdata_support::testdata;

use hedgehog::geometry::hedgehog::Hedgehogs;
use hedgehog::geometry::turtle::Turtle;
use hedgehog::import::SurveyFormat;
use hedgehog::store::Store;

#[test]
fn ferenc_turtles_are_closed_and_15_are_wall_stations() {
    let main = testdata("pmls-ferenc/main.csv");
    let dir = std::env::temp_dir().join(format!("hedgehog-turtles-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut store = Store::open(&dir.join("log.sqlite")).unwrap();
    hedgehog::import::import(&mut store, SurveyFormat::Pmls, &main, None).unwrap();
    let trip = store.trip_by_name("ferenc").unwrap().unwrap();
    let snap = hedgehog::cave::snapshot(&mut store, Some(trip.id)).unwrap();
    let hh = Hedgehogs::from_snapshot(&snap);
    let mut turtles = 0;
    let mut walls = 0;
    for h in hh.stations.values().filter(|h| h.splays.len() >= 20) {
        let t = Turtle::new(h).unwrap();
        t.hull()
            .check_invariants()
            .unwrap_or_else(|e| panic!("station {}: {e}", h.station));
        assert!(t.is_closed(), "station {}", h.station);
        assert!(
            t.volume() > 0.0,
            "station {}: volume {}",
            h.station,
            t.volume()
        );
        assert_eq!(
            t.splay_vertices().len(),
            h.splays.len(),
            "every splay mapped"
        );
        turtles += 1;
        walls += t.is_wall_station() as usize;
    }
    assert_eq!(turtles, 38);
    assert_eq!(walls, 15);
}
