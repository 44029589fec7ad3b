//! What the reconstruction benchmarks share: the input as `hedgehog
//! reconstruct` builds it, the two methods' options, and one run with its
//! figures printed (`benches/reconstruct.rs`, `benches/reconstruct_banyasz.rs`).
#![allow(dead_code)]

use std::collections::BTreeSet;
use std::time::Instant;

use distox_sim::synthetic::CaveSpec;
use glam::DVec3;
use hedgehog::geometry::checks::{CheckOptions, FindingKind, PieceChecks};
use hedgehog::geometry::hedgehog::Hedgehogs;
use hedgehog::geometry::reconstruction::reconstruction_input;
use hedgehog::ids::ShotRowId;
use hedgehog::import::SurveyFormat;
use hedgehog::store::Store;
use reconstruct::{Flow, Input, MeshQuery, Options, Progress};

use super::synthetic_support;

/// The input `hedgehog reconstruct` builds from hedgehogs.
pub fn input_of(hh: &Hedgehogs) -> Input {
    let opts = CheckOptions::default();
    let checks = PieceChecks::new(hh, &opts);
    let outliers: BTreeSet<ShotRowId> = checks
        .report()
        .findings
        .iter()
        .filter(|f| f.kind == FindingKind::Outlier)
        .filter_map(|f| f.shot.map(ShotRowId))
        .collect();
    let (_, field) = checks.fields().next().expect("one piece");
    let scope: BTreeSet<String> = hh.stations.keys().cloned().collect();
    reconstruction_input(field, &scope, &outliers, opts.min_splays).input
}

pub fn ferenc() -> Input {
    let dir = std::env::temp_dir().join(format!("hedgehog-bench-rec-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut store = Store::open(&dir.join("log.sqlite")).unwrap();
    let main =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("testdata/pmls-ferenc/main.csv");
    hedgehog::import::import(&mut store, SurveyFormat::Pmls, &main, None).unwrap();
    let trip = store.trip_by_name("ferenc").unwrap().unwrap();
    let snap = hedgehog::cave::snapshot(&mut store, Some(trip.id)).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    input_of(&Hedgehogs::from_snapshot(&snap))
}

/// Directions from a small deterministic generator.
pub fn directions(n: usize, seed: u64) -> Vec<DVec3> {
    let mut s = seed;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let z = 2.0 * next() - 1.0;
            let a = std::f64::consts::TAU * next();
            let r = (1.0 - z * z).sqrt();
            DVec3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// The Bányász-scale cave's input and points on its true wall.
pub fn banyasz() -> (Input, Vec<DVec3>) {
    let cave = CaveSpec::banyasz().generate().unwrap();
    let mut wall = Vec::new();
    for (k, s) in cave.stations.iter().enumerate() {
        for d in directions(60, 11 + k as u64) {
            if let Some(t) = cave.ray_hit(s.position, d.to_array()) {
                wall.push(DVec3::from(s.position) + d * t);
            }
        }
    }
    (input_of(&synthetic_support::hedgehogs(&cave)), wall)
}

/// The process's peak resident memory since the last reset (MiB).
pub fn peak_mib() -> u64 {
    let s = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        .map_or(0, |k| k / 1024)
}

/// Resets the peak to what is resident now.
pub fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

pub fn run(input: &Input, options: &Options) -> reconstruct::Model {
    reconstruct::reconstruct(input, options, &mut |_: Progress| Flow::Continue).unwrap()
}

/// One run with its figures printed.
pub fn figures(name: &str, input: &Input, options: &Options, wall: &[DVec3]) {
    if let Err(e) = reconstruct::check(input, options) {
        eprintln!("{name}: refused before the work: {e}");
        return;
    }
    reset_peak();
    let start = Instant::now();
    let mut stage_start = Instant::now();
    let model = reconstruct::reconstruct(input, options, &mut |p: Progress| {
        match p {
            Progress::Started(_) => stage_start = Instant::now(),
            Progress::Finished { stage, .. } => eprintln!(
                "  {stage}: {:.1} s, peak {} MiB",
                stage_start.elapsed().as_secs_f64(),
                peak_mib()
            ),
            _ => {}
        }
        Flow::Continue
    })
    .unwrap();
    let (seconds, peak) = (start.elapsed().as_secs_f64(), peak_mib());
    let m = &model.mesh;
    let q = MeshQuery::new(m);
    let with_splays: Vec<DVec3> = input
        .stations
        .iter()
        .filter(|s| !s.triangles.is_empty())
        .map(|s| s.position)
        .collect();
    let inside = with_splays.iter().filter(|&&p| q.contains(p)).count();
    let left_out: BTreeSet<usize> = model.outliers.iter().copied().collect();
    let kept: Vec<f64> = (0..input.splays.len())
        .filter(|i| !left_out.contains(i))
        .map(|i| q.distance(input.splays[i].point))
        .collect();
    let share = |v: &[f64], d: f64| {
        v.iter().filter(|&&x| x <= d).count() as f64 / v.len().max(1) as f64 * 100.0
    };
    let last = model.passes.last().unwrap();
    eprintln!(
        "{name}: {seconds:.1} s, peak {peak} MiB; {} vertices, closed {:?}; {inside} of {} stations inside; {} outliers; {} pinned; {} face pairs crossing; {:.1} % of kept splays within 0.02 m",
        m.vertices.len(),
        m.check_closed(),
        with_splays.len(),
        model.outliers.len(),
        last.pinned,
        last.crossings,
        share(&kept, 0.02),
    );
    if !wall.is_empty() {
        let mut d: Vec<f64> = wall.iter().map(|&w| q.distance(w)).collect();
        d.sort_by(f64::total_cmp);
        eprintln!(
            "  true wall: {:.1} % within 0.30 m, {:.1} % within 0.20 m, median {:.3} m ({} points)",
            share(&d, 0.30),
            share(&d, 0.20),
            d[d.len() / 2],
            d.len()
        );
    }
}

/// Voxels 0.04 then 0.03 m, the deformation solved on a 0.1 m mesh and
/// carried (the crate's default).
pub fn carried() -> Options {
    Options {
        voxels: vec![0.04, 0.03],
        solve_voxel: Some(0.1),
        ..Options::default()
    }
}

/// The method as written: solved on the last pass's mesh.
pub fn as_written(voxels: Vec<f64>) -> Options {
    Options {
        voxels,
        solve_voxel: None,
        ..Options::default()
    }
}
