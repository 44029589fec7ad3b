//! Packet-in to ack-out latency with the real SQLite file: a measurement
//! packet goes into the link, the shot is committed by the store thread
//! (WAL, synchronous=FULL, one transaction), the token is confirmed and the
//! ack byte comes out. Criterion measures the mean and median; the run also
//! prints the p50/p99/max of every single packet it timed.
//!
//! `cargo bench --bench ack_latency`

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use distox_protocol::DeviceModel;
use distox_protocol::link::{Event, Link, LinkConfig};
use distox_protocol::packet::Measurement;
use hedgehog::store::writer::StoreWriter;
use hedgehog::store::{NewShot, now_utc};

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("hedgehog-bench-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (writer, thread) = StoreWriter::spawn(&dir.join("bench.sqlite")).unwrap();
    let (device, trip) = writer
        .call(|s| {
            (
                s.device_or_new(DeviceModel::A3, "bench").unwrap(),
                s.trip_for_logging("bench").unwrap(),
            )
        })
        .unwrap();
    let mut link = Link::new(DeviceModel::A3, LinkConfig::default());
    let samples = Arc::new(Mutex::new(Vec::<Duration>::new()));
    let mut seq = false;
    let mut mm = 1000u32;
    let mut group = c.benchmark_group("ack_latency");
    group
        .sample_size(200)
        .measurement_time(Duration::from_secs(20));
    let s2 = samples.clone();
    group.bench_function("packet_in_to_ack_out", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                mm = mm % 90_000 + 7;
                seq = !seq;
                let packet = Measurement {
                    seq,
                    distance_raw: mm,
                    azimuth_raw: mm as u16,
                    inclination_raw: 100,
                    roll_raw: 0,
                }
                .encode();
                let start = Instant::now();
                link.handle_bytes(start, &packet);
                let Some(Event::Shot {
                    token,
                    id,
                    shot,
                    suspect,
                }) = link.poll_event()
                else {
                    panic!("no shot")
                };
                let dedupe = token.dedupe_state().clone();
                writer
                    .call(move |s| {
                        let at = now_utc();
                        s.store_shot(&NewShot {
                            trip,
                            device: Some(device),
                            link_shot: Some(id),
                            received_at: &at,
                            shot: &shot,
                            suspect,
                            scan_run: None,
                            dedupe: Some(&dedupe),
                            journal: &[],
                            leg_at_s: None,
                            leg_held: false,
                        })
                        .unwrap()
                    })
                    .unwrap();
                link.confirm(token).unwrap();
                let ack = link.poll_transmit().expect("ack");
                let took = start.elapsed();
                assert_eq!(ack.bytes.len(), 1);
                total += took;
                s2.lock().unwrap().push(took);
            }
            total
        })
    });
    group.finish();
    let mut v = samples.lock().unwrap().clone();
    v.sort();
    let q = |p: f64| v[((v.len() as f64 - 1.0) * p).round() as usize];
    println!(
        "ack_latency over {} packets: p50 {:.3} ms, p99 {:.3} ms, max {:.3} ms",
        v.len(),
        q(0.50).as_secs_f64() * 1e3,
        q(0.99).as_secs_f64() * 1e3,
        q(1.0).as_secs_f64() * 1e3
    );
    drop(writer);
    thread.join();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bench);
criterion_main!(benches);
