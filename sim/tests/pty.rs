//! The simulated device on a real pseudo-terminal: a host opens the
//! `/dev/pts/N` path as it would open `/dev/rfcomm0`, closes it with a
//! packet unacknowledged, reopens it, and gets that packet again, which its
//! link recognises. Also a TCP listener taking the next connection.
#![cfg(target_os = "linux")]

use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::os::fd::AsFd;
use std::time::{Duration, Instant};

use distox_protocol::DeviceModel;
use distox_protocol::link::{Event, Link, LinkConfig};
use distox_sim::device::{Device, DeviceConfig};
use distox_sim::run::{Pacing, PresenceWatch, Runner};
use distox_sim::scenario::ScenarioShot;
use distox_sim::transport::{Endpoint, PtyEndpoint, TcpEndpoint};
use nix::poll::{PollFd, PollFlags, PollTimeout, poll};

fn shots(n: usize) -> Vec<ScenarioShot> {
    (0..n)
        .map(|i| ScenarioShot::splay("1", 1.0 + i as f64 * 0.1, i as f64 * 7.0, 3.0))
        .collect()
}

type Started = (
    String,
    std::sync::Arc<std::sync::atomic::AtomicBool>,
    std::sync::Arc<PresenceWatch>,
    std::thread::JoinHandle<distox_sim::run::RunSummary>,
);

fn start(endpoint: Box<dyn Endpoint>, n: usize) -> Started {
    let mut device = Device::new(DeviceConfig::new(distox_sim::Model::X310));
    device.load_shots(shots(n));
    let pacing = Pacing::Every {
        interval: Duration::from_millis(20),
        speed: 1.0,
    };
    let mut runner = Runner::new(device, endpoint, pacing, None);
    let stop = runner.stop_flag();
    let watch = runner.presence_watch();
    let at = runner.describe();
    // It stops by itself once every shot is taken and acknowledged.
    let h = std::thread::spawn(move || {
        runner
            .run(|d| d.remaining() == 0 && d.unsent() == 0)
            .expect("runner")
    });
    (at, stop, watch, h)
}

/// Waits (at most 20 s) for the device to finish by itself, every ack
/// taken in, then stops it whatever it holds.
fn finish(
    stop: &std::sync::atomic::AtomicBool,
    handle: std::thread::JoinHandle<distox_sim::run::RunSummary>,
) -> distox_sim::run::RunSummary {
    let end = Instant::now() + Duration::from_secs(20);
    while !handle.is_finished() && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(10));
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    handle.join().unwrap()
}

/// Waits until the device has seen the host leave (its end closed), so the
/// reopening is a new connection to it, however slow the machine.
fn until_the_device_sees_the_host_gone(watch: &PresenceWatch) {
    let end = Instant::now() + Duration::from_secs(20);
    while watch.connected() {
        assert!(
            Instant::now() < end,
            "the device still sees the host 20 s after it closed its end ({} connections)",
            watch.connections()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Reads from the host side until `want` data packets were handed on, or
/// the deadline; acks each one unless `ack` says not to.
fn host_read<S: Read + Write + AsFd>(
    s: &mut S,
    link: &mut Link,
    want: usize,
    mut ack: impl FnMut(usize) -> bool,
    got: &mut Vec<Vec<u8>>,
) {
    let deadline = Instant::now() + Duration::from_secs(20);
    let start = got.len();
    let mut buf = [0u8; 256];
    while got.len() - start < want && Instant::now() < deadline {
        let mut fds = [PollFd::new(s.as_fd(), PollFlags::POLLIN)];
        poll(&mut fds, PollTimeout::from(50u16)).unwrap();
        let now = Instant::now();
        if fds[0]
            .revents()
            .is_some_and(|r| r.contains(PollFlags::POLLIN))
        {
            let n = s.read(&mut buf).unwrap();
            link.handle_bytes(now, &buf[..n]);
        }
        link.handle_timeout(now);
        while let Some(e) = link.poll_event() {
            let (token, raw) = match e {
                Event::Shot { token, shot, .. } => (token, shot.raw),
                Event::Vector { token, raw, .. } => (token, raw.to_vec()),
                _ => continue,
            };
            let i = got.len();
            got.push(raw);
            if ack(i) {
                link.confirm(token).unwrap();
            } else {
                // Stored, but the ack never leaves: the crash case.
                let _ = link.confirm(token);
                while link.poll_transmit().is_some() {}
            }
        }
        while let Some(t) = link.poll_transmit() {
            s.write_all(&t.bytes).unwrap();
        }
    }
}

fn open_pty(path: &str) -> File {
    OpenOptions::new()
        .read(true)
        .write(true)
        .open(path)
        .expect("open the pty like a serial port")
}

#[test]
fn pty_reopen_resends_the_unacknowledged_packet_once() {
    let (path, stop, watch, handle) = start(Box::new(PtyEndpoint::open().unwrap()), 10);
    assert!(path.starts_with("/dev/pts/"), "{path}");
    let mut link = Link::new(DeviceModel::X310, LinkConfig::default());
    let mut got = Vec::new();
    {
        let mut port = open_pty(&path);
        // Six packets (three shots); the sixth is stored but not acked.
        host_read(&mut port, &mut link, 6, |i| i != 5, &mut got);
        assert_eq!(got.len(), 6);
    } // the host program closes the port
    until_the_device_sees_the_host_gone(&watch);
    let mut port = open_pty(&path);
    link.reconnected(Instant::now());
    host_read(&mut port, &mut link, 14, |_| true, &mut got);
    let summary = finish(&stop, handle);
    assert_eq!(
        got.len(),
        20,
        "10 shots × (measurement + vector), none doubled"
    );
    assert!(
        link.stats().duplicates >= 1,
        "the resend after reopening was recognised"
    );
    assert_eq!(summary.unsent, 0);
    assert!(summary.connections >= 2);
}

#[test]
fn tcp_listener_takes_the_next_connection() {
    let ep = TcpEndpoint::bind("127.0.0.1:0").unwrap();
    let (addr, stop, watch, handle) = start(Box::new(ep), 6);
    let mut link = Link::new(DeviceModel::X310, LinkConfig::default());
    let mut got = Vec::new();
    {
        let mut s = std::net::TcpStream::connect(&addr).unwrap();
        host_read(&mut s, &mut link, 4, |i| i != 3, &mut got);
    }
    until_the_device_sees_the_host_gone(&watch);
    let mut s = std::net::TcpStream::connect(&addr).unwrap();
    link.reconnected(Instant::now());
    host_read(&mut s, &mut link, 8, |_| true, &mut got);
    let summary = finish(&stop, handle);
    assert_eq!(got.len(), 12);
    assert_eq!(summary.unsent, 0);
    assert!(link.stats().duplicates >= 1);
}

/// The arrival times of the first `n` measurement packets a host reads
/// from a device shooting every 100 ms that was switched on 600 ms before
/// the host connected, acking each packet.
fn first_arrivals(wait_for_host: bool, n: usize) -> Vec<Instant> {
    let ep = TcpEndpoint::bind("127.0.0.1:0").unwrap();
    let mut device = Device::new(DeviceConfig::new(distox_sim::Model::X310));
    device.load_shots(shots(n + 4));
    let pacing = Pacing::Every {
        interval: Duration::from_millis(100),
        speed: 1.0,
    };
    let mut runner = Runner::new(device, Box::new(ep), pacing, None);
    let stop = runner.stop_flag();
    let addr = runner.describe();
    let h = std::thread::spawn(move || {
        if wait_for_host {
            runner.wait_for_host().expect("wait");
        }
        runner.run(|d| d.remaining() == 0 && d.unsent() == 0)
    });
    // The device is on and the surveyor could shoot; no host yet.
    std::thread::sleep(Duration::from_millis(600));
    let mut s = std::net::TcpStream::connect(&addr).unwrap();
    let mut link = Link::new(DeviceModel::X310, LinkConfig::default());
    let mut got = Vec::new();
    let mut at = Vec::new();
    while at.len() < n {
        let before = got.len();
        host_read(&mut s, &mut link, 1, |_| true, &mut got);
        assert!(
            got.len() > before,
            "no packet within 20 s ({} read)",
            got.len()
        );
        // Measurement packets (type 1) only, not the vectors.
        if got.last().is_some_and(|p| p[0] & 0x3f == 1) {
            at.push(Instant::now());
        }
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    drop(s);
    let _ = h.join();
    at
}

/// Guards `hedgehog sim --start-on-connect` (`Runner::wait_for_host`): a
/// device whose surveyor waits for the host sends its first shots at the
/// surveyor's pace from the connection on, not as a burst of the shots
/// taken before it.
#[test]
fn a_surveyor_who_waits_for_the_host_sends_no_burst_at_connection() {
    let gaps = |at: &[Instant]| -> Vec<Duration> { at.windows(2).map(|w| w[1] - w[0]).collect() };
    let waited = gaps(&first_arrivals(true, 5));
    assert!(
        waited.iter().all(|g| *g >= Duration::from_millis(50)),
        "shots 100 ms apart came closer: {waited:?}"
    );
    // Without the wait, the shots taken before the host came wait in the
    // device and come one right after another's ack: the test above can
    // fail.
    let burst = gaps(&first_arrivals(false, 5));
    assert!(
        burst.iter().any(|g| *g < Duration::from_millis(50)),
        "no burst of the shots taken before the host: {burst:?}"
    );
}
