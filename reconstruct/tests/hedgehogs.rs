//! The reconstruction on synthetic hedgehogs whose true walls are known
//! (an ellipsoid, a bent tube), at 50 and 150 splays a station: the model
//! must be watertight with faces outward and free of self-intersections,
//! hold every station, pass within
//! 0.02 m of at least 95 % of the splay points, and come within 0.30 m of
//! at least 95 % of points sampled on the true wall (0.20 m for 85 %, a
//! median under 0.07 m: issue 28's figures).

mod support;

use glam::DVec3;
use reconstruct::{Flow, MeshQuery, Options, Progress, reconstruct};
use support::{Ellipsoid, Solid, Tube, quantile, share_within, survey};

fn check_cave(name: &str, solid: &dyn Solid, stations: &[DVec3], splays: usize, voxels: &[f64]) {
    let s = survey(solid, stations, splays, 1500, 7 + splays as u64);
    let options = Options {
        voxels: voxels.to_vec(),
        ..Options::default()
    };
    let mut stages = Vec::new();
    let model = reconstruct(&s.input, &options, &mut |p: Progress| {
        if let Progress::Finished { stage, .. } = p {
            stages.push(stage);
        }
        Flow::Continue
    })
    .unwrap();
    let m = &model.mesh;
    assert_eq!(m.check_closed(), Ok(()), "{name}: watertight");
    let pieces = m.piece_figures();
    assert_eq!(pieces.len(), 1, "{name}: one solid");
    assert!(pieces[0].1 > 0.0, "{name}: faces outward ({})", pieces[0].1);
    assert_eq!(model.passes.last().unwrap().crossings, 0, "{name}");
    let crossing = reconstruct::intersect::self_intersections(m, 10);
    assert!(crossing.is_empty(), "{name}: faces cross: {crossing:?}");
    let q = MeshQuery::new(m);
    for st in &s.stations {
        assert!(q.contains(*st), "{name}: station {st} inside");
    }
    let splay_d: Vec<f64> = s
        .input
        .splays
        .iter()
        .map(|sp| q.distance(sp.point))
        .collect();
    let wall_d: Vec<f64> = s.wall.iter().map(|p| q.distance(*p)).collect();
    let (near, w30, w20, med) = (
        share_within(&splay_d, 0.02),
        share_within(&wall_d, 0.30),
        share_within(&wall_d, 0.20),
        quantile(&wall_d, 0.5),
    );
    eprintln!(
        "{name} at {splays} splays: {} vertices, {} outliers, {} pinned; splays within 2 cm {:.1} %; wall within 30 cm {:.1} %, 20 cm {:.1} %, median {:.3} m",
        m.vertices.len(),
        model.outliers.len(),
        model.passes.last().unwrap().pinned,
        near * 100.0,
        w30 * 100.0,
        w20 * 100.0,
        med
    );
    assert!(near >= 0.95, "{name}: splays within 0.02 m: {near}");
    assert!(w30 >= 0.95, "{name}: wall within 0.30 m: {w30}");
    // Issue 28's stricter figures (the paper's laser-scan comparison gave
    // 92 %, 85 % and 74 mm).
    assert!(w20 >= 0.85, "{name}: wall within 0.20 m: {w20}");
    assert!(med < 0.07, "{name}: median distance of the wall: {med}");
    // Every pass reported its stages, the last one its solves.
    assert!(stages.len() > 3 * voxels.len(), "{stages:?}");
}

fn ellipsoid() -> (Ellipsoid, Vec<DVec3>) {
    (
        Ellipsoid(DVec3::new(4.0, 2.0, 1.5)),
        vec![
            DVec3::new(-2.2, 0.1, -0.1),
            DVec3::new(0.1, -0.2, 0.15),
            DVec3::new(2.3, 0.2, 0.0),
        ],
    )
}

fn tube() -> (Tube, Vec<DVec3>) {
    (
        Tube {
            path: vec![
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(5.0, 0.0, 0.0),
                DVec3::new(9.0, 3.0, 0.0),
                DVec3::new(12.0, 3.0, 1.0),
            ],
            radius: 1.2,
        },
        vec![
            DVec3::new(1.0, 0.1, 0.0),
            DVec3::new(3.5, -0.1, 0.1),
            DVec3::new(6.0, 0.8, 0.0),
            DVec3::new(8.2, 2.4, -0.1),
            DVec3::new(11.0, 3.0, 0.7),
        ],
    )
}

#[test]
fn an_ellipsoid_at_150_splays() {
    let (e, st) = ellipsoid();
    check_cave("ellipsoid", &e, &st, 150, &[0.1, 0.06]);
}

#[test]
fn an_ellipsoid_at_50_splays() {
    let (e, st) = ellipsoid();
    check_cave("ellipsoid", &e, &st, 50, &[0.1, 0.06]);
}

#[test]
fn a_bent_tube_at_150_splays() {
    let (t, st) = tube();
    check_cave("tube", &t, &st, 150, &[0.1, 0.06]);
}

#[test]
fn a_bent_tube_at_50_splays() {
    let (t, st) = tube();
    check_cave("tube", &t, &st, 50, &[0.1, 0.06]);
}
