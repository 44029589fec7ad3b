//! The shots a DistoX kept in its data store, folded into a trip of the
//! station log: each shot of a dump (`distox_protocol::memory`) is matched
//! against the log's shots of that family by its bytes (the measurement,
//! and the vector where there is one, sequence bits aside; two shots with
//! the same bytes count as two); a shot the log has is not added again,
//! the others are added to the trip as recovered shots, in device order,
//! placed at no station (where they were shot is not known) and marked
//! with their slot. Folding the same dump again adds nothing.
//!
//! `hedgehog memory` and the daemon's *Recover shots* both fold through
//! here. It reads no device: the caller brings the bytes.

use std::collections::BTreeMap;

use distox_protocol::DeviceModel;
use distox_protocol::memory::{Layout, Stored, StoredKind, decode};
use distox_protocol::packet::{Measurement, Vector};

use crate::store::{DeviceId, NewTrip, RecoveredShot, Store, StoreError, TripId};

/// Reads `bytes`, a whole dump of a `model`'s data store, and folds its
/// shots into `trip` ([`fold`]); keeps the dump in the log first.
pub fn fold_dump(
    s: &mut Store,
    device: DeviceId,
    model: DeviceModel,
    trip: TripTarget<'_>,
    bytes: &[u8],
) -> Result<Folded, RecoveryError> {
    let layout = Layout::of(model).ok_or(RecoveryError::NoStore(model))?;
    s.store_memory_dump(
        device,
        &crate::store::now_utc(),
        bytes,
        bytes.len() == layout.len(),
    )?;
    let entries = decode(layout, bytes)?;
    let shots: Vec<&Stored> = entries
        .iter()
        .filter(|e| matches!(e.kind, StoredKind::Shot { .. }))
        .collect();
    Ok(fold(s, model, trip, &shots)?)
}

/// Adds the BRIC shots of `shots` (all the device sent when asked for
/// everything through Last Time, oldest first) the log lacks to `trip`.
/// A BRIC shot is recognised by what it is — its primary record: the time
/// stamp and the readings — never by its index, which a memory clear
/// starts again from 1.
pub fn fold_bric(
    s: &mut Store,
    trip: TripTarget<'_>,
    shots: &[crate::store::BricShotRaw<'_>],
) -> Result<Folded, StoreError> {
    let mut logged: BTreeMap<Vec<u8>, usize> = BTreeMap::new();
    for r in s
        .all_shots()?
        .iter()
        .filter(|r| r.model == DeviceModel::Bric.as_str())
    {
        if let Some(p) = r.raw.get(..20) {
            *logged.entry(p.to_vec()).or_default() += 1;
        }
    }
    let mut fresh = Vec::new();
    let mut known = 0;
    for b in shots {
        let Some(p) = b.raw.get(..20) else { continue };
        match logged.get_mut(p) {
            Some(n) if *n > 0 => {
                *n -= 1;
                known += 1;
            }
            _ => {
                let shot = &b.shot;
                let meta = shot.metadata.as_ref();
                fresh.push(RecoveredShot {
                    model: DeviceModel::Bric.as_str(),
                    slot: meta.map_or(-1, |m| m.index as i64),
                    raw: b.raw.to_vec(),
                    vector_raw: None,
                    distance_m: shot.distance_m as f64,
                    azimuth_deg: shot.azimuth_deg as f64,
                    inclination_deg: shot.inclination_deg as f64,
                    roll_deg: meta.map(|m| m.roll_deg as f64),
                    abs_g: None,
                    abs_m: None,
                    dip_deg: meta.map(|m| m.dip_deg as f64),
                })
            }
        }
    }
    let done = Folded {
        in_memory: shots.len(),
        known,
        added: fresh.len(),
    };
    if !fresh.is_empty() {
        let trip_id = trip_id(s, trip)?;
        s.store_recovered(trip_id, &crate::store::now_utc(), &fresh)?;
    }
    Ok(done)
}

fn trip_id(s: &mut Store, trip: TripTarget<'_>) -> Result<TripId, StoreError> {
    Ok(match trip {
        TripTarget::Trip(t) => t,
        TripTarget::Named(name) => match s.trip_by_name(name)? {
            Some(t) => t.id,
            None => s.create_trip(&NewTrip {
                name: name.to_string(),
                ..Default::default()
            })?,
        },
    })
}

/// How many of the shots in `bytes` (a whole dump of a `model`'s data
/// store) the device counts as sent but the log lacks: (shots in the dump,
/// missing). A hot shot (stored, not yet sent) is not missing: the device
/// will send it.
pub fn missing_in_dump(
    s: &mut Store,
    model: DeviceModel,
    bytes: &[u8],
) -> Result<(usize, usize), RecoveryError> {
    let layout = Layout::of(model).ok_or(RecoveryError::NoStore(model))?;
    let entries = decode(layout, bytes)?;
    let shots: Vec<&Stored> = entries
        .iter()
        .filter(|e| matches!(e.kind, StoredKind::Shot { .. }))
        .collect();
    let (_, fresh) = compare(s, model, &shots)?;
    let sent = fresh.iter().filter(|(e, _)| !e.hot).count();
    Ok((shots.len(), sent))
}

/// Why a dump could not be folded.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecoveryError {
    /// The family keeps no data store this reads.
    #[error("a {0} keeps no data store Hedgehog reads (DistoX A3, X310 and DistoX-BLE do)")]
    NoStore(DeviceModel),
    /// The dump is not the whole store.
    #[error(transparent)]
    Dump(#[from] distox_protocol::memory::MemoryError),
    /// The log failed.
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// What folding a dump did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Folded {
    /// Shots the dump holds (of those given).
    pub in_memory: usize,
    /// Of them, shots the log had.
    pub known: usize,
    /// Of them, shots added as recovered.
    pub added: usize,
}

/// The shot's measurement and vector bytes, sequence bits clear.
fn key(measurement: &[u8], vector: Option<&[u8]>) -> (Vec<u8>, Option<Vec<u8>>) {
    let clear = |b: &[u8]| {
        let mut v = b[..8].to_vec();
        v[0] &= 0x7F;
        v
    };
    (
        clear(measurement),
        vector.filter(|v| v.len() >= 8).map(clear),
    )
}

/// Which trip recovered shots go to.
#[derive(Debug, Clone, Copy)]
pub enum TripTarget<'a> {
    /// The trip of this name, created if new (only when a shot is added).
    Named(&'a str),
    /// This trip.
    Trip(TripId),
}

/// Adds the shots of `shots` (entries of a `model`'s dump, oldest first)
/// the log lacks to trip `trip`.
pub fn fold(
    s: &mut Store,
    model: DeviceModel,
    trip: TripTarget<'_>,
    shots: &[&Stored],
) -> Result<Folded, StoreError> {
    let (known, fresh) = compare(s, model, shots)?;
    let done = Folded {
        in_memory: shots.len(),
        known,
        added: fresh.len(),
    };
    if !fresh.is_empty() {
        let rows: Vec<RecoveredShot<'static>> = fresh.into_iter().map(|(_, r)| r).collect();
        let trip_id = trip_id(s, trip)?;
        s.store_recovered(trip_id, &crate::store::now_utc(), &rows)?;
    }
    Ok(done)
}

/// A dump's shot the log lacks, with the row it would be recovered as.
type Fresh<'a> = (&'a Stored, RecoveredShot<'static>);

/// The shots of `shots` the log has (how many) and those it lacks, each
/// with its recovered row.
fn compare<'a>(
    s: &mut Store,
    model: DeviceModel,
    shots: &[&'a Stored],
) -> Result<(usize, Vec<Fresh<'a>>), StoreError> {
    // How many of the log's shots of this family have each shot's bytes.
    let mut logged: BTreeMap<(Vec<u8>, Option<Vec<u8>>), usize> = BTreeMap::new();
    for r in s.all_shots()?.iter().filter(|r| r.model == model.as_str()) {
        // A DistoX-BLE shot is stored as its frame: identifier, two packets.
        let (m, v) = if r.raw.len() == 17 {
            (&r.raw[1..9], Some(&r.raw[9..17]))
        } else {
            (&r.raw[..], r.vector_raw.as_deref())
        };
        if m.len() >= 8 {
            *logged.entry(key(m, v)).or_default() += 1;
        }
    }
    // Each dump shot takes one logged shot with its bytes while any is
    // left (shots recovered before are in the log too, after the shots
    // logged since, so the log's order is no guide; two shots with the
    // same bytes count twice).
    let mut fresh = Vec::new();
    let mut known = 0;
    for &e in shots {
        let StoredKind::Shot {
            measurement,
            vector,
        } = &e.kind
        else {
            continue;
        };
        let k = key(measurement, vector.as_ref().map(|v| &v[..]));
        match logged.get_mut(&k) {
            Some(n) if *n > 0 => {
                *n -= 1;
                known += 1;
            }
            _ => fresh.push((e, recovered(model, e.slot, *measurement, *vector))),
        }
    }
    Ok((known, fresh))
}

/// A stored shot's readings, decoded as the logger decodes a packet.
pub fn recovered(
    model: DeviceModel,
    slot: usize,
    measurement: [u8; 8],
    vector: Option<[u8; 8]>,
) -> RecoveredShot<'static> {
    let m = Measurement::decode(&measurement).ok();
    let v = vector.and_then(|v| Vector::decode(&v).ok());
    RecoveredShot {
        model: model.as_str(),
        slot: slot as i64,
        raw: measurement.to_vec(),
        vector_raw: vector.map(|v| v.to_vec()),
        distance_m: m.map_or(f64::NAN, |m| m.distance_m(model)),
        azimuth_deg: m.map_or(f64::NAN, |m| m.azimuth_deg()),
        inclination_deg: m.map_or(f64::NAN, |m| m.inclination_deg()),
        roll_deg: m.map(|m| model.roll_deg(m.roll_raw, v.map(|v| v.roll_low_raw))),
        abs_g: v.map(|v| v.abs_g_raw as f64),
        abs_m: v.map(|v| v.abs_m_raw as f64),
        dip_deg: v.map(|v| v.dip_deg()),
    }
}
