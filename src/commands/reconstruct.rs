//! `hedgehog reconstruct`: the PMLS model of the cave's walls, natively.
//! The work is `hedgehog::reconstruction`'s, the same the live view's
//! *Reconstruct* runs: it picks the stations as `hedgehog check` does (a
//! trip's own, default the newest, and every station of the cave whose
//! turtle can meet its turtles; `--day` those of every trip that day;
//! `--all` every one), leaves out and lists the checks' outliers, the
//! sparse stations and the untied pieces, and refuses a scope with no
//! usable station or a voxel too small for the memory limit before any
//! long work. Here: a progress bar on stderr while it runs (when stderr
//! is a terminal), one line per stage when it ends (its time, about how
//! much it built, the process's peak memory), a clean stop on Ctrl-C
//! (SIGINT or SIGTERM: exit code 130, "stopped during …: nothing
//! written", no file), and the model written by `export::write_model`
//! (a temporary file, synced, renamed: never half a file).

use std::io::{IsTerminal, Write};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, anyhow};
use hedgehog::cave::{CaveModel, TripPick};
use hedgehog::export::{ModelFormat, check_model_output, write_model};
use hedgehog::reconstruction::{
    ReconstructionError, Scope, Settings, peak_mib, prepare, run as reconstruct_walls,
};
use reconstruct::{Flow, Progress};

use super::open_log_read_only;
use crate::cli::ReconstructArgs;

/// How often the progress bar is drawn again at most.
const BAR_EVERY: Duration = Duration::from_millis(100);

/// What ended the run early.
fn stopped(stage: impl std::fmt::Display) -> ExitCode {
    eprintln!("stopped during {stage}: nothing written");
    ExitCode::from(130)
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
    // Ctrl-C from the start: before the work it ends the run at once, in
    // it at the crate's next report.
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // A second handler cannot be set in one process; the first stays.
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let started = Instant::now();
    let format = ModelFormat::of_path(&out)
        .ok_or_else(|| anyhow!("--out {}: give a .ply, .obj or .stl file", out.display()))?;
    let mut store = open_log_read_only(&db)?;
    check_model_output(&out, &db, force)?;
    let model = CaveModel::load(&mut store, TripPick::Cave, None)
        .with_context(|| format!("reading {}", db.display()))?;
    let scope = match (all, trip, day) {
        (true, _, _) => Scope::All,
        (false, Some(t), _) => Scope::Trip(Some(t)),
        (false, None, Some(d)) => Scope::Day(d),
        (false, None, None) => Scope::Trip(None),
    };
    let settings = Settings {
        voxels: voxel,
        min_splays,
        memory_limit_mib: memory_limit,
    };
    let prepared = prepare(&model, &db, &scope, &settings)?;
    drop(model);
    for note in &prepared.notes {
        eprintln!("{note}");
    }
    eprintln!("{}", prepared.line());
    if stop.load(Ordering::SeqCst) {
        return Ok(stopped("the preparation"));
    }
    let terminal = std::io::stderr().is_terminal();
    let mut drawn: Option<Instant> = None;
    let result = reconstruct_walls(&prepared, &mut |p, tracker| {
        let mut err = std::io::stderr().lock();
        match p {
            Progress::Finished { .. } => {
                if let Some(t) = tracker.done.last() {
                    // Over the bar, which is drawn again below it.
                    let clear = if terminal { "\r\x1b[2K" } else { "" };
                    let _ = writeln!(err, "{clear}{t}");
                    drawn = None;
                }
            }
            _ if terminal && drawn.is_none_or(|d| d.elapsed() >= BAR_EVERY) => {
                let _ = write!(err, "\r\x1b[2K{}", tracker.bar(30));
                let _ = err.flush();
                drawn = Some(Instant::now());
            }
            _ => {}
        }
        if stop.load(Ordering::SeqCst) {
            Flow::Stop
        } else {
            Flow::Continue
        }
    });
    if terminal {
        eprint!("\r\x1b[2K");
    }
    let done = match result {
        Ok(done) => done,
        Err(ReconstructionError::Stopped { stage }) => return Ok(stopped(stage)),
        Err(e) => return Err(e.into()),
    };
    if stop.load(Ordering::SeqCst) {
        return Ok(stopped("the last stage"));
    }
    if !done.outside.is_empty() {
        eprintln!("stations outside the model: {}", done.outside.join(", "));
    }
    let rec = &prepared.rec;
    let options = &prepared.options;
    let m = done.model.clone();
    let solids = m.mesh.pieces().1;
    let (vertices, triangles) = (m.mesh.vertices.len(), m.mesh.triangles.len());
    let what = format!(
        "PMLS model of {}: {} turtles, {} splays, voxels {:?} m",
        prepared.label,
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
    if !done.unassigned.is_empty() {
        let shots: Vec<String> = done.unassigned.iter().map(|s| s.0.to_string()).collect();
        eprintln!(
            "splays no vertex chose (outliers of the reconstruction, left out): shots {}",
            shots.join(", ")
        );
    }
    let dropped: usize = m.passes.iter().map(|p| p.dropped_solids).sum();
    let crossings = m.passes.last().map_or(0, |p| p.crossings);
    let released = m.passes.last().map_or(0, |p| p.released);
    println!(
        "wrote {}: {vertices} vertices, {triangles} triangles, {solids} solid(s) ({dropped} holding no station left out), {crossings} pairs of faces crossing ({released} held vertices let go to undo folds); {} of {} stations inside; {} splays, {} outliers of the checks left out, {} splays no vertex chose; {:.1} s, peak {} MiB",
        path.display(),
        done.inside(&prepared),
        rec.stations.len(),
        rec.input.splays.len(),
        rec.outliers.len(),
        done.unassigned.len(),
        started.elapsed().as_secs_f64(),
        peak_mib().map_or("?".into(), |m| m.to_string())
    );
    Ok(ExitCode::SUCCESS)
}
