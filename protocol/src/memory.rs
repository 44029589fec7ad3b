//! The device's data store as read back through the memory commands: the
//! packets it holds, oldest first.
//!
//! Two layouts (the documents' own words in `firmware-notes/`):
//!
//! - [`Layout::A3`] \[AI\]: 0x0000–0x7FFF, 4096 blocks of 8 bytes, each a
//!   packet whose byte 0 bit 7 is the *hot* flag (stored, not yet sent)
//!   instead of the sequence bit; an empty block has type byte 0x00 or
//!   0xFF; the ring wraps, at least one unused block between its head and
//!   tail. A shot is one block; a calibration reading a G block and an M
//!   block.
//! - [`Layout::X310`] \[ID2\]: 0x0000–0x4BFF, 19 flash blocks of 1 KB, each
//!   56 segments of 18 bytes at `(i / 56) × 1024 + (i % 56) × 18`: packet 1,
//!   packet 2, a hot flag for each (0xFF not yet sent, 0x00 sent); erased
//!   segments (0xFF) between tail and head. A shot is a measurement and its
//!   vector; a calibration reading its G and M. The DistoX-BLE's data store
//!   is read the same way (its own layout is UNCERTAIN, D7).
//!
//! The oldest entry is the first after the longest run of empty slots
//! (cyclically): a ring that never wrapped starts at slot 0. [`decode`]
//! gives every entry with its slot, sequence bits cleared; a slot that
//! holds no packet this crate knows is kept as [`StoredKind::Unknown`].
//! No I/O: the caller reads the bytes ([`crate::ops::Operation::ReadMemory`]).

use crate::model::DeviceModel;
use crate::packet::kind;

/// A data store's layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    /// The A3's 4096 blocks.
    A3,
    /// The X310 family's 1064 segments.
    X310,
}

impl Layout {
    /// The layout of a model's data store (`None`: the SAP and BRIC
    /// families have no such memory map).
    pub fn of(model: DeviceModel) -> Option<Layout> {
        match model {
            DeviceModel::A3 => Some(Layout::A3),
            DeviceModel::X310 | DeviceModel::XBle => Some(Layout::X310),
            _ => None,
        }
    }

    /// Bytes in the data store, from address 0.
    pub fn len(self) -> usize {
        match self {
            Layout::A3 => 4096 * 8,
            Layout::X310 => 19 * 1024,
        }
    }

    /// Always false: a data store has bytes.
    pub fn is_empty(self) -> bool {
        false
    }

    /// Slots (blocks or segments).
    pub fn slots(self) -> usize {
        match self {
            Layout::A3 => 4096,
            Layout::X310 => 19 * 56,
        }
    }
}

/// What a stored entry is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StoredKind {
    /// A shot: its measurement packet and, on the X310 family, its vector.
    Shot {
        /// The measurement packet, sequence bit clear.
        measurement: [u8; 8],
        /// The vector packet, sequence bit clear.
        vector: Option<[u8; 8]>,
    },
    /// A calibration reading: its G and M packets.
    Calibration {
        /// The G packet.
        g: [u8; 8],
        /// The M packet.
        m: [u8; 8],
    },
    /// A slot this crate does not read (kept as it is).
    Unknown(Vec<u8>),
}

/// One entry of the data store.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Stored {
    /// Its first slot (block or segment index).
    pub slot: usize,
    /// Stored but not yet sent to a host.
    pub hot: bool,
    /// What it is.
    pub kind: StoredKind,
}

/// Why a dump cannot be read.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum MemoryError {
    /// The dump is not the whole data store.
    #[error("a {layout:?} data store is {want} bytes; the dump has {got}")]
    Length {
        /// The layout.
        layout: Layout,
        /// Bytes expected.
        want: usize,
        /// Bytes given.
        got: usize,
    },
}

fn packet(b: &[u8]) -> [u8; 8] {
    let mut p = [0u8; 8];
    p.copy_from_slice(&b[..8]);
    p[0] &= 0x7F;
    p
}

fn type_of(b: u8) -> u8 {
    b & 0x3F
}

/// The slots, oldest first: from the first after the longest run of empty
/// slots (cyclically).
fn order(empty: &[bool]) -> Vec<usize> {
    let n = empty.len();
    if empty.iter().all(|e| *e) {
        return Vec::new();
    }
    // The longest cyclic run of empties; the ring starts after it.
    let (mut best_len, mut best_end, mut run) = (0usize, 0usize, 0usize);
    for k in 0..2 * n {
        if empty[k % n] {
            run += 1;
            if run > best_len && run <= n {
                best_len = run;
                best_end = k % n;
            }
        } else {
            run = 0;
        }
    }
    let start = if best_len == 0 { 0 } else { (best_end + 1) % n };
    (0..n)
        .map(|k| (start + k) % n)
        .filter(|&i| !empty[i])
        .collect()
}

/// The entries of a data store dump (`bytes` from address 0), oldest first.
pub fn decode(layout: Layout, bytes: &[u8]) -> Result<Vec<Stored>, MemoryError> {
    if bytes.len() != layout.len() {
        return Err(MemoryError::Length {
            layout,
            want: layout.len(),
            got: bytes.len(),
        });
    }
    Ok(match layout {
        Layout::A3 => decode_a3(bytes),
        Layout::X310 => decode_x310(bytes),
    })
}

fn decode_a3(bytes: &[u8]) -> Vec<Stored> {
    let block = |i: usize| &bytes[i * 8..i * 8 + 8];
    let empty: Vec<bool> = (0..4096)
        .map(|i| matches!(block(i)[0], 0x00 | 0xFF))
        .collect();
    let slots = order(&empty);
    let mut out = Vec::new();
    let mut k = 0;
    while k < slots.len() {
        let i = slots[k];
        let b = block(i);
        let hot = b[0] & 0x80 != 0;
        let t = type_of(b[0]);
        let next = slots.get(k + 1).map(|&j| block(j));
        let kind = match (t, next) {
            (kind::MEASUREMENT, _) => StoredKind::Shot {
                measurement: packet(b),
                vector: None,
            },
            (kind::CALIBRATION_G, Some(m)) if type_of(m[0]) == kind::CALIBRATION_M => {
                k += 1;
                StoredKind::Calibration {
                    g: packet(b),
                    m: packet(m),
                }
            }
            _ => StoredKind::Unknown(b.to_vec()),
        };
        out.push(Stored { slot: i, hot, kind });
        k += 1;
    }
    out
}

fn decode_x310(bytes: &[u8]) -> Vec<Stored> {
    let segment = |i: usize| {
        let at = (i / 56) * 1024 + (i % 56) * 18;
        &bytes[at..at + 18]
    };
    let empty: Vec<bool> = (0..19 * 56)
        .map(|i| segment(i)[..16].iter().all(|&b| b == 0xFF))
        .collect();
    order(&empty)
        .into_iter()
        .map(|i| {
            let s = segment(i);
            let (p1, p2) = (&s[0..8], &s[8..16]);
            let hot = s[16] == 0xFF || (s[17] == 0xFF && !p2.iter().all(|&b| b == 0xFF));
            let kind = match (type_of(p1[0]), type_of(p2[0])) {
                (kind::MEASUREMENT, kind::VECTOR) => StoredKind::Shot {
                    measurement: packet(p1),
                    vector: Some(packet(p2)),
                },
                (kind::MEASUREMENT, _) if p2.iter().all(|&b| b == 0xFF) => StoredKind::Shot {
                    measurement: packet(p1),
                    vector: None,
                },
                (kind::CALIBRATION_G, kind::CALIBRATION_M) => StoredKind::Calibration {
                    g: packet(p1),
                    m: packet(p2),
                },
                _ => StoredKind::Unknown(s.to_vec()),
            };
            Stored { slot: i, hot, kind }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A measurement packet of `n` mm, straight from the packet table.
    fn measurement(n: u16) -> [u8; 8] {
        let [a, b] = n.to_le_bytes();
        [0x01, a, b, 0, 0x40, 0, 0, 0]
    }

    #[test]
    fn a3_blocks_after_the_gap_are_oldest_first_with_their_hot_bit() {
        let mut bytes = vec![0u8; 4096 * 8];
        // Wrapped: blocks 4094, 4095, 0, 1 hold shots 1–4, block 2 is the
        // gap, the rest are empty as well; the G/M pair is at 3000–3001.
        for (slot, n) in [(4094usize, 1u16), (4095, 2), (0, 3), (1, 4)] {
            bytes[slot * 8..slot * 8 + 8].copy_from_slice(&measurement(n));
        }
        bytes[8] |= 0x80; // shot 4 (block 1) is hot
        let g = [0x02, 1, 0, 2, 0, 3, 0, 0];
        let m = [0x03, 4, 0, 5, 0, 6, 0, 0];
        bytes[3000 * 8..3000 * 8 + 8].copy_from_slice(&g);
        bytes[3001 * 8..3001 * 8 + 8].copy_from_slice(&m);
        let d = decode(Layout::A3, &bytes).unwrap();
        let slots: Vec<usize> = d.iter().map(|s| s.slot).collect();
        // The longest empty run is 2..3000, so the ring starts at 3000.
        assert_eq!(slots, vec![3000, 4094, 4095, 0, 1]);
        assert_eq!(d[0].kind, StoredKind::Calibration { g, m });
        assert!(d[4].hot && !d[3].hot);
        assert_eq!(
            d[4].kind,
            StoredKind::Shot {
                measurement: measurement(4),
                vector: None
            }
        );
    }

    #[test]
    fn x310_segments_pair_a_measurement_with_its_vector() {
        let mut bytes = vec![0xFFu8; 19 * 1024];
        let v = [0x04, 0, 0x40, 0, 0x38, 0, 0xD4, 0x12];
        // Segments 0 and 57 (block 1, segment 1): a shot, then one whose
        // vector has not come.
        for (i, vec) in [(0usize, Some(v)), (57, None)] {
            let at = (i / 56) * 1024 + (i % 56) * 18;
            bytes[at..at + 8].copy_from_slice(&measurement(i as u16 + 1));
            if let Some(v) = vec {
                bytes[at + 8..at + 16].copy_from_slice(&v);
            }
            // Sent: both flags clear (the second stays erased with no vector).
            bytes[at + 16] = 0x00;
            if vec.is_some() {
                bytes[at + 17] = 0x00;
            }
        }
        let d = decode(Layout::X310, &bytes).unwrap();
        assert_eq!(d.len(), 2);
        assert_eq!((d[0].slot, d[1].slot), (0, 57));
        assert_eq!(
            d[0].kind,
            StoredKind::Shot {
                measurement: measurement(1),
                vector: Some(v)
            }
        );
        assert!(!d[0].hot && !d[1].hot);
        assert!(matches!(d[1].kind, StoredKind::Shot { vector: None, .. }));
    }

    #[test]
    fn a_dump_of_the_wrong_length_is_refused_and_an_empty_store_holds_nothing() {
        assert_eq!(
            decode(Layout::X310, &[0xFF; 100]),
            Err(MemoryError::Length {
                layout: Layout::X310,
                want: 19456,
                got: 100
            })
        );
        assert_eq!(decode(Layout::A3, &vec![0u8; 32768]).unwrap(), vec![]);
    }
}
