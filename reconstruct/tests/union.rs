//! The voxelised union of two overlapping star-shaped turtles (balls'
//! geodesic spheres), meshed: one closed outward surface of a sphere's
//! topology, enclosing the analytic volume of the two balls' union within
//! the turtles' and the voxels' error; apart, two surfaces.

mod support;

use glam::DVec3;
use reconstruct::{Flow, Progress, surface, voxelise};
use support::ball_turtle;

fn go(_: Progress) -> Flow {
    Flow::Continue
}

/// Two balls of radius `r`, centres `d` apart (`d < 2r`): their union.
fn union_volume(r: f64, d: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let lens = pi * (4.0 * r + d) * (2.0 * r - d).powi(2) / 12.0;
    2.0 * 4.0 / 3.0 * pi * r * r * r - lens
}

#[test]
fn two_overlapping_turtles_make_one_closed_solid_of_their_union_volume() {
    let (r, d) = (1.0, 1.2);
    let a = ball_turtle(DVec3::new(0.13, -0.07, 0.02), r, 3);
    let b = ball_turtle(DVec3::new(0.13 + d, -0.07, 0.02), r, 3);
    // The geodesic sphere's own volume, from its tetrahedra: how much the
    // turtle falls short of the ball.
    let poly: f64 = a
        .triangles
        .iter()
        .map(|t| {
            let [p, q, s] = t.map(|i| a.vertices[i as usize] - a.position);
            p.dot(q.cross(s)) / 6.0
        })
        .sum();
    let ball = 4.0 / 3.0 * std::f64::consts::PI;
    let short = 1.0 - poly / ball;
    assert!(short > 0.0 && short < 0.02, "{short}");
    for h in [0.05, 0.03] {
        let g = voxelise::union(&[a.clone(), b.clone()], h, 0, &mut go).unwrap();
        let m = surface::boundary(&g, h, 0, &mut go).unwrap();
        assert_eq!(m.check_closed(), Ok(()));
        let f = m.piece_figures();
        assert_eq!(f.len(), 1, "one solid");
        assert_eq!(f[0].0, 2, "a sphere's topology");
        let want = union_volume(r, d);
        // The turtles fall short by `short`; the voxel surface, halfway
        // between set and unset centres, is within about half a voxel of
        // the turtles' surface (area about 16 m²).
        let slack = want * short + 16.0 * h * 0.5;
        assert!(
            (f[0].1 - want).abs() < slack,
            "h {h}: {} vs {want} ± {slack}",
            f[0].1
        );
    }
}

#[test]
fn two_apart_turtles_make_two_solids() {
    let a = ball_turtle(DVec3::ZERO, 1.0, 2);
    let b = ball_turtle(DVec3::X * 2.5, 1.0, 2);
    let g = voxelise::union(&[a, b], 0.05, 0, &mut go).unwrap();
    let m = surface::boundary(&g, 0.05, 0, &mut go).unwrap();
    assert_eq!(m.check_closed(), Ok(()));
    let f = m.piece_figures();
    assert_eq!(f.len(), 2);
    assert!(f.iter().all(|p| p.0 == 2 && p.1 > 0.0));
}
