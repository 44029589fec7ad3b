//! A sparse, blocked binary voxel grid: voxel `(i, j, k)` has its centre
//! at `((i + ½) h, (j + ½) h, (k + ½) h)` for voxel size `h`; voxels come
//! in blocks of 8 × 8 × 8 bits (64 bytes), and only blocks holding a set
//! voxel are allocated, so memory follows the solid's volume, not its
//! bounding box. No geometry beyond the index arithmetic.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

/// Voxels along a block's side.
pub const BLOCK: i32 = 8;

/// A block's bits: word `z` holds bit `x + 8 y`.
pub type Bits = [u64; 8];

/// A small multiplicative hasher for integer keys (the standard one is
/// several times slower on the grid's many look-ups).
#[derive(Default, Clone, Copy)]
pub struct FastHasher(u64);

impl Hasher for FastHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(b as u64);
        }
    }
    fn write_u64(&mut self, n: u64) {
        self.0 = (self.0.rotate_left(5) ^ n).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_u32(&mut self, n: u32) {
        self.write_u64(n as u64);
    }
    fn write_i32(&mut self, n: i32) {
        self.write_u64(n as u32 as u64);
    }
    fn write_u8(&mut self, n: u8) {
        self.write_u64(n as u64);
    }
}

/// A hash map with [`FastHasher`].
pub type FastMap<K, V> = HashMap<K, V, BuildHasherDefault<FastHasher>>;

/// A block's key: its voxel coordinates divided by [`BLOCK`] (floored).
pub type BlockKey = [i32; 3];

/// The sparse grid.
#[derive(Debug, Clone, Default)]
pub struct Grid {
    index: FastMap<BlockKey, u32>,
    blocks: Vec<Bits>,
    keys: Vec<BlockKey>,
}

/// Splits a voxel coordinate into its block and the place in the block.
#[inline]
pub fn split(i: i32) -> (i32, usize) {
    (i.div_euclid(BLOCK), i.rem_euclid(BLOCK) as usize)
}

impl Grid {
    /// An empty grid.
    pub fn new() -> Grid {
        Grid::default()
    }

    /// How many blocks are allocated.
    pub fn block_count(&self) -> usize {
        self.blocks.len()
    }

    /// About how many bytes the grid holds.
    pub fn bytes(&self) -> u64 {
        // A block, its key, and the map's entry with its control byte.
        (self.blocks.len() * (64 + 12 + 17)) as u64
    }

    fn block_mut(&mut self, key: BlockKey) -> &mut Bits {
        let n = self.blocks.len() as u32;
        let at = *self.index.entry(key).or_insert(n);
        if at == n {
            self.blocks.push([0; 8]);
            self.keys.push(key);
        }
        &mut self.blocks[at as usize]
    }

    /// The bits of a block, if allocated.
    pub fn block(&self, key: BlockKey) -> Option<&Bits> {
        self.index.get(&key).map(|&i| &self.blocks[i as usize])
    }

    /// Every allocated block with its key.
    pub fn blocks(&self) -> impl Iterator<Item = (BlockKey, &Bits)> {
        self.keys.iter().copied().zip(self.blocks.iter())
    }

    /// Sets voxels `i0..=i1` of row `(j, k)`.
    pub fn set_row(&mut self, i0: i32, i1: i32, j: i32, k: i32) {
        if i1 < i0 {
            return;
        }
        let (bj, y) = split(j);
        let (bk, z) = split(k);
        let (b0, x0) = split(i0);
        let (b1, x1) = split(i1);
        for b in b0..=b1 {
            let lo = if b == b0 { x0 } else { 0 };
            let hi = if b == b1 { x1 } else { 7 };
            let mask = ((0xffu64 >> (7 - hi)) & (0xffu64 << lo)) << (8 * y);
            self.block_mut([b, bj, bk])[z] |= mask;
        }
    }

    /// Sets one voxel.
    pub fn set(&mut self, i: i32, j: i32, k: i32) {
        self.set_row(i, i, j, k);
    }

    /// Whether a voxel is set.
    pub fn get(&self, i: i32, j: i32, k: i32) -> bool {
        let (bi, x) = split(i);
        let (bj, y) = split(j);
        let (bk, z) = split(k);
        self.block([bi, bj, bk])
            .is_some_and(|b| b[z] >> (x + 8 * y) & 1 == 1)
    }

    /// How many voxels are set.
    pub fn count(&self) -> u64 {
        self.blocks
            .iter()
            .map(|b| b.iter().map(|w| w.count_ones() as u64).sum::<u64>())
            .sum()
    }

    /// Every set voxel (for tests and small grids).
    pub fn voxels(&self) -> impl Iterator<Item = [i32; 3]> + '_ {
        self.blocks().flat_map(|(key, bits)| {
            (0..512usize).filter_map(move |n| {
                let (x, y, z) = (n % 8, n / 8 % 8, n / 64);
                (bits[z] >> (x + 8 * y) & 1 == 1).then(|| {
                    [
                        key[0] * BLOCK + x as i32,
                        key[1] * BLOCK + y as i32,
                        key[2] * BLOCK + z as i32,
                    ]
                })
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_across_blocks_and_negative_coordinates_set_exactly_their_voxels() {
        let mut g = Grid::new();
        g.set_row(-10, 20, -1, 9);
        assert_eq!(g.count(), 31);
        for i in -12..23 {
            assert_eq!(g.get(i, -1, 9), (-10..=20).contains(&i), "{i}");
            assert!(!g.get(i, 0, 9) && !g.get(i, -1, 8));
        }
        // Blocks -2, -1, 0, 1, 2 along x, one y and z block each.
        assert_eq!(g.block_count(), 5);
        let mut v: Vec<_> = g.voxels().collect();
        v.sort();
        assert_eq!(v.first(), Some(&[-10, -1, 9]));
        assert_eq!(v.last(), Some(&[20, -1, 9]));
    }

    #[test]
    fn far_apart_voxels_allocate_only_their_blocks() {
        let mut g = Grid::new();
        g.set(0, 0, 0);
        g.set(100_000, -50_000, 7);
        assert_eq!(g.block_count(), 2);
        assert!(g.get(100_000, -50_000, 7));
        assert!(g.bytes() < 1000);
    }
}
