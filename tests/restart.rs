//! Restart recovery (issue 3): the real `fraglam serve` binary is SIGKILLed in the middle of a
//! job and started again on the same database; the job's lease runs out, it is re-queued and
//! finishes, and what was stored before the kill (a finished job and its result) is intact.
//! Then SIGTERM stops the server cleanly.

use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Lease for this test, s: the restarted server re-queues the killed job this long after.
const LEASE_S: &str = "1.5";
const WAIT: Duration = Duration::from_secs(60);

struct Server {
    child: Child,
    addr: String,
    log: mpsc::Receiver<String>,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Start `fraglam serve` on a free port and wait for its "listening on" log line.
fn start(db: &Path) -> Server {
    let mut child = Command::new(env!("CARGO_BIN_EXE_fraglam"))
        .args([
            "serve",
            "--addr",
            "127.0.0.1:0",
            "--workers",
            "1",
            "--lease-s",
            LEASE_S,
            "--db",
        ])
        .arg(db)
        .env("RUST_LOG", "info")
        .env("NO_COLOR", "1")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start fraglam serve");
    let (tx, rx) = mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            eprintln!("  server| {line}");
            let _ = tx.send(line);
        }
    });
    let t = Instant::now();
    let addr = loop {
        let line = rx
            .recv_timeout(WAIT.saturating_sub(t.elapsed()))
            .expect("server did not report its address");
        if let Some(rest) = line.split("listening on http://").nth(1) {
            break rest.split_whitespace().next().unwrap().to_string();
        }
    };
    Server {
        child,
        addr,
        log: rx,
    }
}

impl Server {
    /// One HTTP/1.1 request (Connection: close); returns status and JSON body.
    fn call(&self, method: &str, path: &str, body: &str) -> (u16, Value) {
        let mut s = TcpStream::connect(&self.addr).expect("connect");
        s.set_read_timeout(Some(WAIT)).unwrap();
        write!(
            s,
            "{method} {path} HTTP/1.1\r\nHost: {}\r\nContent-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
            self.addr,
            body.len()
        )
        .unwrap();
        let mut raw = String::new();
        s.read_to_string(&mut raw).expect("read response");
        let (head, body) = raw.split_once("\r\n\r\n").unwrap_or((&raw, ""));
        assert!(
            !head
                .to_ascii_lowercase()
                .contains("transfer-encoding: chunked"),
            "unexpected chunked reply"
        );
        let status = head
            .split_whitespace()
            .nth(1)
            .and_then(|c| c.parse().ok())
            .unwrap_or(0);
        (
            status,
            serde_json::from_str(body)
                .unwrap_or_else(|e| panic!("{method} {path}: {status} {e}: {body}")),
        )
    }

    /// POST a CSV measurement upload (`query` names it and gives its conditions).
    fn upload(&self, query: &str, csv: &str) -> (u16, Value) {
        let mut s = TcpStream::connect(&self.addr).expect("connect");
        s.set_read_timeout(Some(WAIT)).unwrap();
        write!(
            s,
            "POST /api/measurements?{query} HTTP/1.1\r\nHost: {}\r\nContent-Type: text/csv\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{csv}",
            self.addr,
            csv.len()
        )
        .unwrap();
        let mut raw = String::new();
        s.read_to_string(&mut raw).expect("read response");
        let (head, body) = raw.split_once("\r\n\r\n").unwrap_or((&raw, ""));
        let status = head
            .split_whitespace()
            .nth(1)
            .and_then(|c| c.parse().ok())
            .unwrap_or(0);
        (status, serde_json::from_str(body).unwrap_or(Value::Null))
    }

    fn post_id(&self, path: &str, body: Value) -> i64 {
        let (st, v) = self.call("POST", path, &body.to_string());
        assert!(st == 201 || st == 202, "POST {path}: {st} {v}");
        v["id"].as_i64().unwrap_or_else(|| panic!("no id: {v}"))
    }

    fn job(&self, id: i64) -> Value {
        let (st, v) = self.call("GET", &format!("/api/jobs/{id}"), "");
        assert_eq!(st, 200, "{v}");
        v
    }

    fn wait_job(&self, id: i64, what: &str, ok: impl Fn(&Value) -> bool) -> Value {
        let t = Instant::now();
        loop {
            let j = self.job(id);
            if ok(&j) {
                return j;
            }
            assert!(
                t.elapsed() < WAIT,
                "job {id} not {what} after {WAIT:?}: status {} progress {}",
                j["status"],
                j["progress"]
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn saw_log(&self, needle: &str) -> bool {
        self.log.try_iter().any(|l| l.contains(needle))
    }
}

fn submit(s: &Server, spec: Value) -> i64 {
    let (st, v) = s.call("POST", "/api/jobs", &spec.to_string());
    assert_eq!(st, 202, "{v}");
    v["id"].as_i64().unwrap()
}

#[test]
fn a_job_survives_a_killed_server_and_finishes_after_restart() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("fresh/folder/fraglam.db");

    let mut a = start(&db);
    assert!(db.exists(), "the database and its folder are created");
    // one id sequence per resource (migrations/0200_document_ids.sql): models 1, 2 and
    // measurement 1, not 1, 2, 3
    let csv = "displacement_mm,force_n\n0.5,10\n1.0,12\n1.5,13\n2.0,14\n";
    let meas_q = "name=m1&test=mtct&n50=20&uncertainty=1";
    assert_eq!(a.post_id("/api/models", json!({"name": "a"})), 1);
    assert_eq!(a.post_id("/api/models", json!({"name": "b"})), 2);
    let (st, m) = a.upload(meas_q, csv);
    assert_eq!((st, m["id"].as_i64()), (201, Some(1)), "{m}");
    let short = submit(
        &a,
        json!({"test": "mtct", "resolution": "coarse", "displacement_mm": 3}),
    );
    let before = a.wait_job(short, "done", |j| j["status"] == "done");
    let long = submit(
        &a,
        json!({"test": "mtct", "resolution": "coarse", "displacement_mm": 50}),
    );
    let mid = a.wait_job(long, "5 % done", |j| {
        j["status"] == "running" && j["progress"].as_f64().unwrap() >= 0.05
    });
    let p = mid["progress"].as_f64().unwrap();
    assert!(
        p < 0.9,
        "the job must be killed mid-run, it was already at {p}"
    );
    a.child.kill().unwrap(); // SIGKILL: no clean-up runs
    a.child.wait().unwrap();
    drop(a);

    let t = Instant::now();
    let mut b = start(&db);
    let done = b.wait_job(long, "done after restart", |j| j["status"] == "done");
    eprintln!(
        "killed at progress {p:.2}; finished {:.1} s after restart",
        t.elapsed().as_secs_f64()
    );
    assert_eq!(
        done["attempts"], 2,
        "claimed once before the kill, once after"
    );
    assert!(done["result"]["curve"]["strain"]
        .as_array()
        .is_some_and(|c| c.len() >= 10));
    assert!(
        b.saw_log("lease expired"),
        "the restarted server re-queued the job after its lease"
    );
    // nothing stored before the kill is lost
    let after = b.job(short);
    assert_eq!(after["status"], "done");
    assert_eq!(after["result"], before["result"]);
    // the documents keep their ids and each sequence goes on where it was
    let (st, m2) = b.call("GET", "/api/models/2", "");
    assert_eq!((st, m2["name"].as_str()), (200, Some("b")), "{m2}");
    let (st, _) = b.call("GET", "/api/measurements/1", "");
    assert_eq!(st, 200);
    assert_eq!(b.post_id("/api/models", json!({"name": "c"})), 3);
    let (st, m) = b.upload(meas_q, csv);
    assert_eq!((st, m["id"].as_i64()), (201, Some(2)), "{m}");
    // jobs keep their own sequence: the next after the two simulations
    let third = submit(
        &b,
        json!({"test": "mtct", "resolution": "coarse", "displacement_mm": 3}),
    );
    assert_eq!(third, long + 1);

    // SIGTERM: a clean stop
    let st = Command::new("kill")
        .args(["-TERM", &b.child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
    let t = Instant::now();
    let code = loop {
        if let Some(code) = b.child.try_wait().unwrap() {
            break code;
        }
        assert!(
            t.elapsed() < Duration::from_secs(20),
            "server did not stop on SIGTERM"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(code.success(), "exit status after SIGTERM: {code}");
}
