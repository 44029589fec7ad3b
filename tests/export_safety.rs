//! What an export must never do to what the user owns: replace the station
//! log (whatever way its path is spelt, `--force` or not) or another SQLite
//! file, replace a file or a folder's files without `--force`, write two
//! stations into one file where letter case does not count, or leave a
//! folder half-written. The real binary on a real station log.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "hedgehog-export-safety-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn hedgehog(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(args)
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A PMLS survey: stations `names`, 4 m apart eastward, each with 40
/// splays of 3 m all round (a turtle each).
fn survey(dir: &Path, names: &[&str]) -> PathBuf {
    let mut lines = Vec::new();
    for w in names.windows(2) {
        for _ in 0..3 {
            lines.push(format!("1|0|{}|{}|4.000|90.00|0.00", w[0], w[1]));
        }
    }
    for n in names {
        for k in 0..40 {
            let az = (k * 47 % 360) as f64;
            let inc = -80.0 + (k * 37 % 160) as f64;
            lines.push(format!("1|0|{n}||3.000|{az:.2}|{inc:.2}"));
        }
    }
    std::fs::write(dir.join("1.csv"), lines.join("\n") + "\n").unwrap();
    std::fs::write(
        dir.join("main.csv"),
        "id|name|day|team|comment|declination|init_station\n1|t|2026.01.01|||0|\n",
    )
    .unwrap();
    dir.join("main.csv")
}

fn log_with(dir: &Path, names: &[&str]) -> PathBuf {
    let db = dir.join("cave.sqlite");
    let main = survey(dir, names);
    let out = hedgehog(&[
        "import",
        "--db",
        db.to_str().unwrap(),
        "--format",
        "pmls",
        main.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out));
    db
}

fn export(db: &Path, format: &str, out: &Path, force: bool) -> Output {
    let mut args = vec![
        "export",
        "--db",
        db.to_str().unwrap(),
        "--all",
        "--format",
        format,
        "--out",
        out.to_str().unwrap(),
    ];
    if force {
        args.push("--force");
    }
    hedgehog(&args)
}

#[test]
fn an_export_onto_the_station_log_is_refused_and_the_log_left_byte_for_byte() {
    let dir = temp("onto-log");
    let db = log_with(&dir, &["0", "1", "2"]);
    let before = std::fs::read(&db).unwrap();
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    let spelt_otherwise = dir.join("sub/../cave.sqlite");
    for (out, force) in [(&db, false), (&db, true), (&spelt_otherwise, true)] {
        for format in ["survex", "hedgehogs-json"] {
            let o = export(&db, format, out, force);
            assert!(!o.status.success(), "{format} onto {}", out.display());
            assert!(text(&o).contains("is the station log"), "{}", text(&o));
        }
    }
    assert_eq!(std::fs::read(&db).unwrap(), before, "the log untouched");
    // Another station log is refused too, even with --force.
    let other = temp("onto-log-other");
    let db2 = log_with(&other, &["0", "1"]);
    let before2 = std::fs::read(&db2).unwrap();
    let o = export(&db, "survex", &db2, true);
    assert!(!o.status.success());
    assert!(text(&o).contains("is a SQLite database"), "{}", text(&o));
    assert_eq!(std::fs::read(&db2).unwrap(), before2);
    // And a store that can still be read and exported afterwards.
    let ok = export(&db, "survex", &dir.join("cave.svx"), false);
    assert!(ok.status.success(), "{}", text(&ok));
}

#[test]
fn an_existing_file_or_folder_is_kept_without_force_and_replaced_with_it() {
    let dir = temp("exists");
    let db = log_with(&dir, &["0", "1", "2"]);
    let svx = dir.join("mine.svx");
    std::fs::write(&svx, "my own notes\n").unwrap();
    let o = export(&db, "survex", &svx, false);
    assert!(!o.status.success());
    assert!(text(&o).contains("is there already"), "{}", text(&o));
    assert_eq!(std::fs::read_to_string(&svx).unwrap(), "my own notes\n");
    let o = export(&db, "survex", &svx, true);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains(&format!("replaced {}", svx.display())));
    assert!(std::fs::read_to_string(&svx).unwrap().contains("*begin"));

    // A folder export into a folder that holds files.
    let plys = dir.join("turtles");
    std::fs::create_dir_all(&plys).unwrap();
    std::fs::write(plys.join("0.ply"), "old").unwrap();
    std::fs::write(plys.join("README"), "keep me").unwrap();
    let o = export(&db, "turtles-ply", &plys, false);
    assert!(!o.status.success());
    assert!(
        text(&o).contains("a folder holding 2 file(s) is there already"),
        "{}",
        text(&o)
    );
    assert_eq!(std::fs::read(plys.join("0.ply")).unwrap(), b"old");
    let o = export(&db, "turtles-ply", &plys, true);
    assert!(o.status.success(), "{}", text(&o));
    let said = text(&o);
    assert!(
        said.contains(&format!("replaced {}", plys.join("0.ply").display())),
        "{said}"
    );
    assert!(
        !said.contains(&format!("replaced {}", plys.join("1.ply").display())),
        "{said}"
    );
    assert_ne!(std::fs::read(plys.join("0.ply")).unwrap(), b"old");
    assert_eq!(std::fs::read(plys.join("README")).unwrap(), b"keep me");
    // A new folder appears whole, and no staging folder is left about.
    let fresh = dir.join("fresh");
    let o = export(&db, "turtles-ply", &fresh, false);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::read_dir(&fresh).unwrap().count(), 3);
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".hedgehog-"))
        .collect();
    assert!(leftovers.is_empty(), "{leftovers:?}");
}

#[test]
fn two_stations_that_are_one_file_without_letter_case_are_refused() {
    let dir = temp("case");
    let db = log_with(&dir, &["A1", "a1", "B-2"]);
    for format in ["turtles-ply", "turtles-obj", "turtles-stl"] {
        let out = dir.join(format);
        let o = export(&db, format, &out, false);
        assert!(!o.status.success(), "{format}");
        let t = text(&o);
        assert!(t.contains("\"A1\"") && t.contains("\"a1\""), "{t}");
        assert!(t.contains("letter case"), "{t}");
        assert!(!out.exists(), "{format}: nothing written");
    }
}

#[test]
fn a_folder_export_that_fails_part_way_leaves_the_folder_as_it_was() {
    let dir = temp("fails");
    let db = log_with(&dir, &["0", "1", "2"]);
    let plys = dir.join("turtles");
    std::fs::create_dir_all(plys.join("2.ply")).unwrap();
    std::fs::write(plys.join("0.ply"), "old").unwrap();
    let o = export(&db, "turtles-ply", &plys, true);
    assert!(!o.status.success());
    assert!(text(&o).contains("is a folder"), "{}", text(&o));
    assert_eq!(
        std::fs::read(plys.join("0.ply")).unwrap(),
        b"old",
        "not half replaced"
    );
    assert!(!plys.join("1.ply").exists());
}
