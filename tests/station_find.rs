//! `hedgehog station` on a big cave: a name the cave does not have is an
//! error naming the nearest names (a case slip included), never a new
//! station made in silence; `--new` makes one; `--join` names the nearest
//! too.

use std::path::PathBuf;
use std::process::{Command, Output};

mod big_cave_support;

use big_cave_support::big_cave;
use hedgehog::store::Store;

fn temp_db(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "hedgehog-station-find-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.sqlite")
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

#[test]
fn an_unknown_station_is_an_error_naming_the_nearest_names_and_new_makes_it() {
    let db = temp_db("current");
    let (_, today) = big_cave(&db, 900);
    let d = db.to_str().unwrap();
    let stations = |db: &std::path::Path| Store::open(db).unwrap().cave_station_names().unwrap();
    let before = stations(&db).len();
    let current = |db: &std::path::Path| {
        let mut s = Store::open(db).unwrap();
        let id = s.current_station(today).unwrap().unwrap();
        s.cave_station_names()
            .unwrap()
            .into_iter()
            .find(|(i, _)| *i == id)
            .unwrap()
            .1
    };
    // A mistyped name: refused, the nearest names said, nothing changed.
    let out = hedgehog(&["station", "--db", d, "--current", "Pf9001"]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out));
    assert!(
        text(&out).contains("no station `Pf9001` in the cave; nearest names: `Pf900`, `Pf90`"),
        "{}",
        text(&out)
    );
    assert!(text(&out).contains("--new makes `Pf9001` a new station"));
    // A case slip is not a new station either: the one meant comes first.
    let out = hedgehog(&["station", "--db", d, "--current", "pf7"]);
    assert!(!out.status.success(), "{}", text(&out));
    assert!(
        text(&out).contains("no station `pf7` in the cave; nearest names: `Pf7`,"),
        "{}",
        text(&out)
    );
    assert_eq!(stations(&db).len(), before, "no station made");
    assert_eq!(current(&db), "T2", "the caver still stands at T2");
    // The exact name: the current station, the same station row.
    let out = hedgehog(&["station", "--db", d, "--current", "Pf7"]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(
        text(&out).contains("the station surveyed in trip \"cave\""),
        "{}",
        text(&out)
    );
    assert_eq!(current(&db), "Pf7");
    assert_eq!(stations(&db).len(), before);
    // --new: a new station, said so.
    let out = hedgehog(&["station", "--db", d, "--current", "Pf9001", "--new"]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(
        text(&out).contains("Pf9001: a new station"),
        "{}",
        text(&out)
    );
    assert_eq!(current(&db), "Pf9001");
    assert_eq!(stations(&db).len(), before + 1);
}

#[test]
fn join_and_next_name_the_nearest_names_of_a_mistyped_station() {
    let db = temp_db("join");
    big_cave(&db, 900);
    let d = db.to_str().unwrap();
    let out = hedgehog(&["station", "--db", d, "--join", "T2", "--into", "Pf4500"]);
    assert!(!out.status.success(), "{}", text(&out));
    assert!(
        text(&out).contains("no station `Pf4500` in the cave; nearest names: `Pf450`,"),
        "{}",
        text(&out)
    );
    assert!(
        !text(&out).contains("--new"),
        "a join never makes a station"
    );
    // --next names a new station as its use; a case slip of a station of
    // the cave is refused.
    let out = hedgehog(&["station", "--db", d, "--next", "pf450"]);
    assert!(!out.status.success(), "{}", text(&out));
    assert!(
        text(&out).contains("nearest names: `Pf450`"),
        "{}",
        text(&out)
    );
    let out = hedgehog(&["station", "--db", d, "--next", "T3"]);
    assert!(out.status.success(), "{}", text(&out));
    assert!(
        text(&out).contains("will be T3: a new station"),
        "{}",
        text(&out)
    );
}
