//! Fingerprints of results: a value's `Debug` text, every number in it
//! rounded to 10 significant digits, hashed with 64-bit FNV-1a. Shared by
//! `tests/fingerprints.rs`, which pins them, and `benches/field.rs`, which
//! prints them, so that a change meant only to be faster can be seen, and
//! is tested, to give the same results.
//!
//! FNV-1a, not `std`'s `DefaultHasher`, whose algorithm Rust does not
//! promise to keep between releases. The rounding keeps a fingerprint the
//! same where a platform's `sin`, `cos` or `atan2` differs from glibc's in
//! the last bit or two; any change a surveyor could see (a millimetre, a
//! hundredth of a degree, a finding more or less, other words) still
//! changes it.
#![allow(dead_code)]

/// 64-bit FNV-1a of `bytes`.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// `text` with every decimal number in it (one with a `.` or an exponent,
/// as `Debug` prints an `f64`) rounded to 10 significant digits; integers,
/// quoted strings (station names such as `"1.10"`, messages) and
/// everything else as they are.
pub fn rounded(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let mut quoted = false;
    while i < b.len() {
        if quoted || b[i] == b'"' {
            if b[i] == b'\\' && i + 1 < b.len() {
                out.push('\\');
                i += 1;
            } else if b[i] == b'"' {
                quoted = !quoted;
            }
            let c = text[i..].chars().next().unwrap();
            out.push(c);
            i += c.len_utf8();
            continue;
        }
        let starts_number = b[i].is_ascii_digit()
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'));
        if !starts_number {
            let c = text[i..].chars().next().unwrap();
            out.push(c);
            i += c.len_utf8();
            continue;
        }
        let start = i;
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        let mut decimal = false;
        if i + 1 < b.len() && b[i] == b'.' && b[i + 1].is_ascii_digit() {
            decimal = true;
            i += 1;
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
        }
        if i < b.len() && b[i] == b'e' {
            let mut j = i + 1;
            if j < b.len() && b[j] == b'-' {
                j += 1;
            }
            if j < b.len() && b[j].is_ascii_digit() {
                decimal = true;
                while j < b.len() && b[j].is_ascii_digit() {
                    j += 1;
                }
                i = j;
            }
        }
        let n = &text[start..i];
        match n.parse::<f64>() {
            Ok(x) if decimal => out.push_str(&format!("{x:.9e}")),
            _ => out.push_str(n),
        }
    }
    out
}

/// The fingerprint of `value`, as 16 hex digits.
pub fn fingerprint(value: &impl std::fmt::Debug) -> String {
    format!("{:016x}", fnv1a(rounded(&format!("{value:?}")).as_bytes()))
}
