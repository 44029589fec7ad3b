//! Constraint 2 on a dumbbell: two chambers joined by a narrow passage,
//! each station shooting one splay down the passage into the other
//! chamber. The turtles' needles along those splays are thin, and the
//! first biharmonic solve pulls them in across the sight lines; the
//! pins of Constraint 2 must put the sight lines back inside.

mod support;

use glam::DVec3;
use reconstruct::{
    Flow, Input, MeshQuery, Options, Progress, SplayPoint, StationTurtle, reconstruct,
};
use support::{Rng, Solid, Tube, cast, hull};

/// Two balls of radius 1.5 at x = 0 and x = 6 and a passage of radius
/// 0.2 between them.
struct Dumbbell;

impl Solid for Dumbbell {
    fn inside(&self, p: DVec3) -> bool {
        let passage = Tube {
            path: vec![DVec3::ZERO, DVec3::X * 6.0],
            radius: 0.2,
        };
        p.length() < 1.5 || (p - DVec3::X * 6.0).length() < 1.5 || passage.inside(p)
    }
}

fn input() -> (Input, Vec<(DVec3, DVec3)>) {
    let n = 30;
    let stations = [DVec3::new(0.02, 0.01, -0.01), DVec3::new(5.98, -0.01, 0.01)];
    let mut rng = Rng::new(99);
    let mut input = Input::default();
    let mut long = Vec::new();
    for (si, &s) in stations.iter().enumerate() {
        // Few splays: wide faces, so the needles are thin a long way.
        let mut dirs: Vec<DVec3> = (0..n).map(|_| rng.direction()).collect();
        // Down the passage, a little off its axis.
        let toward = if si == 0 { DVec3::X } else { -DVec3::X };
        dirs.push((toward + DVec3::new(0.0, 0.003, 0.002)).normalize());
        let points: Vec<DVec3> = dirs.iter().map(|&d| cast(&Dumbbell, s, d)).collect();
        long.push((s, *points.last().unwrap()));
        for &p in &points {
            input.splays.push(SplayPoint {
                station: si,
                point: p,
            });
        }
        input.stations.push(StationTurtle {
            position: s,
            triangles: hull(&dirs),
            vertices: points,
        });
    }
    (input, long)
}

/// The share of points along the long sight lines (stopping 0.1 m short
/// of their ends) that the model holds.
fn held_share(input: &Input, long: &[(DVec3, DVec3)], rounds: usize) -> (f64, usize) {
    let options = Options {
        voxels: vec![0.05],
        sight_line_rounds: rounds,
        ..Options::default()
    };
    let model = reconstruct(input, &options, &mut |_: Progress| Flow::Continue).unwrap();
    assert_eq!(model.mesh.check_closed(), Ok(()));
    let q = MeshQuery::new(&model.mesh);
    let (mut inside, mut all) = (0, 0);
    for &(s, c) in long {
        let len = s.distance(c);
        let n = ((len - 0.1) / 0.02) as usize;
        for k in 0..n {
            all += 1;
            inside += q.contains(s + (c - s) * (k as f64 * 0.02 / len)) as usize;
        }
    }
    (inside as f64 / all as f64, model.passes[0].pinned)
}

#[test]
fn pins_put_the_sight_lines_down_the_passage_back_inside() {
    let (input, long) = input();
    // The long splays reach the far chambers' walls.
    assert!(long.iter().all(|(s, c)| s.distance(*c) > 7.0));
    let (without, none) = held_share(&input, &long, 0);
    let (with, pinned) = held_share(&input, &long, 2);
    eprintln!("inside without Constraint 2: {without:.3}, with: {with:.3} ({pinned} pinned)");
    assert_eq!(none, 0);
    assert!(
        without < 0.95,
        "the first solve should cut the sight lines: {without}"
    );
    assert!(pinned > 0);
    assert!(with > without && with >= 0.98, "{with} vs {without}");
}
