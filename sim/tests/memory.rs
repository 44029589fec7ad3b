//! The simulated device's data store, read with the protocol crate's own
//! reading of the documents (`distox_protocol::memory`): every shot the
//! device took is there, oldest first, with the bytes it encoded, hot
//! until a host acknowledges it; silent shots are stored but not hot; a
//! ring that wrapped holds the newest shots in order.

use std::time::Instant;

use distox_protocol::memory::{Layout, StoredKind, decode};
use distox_sim::device::{Device, DeviceConfig, encode_shot};
use distox_sim::scenario::ScenarioShot;

fn shots(n: usize) -> Vec<ScenarioShot> {
    (0..n)
        .map(|i| {
            ScenarioShot::splay(
                "1",
                0.5 + i as f64 * 0.017,
                (i as f64 * 37.3) % 360.0,
                ((i as f64 * 11.7) % 170.0) - 85.0,
            )
        })
        .collect()
}

/// The device's shots as the data store gives them back: measurement and
/// vector, and whether each is hot.
fn stored(d: &Device, layout: Layout) -> Vec<(Vec<u8>, Option<Vec<u8>>, bool)> {
    decode(layout, d.flash().bytes())
        .unwrap()
        .into_iter()
        .filter_map(|s| match s.kind {
            StoredKind::Shot {
                measurement,
                vector,
            } => Some((measurement.to_vec(), vector.map(|v| v.to_vec()), s.hot)),
            _ => None,
        })
        .collect()
}

fn encoded(model: distox_sim::Model, s: &[ScenarioShot]) -> Vec<(Vec<u8>, Option<Vec<u8>>)> {
    s.iter()
        .map(|s| {
            let (m, v) = encode_shot(model, s);
            (m.to_vec(), v.map(|v| v.to_vec()))
        })
        .collect()
}

#[test]
fn every_shot_an_x310_took_is_in_its_data_store_hot_until_acknowledged() {
    let now = Instant::now();
    let mut d = Device::new(DeviceConfig::new(distox_sim::Model::X310));
    let scenario = shots(30);
    d.load_shots(scenario.clone());
    // Ten shots while no host listens (hot), then silent mode on (`33`,
    // [ID2]): pending and new shots count as sent.
    for _ in 0..10 {
        d.take_shot(now);
    }
    let hot: Vec<bool> = stored(&d, Layout::X310).iter().map(|s| s.2).collect();
    assert_eq!(hot, vec![true; 10]);
    d.connect(now);
    d.handle_bytes(now, &[0x33]);
    for _ in 0..20 {
        d.take_shot(now);
    }
    let got = stored(&d, Layout::X310);
    let want = encoded(distox_sim::Model::X310, &scenario);
    assert_eq!(
        got.iter()
            .map(|s| (s.0.clone(), s.1.clone()))
            .collect::<Vec<_>>(),
        want
    );
    assert!(got.iter().all(|s| !s.2), "silent mode marks them sent");
}

#[test]
fn an_a3_acknowledged_shot_is_no_longer_hot() {
    let now = Instant::now();
    let mut d = Device::new(DeviceConfig::new(distox_sim::Model::A3));
    let scenario = shots(3);
    d.load_shots(scenario.clone());
    d.connect(now);
    for _ in 0..3 {
        d.take_shot(now);
    }
    // The first is in flight; ack it (seq bit clear: 0x55 [AI]).
    while d.poll_transmit().is_some() {}
    d.handle_bytes(now, &[0x55]);
    let got = stored(&d, Layout::A3);
    assert_eq!(
        got.iter().map(|s| s.2).collect::<Vec<_>>(),
        vec![false, true, true]
    );
    assert_eq!(
        got.iter()
            .map(|s| (s.0.clone(), s.1.clone()))
            .collect::<Vec<_>>(),
        encoded(distox_sim::Model::A3, &scenario)
    );
}

#[test]
fn a_ring_that_wrapped_holds_the_newest_shots_in_order() {
    let now = Instant::now();
    for (model, layout, most) in [
        (distox_sim::Model::X310, Layout::X310, 1008),
        (distox_sim::Model::A3, Layout::A3, 4095),
    ] {
        let mut d = Device::new(DeviceConfig::new(model));
        let n = most + 1500;
        let scenario = shots(n);
        d.load_shots(scenario.clone());
        d.connect(now);
        d.handle_bytes(now, &[0x33]);
        for _ in 0..n {
            d.take_shot(now);
        }
        let got = stored(&d, layout);
        let want = encoded(model, &scenario);
        // The newest, in order, ending with the last shot taken.
        assert!(
            got.len() > most - 56 && got.len() <= most,
            "{model:?}: {}",
            got.len()
        );
        let tail = &want[n - got.len()..];
        assert_eq!(
            got.iter()
                .map(|s| (s.0.clone(), s.1.clone()))
                .collect::<Vec<_>>(),
            tail,
            "{model:?}"
        );
    }
}
