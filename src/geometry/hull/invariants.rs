//! The hull's exhaustive self-check ([`Hull::check_invariants`]), for
//! tests: compiled only with the `hull-invariants` feature (on for the
//! crate's own tests through its dev-dependency on itself) or in unit
//! tests, never in release builds.
//!
//! It reads the hull and reports the first thing wrong; it changes
//! nothing. Costs `O(faces × points)`.

use super::predicates::*;
use super::*;

impl Hull {
    /// Checks the structure exhaustively, with exact predicates, and says
    /// what is wrong. For a 3D hull: every face is a non-degenerate
    /// triangle of current vertices; adjacency is symmetric; every edge is
    /// in exactly two faces with opposite orientations; the surface is
    /// connected and `V - E + F = 2`; every vertex and every stored point is
    /// on the inner side of (or on) every face plane, and every interior
    /// point strictly inside; the volume is positive; no conflict lists are
    /// left. For a flat hull: no faces, every point flat.
    ///
    /// Costs `O(faces × points)`: meant for tests.
    pub fn check_invariants(&self) -> Result<(), String> {
        let n = self.pts.len();
        if [
            self.ids.len(),
            self.kind.len(),
            self.pt_face.len(),
            self.conf_next.len(),
            self.vstamp.len(),
            self.vstart.len(),
        ]
        .iter()
        .any(|&l| l != n)
        {
            return Err("per-point arrays differ in length".into());
        }
        if self.inputs.iter().any(|&(_, p)| p as usize >= n) {
            return Err("an input maps to no stored point".into());
        }
        if self.dedup.len() != n {
            return Err(format!(
                "dedup map has {} keys for {n} points",
                self.dedup.len()
            ));
        }
        for (i, p) in self.pts.iter().enumerate() {
            if self.dedup.get(&key(*p)) != Some(&(i as u32)) {
                return Err(format!("point {i} missing from the dedup map"));
            }
        }
        if !self.three_d {
            if self.live_faces != 0 || self.faces().next().is_some() {
                return Err("flat hull has faces".into());
            }
            if self.kind.iter().any(|k| *k != PointState::Pending) {
                return Err("flat hull has a non-flat point".into());
            }
            if self.pending.len() != n {
                return Err("flat hull does not list every point as pending".into());
            }
            return Ok(());
        }
        if !self.pending.is_empty() {
            return Err("3D hull has pending points".into());
        }
        let live: Vec<u32> = (0..self.fv.len() as u32)
            .filter(|&f| self.fv[f as usize][0] != NONE)
            .collect();
        if live.len() != self.live_faces {
            return Err(format!(
                "{} live faces, counter says {}",
                live.len(),
                self.live_faces
            ));
        }
        let mut referenced = vec![false; n];
        let mut edges: Vec<(u32, u32)> = Vec::with_capacity(3 * live.len());
        for &f in &live {
            let v = self.fv[f as usize];
            if v.iter().any(|&x| x as usize >= n) {
                return Err(format!("face {f} has an invalid vertex"));
            }
            if v[0] == v[1] || v[1] == v[2] || v[0] == v[2] {
                return Err(format!("face {f} repeats a vertex"));
            }
            let (a, b, c) = (
                self.pts[v[0] as usize],
                self.pts[v[1] as usize],
                self.pts[v[2] as usize],
            );
            if collinear(a, b, c) {
                return Err(format!("face {f} is degenerate"));
            }
            let (pl, want) = (self.fpl[f as usize], Plane::new(a, b, c));
            if pl.a != want.a || pl.n != want.n || pl.perm != want.perm {
                return Err(format!("face {f} has a stale cached plane"));
            }
            if self.conf_head[f as usize] != NONE {
                return Err(format!("face {f} has a conflict list left"));
            }
            for i in 0..3 {
                let x = v[i];
                if self.kind[x as usize] != PointState::Vertex {
                    return Err(format!("face {f} uses point {x} which is not a vertex"));
                }
                referenced[x as usize] = true;
                let y = v[(i + 1) % 3];
                edges.push((x, y));
                let g = self.fnb[f as usize][i];
                if g as usize >= self.fv.len() || self.fv[g as usize][0] == NONE {
                    return Err(format!("face {f} edge {i} has no live neighbour"));
                }
                let gv = self.fv[g as usize];
                let j = (0..3).find(|&j| gv[j] == y && gv[(j + 1) % 3] == x);
                match j {
                    Some(j) if self.fnb[g as usize][j] == f => {}
                    _ => return Err(format!("faces {f} and {g} disagree about their edge")),
                }
            }
        }
        edges.sort_unstable();
        if edges.windows(2).any(|w| w[0] == w[1]) {
            return Err("a directed edge appears twice".into());
        }
        if edges
            .iter()
            .any(|&(a, b)| edges.binary_search(&(b, a)).is_err())
        {
            return Err("an edge is not matched by its reverse".into());
        }
        let vcount = self
            .kind
            .iter()
            .filter(|k| **k == PointState::Vertex)
            .count();
        if vcount != self.live_vertices {
            return Err(format!(
                "{vcount} vertices, counter says {}",
                self.live_vertices
            ));
        }
        if referenced.iter().filter(|r| **r).count() != vcount {
            return Err("a vertex is on no face".into());
        }
        let (v, e, f) = (vcount as i64, (edges.len() / 2) as i64, live.len() as i64);
        if v - e + f != 2 {
            return Err(format!("V - E + F = {v} - {e} + {f} != 2"));
        }
        // Connected.
        if live.is_empty() {
            return Err("3D hull has no faces".into());
        }
        let mut seen = vec![false; self.fv.len()];
        let mut stack = vec![live[0]];
        seen[live[0] as usize] = true;
        let mut reached = 0;
        while let Some(g) = stack.pop() {
            reached += 1;
            for &h in &self.fnb[g as usize] {
                if !seen[h as usize] {
                    seen[h as usize] = true;
                    stack.push(h);
                }
            }
        }
        if reached != live.len() {
            return Err("the surface is not connected".into());
        }
        // Convex, and every point classified correctly.
        for &f in &live {
            let fv = self.fv[f as usize];
            let (a, b, c) = (
                self.pts[fv[0] as usize],
                self.pts[fv[1] as usize],
                self.pts[fv[2] as usize],
            );
            for (i, &p) in self.pts.iter().enumerate() {
                let s = orient(a, b, c, p);
                match self.kind[i] {
                    PointState::Vertex if s > 0 => {
                        return Err(format!("vertex {i} is outside face {f}"));
                    }
                    PointState::Interior if s >= 0 => {
                        return Err(format!(
                            "interior point {i} is not strictly inside face {f}"
                        ));
                    }
                    PointState::Vertex | PointState::Interior => {}
                    k => return Err(format!("point {i} left in state {k:?}")),
                }
            }
        }
        let volume = self.volume();
        if volume.is_nan() || volume <= 0.0 {
            return Err("volume is not positive".into());
        }
        if let Some(c) = self.center
            && live.iter().any(|&f| self.orient_face(f, c) >= 0)
        {
            return Err("walk centre is not strictly inside".into());
        }
        Ok(())
    }
}
