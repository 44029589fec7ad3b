//! `hedgehog devices`: the serial ports and the BLE devices around, with
//! the survey device each looks like.

use std::io::{self, Write};
use std::process::ExitCode;

use crate::cli::DevicesArgs;

/// Lists serial ports, then the BLE devices seen within `--scan` seconds.
pub fn run(args: DevicesArgs) -> anyhow::Result<ExitCode> {
    let DevicesArgs { scan } = args;
    let mut out = io::stdout().lock();
    match serialport::available_ports() {
        Ok(ports) if ports.is_empty() => writeln!(out, "serial: no ports found")?,
        Ok(ports) => {
            for p in ports {
                let looks = if p.port_name.contains("rfcomm") {
                    "a Bluetooth serial link (DistoX A3 or X310)"
                } else {
                    "a serial port"
                };
                writeln!(out, "serial  {:<24} {looks}", p.port_name)?;
            }
        }
        Err(e) => writeln!(out, "serial: cannot list ports: {e}")?,
    }
    out.flush()?;
    anyhow::ensure!(
        scan.is_finite() && (0.1..=600.0).contains(&scan),
        "--scan {scan}: give how long to look for BLE devices, from 0.1 to 600 seconds"
    );
    let secs = scan;
    match hedgehog::transport::ble::scan(std::time::Duration::from_secs_f64(secs)) {
        Ok(found) if found.is_empty() => writeln!(out, "ble: no devices seen in {secs} s")?,
        Ok(found) => {
            for f in found {
                let model = f
                    .model
                    .map_or("not a survey device".to_string(), |m| m.to_string());
                writeln!(out, "ble     {:<24} {:<18} {model}", f.name, f.address)?;
            }
        }
        Err(e) => writeln!(out, "ble: {:#}", anyhow::Error::from(e))?,
    }
    Ok(ExitCode::SUCCESS)
}
