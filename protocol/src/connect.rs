//! What the host does, in order, from the moment a link to a device is open
//! until shots flow: one documented list of steps per device family.
//!
//! [`connect_steps`] gives the list; the daemon carries it out (GATT steps
//! through its transport, operations through [`crate::link::Link`]) and the
//! simulated devices are tested against it. Every byte a step sends is in
//! the family's command table in `firmware-notes/`, with its source. This
//! module does no I/O and keeps no state.
//!
//! | family | steps | why |
//! |---|---|---|
//! | A3 | read 0xE000 (firmware), 0x8000 (mode byte), 0x8008 (serial) with `38 lo hi` | \[AI\]: memory read is the 3-byte `0x38` command |
//! | X310 | read 0xE000, the status word (address by firmware), 0x8008 with `38 lo hi` | \[ID2\]; status address from TopoDroid `DeviceX310Details` |
//! | DistoX-BLE | subscribe notify; ask MTU 247; read 0xE000, 0xE004, 0xC044 with framed `3D lo hi 04` | \[XB\]: `0x38` alone is the laser trigger and memory is read with `0x3D`; TopoDroid `DistoXBLEComm` reads the same three addresses. No serial read: 0x8008 is not in \[XB\]'s memory map |
//! | SAP5 | subscribe notify; nothing is written | SAP5 firmware acts on no command (`furbrain/SAP5`) |
//! | SAP6 | subscribe the leg characteristic; nothing is written until a leg is acked | CaveBLE `caveble.py`: one-byte commands only, no memory |
//! | BRIC | subscribe Metadata, then Errors; write Last Time (the newest stored shot's time, when there is one); subscribe Primary last | \[BR\]: sending starts once Primary is subscribed and records of characteristics not yet subscribed are skipped; Last Time moves the sync point, so shots confirmed by the BLE stack but never stored come again. TopoDroid `BricComm` also subscribes Primary last |

use crate::ble::bric::{self, BricTime};
use crate::ble::gatt::GattOp;
use crate::ble::{sap5, sap6, xble};
use crate::model::DeviceModel;
use crate::ops::Operation;

/// The MTU Hedgehog asks for on DistoX-BLE (`firmware-notes/distox-ble.md`):
/// the 52-byte coefficient block then moves in one write.
pub const XBLE_MTU: u16 = 247;

/// One step of a connect sequence.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum ConnectStep {
    /// Enable notifications or indications on this characteristic.
    Subscribe(&'static str),
    /// Ask the BLE stack for this ATT MTU.
    RequestMtu(u16),
    /// Write the BRIC's Last Time characteristic.
    WriteLastTime(BricTime),
    /// Run an operation through the link (memory reads).
    Operation(Operation),
}

impl ConnectStep {
    /// The GATT operation this step is, or `None` for a link operation.
    pub fn gatt(&self) -> Option<GattOp> {
        Some(match self {
            ConnectStep::Subscribe(c) => GattOp::Subscribe {
                characteristic: (*c).to_string(),
            },
            ConnectStep::RequestMtu(m) => GattOp::RequestMtu(*m),
            ConnectStep::WriteLastTime(t) => GattOp::Write {
                characteristic: bric::LAST_TIME.to_string(),
                value: bric::encode_last_time(*t),
            },
            ConnectStep::Operation(_) => return None,
        })
    }
}

/// What the host knows before it connects.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ConnectContext {
    /// BRIC: the time of the newest shot already stored from this device.
    pub bric_last_stored: Option<BricTime>,
}

/// The steps for `model`, in order (see the module table).
pub fn connect_steps(model: DeviceModel, context: ConnectContext) -> Vec<ConnectStep> {
    use ConnectStep::*;
    match model {
        DeviceModel::A3 | DeviceModel::X310 => vec![
            Operation(crate::ops::Operation::FirmwareVersion),
            Operation(crate::ops::Operation::Status),
            Operation(crate::ops::Operation::SerialNumber),
        ],
        DeviceModel::XBle => vec![
            Subscribe(xble::NOTIFY),
            RequestMtu(XBLE_MTU),
            Operation(crate::ops::Operation::FirmwareVersion),
            Operation(crate::ops::Operation::HardwareVersion),
            Operation(crate::ops::Operation::Status),
        ],
        DeviceModel::Sap5 => vec![Subscribe(sap5::NOTIFY)],
        DeviceModel::Sap6 => vec![Subscribe(sap6::LEG)],
        DeviceModel::Bric => {
            let mut v = vec![Subscribe(bric::METADATA), Subscribe(bric::ERRORS)];
            v.extend(context.bric_last_stored.map(WriteLastTime));
            v.push(Subscribe(bric::PRIMARY));
            v
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_subscription_is_in_the_gatt_profile() {
        for model in [
            DeviceModel::XBle,
            DeviceModel::Sap5,
            DeviceModel::Sap6,
            DeviceModel::Bric,
        ] {
            let p = crate::ble::profile(model).unwrap();
            let subs: Vec<_> = connect_steps(model, ConnectContext::default())
                .into_iter()
                .filter_map(|s| match s {
                    ConnectStep::Subscribe(c) => Some(c),
                    _ => None,
                })
                .collect();
            assert_eq!(subs, p.subscribe, "{model}");
        }
    }
}
