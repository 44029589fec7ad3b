//! The synthetic cave: determinism, ground truth, survey conventions, the
//! Bad-quality defects, outliers and the Bányász-sized preset.

use std::collections::HashSet;
use std::time::Instant;

use distox_sim::scenario::ScenarioShot;
use distox_sim::synthetic::{
    CaveSpec, MAX_RANGE_M, Noise, Quality, SpecError, SyntheticCave, shot_direction,
};

fn cave(spec: CaveSpec) -> SyntheticCave {
    match spec.generate() {
        Ok(c) => c,
        Err(e) => panic!("generate failed: {e}"),
    }
}

fn pos(cave: &SyntheticCave, name: &str) -> [f64; 3] {
    match cave.station(name) {
        Some(s) => s.position,
        None => panic!("no station {name}"),
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    dot.clamp(-1.0, 1.0).acos().to_degrees()
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let l = dist(v, [0.0; 3]);
    [v[0] / l, v[1] / l, v[2] / l]
}

fn dir_of(shot: &ScenarioShot) -> [f64; 3] {
    shot_direction(shot.azimuth_deg, shot.inclination_deg)
}

fn splays<'a>(
    cave: &'a SyntheticCave,
    station: &'a str,
) -> impl Iterator<Item = (usize, &'a ScenarioShot)> {
    cave.shots
        .iter()
        .enumerate()
        .filter(move |(_, s)| s.to.is_none() && s.from == station)
}

fn seeds() -> [u64; 4] {
    [1, 2, 77, 0xDEAD_BEEF]
}

#[test]
fn same_seed_same_cave_other_seed_other_cave() {
    let spec = CaveSpec::default();
    let a = cave(spec.clone());
    let b = cave(spec.clone());
    assert_eq!(a.shots, b.shots);
    assert_eq!(a.stations, b.stations);
    assert_eq!(a.outliers, b.outliers);
    assert_eq!(a, b);
    let c = cave(CaveSpec { seed: 2, ..spec });
    assert_ne!(a.shots, c.shots);
    assert_ne!(a.stations, c.stations);
}

#[test]
fn quality_does_not_change_the_cave() {
    let good = cave(CaveSpec::default());
    let bad = cave(CaveSpec {
        quality: Quality::Bad,
        ..CaveSpec::default()
    });
    assert_eq!(good.stations, bad.stations);
    assert_eq!(good.legs, bad.legs);
    assert_ne!(good.shots, bad.shots);
}

#[test]
fn bad_specs_are_refused() {
    let bad = [
        CaveSpec {
            stations: 2,
            ..CaveSpec::default()
        },
        CaveSpec {
            outlier_rate: 1.5,
            ..CaveSpec::default()
        },
        CaveSpec {
            outlier_rate: f64::NAN,
            ..CaveSpec::default()
        },
        CaveSpec {
            noise: Noise {
                azimuth_deg: -1.0,
                ..Noise::default()
            },
            ..CaveSpec::default()
        },
        CaveSpec {
            mean_leg_m: 12.0,
            ..CaveSpec::default()
        },
    ];
    for spec in bad {
        assert!(spec.generate().is_err(), "{spec:?} accepted");
    }
    assert!(matches!(
        CaveSpec {
            stations: 1,
            ..CaveSpec::default()
        }
        .generate(),
        Err(SpecError::Stations { main: 1, side: 2 })
    ));
}

#[test]
fn names_and_legs_follow_the_plan() {
    let c = cave(CaveSpec::default());
    let names: Vec<&str> = c.stations.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(
        names,
        ["A0", "A1", "A2", "A3", "A4", "A5", "A6", "A7", "B1", "B2"]
    );
    let legs: Vec<(&str, &str)> = c
        .legs
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    assert_eq!(
        legs,
        [
            ("A0", "A1"),
            ("A1", "A2"),
            ("A2", "A3"),
            ("A3", "A4"),
            ("A3", "B1"),
            ("A4", "A5"),
            ("A5", "A6"),
            ("A6", "A7"),
            ("B1", "B2"),
        ]
    );
    assert_eq!(c.chambers.len(), 1);
    assert_eq!(c.pillars.len(), 1);
    assert!(
        c.passage_length_m > 40.0 && c.passage_length_m < 80.0,
        "{}",
        c.passage_length_m
    );
}

#[test]
fn shot_order_is_legs_as_triples_then_splays() {
    for seed in seeds() {
        let c = cave(CaveSpec {
            seed,
            ..CaveSpec::default()
        });
        let mut i = 0;
        let mut dead_ends = 0;
        for st in &c.stations {
            let mut outgoing: Vec<&String> = c
                .legs
                .iter()
                .filter(|(f, _)| *f == st.name)
                .map(|(_, t)| t)
                .collect();
            if outgoing.is_empty() {
                // A dead end: a backsight to the station it was reached from.
                let back = c.legs.iter().find(|(_, t)| *t == st.name).map(|(f, _)| f);
                outgoing.extend(back);
                dead_ends += 1;
            }
            for to in &outgoing {
                let triple = &c.shots[i..i + 3];
                for s in triple {
                    assert_eq!(s.from, st.name);
                    assert_eq!(s.to.as_deref(), Some(to.as_str()));
                }
                for a in triple {
                    for b in triple {
                        assert!((a.distance_m - b.distance_m).abs() <= 0.05, "{a:?} {b:?}");
                        let ang = angle_deg(dir_of(a), dir_of(b));
                        assert!(ang <= 1.7, "{ang}° between {a:?} and {b:?}");
                    }
                }
                // The triple measures the true leg (shared error within 3σ).
                let true_d = dist(pos(&c, &st.name), pos(&c, to));
                assert!((triple[0].distance_m - true_d).abs() < 0.03);
                i += 3;
            }
            let n = c.shots[i..]
                .iter()
                .take_while(|s| s.from == st.name && s.to.is_none())
                .count();
            assert_eq!(n, c.spec.splays_per_station, "{}", st.name);
            i += n;
        }
        assert_eq!(i, c.shots.len());
        assert_eq!(
            c.shots.iter().filter(|s| s.to.is_some()).count(),
            3 * (c.legs.len() + dead_ends)
        );
    }
}

#[test]
fn readings_are_in_range() {
    for quality in [Quality::Good, Quality::Bad] {
        let c = cave(CaveSpec {
            quality,
            outlier_rate: 0.1,
            ..CaveSpec::default()
        });
        for s in &c.shots {
            assert!(s.distance_m > 0.0 && s.distance_m < MAX_RANGE_M, "{s:?}");
            assert!((0.0..360.0).contains(&s.azimuth_deg), "{s:?}");
            assert!((-90.0..=90.0).contains(&s.inclination_deg), "{s:?}");
            assert!((0.0..360.0).contains(&s.roll_deg), "{s:?}");
            assert!(!s.backsight);
        }
    }
}

#[test]
fn stations_are_inside_and_legs_are_3_to_8_m() {
    for seed in seeds() {
        let c = cave(CaveSpec {
            seed,
            ..CaveSpec::default()
        });
        for st in &c.stations {
            let w = c.wall_distance(st.position);
            assert!(
                w < -0.5,
                "{} at {:?}: wall distance {w}",
                st.name,
                st.position
            );
        }
        for (a, b) in &c.legs {
            let d = dist(pos(&c, a), pos(&c, b));
            assert!((3.0..=8.0).contains(&d), "{a}-{b}: {d} m");
        }
    }
}

#[test]
fn good_legs_run_through_open_passage() {
    for seed in seeds() {
        let c = cave(CaveSpec {
            seed,
            stations: 40,
            splays_per_station: 10,
            ..CaveSpec::default()
        });
        for (a, b) in &c.legs {
            let (pa, pb) = (pos(&c, a), pos(&c, b));
            for i in 0..=200 {
                let f = i as f64 / 200.0;
                let p = [0, 1, 2].map(|k| pa[k] + (pb[k] - pa[k]) * f);
                let w = c.wall_distance(p);
                assert!(
                    w < 0.0,
                    "seed {seed} leg {a}-{b} leaves the cave at {f}: {w}"
                );
            }
        }
    }
}

#[test]
fn noiseless_splays_end_on_the_wall_and_see_it_first() {
    for seed in seeds() {
        let c = cave(CaveSpec {
            seed,
            noise: Noise::NONE,
            outlier_rate: 0.05,
            ..CaveSpec::default()
        });
        let outliers: HashSet<usize> = c.outliers.iter().copied().collect();
        assert!(!outliers.is_empty());
        for (i, s) in c.shots.iter().enumerate() {
            if s.to.is_some() {
                continue;
            }
            let Some(end) = c.shot_endpoint(s) else {
                panic!("no endpoint for {s:?}");
            };
            let from = pos(&c, &s.from);
            if outliers.contains(&i) {
                // Off the true reading: a water drop or the surveyor.
                let hit = c.ray_hit(from, dir_of(s));
                assert!(
                    hit.is_some_and(|h| (s.distance_m - h).abs() > 0.2 * h),
                    "outlier {i} {s:?} reads the wall at {hit:?}"
                );
                continue;
            }
            let w = c.wall_distance(end);
            assert!(w.abs() < 1e-3, "splay {i} {s:?} ends {w} m off the wall");
            // Nothing in between: the path to the hit is open.
            for k in 1..50 {
                let f = k as f64 / 50.0 * (1.0 - 2e-3 / s.distance_m.max(1e-3));
                let p = [0, 1, 2].map(|j| from[j] + (end[j] - from[j]) * f);
                assert!(c.wall_distance(p) < 0.0, "splay {i} passes through rock");
            }
        }
    }
}

#[test]
fn noisy_splays_end_near_the_wall() {
    let c = cave(CaveSpec::default());
    let outliers: HashSet<usize> = c.outliers.iter().copied().collect();
    let n = Noise::default();
    // 3σ in each angle, 3σ in distance, and a slack for the wall's slope.
    let angle = (3.0 * (n.azimuth_deg + n.inclination_deg)).to_radians();
    for (i, s) in c.shots.iter().enumerate() {
        if s.to.is_some() || outliers.contains(&i) {
            continue;
        }
        let Some(end) = c.shot_endpoint(s) else {
            panic!("no endpoint for {s:?}");
        };
        let tol = 1.2 * (s.distance_m * angle + 3.0 * n.distance_m) + 1e-3;
        let w = c.wall_distance(end);
        assert!(
            w.abs() <= tol,
            "splay {i} {s:?}: {w} m off the wall, tolerance {tol}"
        );
    }
}

#[test]
fn ray_hit_agrees_with_a_fine_march() {
    let c = cave(CaveSpec {
        splays_per_station: 0,
        ..CaveSpec::default()
    });
    let mut checked = 0;
    for st in &c.stations {
        for k in 0..60 {
            // A fixed spread of directions.
            let az = (k as f64 * 137.507_764) % 360.0;
            let inc = -80.0 + 160.0 * (k as f64 + 0.5) / 60.0;
            let d = shot_direction(az, inc);
            let Some(hit) = c.ray_hit(st.position, d) else {
                panic!("no hit from {} toward {az}/{inc}", st.name);
            };
            // March in 5 mm steps: the first rock sample is at the hit.
            let mut t = 0.0;
            while t < MAX_RANGE_M {
                let p = [0, 1, 2].map(|j| st.position[j] + d[j] * t);
                if c.wall_distance(p) >= 0.0 {
                    break;
                }
                t += 0.005;
            }
            assert!(
                t >= hit - 1e-6 && t <= hit + 0.005 + 1e-6,
                "{}: march {t} vs hit {hit}",
                st.name
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 60 * c.stations.len());
    // Degenerate inputs.
    let o = pos(&c, "A0");
    assert_eq!(c.ray_hit(o, [0.0, 0.0, 0.0]), None);
    assert_eq!(c.ray_hit(o, [f64::NAN, 0.0, 1.0]), None);
    assert_eq!(c.ray_hit([1e6, 1e6, 1e6], [0.0, 0.0, 1.0]), None);
}

#[test]
fn wall_distance_is_the_euclidean_distance_near_the_wall() {
    let c = cave(CaveSpec {
        splays_per_station: 0,
        ..CaveSpec::default()
    });
    // From a point in open cave the nearest wall point is in sight, so the
    // shortest ray over many directions is the Euclidean distance.
    let dirs: Vec<[f64; 3]> = (0..800)
        .map(|k| {
            let z = 1.0 - (2.0 * k as f64 + 1.0) / 800.0;
            let r = (1.0 - z * z).sqrt();
            let phi = k as f64 * 2.399_963_229_728_653;
            [r * phi.cos(), r * phi.sin(), z]
        })
        .collect();
    let mut checked = 0;
    for (k, st) in c.stations.iter().enumerate() {
        for k in [k, k + 5] {
            let d = shot_direction(k as f64 * 97.0 % 360.0, -60.0 + 11.0 * (k % 11) as f64);
            let Some(hit) = c.ray_hit(st.position, d) else {
                panic!("no hit");
            };
            for back in [0.02, 0.1, 0.3] {
                if hit <= back + 0.5 {
                    continue;
                }
                let p = [0, 1, 2].map(|j| st.position[j] + d[j] * (hit - back));
                let truth = dirs
                    .iter()
                    .filter_map(|u| c.ray_hit(p, *u))
                    .fold(f64::INFINITY, f64::min);
                let w = c.wall_distance(p);
                assert!(w < 0.0, "{p:?} inside but wall distance {w}");
                assert!(
                    (-w - truth).abs() <= 0.03 * truth + 1e-3,
                    "{p:?}: wall distance {w}, true distance {truth}"
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 40, "{checked}");
    // Continuous across the wall, positive in rock, far outside is far.
    let a0 = pos(&c, "A0");
    let d = shot_direction(33.0, 10.0);
    let Some(hit) = c.ray_hit(a0, d) else {
        panic!("no hit");
    };
    let at = |t: f64| c.wall_distance([0, 1, 2].map(|j| a0[j] + d[j] * t));
    assert!(at(hit).abs() < 1e-6);
    assert!(at(hit - 0.01) < 0.0 && at(hit + 0.01) > 0.0);
    assert!(c.wall_distance([1e4, 1e4, 1e4]) > 1e3);
}

#[test]
fn the_pillar_is_solid_and_surrounded_by_open_space() {
    for seed in seeds() {
        let c = cave(CaveSpec {
            seed,
            ..CaveSpec::default()
        });
        assert_eq!(c.pillars.len(), 1, "seed {seed}");
        let p = &c.pillars[0];
        assert!(c.wall_distance(p.centre) > 0.0, "pillar centre is not rock");
        // Open space around it on most sides at mid-height.
        let open = (0..36)
            .filter(|k| {
                let a = (*k as f64 * 10.0).to_radians();
                let r = p.radius_m + 0.3;
                c.wall_distance([
                    p.centre[0] + r * a.cos(),
                    p.centre[1] + r * a.sin(),
                    p.centre[2],
                ]) < 0.0
            })
            .count();
        assert!(
            open >= 30,
            "seed {seed}: only {open}/36 around the pillar open"
        );
        // Rays hit it: some splay ends on its surface.
        let on_pillar = c
            .shots
            .iter()
            .filter_map(|s| c.shot_endpoint(s))
            .filter(|e| {
                let r = ((e[0] - p.centre[0]).powi(2) + (e[1] - p.centre[1]).powi(2)).sqrt();
                (r - p.radius_m).abs() < 0.1 && (e[2] - p.centre[2]).abs() < p.half_height_m
            })
            .count();
        assert!(
            on_pillar >= 3,
            "seed {seed}: {on_pillar} splays on the pillar"
        );
        // The chamber is roomier than the passage: floor and ceiling are
        // at least its vertical semi-axis away.
        let ch = &c.chambers[0];
        assert!(c.wall_distance(ch.centre) < -1.0);
        for up in [1.0, -1.0] {
            let h = c.ray_hit(ch.centre, [0.0, 0.0, up]);
            assert!(
                h.is_some_and(|h| h >= ch.semi_axes_m[2] - 1e-3),
                "{h:?} vs {:?}",
                ch.semi_axes_m
            );
        }
        assert!(ch.semi_axes_m[2] >= 3.5);
    }
}

#[test]
fn the_side_passage_branches_off_a3() {
    let c = cave(CaveSpec::default());
    let a3 = pos(&c, "A3");
    let b2 = pos(&c, "B2");
    let a4 = pos(&c, "A4");
    assert!(dist(b2, a4) > 4.0, "B2 is not away from the main line");
    assert!(c.legs.contains(&("A3".to_string(), "B1".to_string())));
    assert!(dist(a3, pos(&c, "B1")) >= 3.0);
}

#[test]
fn good_turtles_reach_every_neighbour() {
    for seed in seeds() {
        let c = cave(CaveSpec {
            seed,
            ..CaveSpec::default()
        });
        let outliers: HashSet<usize> = c.outliers.iter().copied().collect();
        for (a, b) in &c.legs {
            for (from, to) in [(a, b), (b, a)] {
                let (pf, pt) = (pos(&c, from), pos(&c, to));
                let d = dist(pf, pt);
                let aim = [0, 1, 2].map(|j| (pt[j] - pf[j]) / d);
                let reaches = splays(&c, from).any(|(i, s)| {
                    !outliers.contains(&i) && s.distance_m > d && angle_deg(dir_of(s), aim) < 6.0
                });
                assert!(
                    reaches,
                    "seed {seed}: no splay from {from} reaches past {to}"
                );
            }
        }
        // Good covers the sphere: every station has splays up, down and
        // toward all four horizontal quarters.
        for st in &c.stations {
            let dirs: Vec<[f64; 3]> = splays(&c, &st.name).map(|(_, s)| dir_of(s)).collect();
            for probe in [
                [0.0, 0.0, 1.0],
                [0.0, 0.0, -1.0],
                [1.0, 0.0, 0.0],
                [-1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, -1.0, 0.0],
            ] {
                let nearest = dirs
                    .iter()
                    .map(|d| angle_deg(*d, probe))
                    .fold(180.0, f64::min);
                assert!(
                    nearest < 20.0,
                    "{}: nearest splay {nearest}° from {probe:?}",
                    st.name
                );
            }
        }
    }
}

#[test]
fn bad_short_station_never_reaches_its_neighbours() {
    for seed in seeds() {
        let c = cave(CaveSpec {
            seed,
            quality: Quality::Bad,
            ..CaveSpec::default()
        });
        let Some(short) = c.short_station.clone() else {
            panic!("no short station");
        };
        assert_eq!(short, "A4");
        let next = c
            .legs
            .iter()
            .filter(|(f, _)| *f == short)
            .map(|(_, t)| dist(pos(&c, &short), pos(&c, t)))
            .fold(f64::INFINITY, f64::min);
        assert!(next.is_finite());
        let (n, longest) =
            splays(&c, &short).fold((0, 0.0f64), |(n, m), (_, s)| (n + 1, m.max(s.distance_m)));
        assert_eq!(n, c.spec.splays_per_station, "{short}");
        assert!(
            longest < next,
            "seed {seed}: {short} splay {longest} m reaches {next} m"
        );
    }
}

#[test]
fn bad_neighbours_of_the_crawl_turn_their_backs_on_it() {
    for seed in seeds() {
        let c = cave(CaveSpec {
            seed,
            quality: Quality::Bad,
            ..CaveSpec::default()
        });
        let short = c.short_station.clone().unwrap();
        assert_eq!(
            c.turned_away_stations,
            vec!["A3".to_string(), "A5".to_string()]
        );
        for st in &c.turned_away_stations {
            let p = pos(&c, st);
            let q = pos(&c, &short);
            let toward = [q[0] - p[0], q[1] - p[1], q[2] - p[2]];
            let n = splays(&c, st).count();
            assert_eq!(n, c.spec.splays_per_station, "{st}");
            let toward = unit(toward);
            for (i, s) in splays(&c, st) {
                // Noise (1.5° azimuth) may tip a shot a hair over the line.
                assert!(
                    angle_deg(dir_of(s), toward) > 85.0,
                    "seed {seed}: {st} shot {i} points into the crawl"
                );
            }
        }
        // The good survey of the same cave does shoot into the crawl.
        let g = cave(CaveSpec {
            seed,
            ..CaveSpec::default()
        });
        let p = pos(&g, "A3");
        let q = pos(&g, "A4");
        let toward = unit([q[0] - p[0], q[1] - p[1], q[2] - p[2]]);
        assert!(splays(&g, "A3").any(|(_, s)| angle_deg(dir_of(s), toward) < 30.0));
        assert!(g.turned_away_stations.is_empty());
    }
}

#[test]
fn bad_station_leaves_the_upper_hemisphere_unsampled() {
    for seed in seeds() {
        let c = cave(CaveSpec {
            seed,
            quality: Quality::Bad,
            ..CaveSpec::default()
        });
        let Some(st) = c.unsampled_up_station.clone() else {
            panic!("no unsampled station");
        };
        assert_eq!(st, "A6");
        assert_ne!(Some(&st), c.short_station.as_ref());
        let incs: Vec<f64> = splays(&c, &st).map(|(_, s)| s.inclination_deg).collect();
        assert_eq!(incs.len(), c.spec.splays_per_station);
        assert!(incs.iter().all(|i| *i < 0.0), "{st} has a splay upward");
        // ... but the lower one is covered.
        assert!(incs.iter().any(|i| *i < -80.0));
        // Other stations do shoot upward.
        assert!(splays(&c, "A2").any(|(_, s)| s.inclination_deg > 45.0));
    }
}

#[test]
fn outliers_match_the_rate_and_are_off_the_wall() {
    let c = cave(CaveSpec {
        stations: 20,
        splays_per_station: 300,
        outlier_rate: 0.05,
        ..CaveSpec::default()
    });
    let splay_count = c.shots.iter().filter(|s| s.to.is_none()).count();
    let expected = 0.05 * splay_count as f64;
    let got = c.outliers.len() as f64;
    assert!(
        (got - expected).abs() < 0.25 * expected,
        "{got} outliers, expected about {expected}"
    );
    let mut long = 0;
    let mut short = 0;
    for &i in &c.outliers {
        let s = &c.shots[i];
        assert!(s.to.is_none(), "a leg marked outlier");
        let end = match c.shot_endpoint(s) {
            Some(e) => e,
            None => panic!("no endpoint"),
        };
        // Short ones (surveyor, rope) end in open passage; long ones (a
        // water drop) overshoot the wall, into rock or the open space
        // beyond.
        if s.distance_m < 0.62 {
            short += 1;
            assert!(c.wall_distance(end) < -0.1, "{s:?}");
        } else {
            long += 1;
            let from = pos(&c, &s.from);
            let hit = c.ray_hit(from, dir_of(s));
            assert!(
                hit.is_some_and(|h| s.distance_m > 1.3 * h),
                "{s:?}, wall at {hit:?}"
            );
        }
    }
    assert!(long > 50 && short > 50, "{long} long, {short} short");
    let none = cave(CaveSpec {
        outlier_rate: 0.0,
        ..CaveSpec::default()
    });
    assert!(none.outliers.is_empty());
}

#[test]
fn banyasz_preset_has_the_papers_size() {
    let t = Instant::now();
    let c = cave(CaveSpec::banyasz());
    let elapsed = t.elapsed();
    eprintln!(
        "banyasz: {} shots, {} stations, {:.0} m passage, {} outliers, generated in {:.2?}",
        c.shots.len(),
        c.stations.len(),
        c.passage_length_m,
        c.outliers.len(),
        elapsed
    );
    assert_eq!(c.stations.len(), 197);
    let splay_count = c.shots.iter().filter(|s| s.to.is_none()).count();
    assert!(
        (splay_count as f64 - 61_000.0).abs() < 6_100.0,
        "{splay_count} splays"
    );
    assert!(
        (c.shots.len() as f64 - 61_000.0).abs() < 6_100.0,
        "{} shots",
        c.shots.len()
    );
    assert!(
        (c.passage_length_m - 810.0).abs() < 81.0,
        "{} m",
        c.passage_length_m
    );
    assert_eq!(c.legs.len(), 196);
    assert!(c.chambers.len() >= 3);
    assert!(!c.pillars.is_empty());
    let expected = 0.01 * splay_count as f64;
    assert!((c.outliers.len() as f64 - expected).abs() < 0.25 * expected);
    for s in &c.shots {
        assert!(s.distance_m > 0.0 && s.distance_m < MAX_RANGE_M);
    }
    for (a, b) in &c.legs {
        let d = dist(pos(&c, a), pos(&c, b));
        assert!((3.0..=8.0).contains(&d), "{a}-{b}: {d} m");
    }
}

/// The layout guarantees over many seeds and sizes (40 seeds here; the
/// generator was also swept over 300 seeds in release while it was written).
#[test]
fn many_seeds_keep_the_guarantees() {
    let (mut chambers, mut pillars) = (0, 0);
    for seed in 0..40u64 {
        for quality in [Quality::Good, Quality::Bad] {
            let stations = 3 + (seed % 30) as usize;
            let c = cave(CaveSpec {
                seed,
                stations,
                side_stations: (seed % 3) as usize,
                splays_per_station: 60,
                quality,
                ..CaveSpec::default()
            });
            for st in &c.stations {
                assert!(
                    c.wall_distance(st.position) < -0.5,
                    "seed {seed}: {} not inside",
                    st.name
                );
            }
            for (a, b) in &c.legs {
                let (pa, pb) = (pos(&c, a), pos(&c, b));
                let d = dist(pa, pb);
                assert!((3.0..=8.0).contains(&d), "seed {seed} {a}-{b}: {d} m");
                for i in 0..=100 {
                    let f = i as f64 / 100.0;
                    let p = [0, 1, 2].map(|k| pa[k] + (pb[k] - pa[k]) * f);
                    assert!(c.wall_distance(p) < 0.0, "seed {seed}: leg {a}-{b} blocked");
                }
            }
            if stations >= 8 {
                assert!(
                    !c.chambers.is_empty(),
                    "seed {seed} ({stations} stations): no chamber"
                );
            }
            chambers += c.chambers.len();
            pillars += c.pillars.len();
            for s in &c.shots {
                assert!(s.distance_m > 0.0 && s.distance_m < MAX_RANGE_M);
            }
            if let Some(short) = &c.short_station {
                let next = c
                    .legs
                    .iter()
                    .filter(|(f, _)| f == short)
                    .map(|(_, t)| dist(pos(&c, short), pos(&c, t)))
                    .fold(f64::INFINITY, f64::min);
                let (n, longest) = splays(&c, short)
                    .fold((0, 0.0f64), |(n, m), (_, s)| (n + 1, m.max(s.distance_m)));
                assert!(longest < next, "seed {seed}: short station reaches");
                assert_eq!(n, 60, "seed {seed}: short station has {n} splays");
            }
            if let Some(up) = &c.unsampled_up_station {
                assert!(splays(&c, up).all(|(_, s)| s.inclination_deg < 0.0));
            }
            if quality == Quality::Good {
                let outliers: HashSet<usize> = c.outliers.iter().copied().collect();
                for (a, b) in &c.legs {
                    for (from, to) in [(a, b), (b, a)] {
                        let (pf, pt) = (pos(&c, from), pos(&c, to));
                        let d = dist(pf, pt);
                        let aim = [0, 1, 2].map(|j| (pt[j] - pf[j]) / d);
                        assert!(
                            splays(&c, from).any(|(i, s)| !outliers.contains(&i)
                                && s.distance_m > d
                                && angle_deg(dir_of(s), aim) < 6.0),
                            "seed {seed}: {from} does not reach {to}"
                        );
                    }
                }
            }
        }
    }
    eprintln!("{pillars} pillars in {chambers} chambers");
    assert!(
        pillars * 10 >= chambers * 9,
        "{pillars} pillars in {chambers} chambers"
    );
}
