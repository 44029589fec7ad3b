//! The reconstructed cave model (`hedgehog reconstruct`: the
//! `reconstruct` crate's mesh) as one mesh file, PLY, OBJ or STL by the
//! output's extension, written as the turtles are (`super::mesh`: cave
//! coordinates, faces counter-clockwise seen from outside) behind the
//! export's guards and commit: never the station log nor a database, a
//! file there already only when asked, a temporary file synced and
//! renamed. It checks nothing of the mesh: the caller hands it a closed
//! one.

use std::path::{Path, PathBuf};

use glam::DVec3;

use super::ExportError;
use super::commit::{check_file, commit};
use super::mesh::{Mesh, obj, ply, stl};

/// The mesh formats a model is written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelFormat {
    /// Binary little-endian PLY, `double` vertices.
    Ply,
    /// Text OBJ, every digit kept.
    Obj,
    /// Binary STL (single precision).
    Stl,
}

impl ModelFormat {
    /// The format a file name's extension names (`.ply`, `.obj`, `.stl`,
    /// any letter case).
    pub fn of_path(path: &Path) -> Option<ModelFormat> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "ply" => Some(ModelFormat::Ply),
            "obj" => Some(ModelFormat::Obj),
            "stl" => Some(ModelFormat::Stl),
            _ => None,
        }
    }
}

/// Checks that `out` may be written (see the module docs), before the
/// long work that makes the model.
pub fn check_model_output(out: &Path, db: &Path, replace: bool) -> Result<(), ExportError> {
    check_file(out, db, replace)
}

/// Writes the model to `out` in `format`; `what` goes in the file's
/// header comment. Returns the path written.
pub fn write_model(
    db: &Path,
    out: &Path,
    replace: bool,
    format: ModelFormat,
    vertices: Vec<DVec3>,
    faces: Vec<[u32; 3]>,
    what: &str,
) -> Result<PathBuf, ExportError> {
    check_file(out, db, replace)?;
    let mesh = Mesh { vertices, faces };
    let bytes = match format {
        ModelFormat::Ply => ply(&mesh, what),
        ModelFormat::Obj => obj(&mesh, "cave", what),
        ModelFormat::Stl => stl(&mesh, what),
    };
    let (files, _) = commit(out, false, &[(String::new(), bytes)], db)?;
    Ok(files
        .into_iter()
        .next()
        .unwrap_or_else(|| out.to_path_buf()))
}
