//! What the benchmarks that report ratios to Qhull share: the reference
//! hull itself (`qhull-reference` feature; `None` without it) and the
//! figures' arithmetic. Included by `field.rs` and `live_shot.rs` through
//! `#[path]`.
#![allow(dead_code)]

use std::time::Duration;

/// Qhull on a turtle's points: the reference. `None` when the bench was
/// built without the `qhull-reference` feature.
#[cfg(feature = "qhull-reference")]
pub fn qhull(points: &[[f64; 3]]) -> Option<usize> {
    let qh = qhull::Qh::builder()
        .compute(true)
        .build_from_iter(points.iter().copied())
        .expect("qhull builds a turtle's hull");
    Some(qh.num_vertices())
}

/// Without the `qhull-reference` feature there is no reference.
#[cfg(not(feature = "qhull-reference"))]
pub fn qhull(_points: &[[f64; 3]]) -> Option<usize> {
    None
}

/// The `q` quantile of sorted figures (nearest rank).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// A duration in milliseconds.
pub fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}
