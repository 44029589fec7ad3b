//! Turtles as meshes: one file per station of the cave whose turtle closes
//! (at least three splays spanning a volume), named after the station
//! (`<station>.ply`; characters outside letters, digits, `_ - .` written
//! `+XX`, a leading `.` as `+2e`). A station's turtle is built from its
//! splays of every trip: a station shot on two days is one turtle, one
//! file. `--trip`/`--day` write the turtles of the stations those trips'
//! shots name, each whole. In the cave's coordinates (east, north, up in
//! metres, the cave's origin at 0, 0, 0). Each mesh holds only
//! the vertices its faces use, faces counter-clockwise seen from outside,
//! and is checked to be watertight (every edge in exactly two faces, once
//! each way) before anything is written.
//!
//! - PLY: binary little-endian, `double` vertices, `uchar`/`int` face lists.
//! - OBJ: text, one `o <station>` object, every digit kept.
//! - STL: binary; STL holds single precision only (about 0.1 mm at 1 km
//!   from the origin), and no shared vertices (readers merge them).

use std::collections::BTreeMap;

use glam::DVec3;

use super::{Cave, ExportError, Format, Header, Rendered, file_stem, one_line};
use crate::geometry::turtle::Turtle;

/// A turtle (or the reconstructed model, `super::model`) ready to write.
pub(super) struct Mesh {
    pub(super) vertices: Vec<DVec3>,
    pub(super) faces: Vec<[u32; 3]>,
}

pub(crate) fn render(
    cave: &Cave,
    format: Format,
    header: &Header,
) -> Result<Rendered, ExportError> {
    let mut files = Vec::new();
    let (mut stations, mut splays) = (0, 0);
    let mut skipped = 0;
    for h in cave.exported_hedgehogs() {
        let Ok(turtle) = Turtle::new(h) else {
            skipped += 1;
            continue;
        };
        if !turtle.is_closed() {
            skipped += 1;
            continue;
        }
        let mesh = closed_mesh(&turtle).map_err(|why| ExportError::OpenMesh {
            station: h.station.clone(),
            why,
        })?;
        let what = format!(
            "turtle of station {}, {} splays; {}",
            one_line(&h.station),
            h.splays.len(),
            header.line()
        );
        let bytes = match format {
            Format::TurtlesObj => obj(&mesh, &h.station, &what),
            Format::TurtlesStl => stl(&mesh, &what),
            _ => ply(&mesh, &what),
        };
        files.push((
            format!("{}.{}", file_stem(&h.station), format.file_extension()),
            bytes,
        ));
        stations += 1;
        splays += h.splays.len();
    }
    if files.is_empty() {
        return Err(ExportError::NothingToWrite {
            format,
            why: format!(
                "no station has a closed turtle ({skipped} station(s) with too few splays, or splays that span no volume)"
            ),
        });
    }
    Ok(Rendered {
        files,
        stations,
        shots: splays,
        splays,
        notes: Vec::new(),
    })
}

/// The turtle's faces over the vertices they use, checked watertight.
fn closed_mesh(t: &Turtle) -> Result<Mesh, String> {
    let (all, faces) = t.mesh();
    let mut map: BTreeMap<usize, u32> = BTreeMap::new();
    let mut vertices = Vec::new();
    let mut out = Vec::with_capacity(faces.len());
    for f in &faces {
        let mut g = [0u32; 3];
        for (k, &i) in f.iter().enumerate() {
            g[k] = *map.entry(i).or_insert_with(|| {
                vertices.push(all[i]);
                (vertices.len() - 1) as u32
            });
        }
        out.push(g);
    }
    // Every directed edge once, and its reverse once.
    let mut edges: BTreeMap<(u32, u32), usize> = BTreeMap::new();
    for f in &out {
        if f[0] == f[1] || f[1] == f[2] || f[0] == f[2] {
            return Err(format!("face {f:?} repeats a vertex"));
        }
        for k in 0..3 {
            *edges.entry((f[k], f[(k + 1) % 3])).or_default() += 1;
        }
    }
    for (&(a, b), &n) in &edges {
        if n != 1 || edges.get(&(b, a)) != Some(&1) {
            return Err(format!("edge {a}-{b} is not shared by exactly two faces"));
        }
    }
    if out.len() < 4 {
        return Err(format!("only {} faces", out.len()));
    }
    Ok(Mesh {
        vertices,
        faces: out,
    })
}

pub(super) fn ply(m: &Mesh, what: &str) -> Vec<u8> {
    let mut b = format!(
        "ply\nformat binary_little_endian 1.0\ncomment {what}\ncomment cave coordinates: east, north, up in metres\n\
         element vertex {}\nproperty double x\nproperty double y\nproperty double z\n\
         element face {}\nproperty list uchar int vertex_indices\nend_header\n",
        m.vertices.len(),
        m.faces.len()
    )
    .into_bytes();
    for v in &m.vertices {
        for c in v.to_array() {
            b.extend_from_slice(&c.to_le_bytes());
        }
    }
    for f in &m.faces {
        b.push(3);
        for i in f {
            b.extend_from_slice(&(*i as i32).to_le_bytes());
        }
    }
    b
}

pub(super) fn obj(m: &Mesh, station: &str, what: &str) -> Vec<u8> {
    let mut s = format!(
        "# {what}\n# cave coordinates: east, north, up in metres\no {}\n",
        one_line(station)
    );
    for v in &m.vertices {
        s.push_str(&format!("v {} {} {}\n", v.x, v.y, v.z));
    }
    for f in &m.faces {
        s.push_str(&format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1));
    }
    s.into_bytes()
}

pub(super) fn stl(m: &Mesh, what: &str) -> Vec<u8> {
    let mut b = Vec::with_capacity(84 + 50 * m.faces.len());
    let mut head = [b' '; 80];
    // "solid" must not start a binary STL's header.
    let text = format!("Hedgehog {what}");
    for (k, c) in text.bytes().take(80).enumerate() {
        head[k] = if c.is_ascii() { c } else { b'?' };
    }
    b.extend_from_slice(&head);
    b.extend_from_slice(&(m.faces.len() as u32).to_le_bytes());
    for f in &m.faces {
        let [a, c, d] = f.map(|i| m.vertices[i as usize]);
        let n = (c - a).cross(d - a).normalize_or_zero();
        for v in [n, a, c, d] {
            for x in v.to_array() {
                b.extend_from_slice(&(x as f32).to_le_bytes());
            }
        }
        b.extend_from_slice(&0u16.to_le_bytes());
    }
    b
}
