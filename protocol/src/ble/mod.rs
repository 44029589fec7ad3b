//! The BLE framings, as codecs onto the same [`crate::shot::Shot`].
//!
//! - [`xble`]: DistoX-BLE, X310 packets in 17-byte notifications; driven by
//!   [`crate::link::Link`] like the classic link.
//! - [`sap5`]: SAP5, plain 8-byte packets, no ack; also driven by `Link`.
//! - [`sap6`]: SAP6 / DiscoX, float records, ack `0x55 + seq`; driven by
//!   `Link`.
//! - [`bric`]: BRIC4 / BRIC5, their own records on three characteristics;
//!   [`bric::BricDecoder`].
//!
//! GATT service and characteristic UUIDs and advertised-name patterns live
//! here so the app's BLE transport needs no protocol knowledge of its own;
//! [`gatt`] spells the GATT operations (subscribe, write a named
//! characteristic, MTU) as messages so that a message transport (the
//! simulator over TCP) carries them the way the BLE stack does. The order of
//! the steps at connect is [`crate::connect`]'s. Nothing here talks to a
//! Bluetooth stack.

pub mod bric;
pub mod gatt;
pub mod sap5;
pub mod sap6;
pub mod xble;

use crate::model::DeviceModel;

/// The GATT layout the transport must use for a device family.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GattProfile {
    /// The family.
    pub model: DeviceModel,
    /// The primary service.
    pub service: &'static str,
    /// Characteristics to subscribe to (notify or indicate), in the order
    /// [`crate::connect::connect_steps`] subscribes them.
    pub subscribe: &'static [&'static str],
    /// The characteristic commands and acks are written to.
    pub write: &'static str,
    /// Advertised-name prefixes that identify the family.
    pub name_prefixes: &'static [&'static str],
}

/// Nordic UART service used by DistoX-BLE and SAP5.
pub const NUS_SERVICE: &str = "6e400001-b5a3-f393-e0a9-e50e24dcca9e";

/// The GATT profiles of every BLE family, for discovery and connection.
pub const PROFILES: [GattProfile; 4] = [
    GattProfile {
        model: DeviceModel::XBle,
        service: NUS_SERVICE,
        subscribe: &[xble::NOTIFY],
        write: xble::WRITE,
        name_prefixes: &["DistoXBLE"],
    },
    GattProfile {
        model: DeviceModel::Sap5,
        service: NUS_SERVICE,
        subscribe: &[sap5::NOTIFY],
        write: sap5::WRITE,
        name_prefixes: &["Shetland_", "SAP5_"],
    },
    GattProfile {
        model: DeviceModel::Sap6,
        service: sap6::SERVICE,
        subscribe: &[sap6::LEG],
        write: sap6::COMMAND,
        name_prefixes: &["SAP6_", "SAP_", "discox_"],
    },
    GattProfile {
        model: DeviceModel::Bric,
        service: bric::MEASUREMENT_SERVICE,
        // Primary last: the BRIC starts sending once Primary is subscribed
        // and skips records of characteristics not subscribed yet [BR].
        subscribe: &[bric::METADATA, bric::ERRORS, bric::PRIMARY],
        write: bric::CONTROL,
        name_prefixes: &["BRIC4_", "BRIC5_", "BRIC5-"],
    },
];

/// The family an advertised name suggests, if any. Classic names
/// (`DistoX`, `DistoX-xxxx`) are recognised too, for the device list.
pub fn model_from_name(name: &str) -> Option<DeviceModel> {
    for p in PROFILES {
        if p.name_prefixes.iter().any(|pre| name.starts_with(pre)) {
            return Some(p.model);
        }
    }
    if name == "DistoX" {
        Some(DeviceModel::A3)
    } else if name.starts_with("DistoX-") {
        Some(DeviceModel::X310)
    } else {
        None
    }
}

/// The GATT profile for a BLE family.
pub fn profile(model: DeviceModel) -> Option<&'static GattProfile> {
    PROFILES.iter().find(|p| p.model == model)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_map_to_families() {
        assert_eq!(model_from_name("DistoXBLE-1234"), Some(DeviceModel::XBle));
        assert_eq!(model_from_name("Shetland_07"), Some(DeviceModel::Sap5));
        assert_eq!(model_from_name("SAP6_AB12"), Some(DeviceModel::Sap6));
        assert_eq!(model_from_name("discox_3"), Some(DeviceModel::Sap6));
        assert_eq!(model_from_name("BRIC4_0039"), Some(DeviceModel::Bric));
        assert_eq!(model_from_name("DistoX-2017"), Some(DeviceModel::X310));
        assert_eq!(model_from_name("DistoX"), Some(DeviceModel::A3));
        assert_eq!(model_from_name("Phone"), None);
    }

    #[test]
    fn sap5_and_xble_characteristics_are_swapped() {
        let x = profile(DeviceModel::XBle).unwrap();
        let s = profile(DeviceModel::Sap5).unwrap();
        assert_eq!(x.write, s.subscribe[0]);
        assert_eq!(s.write, x.subscribe[0]);
    }
}
