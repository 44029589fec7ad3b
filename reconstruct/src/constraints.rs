//! Constraint 1's pairs: the paper's f and f⁻¹. Each mesh vertex is
//! assigned its closest target point (f); each target point assigned to
//! at least one vertex keeps the closest of them; a target assigned to no
//! vertex is reported (for splay points: an outlier, which PMLS removes).
//! The same assignment gives Constraint 2's pins, with the sample points
//! of the sight lines among the targets. No I/O.

use glam::DVec3;

use crate::nearest::Nearest;

/// Which vertex each target keeps, and the targets no vertex chose.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Assignment {
    /// `(vertex, target)`: the target's closest vertex among those whose
    /// closest target it is. One per target, ordered by target.
    pub pairs: Vec<(u32, u32)>,
    /// Targets that no vertex has as its closest.
    pub unassigned: Vec<u32>,
}

/// Assigns `vertices` to `targets` as f and f⁻¹ do. Ties between targets
/// at the same distance go to either.
pub fn assign(vertices: &[DVec3], targets: &[DVec3]) -> Assignment {
    let tree = Nearest::new(targets);
    let mut best: Vec<(f64, u32)> = vec![(f64::INFINITY, u32::MAX); targets.len()];
    for (v, p) in vertices.iter().enumerate() {
        if let Some((c, d)) = tree.nearest(*p) {
            let b = &mut best[c as usize];
            if d < b.0 || (d == b.0 && (v as u32) < b.1) {
                *b = (d, v as u32);
            }
        }
    }
    let mut out = Assignment::default();
    for (c, &(_, v)) in best.iter().enumerate() {
        if v == u32::MAX {
            out.unassigned.push(c as u32);
        } else {
            out.pairs.push((v, c as u32));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_target_keeps_its_closest_chooser_and_an_unchosen_target_is_reported() {
        // Vertices along x at 0..10; targets near 2.2, at 2.4 and 7.9,
        // and one far off.
        let vertices: Vec<DVec3> = (0..=10).map(|i| DVec3::X * i as f64).collect();
        let targets = [
            DVec3::new(2.2, 0.1, 0.0),
            DVec3::new(2.4, 0.0, 0.0),
            DVec3::new(7.9, 0.0, 0.0),
            DVec3::new(5.0, 30.0, 0.0),
        ];
        let a = assign(&vertices, &targets);
        // Vertices 0, 1, 2 choose target 0 (vertex 2 at 0.22 m is the
        // closest); 3, 4, 5 choose target 1 (3 at 0.6 m); 6 to 10 choose
        // target 2 (8 at 0.1 m); none chooses the far one.
        assert_eq!(a.pairs, vec![(2, 0), (3, 1), (8, 2)]);
        assert_eq!(a.unassigned, vec![3]);
    }
}
