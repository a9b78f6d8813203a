//! The Slurm executor against a real cluster (issue 12): a small coarse sweep through a job
//! array gives results equal, bit for bit, to the local executor's; a failing task marks its
//! case failed with Slurm's reason and a re-run runs only the missing cases; the service stores
//! Slurm results under the local cache key, shows progress, and cancels its array.
//!
//! Needs `sbatch` and a running cluster (`scripts/slurm-single-node.sh start`, then
//! `SLURM_CONF`). Without one each test prints a loud SKIP and passes, unless
//! `FRAGLAM_REQUIRE_SLURM=1` (set by `.ci/run`), when it fails.

use axum::body::Body;
use axum::extract::State;
use axum::http::{Request, StatusCode};
use fraglam::service::extract::Id;
use fraglam::service::{app, AppState, ServiceOptions};
use fraglam::service::{sweep, worker};
use http_body_util::BodyExt;
use serde_json::{json, Value};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};
use tower::ServiceExt;

const BIN: &str = env!("CARGO_BIN_EXE_fraglam");
/// Longest wait for a sweep (the machine is shared; Slurm adds ~1-3 s per wave).
const WAIT: Duration = Duration::from_secs(240);

/// True if a cluster answers; else SKIP loudly (or fail when CI said it is up).
fn cluster_up(test: &str) -> bool {
    let ok = Command::new("sinfo")
        .args(["-h", "-o", "%t"])
        .output()
        .is_ok_and(|o| o.status.success() && !o.stdout.is_empty());
    if !ok {
        let msg = format!(
            "SKIP {test}: no Slurm cluster (sbatch/sinfo missing or not answering; \
             run scripts/slurm-single-node.sh install && start, then export SLURM_CONF)"
        );
        if std::env::var("FRAGLAM_REQUIRE_SLURM").is_ok_and(|v| v == "1") {
            panic!("FRAGLAM_REQUIRE_SLURM=1 but {msg}");
        }
        // straight to stderr: the test harness captures eprintln! of passing tests
        let _ = std::io::Write::write_all(
            &mut std::io::stderr(),
            format!("\n{0}\n{msg}\n{0}\n", "=".repeat(72)).as_bytes(),
        );
    }
    ok
}

/// A result without the fields that measure this run's wall-clock time.
fn physics(mut r: Value) -> String {
    for k in ["wall_time_s", "setup_time_s"] {
        r["diagnostics"].as_object_mut().map(|d| d.remove(k));
    }
    // exact: each f64 prints as its shortest round-trip text, one per bit pattern
    r.to_string()
}

/// A result as the store keeps it (JSON text: f32 snapshot coordinates print as f32).
fn stored(r: &fraglam::engine::RunResult) -> Value {
    serde_json::from_str(&serde_json::to_string(r).unwrap()).unwrap()
}

fn read(p: &Path) -> Value {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).unwrap()
}

fn sweep_cli(grid: &Path, out: &Path, args: &[&str]) -> (bool, String) {
    let o = Command::new(BIN)
        .arg("sweep")
        .arg(grid)
        .arg("--out")
        .arg(out)
        .args(args)
        .output()
        .unwrap();
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).to_string(),
    )
}

/// The coarse sweep: 2 crack layouts x 2 seeds, to 1.5 mm.
fn grid() -> Value {
    json!({"name": "slurm-check", "cracks": ["aligned", "offset"], "seeds": 2,
           "base": {"test": "mtct", "resolution": "coarse", "n50": 45, "displacement_mm": 1.5}})
}

#[test]
fn slurm_sweep_equals_local_bit_for_bit_and_reruns_only_missing_cases() {
    if !cluster_up("slurm_sweep_equals_local") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("grid.json");
    std::fs::write(&g, grid().to_string()).unwrap();
    let (local, slurm) = (dir.path().join("local"), dir.path().join("slurm"));
    let (ok, log) = sweep_cli(&g, &local, &["--workers", "2"]);
    assert!(ok, "local sweep failed: {log}");
    let t = Instant::now();
    let (ok, log) = sweep_cli(
        &g,
        &slurm,
        &["--executor", "slurm", "--max-parallel", "2", "--time", "10"],
    );
    assert!(ok, "Slurm sweep failed: {log}");
    assert!(log.contains("Slurm array"), "{log}");
    eprintln!("Slurm sweep of 4 cases: {:.1} s", t.elapsed().as_secs_f64());
    let (ls, ss) = (
        read(&local.join("sweep.json")),
        read(&slurm.join("sweep.json")),
    );
    assert_eq!(ss["executor"], "slurm");
    let cases = ss["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 4);
    for (l, s) in ls["cases"].as_array().unwrap().iter().zip(cases) {
        assert_eq!(s["status"], "done", "{s}");
        let file = s["file"].as_str().unwrap();
        assert_eq!(
            physics(read(&slurm.join(file))),
            physics(read(&local.join(file))),
            "{file}: the Slurm result differs from the local one"
        );
        assert_eq!(l["metrics"], s["metrics"]);
        // each array task wrote its own log next to the specs
        assert!(slurm
            .join(file.replace(".result.json", ".spec.json"))
            .exists());
    }
    assert_eq!(ls["groups"], ss["groups"]);
    assert_eq!(ls["modulus_curves"], ss["modulus_curves"]);

    // a task that fails: its case is failed with Slurm's reason, the others are untouched
    let broken = dir.path().join("broken");
    let g2 = dir.path().join("grid2.json");
    let mut grid2 = grid();
    grid2["seeds"] = json!(1);
    std::fs::write(&g2, grid2.to_string()).unwrap();
    let (ok, log) = sweep_cli(
        &g2,
        &broken,
        &[
            "--executor",
            "slurm",
            "--fraglam-bin",
            "/nonexistent/fraglam",
        ],
    );
    assert!(!ok, "{log}");
    let s = read(&broken.join("sweep.json"));
    for c in s["cases"].as_array().unwrap() {
        assert_eq!(c["status"], "failed");
        let e = c["error"].as_str().unwrap();
        assert!(
            e.contains("Slurm task") && e.contains("FAILED") && e.contains("exit code 127"),
            "{e}"
        );
    }
    // one case's result arrives by other means; the re-run submits only the other one
    let ok_case = &cases[0]["file"];
    std::fs::copy(
        slurm.join(ok_case.as_str().unwrap()),
        broken.join(ok_case.as_str().unwrap()),
    )
    .unwrap();
    let (ok, log) = sweep_cli(&g2, &broken, &["--executor", "slurm"]);
    assert!(ok, "{log}");
    assert!(log.contains("1 to run, 1 already in"), "{log}");
    let s = read(&broken.join("sweep.json"));
    assert!(
        s["cases"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| c["status"] == "done"),
        "{s}"
    );

    // a submitter stopped while its array runs: the next run watches that array, submits none
    let again = dir.path().join("again");
    let mut grid3 = grid2.clone();
    grid3["base"]["displacement_mm"] = json!(6);
    std::fs::write(&g2, grid3.to_string()).unwrap();
    let mut child = Command::new(BIN)
        .args([
            "sweep",
            g2.to_str().unwrap(),
            "--executor",
            "slurm",
            "--out",
            again.to_str().unwrap(),
        ])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t = Instant::now();
    while !again.join("array-0.job").exists() {
        assert!(t.elapsed() < WAIT, "no array submitted");
        std::thread::sleep(Duration::from_millis(50));
    }
    child.kill().unwrap();
    let _ = child.wait();
    let (ok, log) = sweep_cli(&g2, &again, &["--executor", "slurm"]);
    assert!(ok, "{log}");
    assert!(
        log.contains("watching a Slurm array submitted earlier"),
        "{log}"
    );
    assert!(
        !again.join("array-1.tasks").exists(),
        "submitted twice: {log}"
    );
    let s = read(&again.join("sweep.json"));
    assert!(
        s["cases"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| c["status"] == "done"),
        "{s}"
    );
}

/// A service on a temporary database whose Slurm work folder is in it.
fn service(dir: &Path) -> (AppState, axum::Router, worker::Workers) {
    // the array tasks run the real binary, not this test executable
    std::env::set_var("FRAGLAM_BIN", BIN);
    std::env::set_var("FRAGLAM_SLURM_DIR", dir.join("slurm"));
    let opts = ServiceOptions {
        static_dir: Path::new(env!("CARGO_MANIFEST_DIR")).join("static"),
        ..Default::default()
    };
    let state = AppState::open(&dir.join("t.db"), opts).unwrap();
    let w = worker::start(&state, 1);
    let router = app(state.clone());
    (state, router, w)
}

async fn call(app: &axum::Router, method: &str, uri: &str, body: &str) -> (StatusCode, Value) {
    let req = Request::builder()
        .method(method)
        .uri(uri)
        .header("content-type", "application/json")
        .body(Body::from(body.to_string()))
        .unwrap();
    let resp = app.clone().oneshot(req).await.unwrap();
    let status = resp.status();
    let bytes = resp.into_body().collect().await.unwrap().to_bytes();
    (status, serde_json::from_slice(&bytes).unwrap())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn service_runs_a_sweep_through_slurm_caches_it_and_cancels_arrays() {
    if !cluster_up("service_runs_a_sweep_through_slurm") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (state, app, workers) = service(dir.path());
    let mut body = grid();
    body["executor"] = json!("slurm");
    body["slurm"] = json!({"max_parallel": 2, "time": "10"});
    let (st, sub) = call(&app, "POST", "/api/sweeps", &body.to_string()).await;
    assert_eq!(st, StatusCode::ACCEPTED, "{sub}");
    assert_eq!(
        (sub["executor"].as_str(), sub["cached"].as_u64()),
        (Some("slurm"), Some(0))
    );
    let sid = sub["id"].as_i64().unwrap();
    let t = Instant::now();
    let mut saw_progress = false;
    let sw = loop {
        let (_, sw) = call(&app, "GET", &format!("/api/sweeps/{sid}"), "").await;
        saw_progress |= sw["cases"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c["status"] == "running" && c["progress"].as_f64().unwrap() > 0.0);
        if sw["counts"]["done"] == 4 {
            break sw;
        }
        assert!(sw["counts"]["failed"] == 0 && t.elapsed() < WAIT, "{sw}");
        tokio::time::sleep(Duration::from_millis(200)).await;
    };
    eprintln!(
        "service Slurm sweep: {:.1} s, progress seen while running: {saw_progress}",
        t.elapsed().as_secs_f64()
    );
    assert_eq!(sw["executor"], "slurm");
    assert_eq!(sw["slurm_arrays"].as_array().map(Vec::len), Some(1), "{sw}");
    let g = &sw["groups"];
    assert_eq!(g.as_array().unwrap().len(), 2);
    assert_eq!(g[0]["metrics"]["initial_modulus_mpa"]["n"], 2);

    // the same cases run locally (workers): answered from the cache the Slurm run filled
    let mut local = grid();
    local["name"] = json!("local");
    let (_, again) = call(&app, "POST", "/api/sweeps", &local.to_string()).await;
    assert_eq!(
        again["cached"], 4,
        "Slurm results are under the local cache key: {again}"
    );
    // and bit for bit what a local run computes
    let case0 = &sw["cases"][0];
    let (_, job) = call(&app, "GET", &format!("/api/jobs/{}", case0["job_id"]), "").await;
    let plan = fraglam::input::parse_spec(&job["spec"]).unwrap();
    let direct = fraglam::engine::run(&plan, &mut fraglam::engine::Silent).unwrap();
    let (a, b) = (physics(job["result"].clone()), physics(stored(&direct)));
    if a != b {
        let k = a
            .bytes()
            .zip(b.bytes())
            .position(|(x, y)| x != y)
            .unwrap_or(0);
        panic!(
            "Slurm result differs from a local run at byte {k}: {} vs {}",
            &a[k.saturating_sub(80)..(k + 80).min(a.len())],
            &b[k.saturating_sub(80)..(k + 80).min(b.len())]
        );
    }

    // cancelling a running Slurm sweep scancels its array
    let long = json!({"n50": [10, 45], "executor": "slurm",
                      "base": {"resolution": "coarse", "displacement_mm": 10, "seed": 99}});
    let (_, sub) = call(&app, "POST", "/api/sweeps", &long.to_string()).await;
    let lid = sub["id"].as_i64().unwrap();
    let job_id = loop {
        let (_, sw) = call(&app, "GET", &format!("/api/sweeps/{lid}"), "").await;
        if let Some(a) = sw["slurm_arrays"][0]["job_id"].as_str() {
            break a.to_string();
        }
        assert!(t.elapsed() < WAIT, "{sw}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    let (st, c) = call(&app, "POST", &format!("/api/sweeps/{lid}/cancel"), "").await;
    assert_eq!(st, StatusCode::OK, "{c}");
    assert_eq!(c["slurm_arrays_cancelled"], json!([job_id]), "{c}");
    let t2 = Instant::now();
    loop {
        let q = Command::new("squeue")
            .args(["-h", "-j", &job_id])
            .output()
            .unwrap();
        if String::from_utf8_lossy(&q.stdout).trim().is_empty() {
            break;
        }
        assert!(
            t2.elapsed() < Duration::from_secs(30),
            "array {job_id} still queued after scancel"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    let (_, sw) = call(&app, "GET", &format!("/api/sweeps/{lid}"), "").await;
    assert_eq!(sw["counts"]["cancelled"], 2, "{sw}");

    // resubmission runs the cancelled cases in a new array, to done
    // (409 until the cancelled array's watcher has noticed and stopped: about one poll)
    let t3 = Instant::now();
    let r = loop {
        match sweep::resubmit(State(state.clone()), Id(lid)).await {
            Ok(r) => break r.0,
            Err(_) if t3.elapsed() < Duration::from_secs(10) => {
                tokio::time::sleep(Duration::from_millis(200)).await
            }
            Err(_) => panic!("resubmit still refused 10 s after the cancel"),
        }
    };
    assert_eq!(r["resubmitted"].as_array().map(Vec::len), Some(2), "{r}");
    let t3 = Instant::now();
    let sw = loop {
        let (_, sw) = call(&app, "GET", &format!("/api/sweeps/{lid}"), "").await;
        if sw["counts"]["done"] == 2 {
            break sw;
        }
        assert!(sw["counts"]["failed"] == 0 && t3.elapsed() < WAIT, "{sw}");
        tokio::time::sleep(Duration::from_millis(200)).await;
    };
    let states: Vec<&str> = sw["slurm_arrays"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a["state"].as_str().unwrap())
        .collect();
    assert_eq!(states, ["cancelled", "finished"], "{sw}");
    state.begin_shutdown();
    workers.join();
}

/// Ctrl-C on `fraglam sweep --executor slurm` cancels the array: nothing of it stays in the
/// queue, the unfinished cases end as "cancelled" in sweep.json, and the command fails.
#[test]
fn ctrl_c_on_a_slurm_sweep_cancels_its_array() {
    if !cluster_up("ctrl_c_on_a_slurm_sweep") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let g = dir.path().join("grid.json");
    // long enough (50 mm, four cases, one at a time) to be running when SIGINT arrives
    let mut long = grid();
    long["base"]["displacement_mm"] = json!(50);
    std::fs::write(&g, long.to_string()).unwrap();
    let out = dir.path().join("out");
    let mut child = Command::new(BIN)
        .arg("sweep")
        .arg(&g)
        .arg("--out")
        .arg(&out)
        .args(["--executor", "slurm", "--max-parallel", "1", "--time", "10"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let reader = std::thread::spawn(move || {
        use std::io::BufRead;
        let mut all = String::new();
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            if let Some(id) = line
                .strip_prefix("sweep: Slurm array ")
                .and_then(|r| r.split_whitespace().next())
            {
                let _ = tx.send(id.to_string());
            }
            all.push_str(&line);
            all.push('\n');
        }
        all
    });
    let job = rx.recv_timeout(WAIT).expect("no Slurm array submitted");
    // SAFETY: plain kill(2) on our own child
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(t.elapsed() < WAIT, "the sweep did not stop after SIGINT");
        std::thread::sleep(Duration::from_millis(100));
    };
    let log = reader.join().unwrap();
    assert!(!status.success(), "an interrupted sweep must fail: {log}");
    assert!(log.contains("cancelled"), "{log}");
    let summary = read(&out.join("sweep.json"));
    assert!(
        summary["cases"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c["status"] == "failed"
                && c["error"].as_str().is_some_and(|e| e.contains("cancelled"))),
        "{summary}"
    );
    // scancel is asynchronous: the array leaves the queue within a few seconds
    let t = Instant::now();
    loop {
        let q = Command::new("squeue")
            .args(["-h", "-j", &job, "-o", "%i"])
            .output()
            .unwrap();
        if String::from_utf8_lossy(&q.stdout).trim().is_empty() {
            break;
        }
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "array {job} still queued after Ctrl-C: {}",
            String::from_utf8_lossy(&q.stdout)
        );
        std::thread::sleep(Duration::from_millis(500));
    }
}
