//! Which device a short conversation (`hedgehog calibrate`, `hedgehog
//! memory`) talks to: `--device`, `--tcp`, `--ble` or a simulator started
//! in this process (`--sim`), opened through the calibration link.

use anyhow::{Context, bail};
use distox_protocol::DeviceModel;
use hedgehog::calibration::CalibrationLink;
use hedgehog::transport::Address;

/// Which device to talk to.
#[derive(clap::Args)]
pub struct DeviceChoice {
    /// A serial device: /dev/rfcommN, a simulator's /dev/pts/N.
    #[arg(long, value_name = "PATH")]
    pub device: Option<String>,
    /// A simulator's TCP listener.
    #[arg(long, value_name = "ADDR")]
    pub tcp: Option<String>,
    /// A BLE device by name (DistoXBLE-…, BRIC4_…).
    #[arg(long, value_name = "NAME")]
    pub ble: Option<String>,
    /// A simulated A3 or X310 started in this process (default scenario:
    /// calibration-session, 56 real readings played once calibration mode is on).
    #[arg(long, value_name = "SCENARIO", num_args = 0..=1, default_missing_value = "calibration-session")]
    pub sim: Option<String>,
    /// Speed-up factor for --sim.
    #[arg(long, default_value_t = 50.0)]
    pub speed: f64,
    /// Device model: a3, x310, xble (a DistoX: calibrate, memory), bric (memory).
    #[arg(long, default_value = "x310")]
    pub model: DeviceModel,
}

/// A device opened for calibration, with the simulator behind it when
/// `--sim` started one.
pub struct Opened {
    pub link: CalibrationLink,
    _sim: Option<hedgehog::sim_device::RunningSim>,
}

pub fn open_device(d: &DeviceChoice) -> anyhow::Result<Opened> {
    let named = [
        d.device.is_some(),
        d.tcp.is_some(),
        d.ble.is_some(),
        d.sim.is_some(),
    ];
    if named.iter().filter(|n| **n).count() > 1 {
        bail!("name one device: --device, --tcp, --ble or --sim");
    }
    let (address, sim) = if let Some(p) = &d.device {
        (Address::Serial(p.clone()), None)
    } else if let Some(a) = &d.tcp {
        (Address::Tcp(a.clone()), None)
    } else if let Some(n) = &d.ble {
        (Address::Ble(n.clone()), None)
    } else if let Some(scenario) = &d.sim {
        if d.model == DeviceModel::XBle {
            bail!(
                "--sim plays the classic devices on a pseudo-terminal; the simulated DistoX-BLE speaks over TCP: run `hedgehog sim --model xble --listen 127.0.0.1:7777 --calibration` and give --tcp 127.0.0.1:7777 --model xble"
            );
        }
        let sim = hedgehog::sim_device::SimDevice::new(scenario, d.speed, None)
            .listen(d.model)
            .with_context(|| format!("starting the simulated device ({scenario})"))?;
        let path = sim.path().to_string();
        (Address::Serial(path), Some(sim.start_alone()))
    } else {
        bail!("say which device: --device PATH, --tcp ADDR, --ble NAME or --sim");
    };
    let link = CalibrationLink::open(&address, d.model)
        .with_context(|| format!("connecting to {}", address.describe()))?;
    Ok(Opened { link, _sim: sim })
}
