//! The overlap graph of a trip's turtles: which pairs share volume, and
//! the pieces (components) the turtles fall into.
//!
//! [`OverlapGraph`] remembers, for the pairs of turtles that were tested,
//! whether they share volume (sampled with [`overlaps`]), and keeps the
//! graph *complete enough*: every neighbouring pair is tested, and while
//! the graph is in several pieces, every pair in different pieces whose
//! balls meet. Pairs within one piece are never tested: they change
//! nothing. A private union-find counts the pieces. When a turtle changes
//! ([`OverlapGraph::refresh`]) its pairs are tested again, and the pieces
//! counted again only if what the graph knows is not as it was.
//!
//! It does not decide which stations are neighbours (the field walks the
//! legs) nor what to tell the caver about a split (that is
//! [`super::findings`]). No I/O.

use std::collections::BTreeMap;

use super::solid::Solid;
use super::turtle::overlaps;

/// Which tested turtle pairs share volume. Keys are station pairs in name
/// order.
#[derive(Debug, Clone, Default)]
pub(super) struct OverlapGraph {
    /// Turtle pairs (name order) whose balls meet, and whether they share
    /// volume.
    touching: BTreeMap<(String, String), bool>,
    /// After the last [`OverlapGraph::complete`]: how many turtles there
    /// were, and in how many pieces (0: not known).
    last: (usize, usize),
}

impl OverlapGraph {
    /// A graph of pairs already tested.
    pub(super) fn from_tested(tested: impl IntoIterator<Item = ((String, String), bool)>) -> Self {
        OverlapGraph {
            touching: tested.into_iter().collect(),
            last: (0, 0),
        }
    }

    /// The key of a pair: its two names in order.
    pub(super) fn key(a: &str, b: &str) -> (String, String) {
        if a < b {
            (a.to_string(), b.to_string())
        } else {
            (b.to_string(), a.to_string())
        }
    }

    /// Whether two stations' turtles are known to share volume (`false`
    /// for a pair never tested).
    pub(super) fn touch(&self, a: &str, b: &str) -> bool {
        self.touching
            .get(&Self::key(a, b))
            .copied()
            .unwrap_or(false)
    }

    /// Station `station`'s turtle changed (or was made): forgets what was
    /// known of its pairs, tests `pairs` (its neighbouring pairs) again, and
    /// then what else [`OverlapGraph::complete`] needs. Returns whether the
    /// graph is other than it was (a pair that now shares volume or no
    /// longer does, or a turtle that is new). When the pairs tested again
    /// say what they said before, no other pair was known for the station,
    /// and the turtles were already in one piece, nothing else can have
    /// changed and the pieces are not counted again.
    pub(super) fn refresh(
        &mut self,
        solids: &BTreeMap<String, Solid>,
        samples: usize,
        station: &str,
        pairs: Vec<(String, String)>,
    ) -> bool {
        let mut before: Vec<((String, String), bool)> = Vec::new();
        self.touching.retain(|(a, b), v| {
            let mine = a.as_str() == station || b.as_str() == station;
            if mine {
                before.push(((a.clone(), b.clone()), *v));
            }
            !mine
        });
        let mut after: Vec<((String, String), bool)> = Vec::new();
        for (a, b) in pairs {
            let key = (a, b);
            if !self.touching.contains_key(&key) {
                let shared = share_volume(solids, samples, &key.0, &key.1);
                self.touching.insert(key.clone(), shared);
                after.push((key, shared));
            }
        }
        after.sort();
        let same = before == after && self.last == (solids.len(), 1);
        if !same {
            self.complete(solids, samples, Vec::new());
        }
        !same
    }

    /// Tests the pairs the overlap graph needs and has not tested yet:
    /// `pairs` (the neighbouring pairs that may be untested; the others are
    /// known), and, while the graph is in several pieces, every pair of
    /// turtles in different pieces whose balls meet.
    pub(super) fn complete(
        &mut self,
        solids: &BTreeMap<String, Solid>,
        samples: usize,
        pairs: Vec<(String, String)>,
    ) {
        for (a, b) in pairs {
            if !self.touching.contains_key(&(a.clone(), b.clone())) {
                let shared = share_volume(solids, samples, &a, &b);
                self.touching.insert((a, b), shared);
            }
        }
        let names: Vec<String> = solids.keys().cloned().collect();
        let mut uf = UnionFind::new(&names, &self.touching);
        self.last = (names.len(), uf.pieces);
        if uf.pieces == 1 {
            return;
        }
        for i in 0..names.len() {
            for j in i + 1..names.len() {
                self.last = (names.len(), uf.pieces);
                if uf.pieces == 1 {
                    return;
                }
                let (a, b) = (&names[i], &names[j]);
                if uf.same(i, j) || !balls_meet(solids, a, b) {
                    continue;
                }
                let key = (a.clone(), b.clone());
                let shared = match self.touching.get(&key) {
                    Some(v) => *v,
                    None => {
                        let v = share_volume(solids, samples, a, b);
                        self.touching.insert(key, v);
                        v
                    }
                };
                if shared {
                    uf.join(i, j);
                }
            }
        }
        self.last = (names.len(), uf.pieces);
    }

    /// The components of the graph over `names` (turtles joined when they
    /// share volume), each sorted, in name order.
    pub(super) fn components(&self, names: &[String]) -> Vec<Vec<String>> {
        let mut uf = UnionFind::new(names, &self.touching);
        let mut parts: BTreeMap<usize, Vec<String>> = BTreeMap::new();
        for (i, n) in names.iter().enumerate() {
            let r = uf.root(i);
            parts.entry(r).or_default().push(n.clone());
        }
        parts.into_values().collect()
    }
}

/// Whether the balls around two stations' turtles meet (`false` if either
/// has no turtle).
fn balls_meet(solids: &BTreeMap<String, Solid>, a: &str, b: &str) -> bool {
    let (Some(x), Some(y)) = (solids.get(a), solids.get(b)) else {
        return false;
    };
    x.position().distance(y.position()) <= x.reach + y.reach
}

/// Whether two stations' turtles share volume, sampled along `samples`
/// directions (at least 16) from each station (`false` if either has no
/// turtle).
pub(super) fn share_volume(
    solids: &BTreeMap<String, Solid>,
    samples: usize,
    a: &str,
    b: &str,
) -> bool {
    let (Some(x), Some(y)) = (solids.get(a), solids.get(b)) else {
        return false;
    };
    let n = samples.max(16);
    overlaps(&x.turtle, &x.locator, &y.turtle, &y.locator, n)
        || overlaps(&y.turtle, &y.locator, &x.turtle, &x.locator, n)
}

/// Union-find over turtles, joined by the pairs known to share volume.
struct UnionFind {
    parent: Vec<usize>,
    pieces: usize,
}

impl UnionFind {
    fn new(names: &[String], touching: &BTreeMap<(String, String), bool>) -> UnionFind {
        let index: BTreeMap<&str, usize> = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.as_str(), i))
            .collect();
        let mut uf = UnionFind {
            parent: (0..names.len()).collect(),
            pieces: names.len(),
        };
        for ((a, b), shared) in touching {
            if let (true, Some(&i), Some(&j)) =
                (*shared, index.get(a.as_str()), index.get(b.as_str()))
            {
                uf.join(i, j);
            }
        }
        uf
    }

    fn root(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }

    fn same(&mut self, i: usize, j: usize) -> bool {
        self.root(i) == self.root(j)
    }

    fn join(&mut self, i: usize, j: usize) {
        let (ri, rj) = (self.root(i), self.root(j));
        if ri != rj {
            self.parent[ri] = rj;
            self.pieces -= 1;
        }
    }
}
