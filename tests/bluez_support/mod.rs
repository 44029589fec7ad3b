//! A private system bus with the stand-in BlueZ on it (`sim/bluez/`), for
//! tests that run `hedgehog` against btleplug's real D-Bus code: the bus
//! (`dbus-daemon` with `sim/bluez/system-bus.conf`) and the stand-in
//! (python-dbusmock with `sim/bluez/hedgehog_bluez.py`) are child
//! processes, killed when the [`StandIn`] is dropped, so a failing test
//! leaves nothing behind. A missing tool fails the test, naming the tool
//! and its package (`.ci/run` installs them); nothing skips.

// Each test binary uses the part it needs.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// A child process killed and reaped when dropped.
pub struct Proc {
    child: Option<Child>,
}

impl Proc {
    /// Starts `cmd`, failing the test with `what` if it cannot start.
    pub fn spawn(what: &str, cmd: &mut Command) -> Proc {
        let child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {what}: {e}"));
        Proc { child: Some(child) }
    }

    /// The child, taken out of the guard (for a clean, checked stop).
    pub fn take(&mut self) -> Child {
        self.child.take().expect("child taken twice")
    }

    /// The child's pid.
    pub fn id(&self) -> u32 {
        self.child.as_ref().map_or(0, Child::id)
    }

    /// Whether it has exited, and how.
    pub fn exited(&mut self) -> Option<std::process::ExitStatus> {
        self.child
            .as_mut()
            .and_then(|c| c.try_wait().ok().flatten())
    }

    /// Its standard output pipe, for the caller to read.
    pub fn take_stdout(&mut self) -> std::process::ChildStdout {
        self.child
            .as_mut()
            .and_then(|c| c.stdout.take())
            .expect("spawned with a piped stdout")
    }

    /// Its standard error pipe, read into a shared buffer by a thread.
    pub fn capture_stderr(&mut self) -> Arc<Mutex<String>> {
        let pipe = self.child.as_mut().and_then(|c| c.stderr.take());
        capture(pipe)
    }

    /// Its standard output pipe, read into a shared buffer by a thread.
    pub fn capture_stdout(&mut self) -> Arc<Mutex<String>> {
        let pipe = self.child.as_mut().and_then(|c| c.stdout.take());
        capture(pipe)
    }
}

impl Proc {
    /// Kills and reaps it (again: nothing).
    pub fn kill(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        self.kill();
    }
}

/// Reads `pipe` to its end on a thread, line by line, into the buffer.
pub fn capture(pipe: Option<impl Read + Send + 'static>) -> Arc<Mutex<String>> {
    let out = Arc::new(Mutex::new(String::new()));
    if let Some(p) = pipe {
        let o = out.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(p).lines() {
                let Ok(line) = line else { break };
                let mut o = o.lock().unwrap();
                o.push_str(&line);
                o.push('\n');
            }
        });
    }
    out
}

/// Waits until `done` (at most `secs` seconds), failing with `what` and
/// `seen()` (what was last seen) if it never comes.
pub fn wait_for(what: &str, secs: u64, done: &mut dyn FnMut() -> bool, seen: &dyn Fn() -> String) {
    let deadline = Instant::now() + Duration::from_secs(secs);
    while !done() {
        assert!(
            Instant::now() < deadline,
            "timed out after {secs} s waiting for {what}; last seen: {}",
            seen()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The program on PATH, or a failed test naming it and its package.
fn tool(name: &str, package: &str) -> PathBuf {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| p.is_file())
        .unwrap_or_else(|| panic!("{name} not found on PATH: install {package} (.ci/run does)"))
}

/// A Python 3 that has python-dbusmock, dbus-python and PyGObject (the
/// distribution's: a pyenv or venv python on PATH usually lacks them).
fn python_with_dbusmock() -> PathBuf {
    let mut tried = Vec::new();
    for p in ["python3", "/usr/bin/python3"] {
        let ok = Command::new(p)
            .args(["-c", "import dbusmock, dbus, gi"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if ok {
            return PathBuf::from(p);
        }
        tried.push(p);
    }
    panic!(
        "no Python 3 with python-dbusmock, dbus-python and gi (tried {}): \
         install python3-dbusmock (.ci/run does)",
        tried.join(", ")
    )
}

/// One simulated device the stand-in shows: its advertised name, its
/// family (`xble`, `sap5`, `sap6`, `bric`) and the simulator's TCP address.
pub struct Shown<'a> {
    pub name: &'a str,
    pub model: &'a str,
    pub sim: &'a str,
}

/// The private bus and the stand-in BlueZ on it. Dropped: both killed
/// (the stand-in first), their directory removed.
pub struct StandIn {
    /// `DBUS_SYSTEM_BUS_ADDRESS` for the programs under test.
    pub address: String,
    dir: PathBuf,
    standin: Proc,
    stderr: Arc<Mutex<String>>,
    bus: Proc,
}

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

impl StandIn {
    /// Starts a bus and the stand-in with `devices`, and waits until the
    /// stand-in serves `org.bluez` (at most 20 s).
    pub fn start(tag: &str, devices: &[Shown<'_>]) -> StandIn {
        let daemon = tool("dbus-daemon", "dbus (dbus-daemon)");
        tool("dbus-send", "dbus (dbus-send)");
        let python = python_with_dbusmock();
        let dir = std::env::temp_dir().join(format!("hh-bluez-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let socket = dir.join("bus");
        let address = format!("unix:path={}", socket.display());
        let conf = repo().join("sim/bluez/system-bus.conf");
        let mut bus = Proc::spawn(
            "dbus-daemon",
            Command::new(daemon)
                .arg(format!("--config-file={}", conf.display()))
                .arg(format!("--address={address}"))
                .arg("--nofork")
                .stdout(Stdio::null())
                .stderr(Stdio::piped()),
        );
        let bus_err = bus.capture_stderr();
        wait_for(
            "the private bus's socket",
            20,
            &mut || socket.exists(),
            &|| format!("dbus-daemon said: {}", bus_err.lock().unwrap()),
        );
        let params = format!(
            "{{\"devices\": [{}]}}",
            devices
                .iter()
                .map(|d| format!(
                    "{{\"name\": \"{}\", \"model\": \"{}\", \"sim\": \"{}\"}}",
                    d.name, d.model, d.sim
                ))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let template = repo().join("sim/bluez/hedgehog_bluez.py");
        let mut standin = Proc::spawn(
            "the stand-in BlueZ",
            Command::new(python)
                .args(["-m", "dbusmock", "--system", "-l"])
                .arg(dir.join("calls.log"))
                .arg("--template")
                .arg(template)
                .arg("-p")
                .arg(params)
                .env("DBUS_SYSTEM_BUS_ADDRESS", &address)
                .stdout(Stdio::null())
                .stderr(Stdio::piped()),
        );
        let stderr = standin.capture_stderr();
        let mut this = StandIn {
            address,
            dir,
            standin,
            stderr,
            bus,
        };
        let said = this.stderr.clone();
        wait_for(
            "the stand-in BlueZ to serve org.bluez",
            20,
            &mut || {
                let exited = this.standin.exited();
                assert!(
                    exited.is_none(),
                    "the stand-in BlueZ exited ({exited:?}): {}",
                    said.lock().unwrap()
                );
                said.lock().unwrap().contains("hedgehog-bluez: ready")
            },
            &|| said.lock().unwrap().clone(),
        );
        this
    }

    /// What the stand-in said on standard error so far (devices appearing,
    /// connecting, going).
    pub fn said(&self) -> String {
        self.stderr.lock().unwrap().clone()
    }

    /// Calls one of the stand-in's controls (`org.hedgehog.StandIn1`) with
    /// `dbus-send` arguments (`string:NAME`, `uint32:1`); its reply.
    pub fn control(&self, method: &str, args: &[&str]) -> String {
        let out = Command::new("dbus-send")
            .args(["--system", "--print-reply", "--dest=org.bluez", "/"])
            .arg(format!("org.hedgehog.StandIn1.{method}"))
            .args(args)
            .env("DBUS_SYSTEM_BUS_ADDRESS", &self.address)
            .output()
            .unwrap_or_else(|e| panic!("dbus-send {method}: {e}"));
        assert!(
            out.status.success(),
            "{method} {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    /// The stand-in's counters for a device (`relayed`, `dropped`,
    /// `writes`, `subscribes`, `connects`, `rejected`).
    pub fn stats(&self, name: &str) -> BTreeMap<String, u64> {
        let reply = self.control("Stats", &[&format!("string:{name}")]);
        let mut out = BTreeMap::new();
        let mut key = None;
        for line in reply.lines().map(str::trim) {
            if let Some(k) = line.strip_prefix("string ") {
                key = Some(k.trim_matches('"').to_string());
            } else if let Some(v) = line.strip_prefix("uint32 ")
                && let (Some(k), Ok(v)) = (key.take(), v.parse::<u64>())
            {
                out.insert(k, v);
            }
        }
        out
    }

    /// `hedgehog log --ble NAME --quiet --db DB` on this bus.
    pub fn log(&self, name: &str, db: &Path) -> Logger {
        let mut p = Proc::spawn(
            "hedgehog log",
            Command::new(env!("CARGO_BIN_EXE_hedgehog"))
                .args(["log", "--ble", name, "--quiet", "--db"])
                .arg(db)
                .env("DBUS_SYSTEM_BUS_ADDRESS", &self.address)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped()),
        );
        let stdout = p.capture_stdout();
        let stderr = p.capture_stderr();
        Logger {
            proc: p,
            stdout,
            stderr,
        }
    }
}

impl Drop for StandIn {
    fn drop(&mut self) {
        // The stand-in, then the bus (the fields' order does the same);
        // the directory after both.
        self.standin.kill();
        self.bus.kill();
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// A running `hedgehog log`, killed if the test fails before [`Logger::stop`].
pub struct Logger {
    proc: Proc,
    stdout: Arc<Mutex<String>>,
    stderr: Arc<Mutex<String>>,
}

impl Logger {
    /// Its status lines so far (standard output: `--quiet` leaves out the
    /// shot lines) and its standard error.
    pub fn said(&self) -> String {
        format!(
            "{}{}",
            self.stdout.lock().unwrap(),
            self.stderr.lock().unwrap()
        )
    }

    /// Whether it has exited.
    pub fn exited(&mut self) -> Option<std::process::ExitStatus> {
        self.proc.exited()
    }

    /// Stops it as Ctrl-C does (SIGTERM), asserts a clean exit, and gives
    /// back all it said.
    pub fn stop(mut self) -> String {
        let mut child = self.proc.take();
        nix::sys::signal::kill(
            nix::unistd::Pid::from_raw(child.id() as i32),
            nix::sys::signal::Signal::SIGTERM,
        )
        .unwrap();
        let deadline = Instant::now() + Duration::from_secs(20);
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break s;
            }
            if Instant::now() > deadline {
                let _ = child.kill();
                let _ = child.wait();
                panic!(
                    "hedgehog log did not stop within 20 s of SIGTERM: {}",
                    self.said()
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        // The capture threads read to the pipes' end.
        std::thread::sleep(Duration::from_millis(100));
        let said = self.said();
        assert!(status.success(), "hedgehog log exit {status:?}: {said}");
        said
    }
}
