//! The field model followed shot by shot, and its visibility (extended
//! hedgehogs) scored against the simulator's cave walls.

mod synthetic_support;

use distox_sim::synthetic::{CaveSpec, Noise, SyntheticCave};
use glam::DVec3;
use hedgehog::geometry::checks::{CheckOptions, FindingKind, check};
use hedgehog::geometry::field::Field;
use hedgehog::geometry::hedgehog::{Hedgehog, Hedgehogs, SplayVector};
use hedgehog::store::ShotRowId;

fn hedgehogs(cave: &SyntheticCave) -> Hedgehogs {
    synthetic_support::hedgehogs(cave)
}

fn kinds(findings: &[hedgehog::geometry::checks::Finding]) -> Vec<(String, Vec<String>)> {
    let mut v: Vec<(String, Vec<String>)> = findings
        .iter()
        .map(|f| (f.kind.to_string(), f.stations.clone()))
        .collect();
    v.sort();
    v
}

#[test]
fn shots_added_one_by_one_give_the_same_field_as_all_at_once() {
    let cave = CaveSpec {
        seed: 9,
        stations: 6,
        side_stations: 0,
        splays_per_station: 80,
        ..Default::default()
    }
    .generate()
    .unwrap();
    let full = hedgehogs(&cave);
    // Two stations start empty and get every splay one by one, the way the
    // daemon delivers them; the rest are there from the start.
    let growing = ["A2", "A3"];
    let mut start = full.clone();
    for g in growing {
        start.stations.get_mut(g).unwrap().splays.clear();
    }
    let opts = CheckOptions::default();
    let mut field = Field::new(start, opts.clone());
    assert!(field.solid("A2").is_none(), "no turtle without splays");
    let mut updates = Vec::new();
    for g in growing {
        let h = &full.stations[g];
        for (k, s) in h.splays.iter().enumerate() {
            let u = field.add_splay(g, h.position, *s);
            if k + 1 == opts.min_splays {
                assert!(
                    u.turtle_changed,
                    "the turtle is made at {} splays",
                    opts.min_splays
                );
                assert!(field.solid(g).is_some());
            }
            if k + 1 < opts.min_splays {
                assert!(
                    u.findings
                        .iter()
                        .any(|f| f.kind == FindingKind::Sparse && f.stations[0] == g),
                    "a station still short of splays is sparse"
                );
            }
            updates.push((s.shot, u));
        }
    }
    let batch = Field::new(full.clone(), opts.clone());
    for g in growing {
        let (a, b) = (field.solid(g).unwrap(), batch.solid(g).unwrap());
        assert!(
            (a.turtle.volume() - b.turtle.volume()).abs() < 1e-9 * b.turtle.volume(),
            "{g}: {} vs {}",
            a.turtle.volume(),
            b.turtle.volume()
        );
        a.turtle.hull().check_invariants().unwrap();
    }
    // The field grown shot by shot finds what the checks of the whole
    // survey at once find (`check`, as `hedgehog check` runs it): the same
    // findings, word for word, number for number.
    assert_eq!(field.report().findings, check(&full, &opts).findings);
    assert_eq!(field.components(), batch.components());
    // Each update's visibility is what the final field says for that shot
    // while the turtles around it were as they were: the last splay of each
    // growing station sees the final field.
    let ext = batch.extended();
    assert_eq!(field.extended(), ext);
    // The last shot's update saw the final field.
    let h = &full.stations["A3"];
    let last = h.splays.last().unwrap();
    let (_, u) = updates.last().unwrap();
    assert_eq!(
        u.visible_from,
        batch.visible_from("A3", h.position + last.vector)
    );
    assert!(
        ext.extensions.iter().any(|e| &*e.station == "A3"),
        "A3's splays are seen from its neighbours"
    );
}

#[test]
fn extended_hedgehogs_see_only_what_the_cave_walls_let_them_see() {
    let cave = CaveSpec {
        seed: 4,
        noise: Noise::NONE,
        outlier_rate: 0.0,
        ..Default::default()
    }
    .generate()
    .unwrap();
    let hh = hedgehogs(&cave);
    let field = Field::new(hh.clone(), CheckOptions::default());
    let ext = field.extended();
    let splays: usize = hh.stations.values().map(|h| h.splays.len()).sum();
    assert!(
        ext.added() * 10 > splays,
        "neighbouring stations see each other's walls: {} of {splays}",
        ext.added()
    );
    // Ground truth: from the other station, the ray toward the point meets
    // the wall at the point (not before it).
    let (mut seen, mut wrong) = (0, 0);
    for e in &ext.extensions {
        for s in &e.visible_from {
            let from = field.solid(s).unwrap().position();
            let to = e.end - from;
            let wall = cave.ray_hit(from.to_array(), to.to_array());
            seen += 1;
            if wall.is_none_or(|w| w < to.length() - 0.05) {
                wrong += 1;
            }
        }
    }
    eprintln!("{seen} extended points, {wrong} hidden behind a wall");
    // The union of turtles is PMLS's estimate of the cave: where a turtle's
    // face bridges a long view and a near wall it holds some rock, and a few
    // sight lines pass through it. Measured: 13% (seed 4); calling every
    // nearby station's sight line clear would be 42%.
    assert!(
        wrong * 100 <= seen * 15,
        "{wrong} of {seen} hidden behind a wall"
    );
}

#[test]
fn segment_inside_a_star_shaped_turtle_is_not_the_same_as_both_ends_inside() {
    use hedgehog::geometry::field::Solid;
    use hedgehog::geometry::turtle::{Turtle, sphere_directions};
    // A station in a cross-shaped chamber: long arms along ±x and ±y, low
    // elsewhere. The turtle is star-shaped from the station, not convex.
    let splays: Vec<SplayVector> = sphere_directions(400)
        .into_iter()
        .enumerate()
        .map(|(i, d)| {
            let arm = d.x.abs().max(d.y.abs()) > 0.97;
            SplayVector {
                shot: ShotRowId(i as i64),
                vector: d * if arm { 10.0 } else { 1.0 },
            }
        })
        .collect();
    let h = Hedgehog {
        station: "X".into(),
        position: DVec3::new(100.0, 200.0, 50.0),
        splays,
        zero_shot: None,
    };
    let solid = Solid::new(Turtle::new(&h).unwrap());
    let p = h.position;
    let (east, north) = (p + DVec3::new(7.0, 0.0, 0.0), p + DVec3::new(0.0, 7.0, 0.0));
    assert!(solid.contains(east) && solid.contains(north));
    assert!(
        !solid.segment_inside(east, north),
        "from one arm to the other cuts through rock"
    );
    assert!(solid.segment_inside(p, east), "along an arm stays inside");
    assert!(solid.segment_inside(east, p + DVec3::new(3.0, 0.0, 0.1)));
    // Every face's solid angle, seen from a station inside, sums to 4π.
    let total: f64 = solid.locator.face_solid_angles().iter().sum();
    assert!((total - 4.0 * std::f64::consts::PI).abs() < 1e-6, "{total}");
}

/// Shots at neighbouring stations in turn: after each, the field's
/// findings for that station and for the other are those of a field built
/// from scratch on the same hedgehogs (what each station's outlier memo
/// kept must not be stale), and so is the whole report at the end.
#[test]
fn shots_at_neighbouring_stations_in_turn_give_the_findings_of_a_fresh_field() {
    let cave = CaveSpec {
        seed: 5,
        stations: 5,
        side_stations: 0,
        splays_per_station: 90,
        ..Default::default()
    }
    .generate()
    .unwrap();
    let full = hedgehogs(&cave);
    let opts = CheckOptions::default();
    let turns = ["A2", "A3"];
    let mut start = full.clone();
    for g in turns {
        let h = start.stations.get_mut(g).unwrap();
        h.splays.truncate(h.splays.len() - 30);
    }
    let mut field = Field::new(start, opts.clone());
    for k in 0..30 {
        for (i, g) in turns.iter().enumerate() {
            let h = &full.stations[*g];
            let s = h.splays[h.splays.len() - 30 + k];
            let u = field.add_splay(g, h.position, s);
            let fresh = Field::new(field.hedgehogs().clone(), opts.clone());
            assert_eq!(u.findings, fresh.station_findings(g), "{g}, shot {k}");
            let other = turns[1 - i];
            assert_eq!(
                field.station_findings(other),
                fresh.station_findings(other),
                "{other} after a shot at {g}, shot {k}"
            );
        }
    }
    assert_eq!(field.report(), Field::new(full, opts).report());
}

/// A station's round chamber, `n` splays of `r` metres.
fn chamber(name: &str, at: DVec3, r: f64, n: usize, first_shot: i64) -> Hedgehog {
    use hedgehog::geometry::turtle::sphere_directions;
    Hedgehog {
        station: name.into(),
        position: at,
        zero_shot: None,
        splays: sphere_directions(n)
            .into_iter()
            .enumerate()
            .map(|(i, d)| SplayVector {
                shot: ShotRowId(first_shot + i as i64),
                vector: d * r,
            })
            .collect(),
    }
}

fn outlier_shots(findings: &[hedgehog::geometry::checks::Finding]) -> Vec<(i64, Vec<String>)> {
    findings
        .iter()
        .filter(|f| f.kind == FindingKind::Outlier)
        .filter_map(|f| Some((f.shot?, f.stations.clone())))
        .collect()
}

/// Station 2's splay toward station 1 ends 0.4 m from it, inside 1's
/// chamber of 0.8 m but not deep enough to be a finding; then station 1
/// shoots 3 m that way, and the same splay of 2 ends deep inside 1's
/// turtle. Station 2's findings (asked for without a shot at 2) say so, as
/// a fresh field's do: what 2's memo kept about 1's turtle was of the
/// turtle before that shot.
#[test]
fn a_neighbour_that_grows_around_a_splay_end_makes_it_an_outlier() {
    let one = chamber("1", DVec3::ZERO, 0.8, 1000, 0);
    let mut two = chamber("2", DVec3::new(2.0, 0.0, 0.0), 1.5, 200, 1000);
    let toward = ShotRowId(5000);
    two.splays.push(SplayVector {
        shot: toward,
        vector: DVec3::new(-1.6, 0.0, 0.0),
    });
    let mut hh = Hedgehogs::default();
    hh.legs.insert("1".into(), ["2".to_string()].into());
    hh.legs.insert("2".into(), ["1".to_string()].into());
    hh.stations.insert("1".into(), one);
    hh.stations.insert("2".into(), two);
    let opts = CheckOptions::default();
    let mut field = Field::new(hh, opts.clone());
    let before = outlier_shots(&field.station_findings("2"));
    assert!(!before.iter().any(|(s, _)| *s == toward.0), "{before:?}");
    let u = field.add_splay(
        "1",
        DVec3::ZERO,
        SplayVector {
            shot: ShotRowId(6000),
            vector: DVec3::new(3.0, 0.0, 0.0),
        },
    );
    assert!(u.turtle_changed);
    let fresh = Field::new(field.hedgehogs().clone(), opts);
    let after = field.station_findings("2");
    assert_eq!(after, fresh.station_findings("2"));
    assert!(
        outlier_shots(&after).contains(&(toward.0, vec!["2".into(), "1".into()])),
        "{after:?}"
    );
}

/// A chamber with one reading through a water drop (a spike); then a
/// second long reading right beside it, and the wall there looks farther:
/// the first reading's expected length is worked out again from its new
/// neighbours, as a fresh field does.
#[test]
fn a_spike_is_judged_again_when_a_shot_lands_beside_it() {
    let mut one = chamber("1", DVec3::ZERO, 4.0, 300, 0);
    one.splays[10].vector *= 2.5;
    let beside = (one.splays[10].vector.normalize() + DVec3::new(0.0, 0.0, 0.01)).normalize();
    let mut hh = Hedgehogs::default();
    hh.stations.insert("1".into(), one);
    let opts = CheckOptions::default();
    let mut field = Field::new(hh, opts.clone());
    let before = outlier_shots(&field.station_findings("1"));
    assert_eq!(before, vec![(10, vec!["1".to_string()])]);
    let u = field.add_splay(
        "1",
        DVec3::ZERO,
        SplayVector {
            shot: ShotRowId(1000),
            vector: beside * 10.0,
        },
    );
    let fresh = Field::new(field.hedgehogs().clone(), opts);
    assert_eq!(u.findings, fresh.station_findings("1"));
    assert_ne!(outlier_shots(&u.findings), before, "{:?}", u.findings);
}

/// Two chambers 2.5 m apart that do not meet: the trip is split. Station 1
/// then shoots a lobe toward station 2, shot by shot, until the turtles
/// share volume: after every shot the pieces and the kinds of findings are
/// those of a fresh field, and at the end the trip is one piece.
#[test]
fn a_lobe_shot_toward_a_neighbour_joins_the_pieces_shot_by_shot() {
    use hedgehog::geometry::turtle::sphere_directions;
    let mut hh = Hedgehogs::default();
    hh.legs.insert("1".into(), ["2".to_string()].into());
    hh.legs.insert("2".into(), ["1".to_string()].into());
    hh.stations
        .insert("1".into(), chamber("1", DVec3::ZERO, 1.0, 200, 0));
    let at = DVec3::new(2.5, 0.0, 0.0);
    hh.stations
        .insert("2".into(), chamber("2", at, 1.0, 200, 1000));
    let opts = CheckOptions::default();
    let mut field = Field::new(hh, opts.clone());
    assert_eq!(field.components().len(), 2);
    let lobe: Vec<DVec3> = sphere_directions(2000)
        .into_iter()
        .filter(|d| d.x > 0.95)
        .collect();
    assert!(lobe.len() > 20);
    for (k, d) in lobe.iter().enumerate() {
        let s = SplayVector {
            shot: ShotRowId(5000 + k as i64),
            vector: *d * 2.2,
        };
        let u = field.add_splay("1", DVec3::ZERO, s);
        let fresh = Field::new(field.hedgehogs().clone(), opts.clone());
        assert_eq!(field.components(), fresh.components(), "shot {k}");
        // The kinds: a turtle grown shot by shot may be triangulated
        // otherwise than one built at once, and its figures differ in the
        // last bits.
        let findings = kinds(&u.findings);
        assert_eq!(findings, kinds(&fresh.station_findings("1")), "shot {k}");
    }
    assert_eq!(field.components().len(), 1);
}
