//! What the BLE families' host writes look like when they reach the
//! simulator over a byte stream, and the characteristics they name.
//!
//! BLE keeps message boundaries and a TCP stream does not, so every write
//! and notification travels as one length byte and the message. A message
//! starting with 0x00 is a GATT operation (`00 'S' uuid` subscribe, `00 'W'
//! uuid value` write of a characteristic, `00 'M' lo hi` MTU request); any
//! other message is a write to the family's command characteristic. This
//! framing is Hedgehog's own \[HH\], shared by the app's BLE transport and
//! the simulator; no device document defines it, and it is read here on
//! its own, not with the logger's decoder. The UUIDs are the devices':
//! \[XB\] for the DistoX-BLE, \[S5\] `furbrain/SAP5` for the SAP5, \[CB\]
//! `caveble.py` for the SAP6, \[BR\] for the BRIC.

/// First byte of a GATT operation message \[HH\].
pub const CONTROL: u8 = 0x00;

/// DistoX-BLE notify characteristic (device → host) \[XB\].
pub const XBLE_NOTIFY: &str = "6e400003-b5a3-f393-e0a9-e50e24dcca9e";
/// SAP5 notify characteristic: the roles are the reverse of the
/// DistoX-BLE's (\[S5\], firmware-notes/sap5.md).
pub const SAP5_NOTIFY: &str = "6e400002-b5a3-f393-e0a9-e50e24dcca9e";
/// SAP6 leg characteristic (notify) \[CB\].
pub const SAP6_LEG: &str = "137c4435-8a64-4bcb-93f1-3792c6bdc968";
/// BRIC Measurement Primary (indicate) \[BR\] 0x58D1.
pub const BRIC_PRIMARY: &str = "000058d1-0000-1000-8000-00805f9b34fb";
/// BRIC Measurement Metadata (indicate) \[BR\] 0x58D2.
pub const BRIC_METADATA: &str = "000058d2-0000-1000-8000-00805f9b34fb";
/// BRIC Measurement Errors (indicate) \[BR\] 0x58D3.
pub const BRIC_ERRORS: &str = "000058d3-0000-1000-8000-00805f9b34fb";
/// BRIC Last Time (read/write) \[BR\] 0x58D4.
pub const BRIC_LAST_TIME: &str = "000058d4-0000-1000-8000-00805f9b34fb";

const UUID_LEN: usize = 36;

/// A host message as the device sees it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum HostWrite<'a> {
    /// A write to the command characteristic.
    Command(&'a [u8]),
    /// Notifications or indications switched on for a characteristic.
    Subscribe(&'a str),
    /// A write to another characteristic (BRIC Last Time).
    Write(&'a str, &'a [u8]),
    /// An MTU request.
    Mtu(u16),
    /// A control message that is none of these: the BLE stack would never
    /// hand it on.
    Malformed,
}

/// Reads one host message.
pub fn read_host(msg: &[u8]) -> HostWrite<'_> {
    if msg.first() != Some(&CONTROL) {
        return HostWrite::Command(msg);
    }
    let uuid = || {
        msg.get(2..2 + UUID_LEN)
            .and_then(|u| std::str::from_utf8(u).ok())
    };
    match (msg.get(1), uuid()) {
        (Some(b'S'), Some(u)) => HostWrite::Subscribe(u),
        (Some(b'W'), Some(u)) => HostWrite::Write(u, &msg[2 + UUID_LEN..]),
        (Some(b'M'), _) if msg.len() >= 4 => HostWrite::Mtu(u16::from_le_bytes([msg[2], msg[3]])),
        _ => HostWrite::Malformed,
    }
}

/// One message as it travels over the stream: its length, then itself
/// (`None` past 255 bytes, which no simulated device sends).
pub fn frame_message(msg: &[u8]) -> Option<Vec<u8>> {
    let n = u8::try_from(msg.len()).ok()?;
    Some([&[n][..], msg].concat())
}

/// Splits the whole messages off the front of `buf`, leaving a message cut
/// short for the bytes still to come.
pub fn take_messages(buf: &mut Vec<u8>) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let mut at = 0;
    while let Some(&n) = buf.get(at) {
        let end = at + 1 + n as usize;
        if buf.len() < end {
            break;
        }
        out.push(buf[at + 1..end].to_vec());
        at = end;
    }
    buf.drain(..at);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn host_messages_read_as_written() {
        let sub = [&[0x00, b'S'][..], BRIC_PRIMARY.as_bytes()].concat();
        assert_eq!(read_host(&sub), HostWrite::Subscribe(BRIC_PRIMARY));
        let w = [&[0x00, b'W'][..], BRIC_LAST_TIME.as_bytes(), &[0xEA, 0x07]].concat();
        assert_eq!(
            read_host(&w),
            HostWrite::Write(BRIC_LAST_TIME, &[0xEA, 0x07])
        );
        assert_eq!(read_host(&[0x00, b'M', 0xF7, 0x00]), HostWrite::Mtu(247));
        assert_eq!(read_host(b"scan"), HostWrite::Command(b"scan"));
        assert_eq!(read_host(&[0x00, b'S', b'x']), HostWrite::Malformed);
        assert_eq!(read_host(&[0x00]), HostWrite::Malformed);
    }

    #[test]
    fn messages_split_off_whole() {
        let mut buf = vec![3, 1, 2, 3, 1, 9, 5];
        assert_eq!(take_messages(&mut buf), vec![vec![1, 2, 3], vec![9]]);
        assert_eq!(buf, vec![5]);
        assert_eq!(frame_message(&[7, 8]), Some(vec![2, 7, 8]));
        assert_eq!(frame_message(&[0; 256]), None);
    }
}
