//! Whole messages over a byte stream: the length-prefixed framing that
//! carries BLE notifications and writes (DistoX-BLE, SAP5, SAP6, BRIC)
//! over a TCP link between the simulator and the daemon, one message per
//! GATT notification or write, as the BLE transport hands them over.
//!
//! A frame is one byte holding the message's length, then the message.
//! GATT values of these devices are at most 20–57 bytes, well under the
//! 255 a frame can hold. No I/O: bytes in, messages out.

/// One message as a frame. Messages longer than 255 bytes cannot be
/// framed: `None`.
pub fn frame_message(msg: &[u8]) -> Option<Vec<u8>> {
    let n = u8::try_from(msg.len()).ok()?;
    let mut v = Vec::with_capacity(msg.len() + 1);
    v.push(n);
    v.extend_from_slice(msg);
    Some(v)
}

/// Splits the complete frames off the front of `buf`, leaving an
/// incomplete one for the bytes still to come.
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
    fn frames_split_back_into_their_messages_whatever_the_chunks() {
        let msgs: Vec<Vec<u8>> = vec![vec![], vec![1], vec![2; 20], vec![3; 255]];
        let stream: Vec<u8> = msgs
            .iter()
            .flat_map(|m| frame_message(m).unwrap())
            .collect();
        for chunk in [1, 2, 7, 300] {
            let (mut buf, mut got) = (Vec::new(), Vec::new());
            for c in stream.chunks(chunk) {
                buf.extend_from_slice(c);
                got.extend(take_messages(&mut buf));
            }
            assert_eq!(got, msgs, "chunks of {chunk}");
            assert!(buf.is_empty());
        }
        assert_eq!(frame_message(&[0; 256]), None);
    }
}
