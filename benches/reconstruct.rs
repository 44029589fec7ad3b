//! Issue 28's reconstruction figures on the real ferenc survey
//! (`testdata/pmls-ferenc`: 38 turtles, 9,018 splays after the checks'
//! outliers): the time and peak memory of `reconstruct::reconstruct`,
//! with the input built as `hedgehog reconstruct` builds it (the checks'
//! outliers left out, extended turtles). Two methods:
//!
//! - *carried*: voxels 0.04 then 0.03 m, the deformation solved on a
//!   ~0.1 m mesh and carried to the 0.03 m mesh with local solves onto
//!   the splay points (`reconstruct::carry`; the crate's default);
//! - *as written*: the deformation solved on the last pass's own mesh
//!   (`solve_voxel: None`), which at 0.04 then 0.03 m is refused by the
//!   memory estimate before any work (the refusal is printed), so it is
//!   timed at 0.12 then 0.1 m, where it fits.
//!
//! Before timing, each case runs once and prints its figures: every
//! stage's time, the process's peak resident memory during that run
//! (`VmHWM` of `/proc/self/status`, reset through `/proc/self/clear_refs`
//! before it), the mesh, the outliers, the stations inside and the pairs
//! of faces crossing. The Bányász-scale cave is `benches/reconstruct_banyasz.rs`.
//!
//! `cargo bench --bench reconstruct` (ten runs a case, flat sampling:
//! about twenty minutes on the shared machine).

use std::time::Duration;

#[path = "support/reconstruct.rs"]
mod rec_support;
#[path = "../tests/synthetic_support/mod.rs"]
mod synthetic_support;

use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use rec_support::{as_written, carried, ferenc, figures, run};

fn ferenc_bench(c: &mut Criterion) {
    let input = ferenc();
    let mut g = c.benchmark_group("reconstruct ferenc");
    g.sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .measurement_time(Duration::from_secs(60))
        .warm_up_time(Duration::from_millis(1));
    figures(
        "ferenc, as written, 0.04 then 0.03 m",
        &input,
        &as_written(vec![0.04, 0.03]),
        &[],
    );
    let written = as_written(vec![0.12, 0.1]);
    figures("ferenc, as written, 0.12 then 0.1 m", &input, &written, &[]);
    g.bench_function("as written, 0.12 then 0.1 m", |b| {
        b.iter(|| run(&input, &written))
    });
    figures(
        "ferenc, carried from 0.1 m, 0.04 then 0.03 m",
        &input,
        &carried(),
        &[],
    );
    g.bench_function("carried from 0.1 m, 0.04 then 0.03 m", |b| {
        b.iter(|| run(&input, &carried()))
    });
    g.finish();
}

criterion_group!(benches, ferenc_bench);
criterion_main!(benches);
