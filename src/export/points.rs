//! Splay ends as a point cloud (for CloudCompare and the like), in the
//! cave's coordinates (east, north, up in metres, the cave's origin at
//! 0, 0, 0), splays under 0.1 m left out as for the turtles. Points are in
//! station order, each station of the cave once with its splays of every
//! trip (`--trip`/`--day`: the stations those trips' shots name); each
//! point carries its station (an index, listed by name in the header where
//! the format has one) and its shot.
//!
//! - PLY: binary little-endian, `double x y z`, `int station`, `int shot`
//!   (the station log's row id); comments list the station indices.
//! - XYZ: text, `x y z` per line, every digit kept.
//! - LAS 1.2, point data format 0: a 227-byte header with no variable
//!   length records, 20-byte points; coordinates stored as 32-bit integers
//!   at 0.1 mm (scale 0.0001, offset the minimum rounded down to the
//!   metre), so each point is within 0.05 mm of its `f64`; classification 1
//!   (unclassified), one return, point source id the station index (capped
//!   at 65535).

use glam::DVec3;

use super::{Cave, ExportError, Format, Header, Rendered, one_line};

struct Point {
    p: DVec3,
    station: u32,
    shot: i64,
}

pub(crate) fn render(
    cave: &Cave,
    format: Format,
    header: &Header,
) -> Result<Rendered, ExportError> {
    let mut pts = Vec::new();
    let mut names = Vec::new();
    for h in cave.exported_hedgehogs() {
        if h.splays.is_empty() {
            continue;
        }
        let k = names.len() as u32;
        names.push(one_line(&h.station));
        for s in &h.splays {
            pts.push(Point {
                p: h.position + s.vector,
                station: k,
                shot: s.shot.0,
            });
        }
    }
    if pts.is_empty() {
        return Err(ExportError::NothingToWrite {
            format,
            why: "no splay of 0.1 m or more from a placed station".into(),
        });
    }
    let bytes = match format {
        Format::PointsXyz => xyz(&pts),
        Format::PointsLas => las(&pts, header),
        _ => ply(&pts, &names, header),
    };
    Ok(Rendered {
        files: vec![(String::new(), bytes)],
        stations: names.len(),
        shots: pts.len(),
        splays: pts.len(),
        notes: Vec::new(),
    })
}

fn xyz(pts: &[Point]) -> Vec<u8> {
    let mut s = String::with_capacity(pts.len() * 48);
    for p in pts {
        s.push_str(&format!("{} {} {}\n", p.p.x, p.p.y, p.p.z));
    }
    s.into_bytes()
}

fn ply(pts: &[Point], names: &[String], header: &Header) -> Vec<u8> {
    let mut h = format!(
        "ply\nformat binary_little_endian 1.0\ncomment splay ends; {}\ncomment cave coordinates: east, north, up in metres\n",
        header.line()
    );
    for (k, n) in names.iter().enumerate() {
        h.push_str(&format!("comment station {k}: {n}\n"));
    }
    h.push_str(&format!(
        "element vertex {}\nproperty double x\nproperty double y\nproperty double z\nproperty int station\nproperty int shot\nend_header\n",
        pts.len()
    ));
    let mut b = h.into_bytes();
    for p in pts {
        for c in p.p.to_array() {
            b.extend_from_slice(&c.to_le_bytes());
        }
        b.extend_from_slice(&(p.station as i32).to_le_bytes());
        b.extend_from_slice(&(p.shot.clamp(i32::MIN as i64, i32::MAX as i64) as i32).to_le_bytes());
    }
    b
}

/// LAS scale: 0.1 mm.
pub(crate) const LAS_SCALE: f64 = 0.0001;

fn las(pts: &[Point], header: &Header) -> Vec<u8> {
    let lo = pts
        .iter()
        .fold(DVec3::splat(f64::INFINITY), |a, p| a.min(p.p));
    let offset = lo.floor();
    let q = |p: DVec3| -> [i32; 3] {
        let r = ((p - offset) / LAS_SCALE).round();
        [r.x as i32, r.y as i32, r.z as i32]
    };
    let back = |i: [i32; 3]| offset + DVec3::new(i[0] as f64, i[1] as f64, i[2] as f64) * LAS_SCALE;
    let (mut min, mut max) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for p in pts {
        let v = back(q(p.p));
        min = min.min(v);
        max = max.max(v);
    }
    let (year, yday) = year_and_day(&header.at);
    let mut b: Vec<u8> = Vec::with_capacity(227 + 20 * pts.len());
    b.extend_from_slice(b"LASF");
    b.extend_from_slice(&0u16.to_le_bytes()); // file source id
    b.extend_from_slice(&0u16.to_le_bytes()); // global encoding
    b.extend_from_slice(&[0u8; 16]); // project GUID
    b.push(1); // version major
    b.push(2); // version minor
    b.extend_from_slice(&fixed32("Hedgehog (cave survey)"));
    b.extend_from_slice(&fixed32(&header.program));
    b.extend_from_slice(&yday.to_le_bytes());
    b.extend_from_slice(&year.to_le_bytes());
    b.extend_from_slice(&227u16.to_le_bytes()); // header size
    b.extend_from_slice(&227u32.to_le_bytes()); // offset to point data
    b.extend_from_slice(&0u32.to_le_bytes()); // variable length records
    b.push(0); // point data format 0
    b.extend_from_slice(&20u16.to_le_bytes()); // point record length
    b.extend_from_slice(&(pts.len() as u32).to_le_bytes());
    b.extend_from_slice(&(pts.len() as u32).to_le_bytes()); // by return: all first returns
    for _ in 0..4 {
        b.extend_from_slice(&0u32.to_le_bytes());
    }
    for _ in 0..3 {
        b.extend_from_slice(&LAS_SCALE.to_le_bytes());
    }
    for c in offset.to_array() {
        b.extend_from_slice(&c.to_le_bytes());
    }
    for (hi, lo) in [(max.x, min.x), (max.y, min.y), (max.z, min.z)] {
        b.extend_from_slice(&hi.to_le_bytes());
        b.extend_from_slice(&lo.to_le_bytes());
    }
    debug_assert_eq!(b.len(), 227);
    for p in pts {
        for c in q(p.p) {
            b.extend_from_slice(&c.to_le_bytes());
        }
        b.extend_from_slice(&0u16.to_le_bytes()); // intensity
        b.push(1 | (1 << 3)); // return 1 of 1
        b.push(1); // classification: unclassified
        b.push(0); // scan angle rank
        b.push(0); // user data
        b.extend_from_slice(&(p.station.min(u16::MAX as u32) as u16).to_le_bytes());
    }
    b
}

fn fixed32(s: &str) -> [u8; 32] {
    let mut out = [0u8; 32];
    for (k, c) in s.bytes().filter(u8::is_ascii).take(31).enumerate() {
        out[k] = c;
    }
    out
}

/// Year and day of the year (1-based) of an ISO 8601 date.
fn year_and_day(iso: &str) -> (u16, u16) {
    let Some((y, m, d)) = super::parse_date(iso) else {
        return (0, 0);
    };
    let leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    let before = [0, 31, 59, 90, 120, 151, 181, 212, 243, 273, 304, 334];
    let day = before[(m - 1) as usize] + d + (leap && m > 2) as u32;
    (y as u16, day as u16)
}
