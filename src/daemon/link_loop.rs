//! The device loop, one for every family (all are spoken through the
//! protocol's [`Link`]): one connection's reads and writes, the link's
//! events acted on (each data packet stored before its ack is released,
//! each shot then handed to the placement stage), the surveyor's commands
//! sent, and the scan run the placement stage tells of driven. It moves
//! bytes between the transport, the `Link` and the store, and reads
//! nothing of the trip's state itself.
//!
//! A BRIC has no ack to hold back (the BLE stack confirms each record): the
//! link is told at every connect what the log holds from it, so that the
//! BRIC is asked to resume after the newest stored shot, and the link asks
//! again for a shot that could not be stored (`firmware-notes/bric4-bric5.md`).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use distox_protocol::DeviceModel;
use distox_protocol::connect::{ConnectStep, connect_steps};
use distox_protocol::link::{Event, Link, TransmitKind};
use distox_protocol::ops::OperationOutput;

use super::pace::AckPace;
use super::storing::ack_if_stored;
use super::{ConnectionEnd, DeviceCommand, DeviceRun, LinkDropped, Status, framed};
use crate::store::now_utc;
use crate::transport::{Framing, Transport};

/// One connection to a device (DistoX A3, X310, DistoX-BLE, SAP5, SAP6,
/// BRIC4/5): the connect steps, then bytes in, events acted on, bytes out,
/// until the link drops or `stop` is set with no ack outstanding.
pub(super) fn connected(
    run: &mut DeviceRun<'_>,
    link: &mut Link,
    mut t: Box<dyn Transport>,
    stop: &AtomicBool,
    status: &mut impl FnMut(Status),
) -> Result<(), ConnectionEnd> {
    let now = Instant::now();
    link.reconnected(now);
    // A memory read of the connection before is gone with it.
    run.recovering = None;
    run.recover_next = false;
    let messages = t.framing() == Framing::LengthPrefixed;
    if link.model() == DeviceModel::Bric {
        // The newest stored shot by the BRIC's clock (shots that filled a
        // gap are stored after newer ones, so the last row is not always
        // it): the BRIC resumes after it.
        let device = run.device;
        let recent = run.writer.call(move |s| s.recent_raws(device, 64))??;
        link.restore_bric_records(recent.iter().map(Vec::as_slice));
    }
    // The family's connect steps (distox_protocol::connect): GATT steps
    // through the transport first, then the reads through the link.
    for step in connect_steps(link.model(), link.connect_context()) {
        match step {
            ConnectStep::Operation(op) => {
                let _ = link.start_operation(now, op);
            }
            other => {
                if let (true, Some(op)) = (messages, other.gatt()) {
                    let bytes = framed(&op.encode())?;
                    t.write(&bytes).map_err(LinkDropped::from)?;
                    run.journal(false, &bytes, None);
                }
            }
        }
    }
    if let Some(mtu) = t.mtu() {
        link.set_mtu(mtu);
    }
    let mut buf = [0u8; 4096];
    let mut pending = Vec::new();
    let mut firmware: Option<String> = None;
    // Whether a shot just read was held by the device until our last ack
    // (its arrival is the logger's pace, not the surveyor's: `pace`).
    let mut pace = AckPace::default();
    loop {
        let now = Instant::now();
        let wait = link
            .poll_timeout()
            .map(|d| d.saturating_duration_since(now))
            .unwrap_or(Duration::from_millis(50))
            .clamp(Duration::from_millis(1), Duration::from_millis(50));
        let n = t.read(&mut buf, wait).map_err(LinkDropped::from)?;
        let now = Instant::now();
        // The time since our last ack, for the packets this read brings.
        let gap = if n > 0 { pace.since_ack(now) } else { None };
        if n > 0 {
            run.journal(true, &buf[..n], None);
            if messages {
                pending.extend_from_slice(&buf[..n]);
                for m in distox_protocol::framing::take_messages(&mut pending) {
                    link.handle_notification(now, &m);
                }
            } else {
                link.handle_bytes(now, &buf[..n]);
            }
        }
        link.handle_timeout(now);
        send_commands(run, link, now, status);
        while let Some(e) = link.poll_event() {
            busy_is_said(
                handle_event(run, link, e, gap, &mut pace, &mut firmware, status),
                status,
            )?;
        }
        while let Some(tx) = link.poll_transmit() {
            let bytes = if messages {
                framed(&tx.bytes)?
            } else {
                tx.bytes
            };
            t.write(&bytes).map_err(LinkDropped::from)?;
            if tx.kind == TransmitKind::Ack {
                pace.acked(Instant::now());
            }
            run.journal(false, &bytes, None);
        }
        drive_scan(run, link, now, status);
        run.flush_journal_when_due()?;
        if stop.load(Ordering::Relaxed) && !link.has_pending_acks() {
            return Ok(());
        }
    }
}

/// Sends the surveyor's commands to the device (and carries out those for
/// leg detection).
fn send_commands(
    run: &mut DeviceRun<'_>,
    link: &mut Link,
    now: Instant,
    status: &mut impl FnMut(Status),
) {
    use distox_protocol::command::Command;
    let Some(rx) = &run.commands else { return };
    let cmds: Vec<DeviceCommand> = rx.try_iter().collect();
    for c in cmds {
        let cmd = match c {
            DeviceCommand::LaserOn => Command::LaserOn,
            DeviceCommand::LaserOff => Command::LaserOff,
            DeviceCommand::TakeShot => Command::TriggerMeasurement,
            DeviceCommand::CalibrationOn => Command::CalibrationOn,
            DeviceCommand::CalibrationOff => Command::CalibrationOff,
            DeviceCommand::RecoverShots | DeviceCommand::CheckMemory => {
                let add = c == DeviceCommand::RecoverShots;
                let Some(layout) = distox_protocol::memory::Layout::of(link.model()) else {
                    if add {
                        status(Status::Warning(format!(
                            "{c}: a {} keeps no data store Hedgehog reads",
                            link.model()
                        )));
                    }
                    continue;
                };
                if let Some((_, adding)) = run.recovering {
                    // A read is under way; a recovery asked for during a
                    // check reads again once it ends.
                    run.recover_next |= add && !adding;
                    continue;
                }
                start_memory_read(run, link, now, layout, add, status);
                continue;
            }
            DeviceCommand::NotAScan => {
                if run.placement.not_a_scan().is_err() {
                    status(Status::Warning(format!("{c}: the station log is closed")));
                }
                continue;
            }
        };
        if let Err(e) = link.send_command(now, cmd) {
            status(Status::Warning(format!("{c}: {e}")));
        }
    }
}

/// Starts reading the device's whole data store (`add`: its shots the log
/// lacks are then added; else only compared).
fn start_memory_read(
    run: &mut DeviceRun<'_>,
    link: &mut Link,
    now: Instant,
    layout: distox_protocol::memory::Layout,
    add: bool,
    status: &mut impl FnMut(Status),
) {
    let op = distox_protocol::ops::Operation::ReadMemory {
        address: 0,
        len: layout.len() as u16,
    };
    match link.start_operation(now, op) {
        Ok(id) => run.recovering = Some((id, add)),
        Err(e) => status(Status::Warning(format!("reading the device's memory: {e}"))),
    }
}

/// Drives the scan run the placement stage tells of (opened or closed by
/// the live view or `hedgehog scan`), when its interval asks for it.
fn drive_scan(
    run: &mut DeviceRun<'_>,
    link: &mut Link,
    now: Instant,
    status: &mut impl FnMut(Status),
) {
    run.hear_placement(status);
    let state = run.scan_told;
    if state != run.scan {
        run.scan = state;
        run.driver = None;
        let (id, drive) = match state {
            Some((id, drive)) => (Some(id), drive),
            None => (None, None),
        };
        let mut driven = false;
        if let (Some(id), Some(ms)) = (id, drive) {
            match distox_protocol::scan::ScanDriver::new(
                link.model(),
                link.firmware(),
                Duration::from_millis(ms as u64),
            ) {
                Ok(mut d) => {
                    d.start();
                    run.driver = Some(d);
                    driven = true;
                }
                Err(e) => status(Status::Warning(format!(
                    "scan run {id} is marked but not driven: {e}"
                ))),
            }
        }
        status(Status::Scan { run: id, driven });
    }
    if let Some(d) = &mut run.driver
        && let Some(cmd) = d.poll_command(now)
    {
        let _ = link.send_command(now, cmd);
    }
}

/// A busy station log is said, and the loop goes on: what was not stored
/// was not acked, and the device sends it again.
pub(super) fn busy_is_said(
    r: Result<(), ConnectionEnd>,
    status: &mut impl FnMut(Status),
) -> Result<(), ConnectionEnd> {
    match r {
        Err(ConnectionEnd::Busy(why)) => {
            status(Status::StoreBusy(why.to_string()));
            Ok(())
        }
        other => other,
    }
}

/// Acts on one link event: stores what must be stored before its ack,
/// says what the surveyor should know.
fn handle_event(
    run: &mut DeviceRun<'_>,
    link: &mut Link,
    e: Event,
    gap: Option<Duration>,
    pace: &mut AckPace,
    firmware: &mut Option<String>,
    status: &mut impl FnMut(Status),
) -> Result<(), ConnectionEnd> {
    let received_at = now_utc();
    let device = run.device;
    match e {
        Event::Shot {
            token,
            id,
            shot,
            suspect,
        } => {
            let dedupe = token.dedupe_state().clone();
            let held = pace.held(gap);
            let res = run.store_shot(&shot, Some(id), suspect, Some(dedupe), held)?;
            if res.is_ok() {
                super::failpoint::reached("after-commit");
            }
            let stored = ack_if_stored(link, token, res)?;
            run.shot_stored(stored, &shot, suspect, status)?;
        }
        Event::Vector {
            token,
            shot,
            vector,
            raw,
        } => {
            // Sent only after the ack of its measurement packet: the gap
            // is the device's reply latency (`pace`).
            pace.reply_seen(gap);
            let dedupe = token.dedupe_state().clone();
            let res = run.stored(move |s, journal| {
                s.store_vector(device, shot, &vector, &raw, &received_at, &dedupe, journal)
            })?;
            ack_if_stored(link, token, res)?;
        }
        Event::Calibration {
            token,
            reading,
            m,
            raw,
        } => {
            let dedupe = token.dedupe_state().clone();
            let readings: Vec<_> = std::iter::once(reading).chain(m).collect();
            let said: Vec<Status> = readings
                .iter()
                .map(|c| Status::Calibration {
                    sensor: match c.sensor {
                        distox_protocol::packet::Sensor::G => 'G',
                        distox_protocol::packet::Sensor::M => 'M',
                    },
                    xyz: c.xyz,
                })
                .collect();
            let res = run.stored(move |s, journal| {
                s.store_calibration(device, &readings, &raw, &received_at, &dedupe, journal)
            })?;
            ack_if_stored(link, token, res)?;
            said.into_iter().for_each(&mut *status);
        }
        Event::UnknownData { token, raw, error } => {
            let dedupe = token.dedupe_state().clone();
            let msg = error.to_string();
            let res = run.stored(move |s, journal| {
                s.store_unknown(device, &raw, &msg, &received_at, &dedupe, journal)
            })?;
            ack_if_stored(link, token, res)?;
        }
        Event::OperationDone {
            id,
            output: OperationOutput::Memory { data, .. },
        } if run.recovering.is_some_and(|(r, _)| r == id) => {
            let add = run.recovering.take().is_some_and(|(_, add)| add);
            let (model, trip) = (run.spec.model, run.trip);
            if add {
                let folded = run.writer.call(move |s| {
                    crate::recovery::fold_dump(
                        s,
                        device,
                        model,
                        crate::recovery::TripTarget::Trip(trip),
                        &data,
                    )
                })?;
                status(match folded {
                    Ok(f) => Status::Recovered {
                        in_memory: f.in_memory,
                        known: f.known,
                        added: f.added,
                    },
                    Err(e) => Status::Warning(format!("recovering shots: {e}")),
                });
            } else {
                let checked = run
                    .writer
                    .call(move |s| crate::recovery::missing_in_dump(s, model, &data))?;
                status(match checked {
                    Ok((in_memory, missing)) => Status::MemoryChecked { in_memory, missing },
                    Err(e) => Status::Warning(format!("comparing the device's memory: {e}")),
                });
                if std::mem::take(&mut run.recover_next)
                    && let Some(layout) = distox_protocol::memory::Layout::of(model)
                {
                    start_memory_read(run, link, Instant::now(), layout, true, status);
                }
            }
        }
        Event::OperationDone { output, .. } => match output {
            OperationOutput::Firmware(f) => {
                *firmware = Some(f.to_string());
                let fw = f.to_string();
                run.writer
                    .call(move |s| s.set_device_info(device, Some(&fw), None, None))??;
                let looks = if f.major == 1 {
                    DeviceModel::A3
                } else {
                    DeviceModel::X310
                };
                if run.spec.model != DeviceModel::XBle && looks != run.spec.model {
                    status(Status::Warning(format!(
                        "firmware {f} looks like a {looks}, but logging as a {} (use --model {looks})",
                        run.spec.model
                    )));
                }
            }
            OperationOutput::SerialNumber(n) => {
                run.writer
                    .call(move |s| s.set_device_info(device, None, None, Some(n)))??;
                status(Status::Serial(n));
            }
            OperationOutput::Status {
                status: st,
                firmware: f,
            } => {
                status(Status::Device {
                    firmware: f.to_string(),
                    status: Some(format!(
                        "calibration mode {}, silent mode {}",
                        if st.calibration_mode() { "on" } else { "off" },
                        if st.silent_mode() { "on" } else { "off" }
                    )),
                });
            }
            _ => {}
        },
        Event::RequestFailed { id, error } => {
            if run.recovering.is_some_and(|(r, _)| r == id) {
                run.recovering = None;
                status(Status::Warning(format!(
                    "reading the device's memory: {error}; nothing recovered"
                )));
            } else {
                status(Status::Warning(error.to_string()));
            }
        }
        Event::LostShots { first, last } => {
            let msg = format!(
                "BRIC shots {first} to {last} never arrived (a gap in its index); asking for them again"
            );
            run.journal(true, &[], Some(msg.clone()));
            status(Status::Warning(msg));
        }
        Event::IndexReset { previous, now } => status(Status::Warning(format!(
            "BRIC index went back from {previous} to {now} (memory cleared?)"
        ))),
        Event::PossibleGap { .. } => {
            let msg = "SAP5: two packets came with the same sequence bit; shots may have been missed on the link".to_string();
            run.journal(true, &[], Some(msg.clone()));
            status(Status::Warning(msg));
        }
        Event::Discarded { bytes, reason } => {
            run.journal(
                true,
                &[],
                Some(format!("discarded {} bytes: {reason}", bytes.len())),
            );
            status(Status::Discarded {
                reason: reason.to_string(),
            });
        }
        _ => {}
    }
    Ok(())
}
