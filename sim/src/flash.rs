//! The device's data store: every packet the board takes is written into
//! its flash ring, hot (not yet sent) until the host acknowledges it, and
//! the host can read the ring back through the memory commands.
//!
//! The two layouts, as the documents give them:
//!
//! - **A3** (\[AI\], `firmware-notes/distox-a3.md`, "Data store"): 32 KB at
//!   0x0000–0x7FFF, 4096 blocks of 8 bytes. A block holds one packet in
//!   the packet's own layout, except that byte 0 bit 7 means *hot* (stored,
//!   not yet sent) instead of the sequence bit. An empty block has type
//!   byte 0x00. Writing wraps at the end and overwrites the oldest blocks;
//!   at least one unused block always separates the head from the tail.
//! - **X310 family** (\[ID2\], `firmware-notes/distox2-x310.md`, "Data
//!   store"): 19 flash blocks of 1 KB at 0x0000–0x4BFF, each 56 segments
//!   of 18 bytes: packet 1 (bytes 0–7), packet 2 (8–15), a hot flag for
//!   each (16, 17: 0xFF not yet sent, 0x00 sent). A shot is a measurement
//!   and its vector; a calibration reading is its G and M packets. Erased
//!   segments (all 0xFF) separate the tail from the head: the board erases
//!   a whole 1 KB block before it writes into it, and keeps the block
//!   after the one it writes erased, so at most 18 × 56 = 1008 of the 1064
//!   segments hold data (D11). Segment `i` is at `(i / 56) × 1024 + (i %
//!   56) × 18`. The DistoX-BLE is an X310 board: the same layout (its own
//!   data store's layout is UNCERTAIN, D7), read through `3D`.
//!
//! What is Hedgehog's own \[HH\]: the stored packet's byte 0 bit 7 on the
//! X310 family (kept clear: the hot flags say what the sequence bit would
//! not), and the A3's empty type byte (0x00 of the two the document
//! allows). Silent mode marks pending packets and new ones sent (\[AI\]):
//! they are stored, not hot, and never transmitted.

use std::collections::VecDeque;

use crate::wire::distox::Board;

/// A3 blocks.
pub const A3_BLOCKS: usize = 4096;
/// X310 segments: 19 blocks of 56.
pub const X310_SEGMENTS: usize = 19 * 56;

/// Where a queued item's hot flags are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Hot {
    /// An A3 block.
    Block(usize),
    /// One packet of an X310 segment (0 or 1).
    Packet(usize, usize),
    /// Both packets of an X310 segment (a DistoX-BLE frame).
    Segment(usize),
}

/// The data store.
#[derive(Debug, Clone)]
pub struct Flash {
    board: Board,
    bytes: Vec<u8>,
    /// The next block (A3) or segment (X310) to write.
    next: usize,
    /// The hot flags of the items queued for sending, in queue order.
    pending: VecDeque<Hot>,
}

impl Flash {
    /// An empty data store for `board`.
    pub fn new(board: Board) -> Flash {
        let bytes = match board {
            Board::A3 => vec![0u8; A3_BLOCKS * 8],
            _ => vec![0xFFu8; 19 * 1024],
        };
        Flash {
            board,
            bytes,
            next: 0,
            pending: VecDeque::new(),
        }
    }

    /// The byte at data-store address `at`, if `at` is in the data store.
    pub fn byte(&self, at: u16) -> Option<u8> {
        self.bytes.get(at as usize).copied()
    }

    /// The whole data store.
    pub fn bytes(&self) -> &[u8] {
        &self.bytes
    }

    fn segment_at(i: usize) -> usize {
        (i / 56) * 1024 + (i % 56) * 18
    }

    /// Stores what one shot put in the queue (`packets`: one or two
    /// 8-byte packets), hot when `queued` (it waits to be sent), and
    /// remembers where its hot flags are for the acks, one entry per
    /// queued item: a packet on the classic boards, a frame (both packets)
    /// on the DistoX-BLE.
    pub fn store(&mut self, packets: &[Vec<u8>], queued: bool) {
        match self.board {
            Board::A3 => {
                for p in packets {
                    let at = self.next * 8;
                    let mut b = [0u8; 8];
                    let n = p.len().min(8);
                    b[..n].copy_from_slice(&p[..n]);
                    b[0] = (b[0] & 0x7F) | if queued { 0x80 } else { 0 };
                    self.bytes[at..at + 8].copy_from_slice(&b);
                    if queued {
                        self.pending.push_back(Hot::Block(self.next));
                    }
                    self.next = (self.next + 1) % A3_BLOCKS;
                    // The block after the head stays unused.
                    let gap = self.next * 8;
                    self.bytes[gap..gap + 8].fill(0);
                    self.pending.retain(|h| *h != Hot::Block(self.next));
                }
            }
            _ => {
                for pair in packets.chunks(2) {
                    let i = self.next;
                    if i.is_multiple_of(56) {
                        // Into a new 1 KB block: it and the one after it
                        // are erased.
                        for b in [i / 56, (i / 56 + 1) % 19] {
                            self.bytes[b * 1024..(b + 1) * 1024].fill(0xFF);
                            self.pending.retain(|h| match h {
                                Hot::Packet(s, _) | Hot::Segment(s) => *s / 56 != b,
                                Hot::Block(_) => true,
                            });
                        }
                    }
                    let at = Self::segment_at(i);
                    for (k, p) in pair.iter().enumerate() {
                        let mut b = [0xFFu8; 8];
                        let n = p.len().min(8);
                        b[..n].copy_from_slice(&p[..n]);
                        b[0] &= 0x7F;
                        self.bytes[at + 8 * k..at + 8 * k + 8].copy_from_slice(&b);
                        self.bytes[at + 16 + k] = if queued { 0xFF } else { 0x00 };
                    }
                    if queued {
                        if self.board == Board::XBle {
                            self.pending.push_back(Hot::Segment(i));
                        } else {
                            for k in 0..pair.len() {
                                self.pending.push_back(Hot::Packet(i, k));
                            }
                        }
                    }
                    self.next = (i + 1) % X310_SEGMENTS;
                }
            }
        }
    }

    /// The oldest queued item was acknowledged: it is sent.
    pub fn sent(&mut self) {
        match self.pending.pop_front() {
            Some(Hot::Block(b)) => self.bytes[b * 8] &= 0x7F,
            Some(Hot::Packet(s, k)) => self.bytes[Self::segment_at(s) + 16 + k] = 0x00,
            Some(Hot::Segment(s)) => {
                let at = Self::segment_at(s);
                self.bytes[at + 16] = 0x00;
                self.bytes[at + 17] = 0x00;
            }
            None => {}
        }
    }

    /// Every queued item is marked sent (silent mode on \[AI\]).
    pub fn all_sent(&mut self) {
        while !self.pending.is_empty() {
            self.sent();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn packet(kind: u8, n: u8) -> Vec<u8> {
        vec![kind, n, 0, 0, 0, 0, 0, 0]
    }

    #[test]
    fn an_a3_block_is_hot_until_acknowledged_and_the_ring_keeps_a_gap() {
        let mut f = Flash::new(Board::A3);
        f.store(&[packet(1, 1)], true);
        f.store(&[packet(1, 2)], false);
        assert_eq!(f.bytes()[0], 0x81, "hot");
        assert_eq!(f.bytes()[8], 0x01, "silent: stored, not hot");
        f.sent();
        assert_eq!(f.bytes()[0], 0x01);
        // 4096 more: the ring wraps, one block always empty ahead.
        for n in 0..4096u32 {
            f.store(&[packet(1, (n % 250) as u8)], false);
        }
        let empty = (0..A3_BLOCKS).filter(|b| f.bytes()[b * 8] == 0).count();
        assert_eq!(empty, 1);
    }

    #[test]
    fn an_x310_segment_holds_a_shot_with_two_hot_flags_and_a_block_stays_erased() {
        let mut f = Flash::new(Board::X310);
        f.store(&[packet(1, 1), packet(4, 1)], true);
        assert_eq!(&f.bytes()[..2], &[1, 1]);
        assert_eq!(f.bytes()[8], 4);
        assert_eq!(&f.bytes()[16..18], &[0xFF, 0xFF]);
        f.sent();
        assert_eq!(&f.bytes()[16..18], &[0x00, 0xFF]);
        f.sent();
        assert_eq!(&f.bytes()[16..18], &[0x00, 0x00]);
        for n in 0..2000u32 {
            f.store(&[packet(1, (n % 250) as u8), packet(4, 0)], false);
        }
        let used = (0..X310_SEGMENTS)
            .filter(|&i| f.bytes()[Flash::segment_at(i)] != 0xFF)
            .count();
        assert!((1008 - 55..=1008).contains(&used), "{used}");
    }
}
