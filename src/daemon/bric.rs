//! The BRIC4/BRIC5 device loop: the BLE stack confirms each record, so
//! there is no ack to hold back; the BRIC's Last Time, set at connect and
//! on a gap, brings back what the log never stored.
//!
//! It shares the run, the storing and leg detection with the link loop,
//! not the link.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use distox_protocol::DeviceModel;
use distox_protocol::connect::{ConnectContext, connect_steps};

use super::link_loop::busy_is_said;
use super::{ConnectionEnd, DeviceCommand, DeviceRun, LinkDropped, Status, framed};
use crate::transport::Transport;

/// The BRIC4/BRIC5 loop: its records are joined by `BricDecoder`; the BLE
/// stack has confirmed each indication already, so there is no ack to hold
/// back (see `firmware-notes/bric4-bric5.md`). Instead, at connect the
/// BRIC's Last Time is set to the newest stored shot's time before Primary
/// is subscribed, so whatever the BRIC counted as sent but the log never
/// stored comes again; a gap in the index within a connection is reported
/// and rewound the same way. Resends of stored shots are dropped.
pub(super) fn connected_bric(
    run: &mut DeviceRun<'_>,
    mut t: Box<dyn Transport>,
    stop: &AtomicBool,
    status: &mut impl FnMut(Status),
) -> Result<(), ConnectionEnd> {
    use distox_protocol::ble::bric;
    use distox_protocol::ble::bric::{BricDecoder, BricEvent, BricRecord};
    use distox_protocol::ble::gatt::GattOp;
    let device = run.device;
    // The newest stored shot by the BRIC's clock: shots that filled a gap
    // are stored after newer ones, so the last row is not always it.
    let recent = run.writer.call(move |s| s.recent_raws(device, 64))??;
    let newest = recent
        .iter()
        .filter_map(|r| {
            let time = bric::decode_primary(r.get(..20)?).ok()?.0;
            let index = bric::decode_metadata(r.get(20..)?).ok()?.index;
            Some((time, index))
        })
        .max();
    let (last_time, last_index) = (newest.map(|n| n.0), newest.map(|n| n.1));
    let mut decoder = BricDecoder::with_last(last_index, last_time);
    let context = ConnectContext {
        bric_last_stored: last_time,
    };
    let gatt = |run: &mut DeviceRun<'_>, t: &mut Box<dyn Transport>, op: GattOp| {
        let bytes = framed(&op.encode())?;
        run.journal(false, &bytes, None);
        t.write(&bytes)
            .map_err(|e| ConnectionEnd::Link(LinkDropped::Transport(e)))
    };
    // Where the surveyor stands and what the next station is called,
    // before the first record comes.
    busy_is_said(run.follow_trip(status).map(|_| ()), status)?;
    for step in connect_steps(DeviceModel::Bric, context) {
        if let Some(op) = step.gatt() {
            gatt(run, &mut t, op)?;
        }
    }
    let mut buf = [0u8; 1024];
    let mut pending = Vec::new();
    let mut last_rx = Instant::now();
    loop {
        let n = t
            .read(&mut buf, Duration::from_millis(50))
            .map_err(LinkDropped::from)?;
        if n > 0 {
            last_rx = Instant::now();
            run.journal(true, &buf[..n], None);
            pending.extend_from_slice(&buf[..n]);
            for m in distox_protocol::framing::take_messages(&mut pending) {
                let record = match m.first() {
                    Some(1) => BricRecord::Primary,
                    Some(2) => BricRecord::Metadata,
                    Some(3) => BricRecord::Errors,
                    _ => {
                        status(Status::Discarded {
                            reason: "a BRIC message with no record tag".into(),
                        });
                        continue;
                    }
                };
                if let Err(e) = decoder.handle(record, &m[1..]) {
                    run.journal(true, &[], Some(format!("discarded: {e}")));
                    status(Status::Discarded {
                        reason: e.to_string(),
                    });
                }
            }
        } else if last_rx.elapsed() > Duration::from_secs(2) {
            // A record set cut short: keep what came.
            decoder.flush();
        }
        if let Some(rx) = &run.commands {
            let cmds: Vec<DeviceCommand> = rx.try_iter().collect();
            for c in cmds {
                if c == DeviceCommand::NotAScan {
                    run.not_a_scan(status);
                } else {
                    status(Status::Warning(format!(
                        "{c}: the BRIC takes no commands from the host"
                    )));
                }
            }
        }
        while let Some(e) = decoder.poll_event() {
            match e {
                BricEvent::Shot(shot) => {
                    let suspect = !shot.suspect().is_empty();
                    // Busy: the link is dropped and made again, and the
                    // BRIC's Last Time brings the shot back.
                    let (row, scan_run) = run.store_shot(&shot, None, suspect, None)??;
                    run.shot_stored(row, scan_run, &shot, suspect, status);
                }
                BricEvent::LostShots { first, last } => {
                    let msg = format!(
                        "BRIC shots {first} to {last} never arrived (a gap in its index); asking for them again"
                    );
                    run.journal(true, &[], Some(msg.clone()));
                    status(Status::Warning(msg));
                }
                BricEvent::Rewind(at) => {
                    gatt(
                        run,
                        &mut t,
                        GattOp::Write {
                            characteristic: bric::LAST_TIME.to_string(),
                            value: bric::encode_last_time(at),
                        },
                    )?;
                }
                BricEvent::IndexReset { previous, now } => {
                    status(Status::Warning(format!(
                        "BRIC index went back from {previous} to {now} (memory cleared?)"
                    )));
                }
                _ => {}
            }
        }
        run.flush_journal_when_due()?;
        // The current and next station the surveyor sets (a BRIC has no
        // scan run to drive).
        if run.scan_checked.elapsed() >= Duration::from_millis(500) {
            busy_is_said(run.follow_trip(status).map(|_| ()), status)?;
        }
        if stop.load(Ordering::Relaxed) {
            return Ok(());
        }
    }
}
