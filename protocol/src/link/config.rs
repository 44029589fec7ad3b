//! The link's timing and retry settings, per device family.

use std::time::Duration;

use crate::command::Command;
use crate::model::DeviceModel;

/// Timing and retry settings. Use [`LinkConfig::for_model`]: the devices
/// differ (the table per family is in `firmware-notes/`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LinkConfig {
    /// How long to wait for a read's reply before sending it again.
    pub reply_timeout: Duration,
    /// How long to wait for a write's reply (its echo) before sending it
    /// again.
    pub write_timeout: Duration,
    /// How many times a command is sent before it fails.
    pub attempts: u32,
    /// A partial packet older than this is dropped: the device resends a
    /// whole packet every 5 s, so a stream that lost a byte realigns on the
    /// resend.
    pub resync_gap: Duration,
    /// SAP5 only: undo the firmware's spurious distance bit 16
    /// ([`crate::ble::sap5::correct_bit16`]). On by default; a per-device setting,
    /// since a later firmware may fix the bug (`firmware-notes/sap5.md`).
    pub sap5_bit16_fix: bool,
}

impl Default for LinkConfig {
    fn default() -> Self {
        LinkConfig {
            reply_timeout: Duration::from_millis(1000),
            write_timeout: Duration::from_millis(1000),
            attempts: 3,
            resync_gap: Duration::from_millis(1000),
            sap5_bit16_fix: true,
        }
    }
}

impl LinkConfig {
    /// The settings for a device family:
    ///
    /// | family | read reply | write reply | source |
    /// |---|---|---|---|
    /// | A3 | 3 s | 3 s | `firmware-notes/distox-a3.md` (TopoDroid polls 16 × 200 ms) |
    /// | X310 | 1 s | 1 s | Hedgehog's choice; the reply comes within one SPP round trip |
    /// | DistoX-BLE | 2 s | 5 s | TopoDroid, `dev/distox_ble/DistoXBLEComm.java` |
    /// | SAP5, SAP6, BRIC | – | – | no command has a reply |
    ///
    /// Each command is sent at most three times. A BRIC shot whose metadata
    /// or errors have not come after 2 s of silence is handed on with what
    /// came (the BRIC resends its three records after 2 s when one fails;
    /// `firmware-notes/bric4-bric5.md`).
    pub fn for_model(model: DeviceModel) -> Self {
        let (read, write) = match model {
            DeviceModel::A3 => (3000, 3000),
            DeviceModel::XBle => (2000, 5000),
            _ => (1000, 1000),
        };
        let resync = match model {
            DeviceModel::Bric => 2000,
            _ => 1000,
        };
        LinkConfig {
            reply_timeout: Duration::from_millis(read),
            write_timeout: Duration::from_millis(write),
            resync_gap: Duration::from_millis(resync),
            ..LinkConfig::default()
        }
    }

    /// How long to wait for the reply to `command`.
    pub fn timeout_for(&self, command: &Command) -> Duration {
        match command {
            Command::WriteMemory { .. } | Command::WriteBlock { .. } => self.write_timeout,
            _ => self.reply_timeout,
        }
    }
}
