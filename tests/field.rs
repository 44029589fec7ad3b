//! The field model followed shot by shot, and its visibility (extended
//! hedgehogs) scored against the simulator's cave walls.

use distox_sim::synthetic::{CaveSpec, Noise, SyntheticCave};
use glam::DVec3;
use hedgehog::geometry::checks::{CheckOptions, FindingKind, check};
use hedgehog::geometry::field::Field;
use hedgehog::geometry::hedgehog::{Hedgehog, Hedgehogs, SplayVector};
use hedgehog::store::ShotRowId;

fn hedgehogs(cave: &SyntheticCave) -> Hedgehogs {
    Hedgehogs::from_synthetic(cave)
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
    assert_eq!(
        kinds(&field.report().findings),
        kinds(&batch.report().findings)
    );
    assert_eq!(field.components(), batch.components());
    assert_eq!(check(&full, &opts).findings, batch.report().findings);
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
        ext.extensions.iter().any(|e| e.station == "A3"),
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
