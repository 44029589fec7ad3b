//! The model `hedgehog reconstruct` writes, read by Python's trimesh (which
//! `.ci/run` installs, pinned): a small synthetic cave reconstructed as
//! PLY, OBJ and STL, each watertight, consistently wound, enclosing a
//! positive volume (faces outward) and holding every station (trimesh's
//! `contains`). A missing python3 or package fails the test saying what to
//! install (`export_support::python`), never a skip.

mod export_support;

use std::process::Command;

use export_support::{coordinates, python, synthetic_db, temp};

const TRIMESH: &str = r#"
import json
stations = json.load(open(sys.argv[1]))
for path in sys.argv[2:]:
    m = trimesh.load(path, force="mesh")
    inside = m.contains([p for _, p in stations])
    out = [n for (n, _), i in zip(stations, inside) if not i]
    print(path, m.is_watertight, m.is_winding_consistent, repr(float(m.volume)), len(m.faces), ",".join(out) or "-")
"#;

#[test]
fn the_reconstructed_model_is_watertight_outward_and_holds_every_station_in_trimesh() {
    let dir = temp("reconstruct-tools");
    let (db, _) = synthetic_db(&dir);
    let stations: Vec<(String, [f64; 3])> = coordinates(&db, "synthetic").into_iter().collect();
    assert!(stations.len() >= 8, "{} stations", stations.len());
    let list = dir.join("stations.json");
    std::fs::write(&list, serde_json::to_string(&stations).unwrap()).unwrap();
    let mut models = Vec::new();
    for ext in ["ply", "obj", "stl"] {
        let model = dir.join(format!("synthetic.{ext}"));
        let out = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
            .args(["reconstruct", "--db"])
            .arg(&db)
            .args(["--trip", "synthetic", "--voxel", "0.2", "--out"])
            .arg(&model)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(model.is_file(), "{} written", model.display());
        models.push(model);
    }
    let mut args = vec![list.to_str().unwrap()];
    args.extend(models.iter().map(|m| m.to_str().unwrap()));
    let text = python(&dir, TRIMESH, &args);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 3, "one line per model:\n{text}");
    let mut volumes = Vec::new();
    for line in lines {
        let w: Vec<&str> = line.split(' ').collect();
        let (path, watertight, winding, volume, faces, outside) =
            (w[0], w[1], w[2], w[3], w[4], w[5]);
        assert_eq!(watertight, "True", "{path} is not watertight");
        assert_eq!(winding, "True", "{path} is not consistently wound");
        let v: f64 = volume.parse().unwrap();
        assert!(v > 1.0, "{path}: volume {v} m³ (negative: faces inward)");
        let faces: usize = faces.parse().unwrap();
        assert!(faces > 1000, "{path}: {faces} faces");
        assert_eq!(outside, "-", "{path}: stations outside the model");
        volumes.push(v);
    }
    // The three formats hold the same model (STL in single precision).
    for v in &volumes[1..] {
        assert!(
            (v - volumes[0]).abs() < 1e-3 * volumes[0],
            "volumes {volumes:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
