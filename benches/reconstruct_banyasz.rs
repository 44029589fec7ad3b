//! Issue 28's reconstruction figures on the Bányász-scale synthetic cave
//! (`CaveSpec::banyasz()`: 197 stations, about 61,000 splays), whose true
//! walls are known: the time and peak memory of the carried method at
//! voxels 0.04 then 0.03 m (`benches/reconstruct.rs` says what the methods
//! are), and the distances of points on the true wall (where other rays
//! from the stations meet it, 60 a station) to the model. The method as
//! written is refused by the memory estimate at these voxels, and so
//! today is the carried one (40 GiB estimated at 0.04 m); a refused case
//! is printed as such and not timed.
//!
//! `cargo bench --bench reconstruct_banyasz` (ten runs, flat sampling:
//! long; each run is minutes).

use std::time::Duration;

#[path = "support/reconstruct.rs"]
mod rec_support;
#[path = "../tests/synthetic_support/mod.rs"]
mod synthetic_support;

use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use rec_support::{as_written, banyasz, carried, figures, run};

fn banyasz_bench(c: &mut Criterion) {
    let (input, wall) = banyasz();
    let mut g = c.benchmark_group("reconstruct Bányász-scale");
    g.sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .measurement_time(Duration::from_secs(600))
        .warm_up_time(Duration::from_millis(1));
    figures(
        "Bányász-scale, as written, 0.04 then 0.03 m",
        &input,
        &as_written(vec![0.04, 0.03]),
        &wall,
    );
    figures(
        "Bányász-scale, carried from 0.1 m, 0.04 then 0.03 m",
        &input,
        &carried(),
        &wall,
    );
    // Refused by the memory estimate today (BENCHMARKS.md): nothing to
    // time, said on the terminal.
    match reconstruct::check(&input, &carried()) {
        Ok(_) => {
            g.bench_function("carried from 0.1 m, 0.04 then 0.03 m", |b| {
                b.iter(|| run(&input, &carried()))
            });
        }
        Err(e) => eprintln!("Bányász-scale, carried, 0.04 then 0.03 m: NOT TIMED, refused: {e}"),
    }
    g.finish();
}

criterion_group!(benches, banyasz_bench);
criterion_main!(benches);
