//! Makes the bundled recordings in `sim/recordings/` from the real data in
//! the repository's `testdata/` (see `testdata/SOURCES.md`):
//! `cargo run -p distox-sim --example make_recordings`.

use std::path::Path;
use std::time::Duration;

use distox_sim::Model;
use distox_sim::device::{CalibrationReading, DeviceConfig};
use distox_sim::record::{RecordSpec, record};
use distox_sim::survey::read_scenario;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let data = root.join("../testdata");
    let out = root.join("recordings");
    std::fs::create_dir_all(&out)?;

    let shots = read_scenario(&data.join("pmls-ferenc/main.csv"))?;
    let spec = RecordSpec {
        config: DeviceConfig::new(Model::X310),
        shots,
        calibration: vec![],
        interval: Duration::from_millis(1500),
        header: vec![
            ("source".into(), "PMLS ferenc survey (pmls4matlab testdata/ferenc, commit 243dd30, GPL-3.0) rebuilt as an X310 stream by distox-sim, one shot per row, 1.5 s apart".into()),
            ("declination".into(), "0.0 (from main.csv; not applied to the readings)".into()),
        ],
    };
    let mut f = std::io::BufWriter::new(std::fs::File::create(out.join("ferenc-x310.dxlog"))?);
    record(&spec).write(&mut f)?;

    let text = std::fs::read_to_string(data.join("calibration/set1.csv"))?;
    let mut readings = Vec::new();
    for line in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let v: Vec<i16> = line
            .split(',')
            .map(|x| x.trim().parse())
            .collect::<Result<_, _>>()?;
        readings.push(CalibrationReading {
            g: [v[0], v[1], v[2]],
            m: [v[3], v[4], v[5]],
        });
    }
    let spec = RecordSpec {
        config: DeviceConfig::new(Model::X310),
        shots: vec![],
        calibration: readings,
        interval: Duration::from_secs(4),
        header: vec![(
            "source".into(),
            "56 real DistoX calibration readings (SexyTopo CalibrationCalculatorTest, commit 7e684cf, GPL-3.0) played as an X310 calibration session by distox-sim".into(),
        )],
    };
    let mut f = std::io::BufWriter::new(std::fs::File::create(out.join("calibration-x310.dxlog"))?);
    record(&spec).write(&mut f)?;
    let cave = distox_sim::synthetic::CaveSpec {
        seed: 7,
        stations: 3,
        side_stations: 0,
        splays_per_station: 200,
        ..Default::default()
    }
    .generate()?;
    let spec = RecordSpec {
        config: DeviceConfig::new(Model::X310),
        shots: cave.shots,
        calibration: vec![],
        interval: Duration::from_millis(1500),
        header: vec![(
            "source".into(),
            "synthetic scan session: distox-sim's synthetic cave (seed 7, 3 stations, 200 splays each, good quality), legs as triple shots, one shot every 1.5 s".into(),
        )],
    };
    let mut f = std::io::BufWriter::new(std::fs::File::create(
        out.join("synthetic-scan-x310.dxlog"),
    )?);
    record(&spec).write(&mut f)?;
    println!("wrote {}", out.display());
    Ok(())
}
