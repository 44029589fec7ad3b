//! `hedgehog check`: whether a trip's turtles (or the whole cave's) make
//! one cave. The check itself is `hedgehog::geometry`'s; this module picks
//! what to check and writes the findings, as text lines or as JSON objects
//! and a summary object. Exit code 1 when any finding is an alarm. Each
//! piece of the leg network in scope is checked alone; a piece not tied to
//! the cave is an `untied` alarm. The `pmls` notes say where PMLS would
//! place a station of a `--legs measured` PMLS export more than a few
//! centimetres from its coordinates. The `magnetic` notes name the shots
//! whose |M| or dip departs from their device's other shots in the trip
//! (`--magnetic-pct`, `--dip-deg`).

use std::collections::{BTreeMap, BTreeSet};
use std::io::{self, Write};
use std::process::ExitCode;

use hedgehog::cave::{CaveModel, TripPick};
use hedgehog::geometry::checks::{CheckOptions, FindingKind};
use hedgehog::geometry::findings::CheckReport;
use hedgehog::store::Trip;
use hedgehog::survey::magnetic::MagneticRules;

use super::{open_log_read_only, pick_trip};
use crate::cli::CheckArgs;

/// What a check found, with what it looked at.
struct Outcome<'a> {
    /// The trip checked; `None`: the whole cave.
    trip: Option<&'a Trip>,
    /// The stations in scope.
    scope: &'a BTreeSet<String>,
    /// Stations in scope that are not the trip's own.
    around: Vec<&'a String>,
    /// The findings and counts.
    report: &'a CheckReport,
    /// Splay ends seen from other stations (extended hedgehogs).
    extended: usize,
}

/// Runs `hedgehog check`.
pub fn run(args: CheckArgs) -> anyhow::Result<ExitCode> {
    let CheckArgs {
        db,
        trip,
        all,
        json,
        min_splays,
        samples,
        magnetic_pct,
        dip_deg,
    } = args;
    for (flag, v) in [("--magnetic-pct", magnetic_pct), ("--dip-deg", dip_deg)] {
        anyhow::ensure!(
            v.is_finite() && v > 0.0,
            "{flag} {v}: give a positive amount"
        );
    }
    let mut store = open_log_read_only(&db)?;
    // The whole cave is placed and built; the check looks at the
    // trip's stations and the cave's turtles around them.
    let t = if all {
        None
    } else {
        Some(pick_trip(&store, &db, trip.as_deref())?)
    };
    let opts = CheckOptions {
        min_splays,
        samples,
        magnetic: MagneticRules {
            abs_m_pct: magnetic_pct,
            dip_deg,
            ..Default::default()
        },
        ..Default::default()
    };
    let pick = t.as_ref().map_or(TripPick::Cave, |t| TripPick::Id(t.id));
    let mut model = CaveModel::load(&mut store, pick, Some(opts))?;
    // The report of the scope's fields, with the `pmls` notes (where PMLS
    // would place the stations of a `--legs measured` export).
    let report = model.report().unwrap_or_default();
    let extended = model.fields().map_or(0, |f| f.extended().added());
    let snap = model.snapshot();
    let scope = model.checks().map(|c| c.scope.clone()).unwrap_or_default();
    let outcome = Outcome {
        trip: t.as_ref(),
        // Stations of other trips in scope: in it but not the trip's own.
        around: scope
            .iter()
            .filter(|s| !snap.trip_stations.contains(*s))
            .collect(),
        scope: &scope,
        report: &report,
        extended,
    };
    let mut out = io::stdout().lock();
    if json {
        write_json(&mut out, &outcome)?;
    } else {
        write_text(&mut out, &outcome)?;
    }
    let alarm = report.findings.iter().any(|f| f.kind.is_alarm());
    Ok(if alarm {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// One line per finding (`kind message`), then the stations of other
/// trips taken in and a summary line.
fn write_text(out: &mut impl Write, o: &Outcome<'_>) -> anyhow::Result<()> {
    for f in &o.report.findings {
        writeln!(out, "{:<9} {}", f.kind, f.message)?;
    }
    let trip_label = o.trip.map_or("the whole cave".to_string(), |t| {
        format!("trip {:?}", t.details.name)
    });
    if !o.around.is_empty() {
        writeln!(
            out,
            "with {} station(s) of other trips whose turtles can meet {trip_label}'s: {}",
            o.around.len(),
            o.around
                .iter()
                .map(|s| s.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )?;
    }
    writeln!(
        out,
        "{trip_label}: {} turtles, {} overlap component(s), {} finding(s), {} splay ends seen from other stations (extended hedgehogs){}",
        o.report.turtles,
        o.report.overlap_components,
        o.report.findings.len(),
        o.extended,
        if o.report.pieces != 1
            || o.report
                .findings
                .iter()
                .any(|f| f.kind == FindingKind::Untied)
        {
            format!(
                "; {} pieces of the network, each checked alone",
                o.report.pieces
            )
        } else {
            String::new()
        }
    )?;

    Ok(())
}

/// One JSON object per finding, then a summary object (`"kind": "summary"`)
/// with the count of every finding kind, zeros included.
fn write_json(out: &mut impl Write, o: &Outcome<'_>) -> anyhow::Result<()> {
    let mut counts: BTreeMap<&str, usize> = FindingKind::ALL
        .into_iter()
        .map(|k| (k.name(), 0))
        .collect();
    for f in &o.report.findings {
        *counts.entry(f.kind.name()).or_default() += 1;
        writeln!(out, "{}", serde_json::to_string(f)?)?;
    }
    let summary = serde_json::json!({
        "kind": "summary",
        "trip": o.trip.map(|t| t.details.name.clone()),
        "stations": o.scope,
        "stations_of_other_trips": o.around,
        "turtles": o.report.turtles,
        "overlap_components": o.report.overlap_components,
        "pieces": o.report.pieces,
        "counts": counts,
        "extended_points": o.extended,
    });
    writeln!(out, "{summary}")?;
    Ok(())
}
