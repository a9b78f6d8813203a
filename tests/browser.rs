//! Browser test (issue 3): the results page in real headless Chromium against the real server.
//!
//! Starts `fraglam serve` on a free loopback port with a temporary database, then runs
//! `tests/browser/drive.js` (playwright-core driving Debian's `/usr/bin/chromium`), which submits a
//! bad sweep (the API's error must show next to the form), then a 4-case coarse MTCT sweep through
//! the form, waits for it to finish and checks that the stress-strain plots, the modulus plot and
//! the specimen snapshot are drawn and that the browser logged no errors. Issue 15 flows: the API
//! token field (requests carry the bearer token), the specimen detail window following the
//! damage, downloads (metrics CSV link, CSV by `Accept`, the zip, PNG/SVG), a measurement upload
//! through the page, a study and its comparison (log error axis, overlay axes with units, pixels
//! of the error line), a diagnosis from the page (verdict kind, effects and inputs apart,
//! significance against the best alternative) and a new version. Screenshots go to
//! `<target>/tmp/browser/`.
//!
//! Needs `/usr/bin/chromium` (Debian's `chromium` package) and Node.js >= 20 with npm; it fails
//! when they are missing, unless `FRAGLAM_SKIP_BROWSER=1`, which makes it print a loud SKIPPED
//! banner and pass (for machines that cannot install a browser). CI runs `cargo test
//! --no-fail-fast`, so a failure here never hides the other test binaries. playwright-core is pinned in `tests/browser/package.json`
//! and `package-lock.json`; when `tests/browser/node_modules` lacks that version this test runs
//! `npm ci --prefix tests/browser` itself.

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const CHROMIUM: &str = "/usr/bin/chromium";
/// Whole browser run: start-up, a 4-case coarse sweep to 3 mm (seconds on 2 cores), a coarse
/// comparison and a one-effect, one-input diagnosis (tens of seconds), checks.
const DRIVER_TIMEOUT_S: u64 = 600;
const SERVER_START_TIMEOUT_S: u64 = 30;

/// Kills the server when the test ends, pass or fail.
struct Server {
    child: Child,
    log: PathBuf,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Server {
    fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }
}

fn browser_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join("browser")
}

fn read_json(path: &Path) -> Option<serde_json::Value> {
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

/// Installs the pinned playwright-core with `npm ci` unless exactly that version is present.
fn ensure_playwright() {
    let dir = browser_dir();
    let pinned = read_json(&dir.join("package.json"))
        .expect("tests/browser/package.json is readable JSON")["dependencies"]["playwright-core"]
        .as_str()
        .expect("package.json pins playwright-core")
        .to_string();
    let installed = read_json(&dir.join("node_modules/playwright-core/package.json"))
        .and_then(|v| v["version"].as_str().map(str::to_string));
    if installed.as_deref() == Some(pinned.as_str()) {
        return;
    }
    eprintln!("installing playwright-core {pinned} with npm ci --prefix tests/browser");
    let status = Command::new("npm")
        .args(["ci", "--no-audit", "--no-fund", "--prefix"])
        .arg(&dir)
        .status()
        .unwrap_or_else(|e| panic!("cannot run npm ({e}): install Node.js >= 20 and npm (Debian: apt-get install nodejs npm)"));
    assert!(
        status.success(),
        "npm ci --prefix tests/browser failed ({status}); is the npm registry reachable?"
    );
}

fn free_port() -> u16 {
    let l = TcpListener::bind("127.0.0.1:0").expect("bind a free loopback port");
    l.local_addr().expect("local addr").port()
}

/// Status line of `GET /`, or None if nothing answers yet.
fn get_root(port: u16) -> Option<String> {
    let mut s = TcpStream::connect(("127.0.0.1", port)).ok()?;
    s.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
    // a browser names the port in Host when it is not the scheme's default; the server's
    // Host check (DNS-rebinding guard) expects the same
    write!(
        s,
        "GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n"
    )
    .ok()?;
    let mut buf = Vec::new();
    s.read_to_end(&mut buf).ok()?;
    let text = String::from_utf8_lossy(&buf);
    text.lines().next().map(str::to_string)
}

fn start_server(dir: &Path, port: u16) -> Server {
    let log = dir.join("server.log");
    let out = std::fs::File::create(&log).expect("create server log");
    let err = out.try_clone().expect("clone log handle");
    let child = Command::new(env!("CARGO_BIN_EXE_fraglam"))
        .args(["serve", "--addr", &format!("127.0.0.1:{port}"), "--db"])
        .arg(dir.join("t.db"))
        .args(["--workers", "2"])
        // `static/` is found relative to the working directory, as for a user in a checkout.
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .spawn()
        .expect("start fraglam serve");
    let mut server = Server { child, log };
    let deadline = Instant::now() + Duration::from_secs(SERVER_START_TIMEOUT_S);
    loop {
        if let Some(status) = server.child.try_wait().expect("poll server") {
            panic!(
                "fraglam serve exited early ({status}):\n{}",
                server.log_text()
            );
        }
        if let Some(line) = get_root(port) {
            assert!(
                line.contains(" 200"),
                "GET / answered {line:?}, expected 200; server log:\n{}",
                server.log_text()
            );
            return server;
        }
        assert!(
            Instant::now() < deadline,
            "server did not answer on port {port} within {SERVER_START_TIMEOUT_S} s:\n{}",
            server.log_text()
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Runs the driver script to completion or the timeout; returns (success, stdout, stderr).
fn run_driver(url: &str, out_dir: &Path) -> (bool, String, String) {
    let dir = browser_dir();
    let mut child = Command::new("node")
        .arg(dir.join("drive.js"))
        .arg(url)
        .arg(out_dir)
        .current_dir(&dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| {
            panic!("cannot run node ({e}): install Node.js >= 20 (Debian: apt-get install nodejs)")
        });
    // Drain the pipes on threads so a chatty child cannot block on a full pipe.
    let mut so = child.stdout.take().expect("stdout");
    let mut se = child.stderr.take().expect("stderr");
    let t_out = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = so.read_to_string(&mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = se.read_to_string(&mut s);
        s
    });
    let deadline = Instant::now() + Duration::from_secs(DRIVER_TIMEOUT_S);
    let status = loop {
        if let Some(st) = child.try_wait().expect("poll node") {
            break Some(st);
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let stdout = t_out.join().unwrap_or_default();
    let mut stderr = t_err.join().unwrap_or_default();
    if status.is_none() {
        stderr.push_str(&format!("\nkilled after {DRIVER_TIMEOUT_S} s"));
    }
    (status.is_some_and(|s| s.success()), stdout, stderr)
}

/// True (after a loud banner on stderr) when the user asked to skip a browser-less machine.
fn skip_requested(reason: &str) -> bool {
    if std::env::var("FRAGLAM_SKIP_BROWSER").as_deref() != Ok("1") {
        return false;
    }
    eprintln!(
        "\n**********************************************************************\n\
         *** SKIPPED: browser test NOT RUN (FRAGLAM_SKIP_BROWSER=1): {reason}\n\
         *** the results page is untested on this machine\n\
         **********************************************************************\n"
    );
    true
}

#[test]
fn results_page_runs_a_sweep_and_draws_plots_and_snapshot_in_headless_chromium() {
    if !Path::new(CHROMIUM).exists() && skip_requested(&format!("{CHROMIUM} not found")) {
        return;
    }
    assert!(
        Path::new(CHROMIUM).exists(),
        "{CHROMIUM} not found: the browser test needs Debian's chromium package \
         (apt-get install -y chromium; .ci/run installs it); set FRAGLAM_SKIP_BROWSER=1 to skip it loudly"
    );
    ensure_playwright();

    let tmp = tempfile::tempdir().expect("temp dir");
    let port = free_port();
    let server = start_server(tmp.path(), port);

    let out_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("browser");
    let (ok, stdout, stderr) = run_driver(&format!("http://127.0.0.1:{port}/"), &out_dir);
    let log = server.log_text();
    drop(server);
    assert!(
        ok,
        "browser run failed:\n{stderr}\n{stdout}\nscreenshot of the last state: {}\nserver log:\n{log}",
        out_dir.join("last.png").display()
    );
    let report: serde_json::Value = stdout
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str(l).ok())
        .unwrap_or_else(|| panic!("no JSON report from drive.js:\n{stdout}"));
    assert_eq!(report["ok"], true, "report: {report}");
    assert!(
        !log.contains("panicked"),
        "server panicked during the browser run:\n{log}"
    );
    eprintln!(
        "browser test: sweep finished in {} ms; {}; screenshots in {}",
        report["sweep_ms"],
        report["snap_label"],
        out_dir.display()
    );
}
