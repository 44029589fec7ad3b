//! `hedgehog reconstruct` on the real ferenc survey (imported with
//! `hedgehog import --format pmls`): the model file it writes is a closed
//! surface with faces outward, and its summary says every station is
//! inside; a voxel too small for the memory limit and a scope with no
//! usable station are errors before the long work, and nothing is
//! written.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn testdata(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("testdata")
        .join(rel)
}

fn hedgehog(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(args)
        .output()
        .unwrap()
}

/// A station log with ferenc imported.
fn ferenc_log(name: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!(
        "hedgehog-reconstruct-{name}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let db = dir.join("log.sqlite");
    let main = testdata("pmls-ferenc/main.csv");
    let out = hedgehog(&[
        "import",
        "--db",
        db.to_str().unwrap(),
        "--format",
        "pmls",
        main.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (dir, db)
}

/// The vertices and faces of an OBJ file.
fn read_obj(path: &Path) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let text = std::fs::read_to_string(path).unwrap();
    let (mut v, mut f) = (Vec::new(), Vec::new());
    for line in text.lines() {
        let mut w = line.split_whitespace();
        match w.next() {
            Some("v") => {
                let c: Vec<f64> = w.map(|x| x.parse().unwrap()).collect();
                v.push([c[0], c[1], c[2]]);
            }
            Some("f") => {
                let c: Vec<usize> = w.map(|x| x.parse::<usize>().unwrap() - 1).collect();
                assert_eq!(c.len(), 3, "{line}");
                f.push([c[0], c[1], c[2]]);
            }
            _ => {}
        }
    }
    (v, f)
}

#[test]
fn the_ferenc_model_is_watertight_with_every_station_inside() {
    let (dir, db) = ferenc_log("ok");
    let model = dir.join("ferenc.obj");
    let out = hedgehog(&[
        "reconstruct",
        "--db",
        db.to_str().unwrap(),
        "--voxel",
        "0.3,0.25",
        "--out",
        model.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    // The checks' outliers are listed and left out; every stage reported.
    assert!(
        stderr.contains("outlier ") && stderr.contains("(left out)"),
        "{stderr}"
    );
    assert!(stderr.contains("deforming (pass 2, solve 1)"), "{stderr}");
    assert!(stdout.contains("38 of 38 stations inside"), "{stdout}");
    // (Self-intersections: the synthetic caves' tests assert none; on
    // ferenc some folds are left, and the summary counts them.)
    assert!(stdout.contains("pairs of faces crossing"), "{stdout}");
    let (v, f) = read_obj(&model);
    assert!(f.len() > 10_000, "{} faces", f.len());
    // Watertight and consistently oriented: every directed edge once, and
    // its reverse once.
    let mut edges: HashMap<(usize, usize), u32> = HashMap::new();
    for t in &f {
        assert!(t.iter().all(|&i| i < v.len()));
        assert!(t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
        for k in 0..3 {
            *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
        }
    }
    for (&(a, b), &n) in &edges {
        assert_eq!(n, 1, "edge {a}-{b} used {n} times one way");
        assert_eq!(
            edges.get(&(b, a)),
            Some(&1),
            "edge {a}-{b} has no face across it"
        );
    }
    // Outward: a positive enclosed volume, and about the cave's size (the
    // survey spans 20 × 37 × 16 m).
    let vol: f64 = f
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| v[i]);
            (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
                + a[2] * (b[0] * c[1] - b[1] * c[0]))
                / 6.0
        })
        .sum();
    assert!(vol > 50.0 && vol < 20.0 * 37.0 * 16.0, "{vol} m³");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_voxel_too_small_or_no_usable_station_is_refused_before_the_work() {
    let (dir, db) = ferenc_log("bad");
    let model = dir.join("ferenc.ply");
    let out = hedgehog(&[
        "reconstruct",
        "--db",
        db.to_str().unwrap(),
        "--voxel",
        "0.3,0.002",
        "--out",
        model.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("voxel size 0.002 m would need about"),
        "{stderr}"
    );
    assert!(!stderr.contains("voxelising"), "no stage started: {stderr}");
    let out = hedgehog(&[
        "reconstruct",
        "--db",
        db.to_str().unwrap(),
        "--min-splays",
        "100000",
        "--out",
        model.to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("nothing to reconstruct"), "{stderr}");
    let out = hedgehog(&[
        "reconstruct",
        "--db",
        db.to_str().unwrap(),
        "--out",
        dir.join("ferenc.txt").to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains(".ply, .obj or .stl"));
    assert!(!model.exists(), "nothing written");
    let _ = std::fs::remove_dir_all(&dir);
}
