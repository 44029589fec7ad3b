//! `hedgehog reconstruct`: the PMLS model of the cave's walls, natively.
//! It picks the stations as `hedgehog check` does (a trip's own, default
//! the newest, and every station of the cave whose turtle can meet its
//! turtles; `--day` those of every trip that day; `--all` every one),
//! checks them (the outliers the checks find are left out and listed),
//! builds the extended turtles of the cave's piece of the network
//! (`geometry::reconstruction`), runs the `reconstruct` crate with one line
//! on stderr per stage (its time, about how much it built, the process's
//! peak memory), stops cleanly on Ctrl-C (exit code 130, nothing
//! written), checks the model closed, says which stations it holds, and
//! writes it (`export::write_model`). A piece of the network not tied to
//! the cave is in a frame of its own: it is left out and named.

use std::collections::BTreeSet;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, anyhow, bail};
use hedgehog::cave::{CaveModel, TripPick};
use hedgehog::export::{ModelFormat, Selection, check_model_output, select, write_model};
use hedgehog::geometry::checks::{CheckOptions, FindingKind, PieceChecks};
use hedgehog::geometry::reconstruction::{LeftOut, reconstruction_input};
use hedgehog::geometry::scope::trip_scope;
use hedgehog::ids::{ShotRowId, TripId};
use reconstruct::{Flow, MeshQuery, Progress, ReconstructError};

use super::open_log_read_only;
use crate::cli::ReconstructArgs;

/// The process's peak resident memory, MiB (Linux; `None` elsewhere).
fn peak_mib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024)
}

/// Runs `hedgehog reconstruct`.
pub fn run(args: ReconstructArgs) -> anyhow::Result<ExitCode> {
    let ReconstructArgs {
        db,
        trip,
        day,
        all,
        voxel,
        out,
        force,
        min_splays,
        memory_limit,
    } = args;
    let started = Instant::now();
    let format = ModelFormat::of_path(&out)
        .ok_or_else(|| anyhow!("--out {}: give a .ply, .obj or .stl file", out.display()))?;
    let mut store = open_log_read_only(&db)?;
    check_model_output(&out, &db, force)?;
    let model = CaveModel::load(&mut store, TripPick::Cave, None)
        .with_context(|| format!("reading {}", db.display()))?;
    let rows = model.rows();
    let hh = model.hedgehogs();
    let (label, scope) = if all {
        let every: BTreeSet<String> = hh
            .stations
            .iter()
            .filter(|(_, h)| !h.splays.is_empty())
            .map(|(n, _)| n.clone())
            .collect();
        ("the whole cave".to_string(), every)
    } else {
        let selection = match (trip, day) {
            (Some(t), _) => Selection::Trip(t),
            (None, Some(d)) => Selection::Day(d),
            (None, None) => Selection::Trip(
                rows.trips
                    .last()
                    .map(|t| t.details.name.clone())
                    .ok_or_else(|| anyhow!("{}: no trips yet", db.display()))?,
            ),
        };
        let trips = select(&rows.trips, &db, &selection)?;
        let ids: BTreeSet<TripId> = trips.iter().map(|t| t.id).collect();
        let names: BTreeSet<String> = rows
            .shots
            .iter()
            .filter(|s| ids.contains(&s.trip) && !s.deleted)
            .flat_map(|s| [s.from_station, s.to_station])
            .flatten()
            .filter_map(|id| rows.stations.get(&id).cloned())
            .collect();
        let label = match &selection {
            Selection::Day(d) => format!("the trips of {d}"),
            _ => format!("trip {:?}", trips[0].details.name),
        };
        (label, trip_scope(hh, &names, min_splays))
    };
    let opts = CheckOptions {
        min_splays,
        ..Default::default()
    };
    let checks = PieceChecks::new(&hh.scoped(&scope), &opts);
    let report = checks.report();
    let check_outliers: Vec<_> = report
        .findings
        .iter()
        .filter(|f| f.kind == FindingKind::Outlier && f.shot.is_some())
        .collect();
    let outliers: BTreeSet<ShotRowId> = check_outliers
        .iter()
        .filter_map(|f| f.shot.map(ShotRowId))
        .collect();
    let mut fields = checks
        .fields()
        .filter(|(_, f)| f.hedgehogs().stations.keys().any(|s| scope.contains(s)));
    let Some((_, field)) = fields.next() else {
        bail!("{label}: no station with splays to reconstruct");
    };
    for (_, other) in fields {
        let names: Vec<&str> = other
            .hedgehogs()
            .stations
            .keys()
            .map(|s| s.as_str())
            .collect();
        eprintln!(
            "left out: stations {} are a piece of the network not tied to the cave (a frame of their own); reconstruct their trip alone",
            names.join(", ")
        );
    }
    let rec = reconstruction_input(field, &scope, &outliers, min_splays);
    for l in &rec.left_out {
        match l {
            LeftOut::Sparse { station, splays } => {
                eprintln!("left out: station {station}: {splays} splays, fewer than {min_splays}")
            }
            LeftOut::Flat { station } => {
                eprintln!("left out: station {station}: its turtle encloses no volume")
            }
        }
    }
    for f in &check_outliers {
        eprintln!("outlier   {} (left out)", f.message);
    }
    if rec.input.stations.is_empty() {
        bail!(
            "{label}: no station has {min_splays} splays or more and a closed turtle: nothing to reconstruct"
        );
    }
    let options = reconstruct::Options {
        voxels: voxel,
        memory_limit: memory_limit << 20,
        ..reconstruct::Options::default()
    };
    reconstruct::check(&rec.input, &options).with_context(|| label.clone())?;
    eprintln!(
        "{label}: {} turtles, {} splays, {} splay ends seen from other stations; voxels {:?} m",
        rec.input.stations.len(),
        rec.input.splays.len(),
        rec.extended,
        options.voxels
    );
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // A second handler cannot be set in one process; the first stays.
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let mut stage_start = Instant::now();
    let result = reconstruct::reconstruct(&rec.input, &options, &mut |p: Progress| {
        match p {
            Progress::Started(_) => stage_start = Instant::now(),
            Progress::Finished { stage, bytes } => eprintln!(
                "{stage}: {:.1} s, {} MiB built, peak {} MiB",
                stage_start.elapsed().as_secs_f64(),
                bytes >> 20,
                peak_mib().map_or("?".into(), |m| m.to_string())
            ),
            _ => {}
        }
        if stop.load(Ordering::SeqCst) {
            Flow::Stop
        } else {
            Flow::Continue
        }
    });
    let m = match result {
        Ok(m) => m,
        Err(ReconstructError::Cancelled { stage }) => {
            eprintln!("stopped during {stage}: nothing written");
            return Ok(ExitCode::from(130));
        }
        Err(e) => return Err(anyhow::Error::new(e).context(label)),
    };
    m.mesh
        .check_closed()
        .map_err(|f| anyhow!("the model is not a closed surface ({f:?}): nothing written"))?;
    let query = MeshQuery::new(&m.mesh);
    let outside: Vec<&str> = rec
        .input
        .stations
        .iter()
        .zip(&rec.stations)
        .filter(|(s, _)| !query.contains(s.position))
        .map(|(_, n)| n.as_str())
        .collect();
    if !outside.is_empty() {
        eprintln!("stations outside the model: {}", outside.join(", "));
    }
    let solids = m.mesh.pieces().1;
    let (vertices, triangles) = (m.mesh.vertices.len(), m.mesh.triangles.len());
    let what = format!(
        "PMLS model of {label}: {} turtles, {} splays, voxels {:?} m",
        rec.input.stations.len(),
        rec.input.splays.len(),
        options.voxels
    );
    let path = write_model(
        &db,
        &out,
        force,
        format,
        m.mesh.vertices,
        m.mesh.triangles,
        &what,
    )?;
    let unassigned: Vec<String> = m
        .outliers
        .iter()
        .map(|&k| rec.shots[k].0.to_string())
        .collect();
    if !unassigned.is_empty() {
        eprintln!(
            "splays no vertex chose (outliers of the reconstruction, left out): shots {}",
            unassigned.join(", ")
        );
    }
    let dropped: usize = m.passes.iter().map(|p| p.dropped_solids).sum();
    let crossings = m.passes.last().map_or(0, |p| p.crossings);
    let released = m.passes.last().map_or(0, |p| p.released);
    println!(
        "wrote {}: {vertices} vertices, {triangles} triangles, {solids} solid(s) ({dropped} holding no station left out), {crossings} pairs of faces crossing ({released} held vertices let go to undo folds); {} of {} stations inside; {} splays, {} outliers of the checks left out, {} splays no vertex chose; {:.1} s, peak {} MiB",
        path.display(),
        rec.stations.len() - outside.len(),
        rec.stations.len(),
        rec.input.splays.len(),
        rec.outliers.len(),
        unassigned.len(),
        started.elapsed().as_secs_f64(),
        peak_mib().map_or("?".into(), |m| m.to_string())
    );
    Ok(ExitCode::SUCCESS)
}
