//! How the hull is built and kept: randomised incremental construction
//! with conflict lists ([`Hull::from_points`]), one-point insertion
//! ([`Hull::insert`]) by a walk to the face the new point sees, the horizon
//! of the visible faces and a cone of new faces, the splits of a face or an
//! edge for a point exactly on the surface, and the flat (collinear or
//! coplanar) start before the first tetrahedron.
//!
//! One algorithm, kept in one file (about 800 lines): its steps share the
//! conflict lists, epochs and face arrays and only make sense together. The
//! public calls and the hull's data are in [`super`]; the predicates it
//! decides with in `predicates`. No I/O.

use super::predicates::*;
use super::*;

impl Hull {
    pub(super) fn insertion_of(&self, i: usize) -> Insertion {
        match self.kind[i] {
            PointState::Vertex => Insertion::Vertex(i),
            PointState::Interior => Insertion::Interior(i),
            PointState::Pending | PointState::Outside | PointState::OnFace => Insertion::Flat(i),
        }
    }

    /// Stores a point (deduplicated). Returns its index and whether it is
    /// new.
    pub(super) fn add_point(&mut self, p: DVec3, id: u32) -> Result<(u32, bool), HullError> {
        let p = sanitize(p, id)?;
        let k = key(p);
        if let Some(&i) = self.dedup.get(&k) {
            self.inputs.push((id, i));
            return Ok((i, false));
        }
        if self.pts.len() >= MAX_POINTS {
            return Err(HullError::TooManyPoints);
        }
        let i = self.pts.len() as u32;
        self.pts.push(p);
        self.ids.push(id);
        self.kind.push(PointState::Pending);
        self.pt_face.push(NONE);
        self.conf_next.push(NONE);
        self.vstamp.push(0);
        self.vstart.push(NONE);
        self.inputs.push((id, i));
        self.dedup.insert(k, i);
        Ok((i, true))
    }

    /// Exact orientation of `p` against face `f` (`1`: `p` sees it): the
    /// face's cached plane as a semi-static filter, the full predicate when
    /// the filter cannot decide.
    #[inline(always)]
    pub(super) fn orient_face(&self, f: u32, p: DVec3) -> i32 {
        let pl = &self.fpl[f as usize];
        let w = p - pl.a;
        let s = pl.n.x * w.x + pl.n.y * w.y + pl.n.z * w.z;
        let bound =
            O3D_BOUND * (pl.perm.x * w.x.abs() + pl.perm.y * w.y.abs() + pl.perm.z * w.z.abs());
        if s > bound {
            1
        } else if -s > bound {
            -1
        } else {
            self.orient_face_slow(f, p)
        }
    }

    #[inline(never)]
    pub(super) fn orient_face_slow(&self, f: u32, p: DVec3) -> i32 {
        let v = self.fv[f as usize];
        orient(
            self.pts[v[0] as usize],
            self.pts[v[1] as usize],
            self.pts[v[2] as usize],
            p,
        )
    }

    /// Sets the vertices of face slot `f` and its cached plane.
    #[inline]
    pub(super) fn set_face(&mut self, f: u32, v: [u32; 3]) {
        let fu = f as usize;
        self.fv[fu] = v;
        self.fpl[fu] = Plane::new(
            self.pts[v[0] as usize],
            self.pts[v[1] as usize],
            self.pts[v[2] as usize],
        );
    }

    /// Edge signs of `p` (coplanar with face `f`) in face `f`.
    pub(super) fn face_edge_signs(&self, f: u32, p: DVec3) -> Option<[i32; 3]> {
        let v = self.fv[f as usize];
        edge_signs(
            self.pts[v[0] as usize],
            self.pts[v[1] as usize],
            self.pts[v[2] as usize],
            p,
        )
    }

    /// Is `p` (coplanar with face `f`) in its closed triangle?
    pub(super) fn in_face(&self, f: u32, p: DVec3) -> bool {
        matches!(self.face_edge_signs(f, p), Some(e) if e.iter().all(|&s| s >= 0))
    }

    pub(super) fn next_epoch(&mut self) -> u32 {
        if self.epoch >= u32::MAX / 2 - 2 {
            self.fmark.iter_mut().for_each(|m| *m = 0);
            self.vstamp.iter_mut().for_each(|m| *m = 0);
            self.epoch = 0;
        }
        self.epoch += 1;
        self.epoch
    }

    pub(super) fn alloc_face(&mut self, v: [u32; 3]) -> u32 {
        self.live_faces += 1;
        let f = if let Some(f) = self.free.pop() {
            let fu = f as usize;
            self.fnb[fu] = [NONE; 3];
            self.conf_head[fu] = NONE;
            f
        } else {
            let f = self.fv.len() as u32;
            self.fv.push(v);
            self.fpl.push(Plane::default());
            self.fnb.push([NONE; 3]);
            self.conf_head.push(NONE);
            self.fmark.push(0);
            self.fhint.push(NONE);
            f
        };
        self.set_face(f, v);
        f
    }

    /// In face `g`, points the neighbour entry that is `old` to `new`.
    pub(super) fn replace_nb(&mut self, g: u32, old: u32, new: u32) -> Result<(), HullError> {
        let nb = &mut self.fnb[g as usize];
        match nb.iter_mut().find(|x| **x == old) {
            Some(x) => {
                *x = new;
                Ok(())
            }
            None => Err(HullError::Internal("neighbour link not found")),
        }
    }

    #[inline]
    pub(super) fn push_conf(&mut self, f: u32, p: u32, kind: PointState) {
        let (fu, pu) = (f as usize, p as usize);
        self.conf_next[pu] = self.conf_head[fu];
        self.conf_head[fu] = p;
        self.pt_face[pu] = f;
        self.kind[pu] = kind;
    }

    /// Puts point `p`, known not to be outside the hull before the faces in
    /// `cands` were created and not in any other conflict list, in the
    /// conflict list of a candidate face it sees, or of one it lies on, or
    /// marks it interior. Correct when every face of the hull that `p` might
    /// see or lie on (but not lie inside of) is among `cands`.
    pub(super) fn assign(&mut self, p: u32, cands: &[u32]) {
        let pp = self.pts[p as usize];
        self.s_zero.clear();
        for &f in cands {
            let s = self.orient_face(f, pp);
            if s > 0 {
                self.push_conf(f, p, PointState::Outside);
                return;
            }
            if s == 0 {
                self.s_zero.push(f);
            }
        }
        for k in 0..self.s_zero.len() {
            let f = self.s_zero[k];
            if self.in_face(f, pp) {
                self.push_conf(f, p, PointState::OnFace);
                return;
            }
        }
        let pu = p as usize;
        self.kind[pu] = PointState::Interior;
        self.pt_face[pu] = NONE;
    }

    /// [`Hull::assign`] against the new faces of a cone (`newf`), trying
    /// them in cyclic order around the apex from `hint` (a new face near the
    /// point's removed face) when there is one.
    pub(super) fn assign_cone(&mut self, p: u32, hint: u32, newf: &[u32]) {
        if hint == NONE {
            return self.assign(p, newf);
        }
        let pp = self.pts[p as usize];
        let mut f = hint;
        let mut any_zero = false;
        for _ in 0..newf.len() {
            let s = self.orient_face(f, pp);
            if s > 0 {
                self.push_conf(f, p, PointState::Outside);
                return;
            }
            any_zero |= s == 0;
            // The next new face around the apex.
            f = self.fnb[f as usize][1];
        }
        if any_zero {
            return self.assign(p, newf);
        }
        let pu = p as usize;
        self.kind[pu] = PointState::Interior;
        self.pt_face[pu] = NONE;
    }

    /// While flat: extends the basis with `i`; true if `i` is off the
    /// basis plane (the four make a tetrahedron).
    pub(super) fn advance_basis(&mut self, i: u32) -> bool {
        let p = self.pts[i as usize];
        let b = self
            .basis
            .map(|x| if x == NONE { p } else { self.pts[x as usize] });
        match self.basis_len {
            0 | 1 => {
                self.basis[self.basis_len] = i;
                self.basis_len += 1;
                false
            }
            2 => {
                if !collinear(b[0], b[1], p) {
                    self.basis[2] = i;
                    self.basis_len = 3;
                }
                false
            }
            _ => orient(b[0], b[1], b[2], p) != 0,
        }
    }

    /// A well-shaped initial tetrahedron among `cand`, found with floating
    /// point and verified exactly.
    pub(super) fn heuristic_simplex(&self, cand: &[u32]) -> Option<[u32; 4]> {
        if cand.len() < 4 {
            return None;
        }
        let p = |i: u32| self.pts[i as usize];
        let argmax = |score: &dyn Fn(DVec3) -> f64| -> u32 {
            let mut best = cand[0];
            let mut best_s = f64::NEG_INFINITY;
            for &i in cand {
                let s = score(p(i));
                if s > best_s {
                    best_s = s;
                    best = i;
                }
            }
            best
        };
        let i0 = argmax(&|q: DVec3| -q.x);
        let a = p(i0);
        let i1 = argmax(&|q: DVec3| (q - a).length_squared());
        let ab = p(i1) - a;
        let i2 = argmax(&|q: DVec3| (q - a).cross(ab).length_squared());
        let n = ab.cross(p(i2) - a);
        let i3 = argmax(&|q: DVec3| n.dot(q - a).abs());
        if i0 == i1 || collinear(a, p(i1), p(i2)) || orient(a, p(i1), p(i2), p(i3)) == 0 {
            return None;
        }
        Some([i0, i1, i2, i3])
    }

    /// From the flat state with every stored point pending: becomes 3D if
    /// the points allow it, else stays flat with the basis computed.
    pub(super) fn build_pending(&mut self) -> Result<(), HullError> {
        let pend = std::mem::take(&mut self.pending);
        let simplex = self.heuristic_simplex(&pend).or_else(|| {
            self.basis_len = 0;
            self.basis = [NONE; 3];
            pend.iter()
                .find(|&&i| self.advance_basis(i))
                .map(|&i| [self.basis[0], self.basis[1], self.basis[2], i])
        });
        match simplex {
            Some(s) => {
                let rest: Vec<u32> = pend.into_iter().filter(|x| !s.contains(x)).collect();
                self.go_3d(s, rest)
            }
            None => {
                self.pending = pend;
                Ok(())
            }
        }
    }

    /// Builds the tetrahedron `simplex` and then inserts `rest` (every other
    /// stored point) in random order with conflict lists.
    pub(super) fn go_3d(&mut self, simplex: [u32; 4], mut rest: Vec<u32>) -> Result<(), HullError> {
        let [a, mut b, mut c, d] = simplex;
        let s = orient(
            self.pts[a as usize],
            self.pts[b as usize],
            self.pts[c as usize],
            self.pts[d as usize],
        );
        if s == 0 {
            return Err(HullError::Internal("initial simplex is flat"));
        }
        if s > 0 {
            std::mem::swap(&mut b, &mut c);
        }
        self.three_d = true;
        self.pending.clear();
        self.basis = [NONE; 3];
        self.basis_len = 0;
        let tet = [[a, b, c], [b, a, d], [b, d, c], [a, c, d]];
        let mut fs = [0u32; 4];
        for (k, v) in tet.iter().enumerate() {
            fs[k] = self.alloc_face(*v);
        }
        for (k, v) in tet.iter().enumerate() {
            for i in 0..3 {
                let (x, y) = (v[i], v[(i + 1) % 3]);
                let other = tet
                    .iter()
                    .position(|w| (0..3).any(|j| w[j] == y && w[(j + 1) % 3] == x));
                match other {
                    Some(o) => self.fnb[fs[k] as usize][i] = fs[o],
                    None => return Err(HullError::Internal("tetrahedron adjacency")),
                }
            }
        }
        for x in [a, b, c, d] {
            self.kind[x as usize] = PointState::Vertex;
        }
        self.live_vertices = 4;
        self.last_face = fs[0];
        let centroid = (self.pts[a as usize]
            + self.pts[b as usize]
            + self.pts[c as usize]
            + self.pts[d as usize])
            * 0.25;
        let centroid = DVec3::new(flush(centroid.x), flush(centroid.y), flush(centroid.z));
        self.center = fs
            .iter()
            .all(|&f| self.orient_face(f, centroid) < 0)
            .then_some(centroid);

        // Random order (Fisher-Yates), then partition and insert.
        for k in (1..rest.len()).rev() {
            let j = (splitmix(&mut self.rng) % (k as u64 + 1)) as usize;
            rest.swap(k, j);
        }
        for &p in &rest {
            self.assign(p, &fs);
        }
        for &p in &rest {
            let pu = p as usize;
            match self.kind[pu] {
                PointState::Outside => self.add_outside(p, self.pt_face[pu])?,
                PointState::OnFace => self.add_on_face(p, self.pt_face[pu])?,
                _ => {}
            }
        }
        if self.center.is_none() {
            self.find_center();
        }
        Ok(())
    }

    /// Tries the centroid of the vertices as the walk centre (checked
    /// exactly against every face).
    pub(super) fn find_center(&mut self) {
        let mut sum = DVec3::ZERO;
        let mut count = 0usize;
        for i in self.hull_vertices() {
            sum += self.pts[i];
            count += 1;
        }
        self.center_retry = 2 * self.live_vertices.max(4);
        if count == 0 {
            return;
        }
        let c = sum / count as f64;
        let c = DVec3::new(flush(c.x), flush(c.y), flush(c.z));
        if !c.is_finite() {
            return;
        }
        let inside = (0..self.fv.len() as u32)
            .filter(|&f| self.fv[f as usize][0] != NONE)
            .all(|f| self.orient_face(f, c) < 0);
        if inside {
            self.center = Some(c);
        }
    }

    /// A point inside (or on) the hull to measure volumes from.
    pub(super) fn reference_point(&self) -> DVec3 {
        self.center
            .or_else(|| self.faces().next().map(|[a, _, _]| self.pts[a]))
            .unwrap_or(DVec3::ZERO)
    }

    /// Any live face.
    pub(super) fn any_face(&self) -> Option<u32> {
        if (self.last_face as usize) < self.fv.len() && self.fv[self.last_face as usize][0] != NONE
        {
            return Some(self.last_face);
        }
        (0..self.fv.len() as u32).find(|&f| self.fv[f as usize][0] != NONE)
    }

    /// Walks from the last face to the face whose cone from `c` (strictly
    /// inside) contains `q`. `None` if the walk takes too long.
    pub(super) fn walk(&self, c: DVec3, q: DVec3) -> Option<u32> {
        let mut f = self.any_face()?;
        let mut prev = NONE;
        let max_steps = self.live_faces + 64;
        for step in 0..max_steps {
            let fu = f as usize;
            let v = self.fv[fu];
            let nb = self.fnb[fu];
            // Pseudo-random first edge: a stochastic walk cannot cycle
            // forever.
            let r = ((step as u32 ^ f).wrapping_mul(0x9E37_79B9) >> 16) % 3;
            let mut moved = false;
            for k in 0..3 {
                let e = ((r + k) % 3) as usize;
                if nb[e] == prev {
                    continue;
                }
                let (x, y) = (self.pts[v[e] as usize], self.pts[v[(e + 1) % 3] as usize]);
                if orient(c, x, y, q) < 0 {
                    prev = f;
                    f = nb[e];
                    moved = true;
                    break;
                }
            }
            if !moved {
                return Some(f);
            }
        }
        None
    }

    /// Locates `q` against the 3D hull exactly.
    pub(super) fn locate(&self, q: DVec3) -> Result<Loc, HullError> {
        if let Some(c) = self.center
            && let Some(f) = self.walk(c, q)
        {
            let s = self.orient_face(f, q);
            if s > 0 {
                return Ok(Loc::Outside(f));
            }
            if s < 0 {
                return Ok(Loc::Inside);
            }
            if self.in_face(f, q) {
                return Ok(Loc::OnFace(f));
            }
        }
        // Brute force.
        let mut zero = Vec::new();
        for f in 0..self.fv.len() as u32 {
            if self.fv[f as usize][0] == NONE {
                continue;
            }
            let s = self.orient_face(f, q);
            if s > 0 {
                return Ok(Loc::Outside(f));
            }
            if s == 0 {
                zero.push(f);
            }
        }
        if zero.is_empty() {
            return Ok(Loc::Inside);
        }
        zero.into_iter()
            .find(|&f| self.in_face(f, q))
            .map(Loc::OnFace)
            .ok_or(HullError::Internal("point on a face plane but in no face"))
    }

    /// Inserts point `q`, which strictly sees face `start`: replaces the
    /// faces visible from `q` by a cone of new faces, and moves the conflict
    /// points of the removed faces to new faces.
    pub(super) fn add_outside(&mut self, q: u32, start: u32) -> Result<(), HullError> {
        let ep = self.next_epoch();
        let vis = 2 * ep;
        let notvis = vis + 1;
        let qp = self.pts[q as usize];
        let mut stack = std::mem::take(&mut self.s_stack);
        let mut visible = std::mem::take(&mut self.s_visible);
        let mut horizon = std::mem::take(&mut self.s_horizon);
        stack.clear();
        visible.clear();
        horizon.clear();
        self.fmark[start as usize] = vis;
        visible.push(start);
        stack.push(start);
        while let Some(f) = stack.pop() {
            let fu = f as usize;
            let nb = self.fnb[fu];
            let v = self.fv[fu];
            for i in 0..3 {
                let g = nb[i];
                let m = self.fmark[g as usize];
                if m == vis {
                    continue;
                }
                if m != notvis {
                    if self.orient_face(g, qp) > 0 {
                        self.fmark[g as usize] = vis;
                        visible.push(g);
                        stack.push(g);
                        continue;
                    }
                    self.fmark[g as usize] = notvis;
                }
                horizon.push((v[i], v[(i + 1) % 3], g, f));
            }
        }
        let r = self.build_cone(q, ep, &visible, &horizon);
        self.s_stack = stack;
        self.s_visible = visible;
        self.s_horizon = horizon;
        r
    }

    pub(super) fn build_cone(
        &mut self,
        q: u32,
        ep: u32,
        visible: &[u32],
        horizon: &[(u32, u32, u32, u32)],
    ) -> Result<(), HullError> {
        if horizon.len() < 3 {
            return Err(HullError::Internal("horizon has fewer than three edges"));
        }
        let mut orphans = std::mem::take(&mut self.s_orphans);
        orphans.clear();
        for &f in visible {
            let fu = f as usize;
            let mut p = self.conf_head[fu];
            self.conf_head[fu] = NONE;
            while p != NONE {
                let next = self.conf_next[p as usize];
                if p != q {
                    orphans.push((p, f));
                }
                p = next;
            }
        }
        for &(a, _, _, _) in horizon {
            self.vstamp[a as usize] = ep;
        }
        for &f in visible {
            for v in self.fv[f as usize] {
                let vu = v as usize;
                if self.vstamp[vu] != ep && self.kind[vu] == PointState::Vertex {
                    self.kind[vu] = PointState::Interior;
                    self.live_vertices -= 1;
                }
            }
        }
        for &f in visible {
            self.fv[f as usize] = [NONE; 3];
            self.free.push(f);
        }
        self.live_faces -= visible.len();

        let mut newf = std::mem::take(&mut self.s_new);
        newf.clear();
        for &f in visible {
            self.fhint[f as usize] = NONE;
        }
        for &(a, b, g, src) in horizon {
            let nf = self.alloc_face([a, b, q]);
            if self.fhint[src as usize] == NONE {
                self.fhint[src as usize] = nf;
            }
            self.fnb[nf as usize][0] = g;
            let gv = self.fv[g as usize];
            let j = if gv[0] == b && gv[1] == a {
                0
            } else if gv[1] == b && gv[2] == a {
                1
            } else if gv[2] == b && gv[0] == a {
                2
            } else {
                return Err(HullError::Internal("horizon edge not found in its face"));
            };
            self.fnb[g as usize][j] = nf;
            self.vstart[a as usize] = nf;
            newf.push(nf);
        }
        for &nf in &newf {
            let b = self.fv[nf as usize][1];
            if self.vstamp[b as usize] != ep {
                return Err(HullError::Internal("horizon is not a cycle"));
            }
            let next = self.vstart[b as usize];
            self.fnb[nf as usize][1] = next;
            self.fnb[next as usize][2] = nf;
        }
        let qu = q as usize;
        self.kind[qu] = PointState::Vertex;
        self.pt_face[qu] = NONE;
        self.live_vertices += 1;
        for &(p, old) in &orphans {
            let hint = self.fhint[old as usize];
            self.assign_cone(p, hint, &newf);
        }
        self.last_face = newf[0];
        self.s_orphans = orphans;
        self.s_new = newf;
        Ok(())
    }

    /// Inserts point `p`, which lies on the closed triangle of face `f` (and
    /// is no vertex of it), by splitting the face or the edge it is on.
    pub(super) fn add_on_face(&mut self, p: u32, f: u32) -> Result<(), HullError> {
        let signs = self
            .face_edge_signs(f, self.pts[p as usize])
            .ok_or(HullError::Internal("degenerate face"))?;
        let zeros = signs.iter().filter(|&&s| s == 0).count();
        if signs.iter().any(|&s| s < 0) || zeros > 1 {
            return Err(HullError::Internal("point is not inside its face"));
        }
        match signs.iter().position(|&s| s == 0) {
            None => self.split_face(p, f)?,
            Some(i) => self.split_edge(p, f, i)?,
        }
        let pu = p as usize;
        self.kind[pu] = PointState::Vertex;
        self.pt_face[pu] = NONE;
        self.live_vertices += 1;
        Ok(())
    }

    /// Moves the conflict list starting at `head` (a face that was split
    /// into `parts`, all in its plane) to those parts, skipping `skip`.
    pub(super) fn redistribute(
        &mut self,
        head: u32,
        skip: u32,
        parts: &[u32],
    ) -> Result<(), HullError> {
        let mut x = head;
        while x != NONE {
            let next = self.conf_next[x as usize];
            if x != skip {
                match self.kind[x as usize] {
                    // Same plane, same visibility.
                    PointState::Outside => self.push_conf(parts[0], x, PointState::Outside),
                    PointState::OnFace => {
                        let xp = self.pts[x as usize];
                        let part = parts
                            .iter()
                            .copied()
                            .find(|&g| self.in_face(g, xp))
                            .ok_or(HullError::Internal("split lost a point on the face"))?;
                        self.push_conf(part, x, PointState::OnFace);
                    }
                    _ => return Err(HullError::Internal("unexpected point in a conflict list")),
                }
            }
            x = next;
        }
        Ok(())
    }

    /// Splits face `f = (a, b, c)` at `p` strictly inside it.
    pub(super) fn split_face(&mut self, p: u32, f: u32) -> Result<(), HullError> {
        let fu = f as usize;
        let [a, b, c] = self.fv[fu];
        let [n0, n1, n2] = self.fnb[fu];
        let head = self.conf_head[fu];
        self.conf_head[fu] = NONE;
        let f1 = self.alloc_face([b, c, p]);
        let f2 = self.alloc_face([c, a, p]);
        self.set_face(f, [a, b, p]);
        self.fnb[fu] = [n0, f1, f2];
        self.fnb[f1 as usize] = [n1, f2, f];
        self.fnb[f2 as usize] = [n2, f, f1];
        self.replace_nb(n1, f, f1)?;
        self.replace_nb(n2, f, f2)?;
        self.redistribute(head, p, &[f, f1, f2])?;
        self.last_face = f;
        Ok(())
    }

    /// Splits the edge `i` of face `f` (and the neighbouring face) at `p`,
    /// which lies strictly inside that edge.
    pub(super) fn split_edge(&mut self, p: u32, f: u32, i: usize) -> Result<(), HullError> {
        let fu = f as usize;
        let v = self.fv[fu];
        let nb = self.fnb[fu];
        let (a, b, c) = (v[i], v[(i + 1) % 3], v[(i + 2) % 3]);
        let (x1, x2, g) = (nb[(i + 1) % 3], nb[(i + 2) % 3], nb[i]);
        let gu = g as usize;
        let gv = self.fv[gu];
        let gn = self.fnb[gu];
        let j = (0..3)
            .find(|&j| gv[j] == b && gv[(j + 1) % 3] == a)
            .ok_or(HullError::Internal("split edge not found in the neighbour"))?;
        let d = gv[(j + 2) % 3];
        let (y1, y2) = (gn[(j + 1) % 3], gn[(j + 2) % 3]);
        let fhead = self.conf_head[fu];
        let ghead = self.conf_head[gu];
        self.conf_head[fu] = NONE;
        self.conf_head[gu] = NONE;
        let f2 = self.alloc_face([p, b, c]);
        let g2 = self.alloc_face([p, a, d]);
        self.set_face(f, [a, p, c]);
        self.fnb[fu] = [g2, f2, x2];
        self.fnb[f2 as usize] = [g, x1, f];
        self.set_face(g, [b, p, d]);
        self.fnb[gu] = [f2, g2, y2];
        self.fnb[g2 as usize] = [f, y1, g];
        self.replace_nb(x1, f, f2)?;
        self.replace_nb(y1, g, g2)?;
        self.redistribute(fhead, p, &[f, f2])?;
        self.redistribute(ghead, p, &[g, g2])?;
        self.last_face = f;
        Ok(())
    }

    /// Containment while flat (exact; `O(n log n)`).
    pub(super) fn flat_contains(&self, p: DVec3) -> bool {
        let pts: Vec<DVec3> = self.pending.iter().map(|&i| self.pts[i as usize]).collect();
        let b = |k: usize| self.pts[self.basis[k] as usize];
        match self.basis_len {
            0 => false,
            1 => p == b(0),
            2 => {
                let (b0, b1) = (b(0), b(1));
                if !collinear(b0, b1, p) {
                    return false;
                }
                let Some(k) = (0..3).find(|&k| coord(b0, k) != coord(b1, k)) else {
                    return false;
                };
                let lo = pts
                    .iter()
                    .map(|q| coord(*q, k))
                    .fold(f64::INFINITY, f64::min);
                let hi = pts
                    .iter()
                    .map(|q| coord(*q, k))
                    .fold(f64::NEG_INFINITY, f64::max);
                (lo..=hi).contains(&coord(p, k))
            }
            _ => {
                let (b0, b1, b2) = (b(0), b(1), b(2));
                if orient(b0, b1, b2, p) != 0 {
                    return false;
                }
                let Some((k, _)) = projection_axis(b0, b1, b2) else {
                    return false;
                };
                let (u, v) = ((k + 1) % 3, (k + 2) % 3);
                let mut q: Vec<(f64, f64)> =
                    pts.iter().map(|x| (coord(*x, u), coord(*x, v))).collect();
                q.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1)));
                q.dedup();
                // Andrew's monotone chain, counter-clockwise, collinear
                // points dropped.
                let turn = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
                    orient2d(o.0, o.1, a.0, a.1, b.0, b.1)
                };
                let mut hull: Vec<(f64, f64)> = Vec::with_capacity(2 * q.len());
                for pass in 0..2 {
                    let start = hull.len();
                    let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 {
                        Box::new(q.iter())
                    } else {
                        Box::new(q.iter().rev())
                    };
                    for &x in iter {
                        while hull.len() >= start + 2
                            && turn(hull[hull.len() - 2], hull[hull.len() - 1], x) <= 0
                        {
                            hull.pop();
                        }
                        hull.push(x);
                    }
                    hull.pop();
                }
                let pp = (coord(p, u), coord(p, v));
                let m = hull.len();
                m >= 3 && (0..m).all(|i| turn(hull[i], hull[(i + 1) % m], pp) >= 0)
            }
        }
    }
}
