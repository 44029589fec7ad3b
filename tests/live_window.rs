//! A real `hedgehog live` window on a virtual X server (Xvfb, Mesa's
//! software GL): started with a simulated device, it logs shots into the
//! station log, its title names the trip and the station count, a
//! screenshot of it is not blank, and SIGTERM closes the window and stops
//! the daemon cleanly. The screenshot is kept under `target/ci-artifacts/`.
//!
//! Needs `Xvfb`, ImageMagick (`import`, `convert`) and `xdotool`
//! (`.ci/run` installs them). Without one of them the tests fail, naming it
//! and the `apt-get install` that brings it: a test that skipped would pass
//! with the window untested.

#![cfg(target_os = "linux")]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

mod big_cave_support;
mod testdata_support;

use hedgehog::store::{Store, Table};
use testdata_support::testdata;

fn have(tool: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

struct Kill(Child);
impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts Xvfb on a free display with a 1280×800 screen; returns it and
/// the display name.
fn xvfb() -> (Kill, String) {
    xvfb_sized("1280x800x24")
}

/// Starts Xvfb on a free display with a screen of this geometry.
fn xvfb_sized(screen: &str) -> (Kill, String) {
    let mut child = Command::new("Xvfb")
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            screen,
            "-nolisten",
            "tcp",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("starting Xvfb");
    let mut line = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut line)
        .expect("Xvfb says its display");
    let n = line.trim().to_string();
    assert!(!n.is_empty(), "Xvfb gave no display number");
    (Kill(child), format!(":{n}"))
}

fn counts(db: &Path) -> Option<(i64, usize)> {
    let mut s = Store::open_read_only(db).ok()?;
    let shots = s.count(Table::Shots).ok()?;
    let trip = s.trip_by_name("window test").ok()??;
    Some((shots, s.station_names(trip.id).ok()?.len()))
}

fn window_name(display: &str) -> Option<String> {
    let out = Command::new("xdotool")
        .args(["search", "--name", "^Hedgehog", "getwindowname"])
        .env("DISPLAY", display)
        .output()
        .ok()?;
    let s = String::from_utf8_lossy(&out.stdout).trim().to_string();
    (!s.is_empty()).then_some(s)
}

fn stations_in(title: &str) -> Option<usize> {
    title
        .split(" — ")
        .find_map(|part| part.strip_suffix(" stations"))?
        .parse()
        .ok()
}

/// Fails the test, naming the tool, when a window tool is not installed.
fn require_tools() {
    let tools = [
        ("Xvfb", "xvfb"),
        ("import", "imagemagick"),
        ("convert", "imagemagick"),
        ("xdotool", "xdotool"),
    ];
    let missing: Vec<String> = tools
        .iter()
        .filter(|(t, _)| !have(t))
        .map(|(t, p)| format!("{t} (package {p})"))
        .collect();
    assert!(
        missing.is_empty(),
        "the window test needs {}: `.ci/run` installs them, or \
         `apt-get install xvfb imagemagick xdotool libgl1-mesa-dri libegl1`",
        missing.join(", ")
    );
}

/// Where the screenshots are kept for CI: `target/ci-artifacts/`.
fn artifacts() -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .parent()
        .unwrap()
        .join("ci-artifacts");
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Says where an artifact is, straight to the process's stderr, past the
/// test harness's capture, so the CI log names it even when the test
/// passes.
fn say_artifact(what: &str, path: &Path) {
    use std::io::Write;
    let _ = writeln!(
        std::io::stderr().lock(),
        "{what} (CI artifact): {}",
        path.display()
    );
}

#[test]
fn live_window_under_xvfb_logs_shows_the_trip_and_is_not_blank() {
    require_tools();
    let dir = std::env::temp_dir().join(format!("hedgehog-live-window-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let db = dir.join("log.sqlite");
    let (_x, display) = xvfb();
    let app = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "live",
            "--sim",
            "synthetic-good",
            "--speed",
            "50",
            "--trip",
            "window test",
            "--db",
        ])
        .arg(&db)
        .env("DISPLAY", &display)
        .env_remove("WAYLAND_DISPLAY")
        // Mesa's software renderer; eframe's own storage kept out of $HOME.
        .env("LIBGL_ALWAYS_SOFTWARE", "1")
        .env("XDG_DATA_HOME", &dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut app = Kill(app);

    // Shots arrive, the window shows them.
    let end = Instant::now() + Duration::from_secs(90);
    let (title, before, after) = loop {
        assert!(Instant::now() < end, "no window with shots within 90 s");
        if let Ok(Some(status)) = app.0.try_wait() {
            let mut err = String::new();
            let _ = std::io::Read::read_to_string(app.0.stderr.as_mut().unwrap(), &mut err);
            panic!("hedgehog live exited early ({status}): {err}");
        }
        std::thread::sleep(Duration::from_millis(300));
        let Some(before) = counts(&db) else { continue };
        if before.0 < 50 || before.1 < 3 {
            continue;
        }
        let Some(title) = window_name(&display) else {
            continue;
        };
        let after = counts(&db).unwrap_or(before);
        // The title can lag a frame behind the log: wait until it has a count.
        if stations_in(&title).is_some_and(|n| n >= 3) {
            break (title, before, after);
        }
    };
    assert!(
        title.starts_with("Hedgehog — trip window test — "),
        "title {title:?}"
    );
    let n = stations_in(&title).unwrap();
    // The view lags the log by at most a scene: between the counts read
    // just before the title was, and the count a moment after.
    assert!(
        n <= after.1 && n + 2 >= before.1,
        "title says {n} stations; the log had {} then {}",
        before.1,
        after.1
    );

    // A screenshot, kept for CI. The window draws its turtles a few
    // frames after the title changes (slower on a loaded machine): take
    // screenshots until one shows the view drawn, or 30 s pass.
    let png = artifacts().join("live-window.png");
    let end = Instant::now() + Duration::from_secs(30);
    let (sd, colours, view, vc) = loop {
        let shot = screenshot(&display, &png);
        let drawn = shot.0 > 0.05 && shot.1 > 100 && shot.3 > 20;
        if drawn || Instant::now() > end {
            break shot;
        }
        std::thread::sleep(Duration::from_millis(250));
    };
    say_artifact("live window screenshot", &png);
    assert!(
        sd > 0.05 && colours > 100,
        "the screenshot looks blank after 30 s: standard deviation {sd}, {colours} colours ({})",
        png.display()
    );
    // The 3D view drew the turtles: the left half of the window (the view)
    // holds more than its dark background.
    assert!(
        vc > 20,
        "the 3D view is empty after 30 s: {view} ({})",
        png.display()
    );

    // SIGTERM closes the window as its close button does (there is no
    // window manager here to ask), stopping the daemon and closing the log.
    nix::sys::signal::kill(
        nix::unistd::Pid::from_raw(app.0.id() as i32),
        nix::sys::signal::Signal::SIGTERM,
    )
    .unwrap();
    let end = Instant::now() + Duration::from_secs(20);
    let status = loop {
        if let Ok(Some(s)) = app.0.try_wait() {
            break Some(s);
        }
        if Instant::now() > end {
            break None;
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let status = status.expect("hedgehog live did not exit within 20 s of closing its window");
    let mut err = String::new();
    let _ = std::io::Read::read_to_string(app.0.stderr.as_mut().unwrap(), &mut err);
    assert!(status.success(), "exit status {status}: {err}");
    let (shots, _) = counts(&db).unwrap();
    assert!(shots >= before.0);
}

/// Takes a screenshot of the whole display into `png`; returns its
/// standard deviation and colour count, and those of the 3D view's part
/// (as `convert` printed them, and the count).
fn screenshot(display: &str, png: &Path) -> (f64, usize, String, usize) {
    let ok = Command::new("import")
        .args(["-window", "root"])
        .arg(png)
        .env("DISPLAY", display)
        .status()
        .unwrap();
    assert!(ok.success(), "import failed");
    stats(png, "400x400+40+260")
}

/// The standard deviation and colour count of a picture, and those of one
/// part of it (`crop`, ImageMagick geometry).
fn stats(png: &Path, crop: &str) -> (f64, usize, String, usize) {
    let stats = |crop: &[&str]| {
        let out = Command::new("convert")
            .arg(png)
            .args(crop)
            .args(["-format", "%[fx:standard_deviation] %k", "info:"])
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stdout).to_string()
    };
    let whole = stats(&[]);
    let mut it = whole.split_whitespace();
    let sd: f64 = it.next().and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let colours: usize = it.next().and_then(|s| s.parse().ok()).unwrap_or(0);
    let view = stats(&["-crop", crop]);
    let vc: usize = view
        .split_whitespace()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    (sd, colours, view, vc)
}

/// The sizes the window is laid out for: a 10" tablet in landscape and in
/// portrait, and a laptop (pixels).
const SIZES: [(u32, u32); 3] = [(1280, 800), (800, 1280), (1920, 1080)];

/// A scripted session under Xvfb for each of three surveys: ferenc
/// imported and watched (`live --watch`), a big cave of 900 stations
/// opened to edit (`live --db`), and the bad synthetic survey logged from
/// the simulator (`live --sim synthetic-bad`). Each window is resized to
/// each of the three sizes in turn and photographed once it has settled;
/// the screenshots are kept as CI artifacts, `live-<survey>-<W>x<H>.png`,
/// their paths printed. Each must show the window drawn, its 3D view
/// included.
#[test]
fn screenshots_at_tablet_and_laptop_sizes_of_ferenc_and_the_bad_survey() {
    require_tools();
    let dir = std::env::temp_dir().join(format!("hedgehog-live-shots-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let ferenc = testdata("pmls-ferenc/main.csv");
    let mut sessions: Vec<(&str, Vec<String>, PathBuf)> = Vec::new();
    {
        let db = dir.join("ferenc.sqlite");
        let out = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
            .args(["import", "--format", "pmls", "--db"])
            .arg(&db)
            .arg(&ferenc)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        sessions.push((
            "ferenc",
            vec!["live".into(), "--watch".into(), db.display().to_string()],
            db,
        ));
    }
    // A big cave (900 stations of an earlier trip, the trip in view's
    // three with turtles), edited in the window (`--db`, no device): the
    // whole station bar shows.
    {
        let db = dir.join("big.sqlite");
        let (_, today) = big_cave_support::big_cave(&db, 900);
        big_cave_support::add_turtles(&db, today, &["Pf450", "T1", "T2"], 60, 3.0);
        sessions.push((
            "big-cave",
            ["live", "--trip", "today", "--db"]
                .map(String::from)
                .into_iter()
                .chain([db.display().to_string()])
                .collect(),
            db,
        ));
    }
    // What `--sim synthetic-bad` plays: the default bad cave of seed 1.
    let crawl = distox_sim::synthetic::CaveSpec {
        seed: 1,
        quality: distox_sim::synthetic::Quality::Bad,
        ..Default::default()
    }
    .generate()
    .unwrap()
    .short_station
    .unwrap();
    let crawl_alarm = format!(" — 1 alarm: isolated {crawl}");
    let bad = dir.join("bad.sqlite");
    sessions.push((
        "bad-synthetic",
        [
            "live",
            "--sim",
            "synthetic-bad",
            "--speed",
            "40",
            "--trip",
            "bad",
            "--db",
        ]
        .map(String::from)
        .into_iter()
        .chain([bad.display().to_string()])
        .collect(),
        bad,
    ));
    // One screen big enough for every size; the window is moved to its
    // top left corner and resized (no window manager here to do it).
    let (_x, display) = xvfb_sized("1920x1280x24");
    for (name, args, db) in sessions {
        let home = dir.join(format!("home-{name}"));
        // What the window remembers from an earlier run (eframe's storage):
        // the bad survey's window lists every station's findings, alarms
        // first.
        let storage = home.join("hedgehog-live");
        std::fs::create_dir_all(&storage).unwrap();
        if name == "bad-synthetic" {
            std::fs::write(
                storage.join("app.ron"),
                "{\"app\": \"(all_findings:true)\"}",
            )
            .unwrap();
        }
        let app = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
            .args(&args)
            .env("DISPLAY", &display)
            .env_remove("WAYLAND_DISPLAY")
            .env("LIBGL_ALWAYS_SOFTWARE", "1")
            .env("XDG_DATA_HOME", &home)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let mut app = Kill(app);
        // The session's script: wait for the window, and for the log to
        // stop growing (the simulator has played the whole survey).
        // (At 40 times a surveyor's pace leg detection still finds the
        // legs of the bad survey.)
        let end = Instant::now() + Duration::from_secs(180);
        let mut last = (-1, Instant::now());
        let window = loop {
            assert!(
                Instant::now() < end,
                "{name}: no settled window within 180 s (title {:?}, {} shots)",
                window_name(&display),
                last.0
            );
            if let Ok(Some(status)) = app.0.try_wait() {
                let mut err = String::new();
                let _ = std::io::Read::read_to_string(app.0.stderr.as_mut().unwrap(), &mut err);
                panic!("{name}: hedgehog live exited early ({status}): {err}");
            }
            std::thread::sleep(Duration::from_millis(300));
            let shots = Store::open_read_only(&db)
                .ok()
                .and_then(|s| s.count(Table::Shots).ok())
                .unwrap_or(0);
            if shots != last.0 {
                last = (shots, Instant::now());
                continue;
            }
            // The bad survey's window has checked the whole survey when its
            // title names the crawl station's isolated turtle (the one
            // alarm of that survey, `live --sim` saying where the side
            // passage starts).
            let title = window_name(&display).unwrap_or_default();
            if shots > 0
                && last.1.elapsed() > Duration::from_secs(3)
                && let Some(id) = window_id(&display)
                && stations_in(&title).is_some()
                && (name != "bad-synthetic" || title.ends_with(&crawl_alarm))
            {
                break id;
            }
        };
        for (w, h) in SIZES {
            let xdo = |args: &[&str]| {
                let ok = Command::new("xdotool")
                    .args(args)
                    .env("DISPLAY", &display)
                    .status()
                    .unwrap();
                assert!(ok.success(), "xdotool {args:?}");
            };
            xdo(&["windowmove", &window, "0", "0"]);
            xdo(&["windowsize", &window, &w.to_string(), &h.to_string()]);
            // The window really is that size (no window manager here to
            // refuse it; the X server says so once it has done it).
            let end = Instant::now() + Duration::from_secs(10);
            loop {
                let size = window_size(&display, &window);
                if size == Some((w, h)) {
                    break;
                }
                assert!(
                    Instant::now() < end,
                    "{name}: the window is {size:?}, not {w}×{h}"
                );
                std::thread::sleep(Duration::from_millis(100));
            }
            // The pointer rests off the window's controls, in its 3D view.
            xdo(&["mousemove", &(w / 4).to_string(), &(h / 3).to_string()]);
            let png = artifacts().join(format!("live-{name}-{w}x{h}.png"));
            let end = Instant::now() + Duration::from_secs(30);
            let (sd, colours, view, vc) = loop {
                std::thread::sleep(Duration::from_millis(1500));
                let shot = screenshot_of(&display, &png, (w, h));
                if (shot.0 > 0.05 && shot.1 > 100 && shot.3 > 20) || Instant::now() > end {
                    break shot;
                }
            };
            say_artifact(&format!("live window, {name}, {w}×{h}"), &png);
            assert!(
                sd > 0.05 && colours > 100,
                "{name} {w}×{h}: the screenshot looks blank: standard deviation {sd}, {colours} colours ({})",
                png.display()
            );
            assert!(
                vc > 20,
                "{name} {w}×{h}: the 3D view is empty: {view} ({})",
                png.display()
            );
            // The cave is drawn in it: a good share of the middle of the
            // 3D view is not its background colour (labels alone cover
            // far less).
            let drawn = drawn_share(&png, (w, h));
            assert!(
                drawn > 0.10,
                "{name} {w}×{h}: only {:.1}% of the 3D view's middle differs from its background ({})",
                100.0 * drawn,
                png.display()
            );
        }
        nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(app.0.id() as i32),
            nix::sys::signal::Signal::SIGTERM,
        )
        .unwrap();
        let end = Instant::now() + Duration::from_secs(20);
        let status = loop {
            if let Ok(Some(s)) = app.0.try_wait() {
                break s;
            }
            assert!(
                Instant::now() < end,
                "{name}: hedgehog live did not exit within 20 s of SIGTERM"
            );
            std::thread::sleep(Duration::from_millis(100));
        };
        assert!(
            status.success(),
            "{name}: exit status {status} after SIGTERM"
        );
    }
}

/// The window's size as the X server has it.
fn window_size(display: &str, window: &str) -> Option<(u32, u32)> {
    let out = Command::new("xdotool")
        .args(["getwindowgeometry", "--shell", window])
        .env("DISPLAY", display)
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let field = |k: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(k))
            .and_then(|v| v.trim().parse().ok())
    };
    Some((field("WIDTH=")?, field("HEIGHT=")?))
}

/// The share of the 3D view's middle (where [`screenshot_of`] crops it)
/// whose pixels are not the view's background colour, rgb(8, 10, 14)
/// (`live::view3d`), within a small fuzz.
fn drawn_share(png: &Path, (w, h): (u32, u32)) -> f64 {
    let (cx, cy) = if h > w {
        (w / 2, h * 37 / 100)
    } else {
        (w * 29 / 100, h * 55 / 100)
    };
    let (cw, ch) = (w / 5, h / 6);
    let out = Command::new("convert")
        .arg(png)
        .args([
            "-crop",
            &format!("{cw}x{ch}+{}+{}", cx - cw / 2, cy - ch / 2),
            "+repage",
        ])
        .args(["-fuzz", "3%", "-fill", "black", "-opaque", "rgb(8,10,14)"])
        .args(["-fill", "white", "+opaque", "black", "-colorspace", "gray"])
        .args(["-format", "%[fx:mean]", "info:"])
        .output()
        .unwrap();
    String::from_utf8_lossy(&out.stdout)
        .trim()
        .parse()
        .unwrap_or(0.0)
}

fn window_id(display: &str) -> Option<String> {
    let out = Command::new("xdotool")
        .args(["search", "--name", "^Hedgehog"])
        .env("DISPLAY", display)
        .output()
        .ok()?;
    let s = String::from_utf8_lossy(&out.stdout);
    s.lines()
        .next()
        .map(|l| l.trim().to_string())
        .filter(|l| !l.is_empty())
}

/// Takes a screenshot of the top left `w` × `h` of the display (where the
/// window is) into `png`; returns what [`screenshot`] does, the 3D view's
/// part taken where it is at that size (top left in landscape, top in
/// portrait, under the bars).
fn screenshot_of(display: &str, png: &Path, (w, h): (u32, u32)) -> (f64, usize, String, usize) {
    let ok = Command::new("import")
        .args([
            "-window",
            "root",
            "-crop",
            &format!("{w}x{h}+0+0"),
            "+repage",
        ])
        .arg(png)
        .env("DISPLAY", display)
        .status()
        .unwrap();
    assert!(ok.success(), "import failed");
    // The middle of the 3D view: the left part of the window under the
    // bars in landscape, the upper part in portrait.
    let (cx, cy) = if h > w {
        (w / 2, h * 37 / 100)
    } else {
        (w * 29 / 100, h * 55 / 100)
    };
    let (cw, ch) = (w / 5, h / 6);
    stats(png, &format!("{cw}x{ch}+{}+{}", cx - cw / 2, cy - ch / 2))
}
