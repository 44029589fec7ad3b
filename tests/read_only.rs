//! `hedgehog` on a station log it may not write: a read-only file, a file
//! in a read-only folder, and a read-only folder holding a `-wal` with no
//! `-shm` beside it (a killed logger's files, copied). The commands that
//! only read (`stations`, `check`, `export`) print what they print on a
//! writable copy; a command that writes (`station --current`) says the log
//! is not writable, naming it, and changes nothing.
//!
//! Root writes any file whatever its mode, so when the tests run as root
//! (as in CI) the commands run as the user `nobody` (uid and gid 65534),
//! for whom the modes hold; as any other user they run as that user.
#![cfg(unix)]

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use hedgehog::store::Store;

/// The user the read-only commands run as when the tests run as root.
const NOBODY: u32 = 65534;

struct Setup {
    dir: PathBuf,
    /// The binary, where the command's user can run it.
    bin: PathBuf,
    /// `Some(NOBODY)` when the tests run as root.
    user: Option<u32>,
}

fn setup(name: &str) -> Setup {
    let dir =
        std::env::temp_dir().join(format!("hedgehog-read-only-{}-{name}", std::process::id()));
    if dir.exists() {
        make_writable(&dir);
        std::fs::remove_dir_all(&dir).unwrap();
    }
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
    // Who the test runs as: the owner of a file it makes.
    let probe = dir.join("probe");
    std::fs::write(&probe, b"").unwrap();
    let root = std::fs::metadata(&probe).unwrap().uid() == 0;
    let user = root.then_some(NOBODY);
    // The target folder may not be open to nobody (/root/...): a link, or
    // a copy, of the binary in the test's folder.
    let bin = if root {
        let bin = dir.join("hedgehog");
        if std::fs::hard_link(env!("CARGO_BIN_EXE_hedgehog"), &bin).is_err() {
            std::fs::copy(env!("CARGO_BIN_EXE_hedgehog"), &bin).unwrap();
        }
        std::fs::set_permissions(&bin, std::fs::Permissions::from_mode(0o755)).unwrap();
        bin
    } else {
        PathBuf::from(env!("CARGO_BIN_EXE_hedgehog"))
    };
    Setup { dir, bin, user }
}

/// Gives a folder to the command's user (a folder of their own, as the
/// surveyor's home is theirs), with `mode`.
fn own(s: &Setup, dir: &Path, mode: u32) {
    std::fs::create_dir_all(dir).unwrap();
    if let Some(u) = s.user {
        std::os::unix::fs::chown(dir, Some(u), Some(u)).unwrap();
    }
    std::fs::set_permissions(dir, std::fs::Permissions::from_mode(mode)).unwrap();
}

fn set_mode(path: &Path, mode: u32) {
    std::fs::set_permissions(path, std::fs::Permissions::from_mode(mode)).unwrap();
}

/// So that the test's folder can be removed again.
fn make_writable(dir: &Path) {
    for e in walk(dir) {
        let _ = std::fs::set_permissions(&e, std::fs::Permissions::from_mode(0o755));
    }
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = vec![dir.to_path_buf()];
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(walk(&p));
            } else {
                out.push(p);
            }
        }
    }
    out
}

/// `hedgehog ARGS` as the test's own user (to make and read the
/// writable logs).
fn run_as_me(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(args)
        .output()
        .unwrap()
}

/// `hedgehog ARGS` as the command's user: nobody when the test is root.
fn run_as_user(s: &Setup, args: &[&str]) -> Output {
    let mut c = Command::new(&s.bin);
    c.args(args).env("HOME", &s.dir);
    if let Some(u) = s.user {
        c.uid(u).gid(u);
    }
    c.output()
        .unwrap_or_else(|e| panic!("running {} as user {:?}: {e}", s.bin.display(), s.user))
}

fn text(o: &Output) -> String {
    format!(
        "status {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn data(rel: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
        .to_string_lossy()
        .into_owned()
}

/// A log of the two-trip test survey (made and closed: no `-wal` left).
fn make_log(path: &Path) {
    let o = run_as_me(&[
        "import",
        "--db",
        path.to_str().unwrap(),
        "--format",
        "pmls",
        &data("v2-two-trip-survey/main.csv"),
    ]);
    assert!(o.status.success(), "{}", text(&o));
}

/// The reading commands on `db`, as `run` runs them: each one's exit
/// status and standard output, and the Survex export's text (written to
/// `out`).
fn readings(db: &Path, out: &Path, run: &dyn Fn(&[&str]) -> Output) -> Vec<(Option<i32>, String)> {
    let db = db.to_str().unwrap();
    let svx = out.join("cave.svx");
    let _ = std::fs::remove_file(&svx);
    let mut got = Vec::new();
    for args in [
        vec!["stations", "--db", db],
        vec!["check", "--db", db],
        vec!["check", "--all", "--json", "--db", db],
    ] {
        let o = run(&args);
        assert!(
            o.stderr.is_empty() || !String::from_utf8_lossy(&o.stderr).contains("hedgehog:"),
            "{args:?}: {}",
            text(&o)
        );
        got.push((
            o.status.code(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
        ));
    }
    let o = run(&[
        "export",
        "--db",
        db,
        "--all",
        "--format",
        "survex",
        "--out",
        svx.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "export: {}", text(&o));
    // Its first line says when it was written.
    let svx = std::fs::read_to_string(&svx).unwrap();
    let (stamp, rest) = svx.split_once('\n').unwrap();
    assert!(
        stamp.starts_with("; Hedgehog ") && stamp.contains(" export of cave.sqlite, "),
        "{stamp}"
    );
    got.push((o.status.code(), rest.to_string()));
    got
}

/// A writing command on `db` fails, saying `why`, and leaves the file as
/// it was.
fn assert_not_writable(s: &Setup, db: &Path, why: &str) {
    let before = std::fs::read(db).unwrap();
    let o = run_as_user(
        s,
        &["station", "--current", "2", "--db", db.to_str().unwrap()],
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains(&format!(
            "{}: the station log is not writable: {why}",
            db.display()
        )),
        "{t}"
    );
    assert!(t.contains("nothing was changed"), "{t}");
    assert!(!t.contains("panicked"), "{t}");
    assert_eq!(std::fs::read(db).unwrap(), before, "the log unchanged");
}

#[test]
fn a_read_only_log_reads_as_a_writable_one_and_refuses_writes_by_name() {
    let s = setup("file");
    let out = s.dir.join("out");
    own(&s, &out, 0o755);
    let writable = s.dir.join("w").join("cave.sqlite");
    std::fs::create_dir_all(writable.parent().unwrap()).unwrap();
    make_log(&writable);
    let want = readings(&writable, &out, &|a| run_as_me(a));
    assert!(want[0].1.lines().count() > 5, "stations listed: {want:?}");

    // A read-only file in the user's own folder.
    let folder = s.dir.join("file-444");
    own(&s, &folder, 0o755);
    let db = folder.join("cave.sqlite");
    std::fs::copy(&writable, &db).unwrap();
    set_mode(&db, 0o444);
    let got = readings(&db, &out, &|a| run_as_user(&s, a));
    assert_eq!(got, want, "a read-only file reads as the writable one");
    assert_not_writable(&s, &db, "the file is read-only");

    // A writable file in a read-only folder: no -wal or -shm can be made.
    let folder = s.dir.join("folder-555");
    own(&s, &folder, 0o755);
    let db = folder.join("cave.sqlite");
    std::fs::copy(&writable, &db).unwrap();
    set_mode(&db, 0o666);
    set_mode(&folder, 0o555);
    let got = readings(&db, &out, &|a| run_as_user(&s, a));
    assert_eq!(
        got, want,
        "a log in a read-only folder reads as the writable one"
    );
    assert_not_writable(
        &s,
        &db,
        &format!(
            "SQLite cannot make or write its -wal and -shm files beside it (is {} read-only?)",
            folder.display()
        ),
    );
    let files: Vec<_> = std::fs::read_dir(&folder)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(files, ["cave.sqlite"], "nothing made beside it");

    make_writable(&s.dir);
    std::fs::remove_dir_all(&s.dir).unwrap();
}

#[test]
fn a_read_only_folder_with_a_wal_and_no_shm_reads_every_committed_shot() {
    let s = setup("wal");
    let out = s.dir.join("out");
    own(&s, &out, 0o755);
    let writable = s.dir.join("w").join("cave.sqlite");
    std::fs::create_dir_all(writable.parent().unwrap()).unwrap();
    make_log(&writable);
    let folder = s.dir.join("killed");
    own(&s, &folder, 0o755);
    let db = folder.join("cave.sqlite");
    {
        // A second survey committed into the -wal, copied while the log
        // is still open (as a killed logger leaves it), without its -shm.
        let mut store = Store::open(&writable).unwrap();
        hedgehog::import::import(
            &mut store,
            hedgehog::import::SurveyFormat::Pmls,
            Path::new(&data("pmls-shared-names/main.csv")),
            None,
        )
        .unwrap();
        let wal = PathBuf::from(format!("{}-wal", writable.display()));
        assert!(
            std::fs::metadata(&wal).unwrap().len() > 0,
            "the import is in the -wal"
        );
        std::fs::copy(&writable, &db).unwrap();
        std::fs::copy(&wal, folder.join("cave.sqlite-wal")).unwrap();
        // The main file alone has only the first survey's two trips.
        let alone = s.dir.join("alone.sqlite");
        std::fs::copy(&writable, &alone).unwrap();
        assert_eq!(
            Store::open_read_only(&alone)
                .unwrap()
                .trips()
                .unwrap()
                .len(),
            2
        );
    }
    // Closed: the writable log has all six trips, checkpointed.
    assert_eq!(
        Store::open_read_only(&writable)
            .unwrap()
            .trips()
            .unwrap()
            .len(),
        6
    );
    let want = readings(&writable, &out, &|a| run_as_me(a));
    assert!(want[3].1.contains("*title \"Barlang (id 4)\""), "{want:?}");

    set_mode(&db, 0o444);
    set_mode(&folder.join("cave.sqlite-wal"), 0o444);
    set_mode(&folder, 0o555);
    let got = readings(&db, &out, &|a| run_as_user(&s, a));
    assert_eq!(got, want, "the -wal's trips are read too");
    let files: Vec<_> = std::fs::read_dir(&folder)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(files.len(), 2, "nothing made beside it: {files:?}");
    assert_not_writable(&s, &db, "the file is read-only");

    make_writable(&s.dir);
    std::fs::remove_dir_all(&s.dir).unwrap();
}
