//! Bad input and stopping: each is a typed error naming where, raised
//! before the long work where the input already tells.

mod support;

use glam::DVec3;
use reconstruct::{
    Flow, Input, Options, Progress, ReconstructError, SplayPoint, Stage, StationTurtle, check,
    reconstruct,
};
use support::ball_turtle;

fn ball_input() -> Input {
    let t = ball_turtle(DVec3::ZERO, 1.0, 2);
    let splays = t
        .vertices
        .iter()
        .map(|&p| SplayPoint {
            station: 0,
            point: p,
        })
        .collect();
    Input {
        stations: vec![t],
        splays,
    }
}

fn go(_: Progress) -> Flow {
    Flow::Continue
}

#[test]
fn no_station_with_a_face_is_refused() {
    let input = Input {
        stations: vec![StationTurtle {
            position: DVec3::ZERO,
            vertices: vec![DVec3::X],
            triangles: vec![],
        }],
        splays: vec![],
    };
    assert_eq!(
        reconstruct(&input, &Options::default(), &mut go).unwrap_err(),
        ReconstructError::NoStation
    );
    assert_eq!(
        reconstruct(&Input::default(), &Options::default(), &mut go).unwrap_err(),
        ReconstructError::NoStation
    );
}

#[test]
fn bad_stations_splays_and_voxels_are_named() {
    let mut input = ball_input();
    input.stations[0].triangles[3] = [0, 1, 9999];
    assert!(matches!(
        check(&input, &Options::default()),
        Err(ReconstructError::BadStation { station: 0, ref what }) if what.contains("triangle 3")
    ));
    let mut input = ball_input();
    input.stations[0].position = DVec3::new(f64::NAN, 0.0, 0.0);
    assert!(matches!(
        check(&input, &Options::default()),
        Err(ReconstructError::BadStation { station: 0, .. })
    ));
    let mut input = ball_input();
    input.splays[5].station = 3;
    assert!(matches!(
        check(&input, &Options::default()),
        Err(ReconstructError::BadSplay { splay: 5, .. })
    ));
    for voxels in [vec![], vec![0.04, 0.0], vec![f64::INFINITY], vec![-0.03]] {
        let options = Options {
            voxels: voxels.clone(),
            ..Options::default()
        };
        assert!(
            matches!(
                check(&ball_input(), &options),
                Err(ReconstructError::BadVoxel { .. })
            ),
            "{voxels:?}"
        );
    }
}

#[test]
fn a_voxel_too_small_for_the_memory_limit_is_refused_before_any_stage() {
    let options = Options {
        voxels: vec![0.05, 0.0005],
        memory_limit: 1 << 30,
        ..Options::default()
    };
    let mut started = 0;
    let err = reconstruct(&ball_input(), &options, &mut |p: Progress| {
        started += matches!(p, Progress::Started(_)) as u32;
        Flow::Continue
    })
    .unwrap_err();
    assert!(
        matches!(err, ReconstructError::TooBig { voxel, limit_mib: 1024, .. } if voxel == 0.0005),
        "{err:?}"
    );
    assert_eq!(started, 0, "nothing started");
}

#[test]
fn stopping_at_any_stage_returns_that_stage() {
    let options = Options {
        voxels: vec![0.1, 0.08],
        ..Options::default()
    };
    // Every stage the whole run starts, in order.
    let mut all = Vec::new();
    reconstruct(&ball_input(), &options, &mut |p: Progress| {
        if let Progress::Started(s) = p {
            all.push(s);
        }
        Flow::Continue
    })
    .unwrap();
    assert_eq!(all[0], Stage::Voxelise { pass: 0 });
    assert!(
        all.contains(&Stage::Deform { pass: 1, round: 0 }),
        "{all:?}"
    );
    for &stop in &all {
        let err = reconstruct(&ball_input(), &options, &mut |p: Progress| match p {
            Progress::Started(s) if s == stop => Flow::Stop,
            _ => Flow::Continue,
        })
        .unwrap_err();
        assert_eq!(err, ReconstructError::Cancelled { stage: stop });
    }
}
