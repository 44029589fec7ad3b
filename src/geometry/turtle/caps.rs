//! The gaps in a turtle's sampling: its largest empty caps of directions,
//! kept up to date splay by splay.

use glam::DVec3;

use super::*;

impl Turtle {
    /// Gaps in the sampling: the largest empty spherical caps among the
    /// splay directions (no splay within the cap), largest first, as (solid
    /// angle in steradians, direction of the cap's centre); at most `max`,
    /// not overlapping. A cap holding the zero-shot direction is the wall,
    /// not a gap, and is left out.
    pub fn empty_caps(&self, max: usize) -> Vec<(f64, DVec3)> {
        if !self
            .splays
            .iter()
            .any(|(_, p)| self.hull.vertices()[*p] != DVec3::ZERO)
        {
            return Vec::new();
        }
        // The nearest splay's angle (as a cosine) for a fixed spread of
        // probe directions.
        let probes = cap_probes();
        let mut nearest: Vec<(f64, DVec3)> = self
            .cap_nearest()
            .iter()
            .zip(&probes.dirs)
            .map(|(&c, &p)| (c, p))
            .collect();
        let mut out = Vec::new();
        while out.len() < max {
            let Some(&(cos, centre)) = nearest.iter().min_by(|a, b| a.0.total_cmp(&b.0)) else {
                break;
            };
            let cos = cos.clamp(-1.0, 1.0);
            if cos >= 0.9999 {
                break;
            }
            let sr = 2.0 * std::f64::consts::PI * (1.0 - cos);
            let wall = self.zero_shot.is_some_and(|z| z.dot(centre) >= cos);
            if !wall {
                out.push((sr, centre));
            }
            // Probes inside this cap cannot centre another.
            nearest.retain(|(_, p)| p.dot(centre) < cos);
        }
        out
    }

    /// Per probe of [`cap_probes`]: the cosine of the angle to the nearest
    /// splay direction (−1 with none), worked out once and then kept up to
    /// date splay by splay ([`Turtle::add_splay`]).
    fn cap_nearest(&self) -> &[f64] {
        self.cap_nearest.get_or_init(|| {
            let mut nearest = vec![-1.0; cap_probes().dirs.len()];
            for (_, p) in &self.splays {
                nearest_with(&mut nearest, self.hull.vertices()[*p]);
            }
            nearest
        })
    }

    /// Works out what [`Turtle::empty_caps`] needs now rather than at its
    /// first call (a solid does, so that the first shot after a field is
    /// built costs what the others do).
    pub(in crate::geometry) fn prepare_caps(&self) {
        self.cap_nearest();
    }
}

/// The probe directions of [`Turtle::empty_caps`], made once, by
/// coordinate so that the nearest-splay sweep runs on whole lanes.
pub(super) struct CapProbes {
    dirs: Vec<DVec3>,
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

pub(super) fn cap_probes() -> &'static CapProbes {
    static PROBES: std::sync::OnceLock<CapProbes> = std::sync::OnceLock::new();
    PROBES.get_or_init(|| {
        let dirs = sphere_directions(1500);
        CapProbes {
            x: dirs.iter().map(|d| d.x).collect(),
            y: dirs.iter().map(|d| d.y).collect(),
            z: dirs.iter().map(|d| d.z).collect(),
            dirs,
        }
    })
}

/// Takes splay direction `d` into every probe's nearest cosine (the
/// station's own point, the zero vector, is no splay direction). The dot
/// product is `DVec3::dot`'s, term by term in its order, and the maximum
/// `f64::max`, so the result is the same bit for bit in whatever order
/// the splays come.
pub(super) fn nearest_with(nearest: &mut [f64], d: DVec3) {
    if d == DVec3::ZERO {
        return;
    }
    let p = cap_probes();
    for (((n, x), y), z) in nearest.iter_mut().zip(&p.x).zip(&p.y).zip(&p.z) {
        *n = n.max((d.x * x) + (d.y * y) + (d.z * z));
    }
}

/// A fixed spread of unit directions (a Fibonacci sphere).
pub fn sphere_directions(n: usize) -> Vec<DVec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            DVec3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}
