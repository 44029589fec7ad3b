//! BLE devices through `btleplug` (BlueZ over D-Bus on Linux): found by
//! their advertised name patterns and connected; notifications come out of
//! [`Transport::read`] as length-prefixed messages (one per notification).
//! Length-prefixed writes are either commands for the family's write
//! characteristic or GATT operations (`distox_protocol::ble::gatt`: the
//! subscriptions and the BRIC's Last Time write, in the order
//! `distox_protocol::connect` gives), carried out here on the device. A
//! characteristic that offers write-with-response is written with response
//! (as TopoDroid's `BleUtils` chooses); otherwise without. The ATT MTU is
//! exchanged by BlueZ itself when it connects (btleplug has no request);
//! [`Transport::mtu`] reports what was granted so the link sizes its block
//! transfers. The GATT layout of each family is `distox_protocol::ble`'s.
//!
//! Where there is no D-Bus, no BlueZ or no adapter, the error says so; it
//! never panics. Every Bluetooth error carries BlueZ's own reason (a write
//! the device refused names the characteristic and the ATT error). A link
//! that drops, or an adapter powered off, is seen from BlueZ's events (not
//! only at the next write: a SAP5 is never written to) and read as
//! [`TransportError::Disconnected`], so the daemon reconnects. Dropping the
//! transport disconnects the device, as the caver who stops the logger
//! expects (BlueZ would otherwise hold the link and the device would not
//! show to another host). A tokio runtime lives inside the transport, so the
//! daemon's loop stays the same blocking loop as for serial ports.
//!
//! Tested against btleplug's own code on a private D-Bus with a stand-in
//! BlueZ (`sim/bluez/`, `tests/ble_bluez.rs`).

use std::sync::mpsc;
use std::time::Duration;

use btleplug::api::{
    Central, CentralEvent, CentralState, CharPropFlags, Characteristic, Manager as _,
    Peripheral as _, ScanFilter, WriteType,
};
use btleplug::platform::{Adapter, Manager, Peripheral};
use distox_protocol::DeviceModel;
use distox_protocol::ble::bric::BricRecord;
use distox_protocol::ble::gatt::{GattOp, HostMessage};
use distox_protocol::ble::{self, GattProfile, bric};
use futures::StreamExt;
use uuid::Uuid;

use super::{Framing, Transport, TransportError};

/// A BLE device seen while scanning.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Found {
    /// Advertised name.
    pub name: String,
    /// Its address as BlueZ names it.
    pub address: String,
    /// The family its name suggests.
    pub model: Option<DeviceModel>,
}

/// A Bluetooth failure, saying what was being done and BlueZ's reason
/// (`TransportError::Io` shows only `what`, so the reason goes in too).
fn bt_error(what: &str, e: impl std::fmt::Display) -> TransportError {
    TransportError::Io {
        what: format!("Bluetooth: {what}: {}", e.to_string().trim_end()),
        source: std::io::Error::other(e.to_string()),
    }
}

/// What the runtime's tasks hand the blocking side.
#[derive(Debug)]
enum Incoming {
    /// A notification or indication: the characteristic and its value.
    Value(Uuid, Vec<u8>),
    /// The link is gone (why, as BlueZ told it).
    Lost(&'static str),
}

fn runtime() -> Result<tokio::runtime::Runtime, TransportError> {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| bt_error("starting the BLE runtime", e))
}

async fn adapter() -> Result<Adapter, TransportError> {
    let manager = Manager::new().await.map_err(|e| {
        TransportError::NoBluetooth(format!(
            "cannot reach BlueZ over D-Bus (is the bluetooth service running?): {e}"
        ))
    })?;
    let adapters = manager.adapters().await.map_err(|e| {
        TransportError::NoBluetooth(format!(
            "cannot list Bluetooth adapters (is BlueZ running?): {e}"
        ))
    })?;
    adapters
        .into_iter()
        .next()
        .ok_or_else(|| TransportError::NoBluetooth("no Bluetooth adapter found".into()))
}

async fn scan_on(
    central: &Adapter,
    time: Duration,
) -> Result<Vec<(Found, Peripheral)>, TransportError> {
    central
        .start_scan(ScanFilter::default())
        .await
        .map_err(|e| bt_error("cannot scan", e))?;
    tokio::time::sleep(time).await;
    let _ = central.stop_scan().await;
    let mut out = Vec::new();
    for p in central
        .peripherals()
        .await
        .map_err(|e| bt_error("listing devices", e))?
    {
        let props = p.properties().await.ok().flatten();
        let Some(name) = props.as_ref().and_then(|p| p.local_name.clone()) else {
            continue;
        };
        out.push((
            Found {
                model: ble::model_from_name(&name),
                address: p.address().to_string(),
                name,
            },
            p,
        ));
    }
    Ok(out)
}

/// Scans for `time` and lists the named devices seen.
pub fn scan(time: Duration) -> Result<Vec<Found>, TransportError> {
    let rt = runtime()?;
    rt.block_on(async {
        let central = adapter().await?;
        Ok(scan_on(&central, time)
            .await?
            .into_iter()
            .map(|(f, _)| f)
            .collect())
    })
}

/// How to write a characteristic: with response where it offers that.
pub fn write_type(properties: CharPropFlags) -> WriteType {
    if properties.contains(CharPropFlags::WRITE) {
        WriteType::WithResponse
    } else {
        WriteType::WithoutResponse
    }
}

/// An open BLE link.
pub struct BleTransport {
    rt: tokio::runtime::Runtime,
    peripheral: Peripheral,
    write: btleplug::api::Characteristic,
    chars: Vec<Characteristic>,
    rx: mpsc::Receiver<Incoming>,
    /// For a BRIC: each record characteristic with its message tag.
    tags: Vec<(Uuid, u8)>,
    pending: Vec<u8>,
    outgoing: Vec<u8>,
    name: String,
}

impl BleTransport {
    /// Finds the device named `name` (scanning for up to 10 s) and connects.
    /// The host subscribes by writing GATT operation messages. Returns the
    /// transport and the family.
    pub fn connect(name: &str) -> Result<(Self, DeviceModel), TransportError> {
        let model = ble::model_from_name(name).ok_or_else(|| {
            bt_error(
                "unknown device name",
                format!("{name:?} matches no DistoX-BLE, SAP or BRIC name pattern"),
            )
        })?;
        let profile: &GattProfile =
            ble::profile(model).ok_or_else(|| bt_error("not a BLE family", format!("{model}")))?;
        let rt = runtime()?;
        let (tx, rx) = mpsc::channel();
        let (peripheral, write, chars) = rt.block_on(async {
            let central = adapter().await?;
            let found = scan_on(&central, Duration::from_secs(10)).await?;
            let (_, p) = found
                .into_iter()
                .find(|(f, _)| f.name == name || f.address.eq_ignore_ascii_case(name))
                .ok_or_else(|| TransportError::NoSuchDevice(format!("ble:{name}")))?;
            p.connect().await.map_err(|e| bt_error("connecting", e))?;
            p.discover_services()
                .await
                .map_err(|e| bt_error("discovering services", e))?;
            let chars = p.characteristics();
            let find = |u: &str| {
                let want = Uuid::parse_str(u).ok();
                chars.iter().find(|c| Some(c.uuid) == want).cloned()
            };
            let write = find(profile.write).ok_or_else(|| {
                bt_error("the device lacks its write characteristic", profile.write)
            })?;
            for s in profile.subscribe {
                find(s).ok_or_else(|| bt_error("the device lacks a characteristic", *s))?;
            }
            let mut stream = p
                .notifications()
                .await
                .map_err(|e| bt_error("notifications", e))?;
            let values = tx.clone();
            tokio::spawn(async move {
                while let Some(n) = stream.next().await {
                    if values.send(Incoming::Value(n.uuid, n.value)).is_err() {
                        break;
                    }
                }
            });
            // The link's end, from BlueZ's events: the device's Connected
            // going false, or the adapter powered off.
            let mut events = central
                .events()
                .await
                .map_err(|e| bt_error("watching the link", e))?;
            let id = p.id();
            tokio::spawn(async move {
                while let Some(e) = events.next().await {
                    let why = match e {
                        CentralEvent::DeviceDisconnected(d) if d == id => "the device disconnected",
                        CentralEvent::StateUpdate(CentralState::PoweredOff) => {
                            "the Bluetooth adapter was powered off"
                        }
                        _ => continue,
                    };
                    let _ = tx.send(Incoming::Lost(why));
                    break;
                }
            });
            // A drop before the watch began would go unseen.
            if !p.is_connected().await.unwrap_or(false) {
                return Err(TransportError::Disconnected(format!(
                    "ble:{name}: the device disconnected while connecting"
                )));
            }
            let chars = chars.into_iter().collect();
            Ok::<_, TransportError>((p, write, chars))
        })?;
        // Tags by characteristic, not by subscription order (which puts
        // Primary last).
        let tags = if model == DeviceModel::Bric {
            [
                (bric::PRIMARY, BricRecord::Primary),
                (bric::METADATA, BricRecord::Metadata),
                (bric::ERRORS, BricRecord::Errors),
            ]
            .iter()
            .filter_map(|(u, r)| Some((Uuid::parse_str(u).ok()?, r.tag())))
            .collect()
        } else {
            Vec::new()
        };
        Ok((
            BleTransport {
                rt,
                peripheral,
                write,
                chars,
                rx,
                tags,
                pending: Vec::new(),
                outgoing: Vec::new(),
                name: name.to_string(),
            },
            model,
        ))
    }
}

impl Transport for BleTransport {
    fn read(&mut self, buf: &mut [u8], timeout: Duration) -> Result<usize, TransportError> {
        if self.pending.is_empty() {
            // Let the runtime deliver notifications while we wait.
            let got = self.rt.block_on(async {
                let deadline = tokio::time::Instant::now() + timeout;
                loop {
                    match self.rx.try_recv() {
                        Ok(Incoming::Value(u, v)) => return Ok(Some((u, v))),
                        Ok(Incoming::Lost(why)) => return Err(why),
                        Err(mpsc::TryRecvError::Disconnected) => {
                            return Err("the notification stream ended");
                        }
                        Err(mpsc::TryRecvError::Empty) => {}
                    }
                    if tokio::time::Instant::now() >= deadline {
                        return Ok(None);
                    }
                    tokio::time::sleep(Duration::from_millis(2)).await;
                }
            });
            match got {
                Ok(Some((uuid, v))) => {
                    // A BRIC's records are told apart by their characteristic:
                    // the message starts with the record's tag (BricRecord::tag).
                    let msg = match self.tags.iter().find(|(t, _)| *t == uuid) {
                        Some((_, tag)) => [&[*tag][..], &v].concat(),
                        None => v,
                    };
                    // A value too long to frame is not one these devices
                    // send: said as a lost link, not cut short.
                    self.pending =
                        distox_protocol::framing::frame_message(&msg).ok_or_else(|| {
                            TransportError::Disconnected(format!(
                                "ble:{}: a notification of {} bytes (at most 255 are framed)",
                                self.name,
                                msg.len()
                            ))
                        })?;
                }
                Ok(None) => return Ok(0),
                Err(why) => {
                    return Err(TransportError::Disconnected(format!(
                        "ble:{}: {why}",
                        self.name
                    )));
                }
            }
        }
        let n = buf.len().min(self.pending.len());
        buf[..n].copy_from_slice(&self.pending[..n]);
        self.pending.drain(..n);
        Ok(n)
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), TransportError> {
        // (A BRIC takes ASCII commands on its control characteristic the same way.)
        self.outgoing.extend_from_slice(bytes);
        for msg in distox_protocol::framing::take_messages(&mut self.outgoing) {
            let name = &self.name;
            let refused = |c: &Characteristic, e: btleplug::Error| {
                bt_error(&format!("ble:{name}: writing characteristic {}", c.uuid), e)
            };
            let find = |u: &str| {
                let want = Uuid::parse_str(u).ok();
                self.chars
                    .iter()
                    .find(|c| Some(c.uuid) == want)
                    .cloned()
                    .ok_or_else(|| bt_error("the device lacks a characteristic", u))
            };
            let p = &self.peripheral;
            match HostMessage::decode(&msg).map_err(|e| bt_error("bad GATT operation", e))? {
                HostMessage::Command(b) => {
                    let c = &self.write;
                    self.rt
                        .block_on(p.write(c, &b, write_type(c.properties)))
                        .map_err(|e| refused(c, e))?;
                }
                HostMessage::Gatt(GattOp::Subscribe { characteristic }) => {
                    let c = find(&characteristic)?;
                    self.rt
                        .block_on(p.subscribe(&c))
                        .map_err(|e| bt_error("subscribing", e))?;
                }
                HostMessage::Gatt(GattOp::Write {
                    characteristic,
                    value,
                }) => {
                    let c = find(&characteristic)?;
                    self.rt
                        .block_on(p.write(&c, &value, write_type(c.properties)))
                        .map_err(|e| refused(&c, e))?;
                }
                // BlueZ exchanges the MTU when it connects; see `mtu`.
                HostMessage::Gatt(GattOp::RequestMtu(_)) => {}
            }
        }
        Ok(())
    }

    fn mtu(&self) -> Option<u16> {
        Some(self.peripheral.mtu())
    }

    fn framing(&self) -> Framing {
        Framing::LengthPrefixed
    }
}

impl Drop for BleTransport {
    /// Disconnects the device (for at most 2 s): BlueZ keeps a link up
    /// after its client has gone, and the device would not show to
    /// another host.
    fn drop(&mut self) {
        let p = &self.peripheral;
        let _ = self
            .rt
            .block_on(async { tokio::time::timeout(Duration::from_secs(2), p.disconnect()).await });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_with_response_where_the_characteristic_offers_it() {
        assert_eq!(
            write_type(CharPropFlags::WRITE | CharPropFlags::WRITE_WITHOUT_RESPONSE),
            WriteType::WithResponse
        );
        assert_eq!(
            write_type(CharPropFlags::WRITE_WITHOUT_RESPONSE),
            WriteType::WithoutResponse
        );
    }

    /// The BRIC's characteristics are 16-bit SIG UUIDs; every platform
    /// hands them out in the 128-bit form the profile spells, so matching
    /// is by value, never by a string's prefix.
    #[test]
    fn bric_short_uuids_match_in_their_128_bit_form() {
        use btleplug::api::bleuuid::uuid_from_u16;
        for (short, spelled) in [
            (0x58D0, bric::MEASUREMENT_SERVICE),
            (0x58D1, bric::PRIMARY),
            (0x58D2, bric::METADATA),
            (0x58D3, bric::ERRORS),
            (0x58D4, bric::LAST_TIME),
            (0x58E1, bric::CONTROL),
        ] {
            assert_eq!(Uuid::parse_str(spelled).ok(), Some(uuid_from_u16(short)));
        }
    }
}
