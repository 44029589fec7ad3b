//! Incremental 3D convex hull in `f64` with exact predicates: the
//! triangulation behind a station's turtle.
//!
//! A turtle is the convex hull of a station's unit splay directions (plus the
//! station itself, the origin), with each vertex afterwards put back at its
//! measured length. This module builds and maintains that hull; it knows
//! nothing about lengths, stations or shots beyond a caller-chosen `u32` id
//! per input point.
//!
//! What it does:
//! - [`Hull::from_points`] builds a hull by randomised incremental
//!   construction with conflict lists (each outside point remembers one face
//!   it sees; each face keeps the list of its points), in expected
//!   `O(n log n)`.
//! - [`Hull::insert`] adds one point to an existing hull without rebuilding:
//!   a walk over the faces from the last touched face finds the face hit by
//!   the ray from an interior point towards the new point, a search over the
//!   faces visible from the point finds the horizon, and a cone of new faces
//!   replaces the visible ones.
//! - [`Hull::faces`] lists the faces, [`Hull::face_neighbours`] the faces
//!   across each face's edges in that order (the hull keeps them: nothing
//!   is searched).
//! - All geometric decisions use an exact orientation predicate
//!   ([`orient3d`]): a floating-point filter with a proven error bound, and
//!   exact expansion arithmetic (two-sum, two-product) when the filter cannot
//!   decide. There are no tolerances; the result is the exact convex hull of
//!   the stored coordinates.
//! - Degeneracies: exact duplicates map to the stored point
//!   ([`Insertion::Duplicate`]). A point exactly on the hull surface (in the
//!   plane of a face and inside it, or on an edge) becomes a vertex: its face
//!   (or the two faces of its edge) is split, so coplanar faces are
//!   triangulated through every input point lying on them, and the final set
//!   of vertices is exactly the set of stored points on the boundary of the
//!   convex hull, independent of insertion order. A point strictly inside is
//!   kept (and reported as [`PointStatus::Interior`]); a vertex that ends up
//!   strictly inside after a later insertion becomes interior too. Inputs
//!   that are all collinear or coplanar are kept and the hull is "flat"
//!   ([`Hull::is_3d`] is false, there are no faces) until a point off their
//!   plane arrives.
//! - Non-finite coordinates are rejected with [`HullError::NonFinite`]. The
//!   exactness proof needs magnitudes in `{0} ∪ [2^-200, 2^200]`: larger
//!   magnitudes are rejected ([`HullError::OutOfRange`]); smaller non-zero
//!   magnitudes (below about `6.2e-61`) are flushed to zero on input, and the
//!   stored (flushed) coordinates are what [`Hull::vertices`] returns. `-0.0`
//!   is stored as `0.0`.
//!
//! What it does not do: it does not scale points by their lengths (the
//! caller does that with the ids), it does not delete points, it does
//! not merge coplanar faces (faces are always triangles; coplanar
//! neighbours are allowed), and it does not report which faces an insertion
//! changed (the caller re-reads [`Hull::faces`], whose order changes as the
//! hull changes). It does not depend on Qhull; Qhull is used only as a test
//! oracle.

use std::collections::HashMap;
use std::fmt;
use std::hash::{BuildHasherDefault, Hash, Hasher};

use glam::DVec3;

/// "No index": end of a list, no face, no point.
const NONE: u32 = u32::MAX;

/// Largest number of distinct points a hull may hold (faces stay below
/// `2^32` with room to spare).
const MAX_POINTS: usize = (1 << 30) - 1;

/// Magnitudes above this are rejected (`2^200`).
const MAX_MAGNITUDE: f64 = f64::from_bits((1023 + 200) << 52);

/// Non-zero magnitudes below this are flushed to zero (`2^-200`).
const MIN_MAGNITUDE: f64 = f64::from_bits((1023 - 200) << 52);

mod build;
#[cfg(any(test, feature = "hull-invariants"))]
mod invariants;
mod predicates;

pub use predicates::orient3d;
use predicates::*;

// ---------------------------------------------------------------------------
// Public types
// ---------------------------------------------------------------------------

/// Why an input point was refused. The hull is unchanged by a refused point,
/// except after [`HullError::Internal`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HullError {
    /// A coordinate is NaN or infinite.
    NonFinite {
        /// The caller's id of the point.
        id: u32,
    },
    /// A coordinate's magnitude exceeds `2^200` (about `1.6e60`).
    OutOfRange {
        /// The caller's id of the point.
        id: u32,
    },
    /// The hull already holds the maximum number of distinct points
    /// (`2^30 - 1`).
    TooManyPoints,
    /// An internal consistency check failed. This is a bug; the hull should
    /// be discarded and rebuilt.
    Internal(&'static str),
}

impl fmt::Display for HullError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HullError::NonFinite { id } => write!(f, "point {id} has a NaN or infinite coordinate"),
            HullError::OutOfRange { id } => {
                write!(
                    f,
                    "point {id} has a coordinate larger than 2^200 in magnitude"
                )
            }
            HullError::TooManyPoints => write!(f, "the hull holds the maximum number of points"),
            HullError::Internal(what) => write!(f, "convex hull internal error: {what}"),
        }
    }
}

impl std::error::Error for HullError {}

/// What [`Hull::insert`] did with a point. Indices are indices into
/// [`Hull::vertices`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Insertion {
    /// The point was stored at this index and is now a hull vertex (it was
    /// outside the hull, or exactly on its surface).
    Vertex(usize),
    /// The point has exactly the coordinates of the stored point at this
    /// index (whatever that point's status); nothing changed but the record
    /// of the id.
    Duplicate(usize),
    /// The point was stored at this index and lies strictly inside the hull.
    Interior(usize),
    /// The point was stored at this index; the points so far are all
    /// coplanar (or collinear, or one), so there is no 3D hull yet.
    Flat(usize),
}

/// The current status of a stored point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointStatus {
    /// A vertex of the hull.
    Vertex,
    /// Strictly inside the hull.
    Interior,
    /// Stored while the hull is not yet 3D.
    Flat,
}

/// Where a stored point stands while the hull is built (finer than the
/// public [`PointStatus`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum PointState {
    /// Stored before the hull became 3D.
    Pending,
    /// Strictly outside; in the conflict list of a face it sees.
    Outside,
    /// On the closed triangle of a face, in that face's conflict list.
    OnFace,
    /// A hull vertex.
    Vertex,
    /// Strictly inside.
    Interior,
}

/// Result of locating a point against a 3D hull.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Loc {
    Outside(u32),
    OnFace(u32),
    Inside,
}

/// Dedup key: the bit patterns of the (sanitised) coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Key(u64, u64, u64);

impl Hash for Key {
    fn hash<H: Hasher>(&self, h: &mut H) {
        h.write_u64(self.0);
        h.write_u64(self.1);
        h.write_u64(self.2);
    }
}

/// A small fast hasher for [`Key`] (multiply-rotate, murmur finaliser).
#[derive(Clone, Copy, Debug, Default)]
struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }
    #[inline]
    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0 ^ x)
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .rotate_left(29);
    }
    #[inline]
    fn finish(&self) -> u64 {
        let mut h = self.0;
        h ^= h >> 33;
        h = h.wrapping_mul(0xFF51_AFD7_ED55_8CCD);
        h ^= h >> 33;
        h = h.wrapping_mul(0xC4CE_B9FE_1A85_EC53);
        h ^ (h >> 33)
    }
}

type KeyMap = HashMap<Key, u32, BuildHasherDefault<KeyHasher>>;

/// Flushes tiny magnitudes (and `-0.0`) to `0.0`.
#[inline]
fn flush(x: f64) -> f64 {
    if x.abs() < MIN_MAGNITUDE { 0.0 } else { x }
}

/// Checks and normalises an input point (see the module documentation).
fn sanitize(p: DVec3, id: u32) -> Result<DVec3, HullError> {
    let mut out = [0.0; 3];
    for (o, x) in out.iter_mut().zip(p.to_array()) {
        if !x.is_finite() {
            return Err(HullError::NonFinite { id });
        }
        if x.abs() > MAX_MAGNITUDE {
            return Err(HullError::OutOfRange { id });
        }
        *o = flush(x);
    }
    Ok(DVec3::from_array(out))
}

#[inline]
fn key(p: DVec3) -> Key {
    Key(p.x.to_bits(), p.y.to_bits(), p.z.to_bits())
}

/// One step of SplitMix64.
#[inline]
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

// ---------------------------------------------------------------------------
// The hull
// ---------------------------------------------------------------------------

/// An incrementally maintained 3D convex hull of points with caller ids.
///
/// Every distinct point ever inserted is stored once, at a stable index
/// into [`Hull::vertices`]; faces are triangles of such indices,
/// counter-clockwise seen from outside (outward normals). Each stored point
/// is, at any time, a hull vertex, strictly interior, or (while the hull is
/// not yet 3D) flat; every input id maps to a stored point ([`Hull::inputs`]).
#[derive(Clone)]
pub struct Hull {
    // Per stored point.
    pts: Vec<DVec3>,
    ids: Vec<u32>,
    kind: Vec<PointState>,
    /// Conflict face of an `Outside` / `OnFace` point.
    pt_face: Vec<u32>,
    /// Next point in the same conflict list.
    conf_next: Vec<u32>,
    /// Horizon mark (epoch) during an insertion.
    vstamp: Vec<u32>,
    /// New face whose horizon edge starts at this vertex (valid when
    /// `vstamp` is the current epoch).
    vstart: Vec<u32>,
    /// Every accepted input: (id, stored point).
    inputs: Vec<(u32, u32)>,
    dedup: KeyMap,

    // Per face slot. A dead slot has `fv == [NONE; 3]`.
    fv: Vec<[u32; 3]>,
    /// Cached plane of each face (floating point, for the filter).
    fpl: Vec<Plane>,
    /// `fnb[f][i]` is the face across edge `(fv[f][i], fv[f][(i+1)%3])`.
    fnb: Vec<[u32; 3]>,
    conf_head: Vec<u32>,
    /// Visibility marks: `2*epoch` visible, `2*epoch+1` tested not visible.
    fmark: Vec<u32>,
    /// During an insertion, for a removed face with a horizon edge: the new
    /// face on that edge (where its conflict points are looked for first).
    fhint: Vec<u32>,
    free: Vec<u32>,
    live_faces: usize,
    live_vertices: usize,

    three_d: bool,
    /// While flat: the first point, the first other point, the first point
    /// not collinear with those two.
    basis: [u32; 3],
    basis_len: usize,
    /// While flat: every stored point.
    pending: Vec<u32>,
    /// A point strictly inside the hull (for walks), if one is known.
    center: Option<DVec3>,
    /// Vertex count at which to try again to find `center`.
    center_retry: usize,
    last_face: u32,
    epoch: u32,
    rng: u64,

    // Scratch.
    s_stack: Vec<u32>,
    s_visible: Vec<u32>,
    /// Horizon edges `(a, b, outside face, visible face)`.
    s_horizon: Vec<(u32, u32, u32, u32)>,
    s_new: Vec<u32>,
    /// Conflict points of removed faces, with the face they were in.
    s_orphans: Vec<(u32, u32)>,
    s_zero: Vec<u32>,
}

impl Default for Hull {
    fn default() -> Self {
        Self::new()
    }
}

impl fmt::Debug for Hull {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Hull")
            .field("points", &self.pts.len())
            .field("inputs", &self.inputs.len())
            .field("three_d", &self.three_d)
            .field("vertices", &self.live_vertices)
            .field("faces", &self.live_faces)
            .finish()
    }
}

impl Hull {
    /// An empty hull.
    pub fn new() -> Self {
        Self::with_capacity(0)
    }

    /// An empty hull with room for `points` distinct points.
    pub fn with_capacity(points: usize) -> Self {
        let mut h = Hull {
            pts: Vec::new(),
            ids: Vec::new(),
            kind: Vec::new(),
            pt_face: Vec::new(),
            conf_next: Vec::new(),
            vstamp: Vec::new(),
            vstart: Vec::new(),
            inputs: Vec::new(),
            dedup: KeyMap::default(),
            fv: Vec::new(),
            fpl: Vec::new(),
            fnb: Vec::new(),
            conf_head: Vec::new(),
            fmark: Vec::new(),
            fhint: Vec::new(),
            free: Vec::new(),
            live_faces: 0,
            live_vertices: 0,
            three_d: false,
            basis: [NONE; 3],
            basis_len: 0,
            pending: Vec::new(),
            center: None,
            center_retry: 0,
            last_face: NONE,
            epoch: 0,
            rng: 0x5EED_0F70_271E_u64,
            s_stack: Vec::new(),
            s_visible: Vec::new(),
            s_horizon: Vec::new(),
            s_new: Vec::new(),
            s_orphans: Vec::new(),
            s_zero: Vec::new(),
        };
        h.reserve(points);
        h
    }

    /// Reserves room for `additional` more distinct points (and their
    /// faces), so that the next insertions do not reallocate. A hint: if the
    /// memory is not available, nothing is reserved (and nothing panics).
    pub fn reserve(&mut self, additional: usize) {
        let additional = additional.min(MAX_POINTS.saturating_sub(self.pts.len()));
        let faces = 2 * additional + 8;
        // Failures are ignored: the vectors grow on demand instead.
        let _ = self.pts.try_reserve(additional);
        let _ = self.ids.try_reserve(additional);
        let _ = self.kind.try_reserve(additional);
        let _ = self.pt_face.try_reserve(additional);
        let _ = self.conf_next.try_reserve(additional);
        let _ = self.vstamp.try_reserve(additional);
        let _ = self.vstart.try_reserve(additional);
        let _ = self.inputs.try_reserve(additional);
        let _ = self.dedup.try_reserve(additional);
        let _ = self.fv.try_reserve(faces);
        let _ = self.fpl.try_reserve(faces);
        let _ = self.fnb.try_reserve(faces);
        let _ = self.conf_head.try_reserve(faces);
        let _ = self.fmark.try_reserve(faces);
        let _ = self.fhint.try_reserve(faces);
    }

    /// Builds the hull of `points` (each with the caller's id) from scratch,
    /// by randomised incremental construction with conflict lists. The
    /// result is the same hull as inserting the points one by one (up to
    /// the triangulation of coplanar faces), and deterministic.
    ///
    /// Fails if any point has a non-finite or out-of-range coordinate (see
    /// [`HullError`]); the error names the first such point's id.
    pub fn from_points(points: &[(DVec3, u32)]) -> Result<Self, HullError> {
        let mut h = Hull::with_capacity(points.len());
        for &(p, id) in points {
            let (i, new) = h.add_point(p, id)?;
            if new {
                h.pending.push(i);
            }
        }
        h.build_pending()?;
        Ok(h)
    }

    /// Adds one point with the caller's `id`, updating the hull in place.
    ///
    /// A point outside the hull or exactly on its surface becomes a vertex
    /// ([`Insertion::Vertex`]; vertices it swallows become interior); a
    /// point strictly inside is only recorded. While the hull is flat, the
    /// point is recorded; the first point off the plane of the others makes
    /// the hull 3D (all recorded points are then inserted at once).
    ///
    /// Cost: a hash lookup for duplicates, a walk over the faces from the
    /// last touched face (in practice about the square root of the face
    /// count in steps, one or two predicates each), then work proportional
    /// to the number of faces the point sees.
    ///
    /// On error (non-finite or out-of-range coordinates) the point is not
    /// recorded and the hull is unchanged.
    pub fn insert(&mut self, p: DVec3, id: u32) -> Result<Insertion, HullError> {
        let (i, new) = self.add_point(p, id)?;
        let iu = i as usize;
        if !new {
            return Ok(Insertion::Duplicate(iu));
        }
        if !self.three_d {
            self.pending.push(i);
            if self.advance_basis(i) {
                let simplex = [self.basis[0], self.basis[1], self.basis[2], i];
                let rest: Vec<u32> = std::mem::take(&mut self.pending)
                    .into_iter()
                    .filter(|x| !simplex.contains(x))
                    .collect();
                self.go_3d(simplex, rest)?;
                return Ok(self.insertion_of(iu));
            }
            return Ok(Insertion::Flat(iu));
        }
        match self.locate(self.pts[iu])? {
            Loc::Outside(f) => {
                self.kind[iu] = PointState::Outside;
                self.add_outside(i, f)?;
            }
            Loc::OnFace(f) => self.add_on_face(i, f)?,
            Loc::Inside => self.kind[iu] = PointState::Interior,
        }
        if self.center.is_none() && self.live_vertices >= self.center_retry {
            self.find_center();
        }
        Ok(self.insertion_of(iu))
    }

    /// Whether the hull is three-dimensional (has faces). False while all
    /// points stored so far are coplanar.
    pub fn is_3d(&self) -> bool {
        self.three_d
    }

    /// Every distinct stored point, at the index faces refer to. Not every
    /// entry is currently a hull vertex: see [`Hull::status`].
    pub fn vertices(&self) -> &[DVec3] {
        &self.pts
    }

    /// The id of the first input that stored each point, parallel to
    /// [`Hull::vertices`].
    pub fn vertex_ids(&self) -> &[u32] {
        &self.ids
    }

    /// Every accepted input in order, as `(id, index into vertices())`;
    /// exact duplicates share an index.
    pub fn inputs(&self) -> impl ExactSizeIterator<Item = (u32, usize)> + '_ {
        self.inputs.iter().map(|&(id, p)| (id, p as usize))
    }

    /// The status of stored point `i`, or `None` if there is no such point.
    pub fn status(&self, i: usize) -> Option<PointStatus> {
        Some(match self.kind.get(i)? {
            PointState::Vertex => PointStatus::Vertex,
            PointState::Interior => PointStatus::Interior,
            PointState::Pending | PointState::Outside | PointState::OnFace => PointStatus::Flat,
        })
    }

    /// Whether stored point `i` is currently a hull vertex.
    pub fn is_vertex(&self, i: usize) -> bool {
        self.kind.get(i) == Some(&PointState::Vertex)
    }

    /// Indices of the current hull vertices, in increasing order.
    pub fn hull_vertices(&self) -> impl Iterator<Item = usize> + '_ {
        self.kind
            .iter()
            .enumerate()
            .filter(|(_, k)| **k == PointState::Vertex)
            .map(|(i, _)| i)
    }

    /// Number of current hull vertices.
    pub fn vertex_count(&self) -> usize {
        self.live_vertices
    }

    /// The faces, as indices into [`Hull::vertices`], counter-clockwise seen
    /// from outside. Empty while the hull is not 3D.
    pub fn faces(&self) -> impl Iterator<Item = [usize; 3]> + '_ {
        self.fv
            .iter()
            .filter(|v| v[0] != NONE)
            .map(|v| [v[0] as usize, v[1] as usize, v[2] as usize])
    }

    /// Per face of [`Hull::faces`] (in its order): the faces across its
    /// edges, as indices into that order; entry `k` is the face across the
    /// edge from corner `k` to corner `k + 1` (mod 3), the one that has
    /// that edge the other way round. `usize::MAX` where there is none
    /// (never in a 3D hull).
    pub fn face_neighbours(&self) -> Vec<[usize; 3]> {
        let mut index = vec![usize::MAX; self.fv.len()];
        let mut next = 0;
        for (slot, v) in self.fv.iter().enumerate() {
            if v[0] != NONE {
                index[slot] = next;
                next += 1;
            }
        }
        let across = |f: u32| index.get(f as usize).copied().unwrap_or(usize::MAX);
        self.fv
            .iter()
            .zip(&self.fnb)
            .filter(|(v, _)| v[0] != NONE)
            .map(|(_, n)| n.map(across))
            .collect()
    }

    /// Number of faces.
    pub fn face_count(&self) -> usize {
        self.live_faces
    }

    /// Exactly: is `p` inside the hull or on its surface? For a flat hull:
    /// is `p` in the (lower-dimensional) convex hull of the stored points?
    /// Points with non-finite coordinates are never contained; tiny
    /// coordinates are flushed to zero as on insertion.
    pub fn contains(&self, p: DVec3) -> bool {
        let p = match sanitize(p, 0) {
            Ok(p) => p,
            Err(_) => return false,
        };
        if self.three_d {
            matches!(self.locate(p), Ok(Loc::Inside) | Ok(Loc::OnFace(_)))
        } else {
            self.flat_contains(p)
        }
    }

    /// The enclosed volume (0 while flat). Each face's tetrahedron with an
    /// interior point is computed to about one unit in the last place (with
    /// exact arithmetic where floating point would cancel) and summed with
    /// compensation, so the result is accurate to a few units in the last
    /// place and does not depend on how coplanar faces are triangulated.
    pub fn volume(&self) -> f64 {
        if !self.three_d {
            return 0.0;
        }
        let r = self.reference_point();
        let (mut sum, mut comp) = (0.0f64, 0.0f64);
        for [a, b, c] in self.faces() {
            let t = det3_value(self.pts[a], self.pts[b], self.pts[c], r);
            // Neumaier summation.
            let s = sum + t;
            comp += if sum.abs() >= t.abs() {
                (sum - s) + t
            } else {
                (t - s) + sum
            };
            sum = s;
        }
        (sum + comp) / 6.0
    }

    /// The surface area (floating point; 0 while flat).
    pub fn surface_area(&self) -> f64 {
        self.faces()
            .map(|[a, b, c]| {
                let (a, b, c) = (self.pts[a], self.pts[b], self.pts[c]);
                (b - a).cross(c - a).length()
            })
            .sum::<f64>()
            * 0.5
    }
}

#[cfg(test)]
mod tests {
    use super::predicates::expansion;
    use super::*;

    #[test]
    fn geometry_orient_basic_signs() {
        let a = DVec3::new(0.0, 0.0, 0.0);
        let b = DVec3::new(1.0, 0.0, 0.0);
        let c = DVec3::new(0.0, 1.0, 0.0);
        assert_eq!(orient(a, b, c, DVec3::Z), 1);
        assert_eq!(orient(a, b, c, -DVec3::Z), -1);
        assert_eq!(orient(a, b, c, DVec3::new(5.0, -3.0, 0.0)), 0);
        assert_eq!(orient2d(0.0, 0.0, 1.0, 0.0, 0.0, 1.0), 1);
    }

    #[test]
    fn geometry_orient_exact_on_tiny_offsets() {
        // d is 2^-60 above a plane through points with coordinates near 1:
        // far below the filter's resolution.
        let a = DVec3::new(1.0, 1.0, 1.0);
        let b = DVec3::new(1.0 + f64::EPSILON, 1.0, 1.0);
        let c = DVec3::new(1.0, 1.0 + f64::EPSILON, 1.0);
        let up = DVec3::new(1.5, 1.5, 1.0 + f64::EPSILON);
        let on = DVec3::new(3.0, -7.0, 1.0);
        assert_eq!(orient(a, b, c, up), 1);
        assert_eq!(orient(a, b, c, on), 0);
        assert_eq!(orient(a, c, b, up), -1);
        // A plane whose points are not exactly representable differences.
        let p = DVec3::new(0.1, 0.2, 0.3);
        let q = DVec3::new(1e-30, 0.7, 0.3);
        let r = DVec3::new(0.5, 1e10, 0.3);
        assert_eq!(orient(p, q, r, DVec3::new(-4.0, 1e-20, 0.3)), 0);
        assert_ne!(
            orient(p, q, r, DVec3::new(-4.0, 1e-20, 0.3 + 0.3 * f64::EPSILON)),
            0
        );
    }

    #[test]
    fn geometry_expansion_sum_is_exact() {
        let mut h = [0.0; 8];
        let n = expansion::sum(&[1e-30, 1.0], &[-1.0, 1e30], &mut h);
        assert_eq!(&h[..n], &[1e-30, 1e30]);
        let mut h = [0.0; 8];
        let n = expansion::scale(&[1.0 + f64::EPSILON], 1.0 + f64::EPSILON, &mut h);
        let total: f64 = h[..n].iter().sum();
        assert_eq!(total, 1.0 + 2.0 * f64::EPSILON);
        assert_eq!(h[0], f64::EPSILON * f64::EPSILON);
    }

    #[test]
    fn geometry_sanitize_rules() {
        assert_eq!(
            sanitize(DVec3::new(f64::NAN, 0.0, 0.0), 7),
            Err(HullError::NonFinite { id: 7 })
        );
        assert_eq!(
            sanitize(DVec3::new(1e61, 0.0, 0.0), 8),
            Err(HullError::OutOfRange { id: 8 })
        );
        let s = sanitize(DVec3::new(-0.0, 1e-70, 1.0), 0);
        assert_eq!(
            s.map(|p| p.to_array().map(f64::to_bits)),
            Ok([0, 0, 1f64.to_bits()])
        );
    }

    #[test]
    fn geometry_face_neighbours_share_each_edge_the_other_way_round() {
        // A hull built at once, then grown point by point (faces freed and
        // their slots reused).
        let pts: Vec<(DVec3, u32)> = (0..60u32)
            .map(|i| {
                let (a, z) = (i as f64 * 2.399_963, 1.0 - (2 * i + 1) as f64 / 120.0);
                let r = (1.0 - z * z).sqrt();
                (DVec3::new(r * a.cos(), r * a.sin(), z), i)
            })
            .collect();
        let mut h = Hull::from_points(&pts[..20]).unwrap();
        for &(p, id) in &pts[20..] {
            h.insert(p, id).unwrap();
            let faces: Vec<[usize; 3]> = h.faces().collect();
            let nb = h.face_neighbours();
            assert_eq!(nb.len(), faces.len());
            for (f, v) in faces.iter().enumerate() {
                for k in 0..3 {
                    let (a, b) = (v[k], v[(k + 1) % 3]);
                    let g = faces[nb[f][k]];
                    assert!((0..3).any(|j| g[j] == b && g[(j + 1) % 3] == a));
                }
            }
        }
    }
}
