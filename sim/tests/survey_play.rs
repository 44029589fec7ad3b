//! The simulator plays survey files: a 17-field PMLS file with its
//! deleted shots and rolls, and a Polygon centreline's legs.

use distox_sim::survey::{read_scenario, scenario};

#[path = "../../tests/testdata_support/mod.rs"]
mod testdata_support;

use testdata_support::testdata;

#[cfg(target_os = "linux")]
#[test]
fn the_simulator_plays_a_17_field_file_deleted_shots_included() {
    use distox_protocol::DeviceModel;
    use distox_protocol::link::{Event, Link, LinkConfig};
    use distox_sim::setup::{Listen, Scenario, Sim, SimOptions, build};
    use std::io::{Read, Write};
    use std::os::fd::AsFd;
    use std::time::{Duration, Instant};

    let main = testdata("polygon/pmls/main.csv");
    let want = read_scenario(&main).unwrap();
    // As `hedgehog sim --survey FILE` builds it.
    let opts = SimOptions {
        model: distox_sim::Model::X310,
        firmware: None,
        scenario: Scenario::from_name(main.to_str().unwrap(), 1),
        interval: Duration::from_millis(5),
        speed: 1.0,
        faults: None,
        listen: Listen::Pty,
    };
    // A Polygon centreline plays too, its legs as shots.
    {
        let cave = testdata("polygon/example.cave");
        let cave = SimOptions {
            scenario: Scenario::from_name(cave.to_str().unwrap(), 1),
            ..opts.clone()
        };
        let Sim::Distox(runner) = build(&cave).unwrap() else {
            panic!("an X310 is a DistoX");
        };
        assert_eq!(runner.device().remaining(), 7);
    }
    let mut sim = build(&opts).unwrap();
    let Sim::Distox(runner) = &sim else {
        panic!("an X310 is a DistoX");
    };
    assert_eq!(runner.device().remaining(), 80, "deleted shots are played");
    let path = sim.describe();
    let stop = sim.stop_flag();
    let h = std::thread::spawn(move || sim.run());
    let mut port = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(&path)
        .unwrap();
    let mut link = Link::new(DeviceModel::X310, LinkConfig::default());
    let mut shots = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut buf = [0u8; 256];
    while shots.len() < 80 && Instant::now() < deadline {
        let mut fds = [nix::poll::PollFd::new(
            port.as_fd(),
            nix::poll::PollFlags::POLLIN,
        )];
        nix::poll::poll(&mut fds, nix::poll::PollTimeout::from(50u16)).unwrap();
        let now = Instant::now();
        if fds[0]
            .revents()
            .is_some_and(|r| r.contains(nix::poll::PollFlags::POLLIN))
        {
            let n = port.read(&mut buf).unwrap();
            link.handle_bytes(now, &buf[..n]);
        }
        link.handle_timeout(now);
        while let Some(e) = link.poll_event() {
            match e {
                Event::Shot { token, shot, .. } => {
                    shots.push(shot);
                    link.confirm(token).unwrap();
                }
                Event::Vector { token, .. } => link.confirm(token).unwrap(),
                _ => {}
            }
        }
        while let Some(t) = link.poll_transmit() {
            port.write_all(&t.bytes).unwrap();
        }
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let _ = h.join();
    assert_eq!(shots.len(), 80);
    for (got, w) in shots.iter().zip(&want) {
        assert_eq!(got.distance_m(), w.distance_m);
        let d = (got.azimuth_deg() - w.azimuth_deg).rem_euclid(360.0);
        assert!(
            d.min(360.0 - d) < 0.006,
            "{} vs {}",
            got.azimuth_deg(),
            w.azimuth_deg
        );
        assert!((got.inclination_deg() - w.inclination_deg).abs() < 0.006);
        // The measurement's coarse roll (1/256 of a turn); the vector has
        // the rest.
        let roll = got.roll_deg().expect("a DistoX sends its roll");
        let r = (roll - w.roll_deg).rem_euclid(360.0);
        assert!(r.min(360.0 - r) < 1.5, "roll {roll} vs {}", w.roll_deg);
    }
    // Shot 6 (deleted in TopoDroid) came through like the others.
    assert_eq!(shots[5].distance_m(), 2.932);
}

/// A survey file's shots as the device plays them: every row, the deleted
/// ones too, each with the roll its line gives (0 when it gives none or
/// the roll does not read).
#[test]
fn a_survey_file_is_played_with_its_rolls_and_its_deleted_shots() {
    let dir = std::env::temp_dir().join(format!("hedgehog-survey-play-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("1.csv");
    std::fs::write(
        &f,
        "1|1|0|1|2.0|10|5|33.5\n1|2|1||1.0|20|-5|44.5|1|1|1\n1|3|1||1.0|20|-5|x|1|1|1|1|1|1|1\n",
    )
    .unwrap();
    let text = std::fs::read_to_string(&f).unwrap();
    let s = survey_files::pmls::parse_pmls_trip(&f, &text).unwrap();
    let played = scenario(&s);
    let rolls: Vec<f64> = played.iter().map(|x| x.roll_deg).collect();
    assert_eq!(rolls, [33.5, 44.5, 0.0]);
    // The third row is deleted (status 1 in the 15-field layout): played.
    assert!(s.details[2].deleted);
    assert_eq!(played[2].to, None);
    assert_eq!(
        (
            played[2].distance_m,
            played[2].azimuth_deg,
            played[2].inclination_deg
        ),
        (1.0, 20.0, -5.0)
    );
    assert!(played.iter().all(|x| !x.backsight));

    // The 17-field example: 80 rows, shots 6 and 46 deleted, each played
    // with the roll in field 8 of its line.
    let main = testdata("polygon/pmls/main.csv");
    let played = read_scenario(&main).unwrap();
    assert_eq!(played.len(), 80);
    let rows = std::fs::read_to_string(testdata("polygon/pmls/1.csv")).unwrap();
    let rows: Vec<&str> = rows.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(rows.len(), 80);
    for (shot, row) in played.iter().zip(&rows) {
        let roll: f64 = row.split('|').nth(7).unwrap().parse().unwrap();
        assert_eq!(shot.roll_deg, roll, "{row}");
    }
    assert_eq!(played[0].roll_deg, 332.7158102485);

    // ferenc's 7-field rows give no roll: all 9,494 are played at 0.
    let ferenc = read_scenario(&testdata("pmls-ferenc/main.csv")).unwrap();
    assert_eq!(ferenc.len(), 9494);
    assert!(ferenc.iter().all(|x| x.roll_deg == 0.0));
}
