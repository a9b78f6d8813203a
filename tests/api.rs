//! API tests (issue 3) against the real router and a temporary database, with real worker
//! threads running the engine: submit -> run -> fetch, progress events, sweep aggregation,
//! cancellation, cache reuse, failed jobs, and a 4xx for each kind of bad input.
//!
//! Specs are coarse MTCT runs to 3 mm (under a second each in release); the cancellation test
//! uses a run to 50 mm (seconds) so that it is cancelled mid-run.

use axum::body::Body;
use axum::http::{Request, StatusCode};
use axum::Router;
use fraglam::service::worker::{self, Workers};
use fraglam::service::{app, AppState, ServiceOptions};
use http_body_util::BodyExt;
use serde_json::{json, Value};
use std::time::{Duration, Instant};
use tower::ServiceExt;

const SHORT: &str = r#"{"test": "mtct", "resolution": "coarse", "displacement_mm": 3}"#;
const LONG: &str = r#"{"test": "mtct", "resolution": "coarse", "displacement_mm": 50}"#;
/// Longest wait for a job in these tests (generous: the machine is shared).
const WAIT: Duration = Duration::from_secs(60);

/// A service on a temporary database with `workers` worker threads.
struct Svc {
    _dir: tempfile::TempDir,
    state: AppState,
    app: Router,
    workers: Option<Workers>,
}

impl Drop for Svc {
    fn drop(&mut self) {
        self.state.begin_shutdown();
        if let Some(w) = self.workers.take() {
            w.join();
        }
    }
}

fn svc(workers: usize) -> Svc {
    let dir = tempfile::tempdir().unwrap();
    let opts = ServiceOptions {
        static_dir: std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("static"),
        ..Default::default()
    };
    let state = AppState::open(&dir.path().join("data/t.db"), opts).unwrap();
    let w = worker::start(&state, workers);
    Svc {
        _dir: dir,
        app: app(state.clone()),
        state,
        workers: Some(w),
    }
}

impl Svc {
    async fn raw(
        &self,
        method: &str,
        uri: &str,
        body: impl Into<Body>,
    ) -> (StatusCode, Vec<u8>, String) {
        let req = Request::builder()
            .method(method)
            .uri(uri)
            .header("content-type", "application/json")
            .body(body.into())
            .unwrap();
        let resp = self.app.clone().oneshot(req).await.unwrap();
        let status = resp.status();
        let ctype = resp
            .headers()
            .get("content-type")
            .map(|v| v.to_str().unwrap().to_string())
            .unwrap_or_default();
        let bytes = resp
            .into_body()
            .collect()
            .await
            .unwrap()
            .to_bytes()
            .to_vec();
        (status, bytes, ctype)
    }

    async fn call(&self, method: &str, uri: &str, body: &str) -> (StatusCode, Value) {
        let (status, bytes, _) = self.raw(method, uri, body.to_string()).await;
        let v = serde_json::from_slice(&bytes).unwrap_or_else(|e| {
            panic!(
                "{method} {uri}: {status} body is not JSON ({e}): {}",
                String::from_utf8_lossy(&bytes)
            )
        });
        (status, v)
    }

    async fn get(&self, uri: &str) -> Value {
        let (s, v) = self.call("GET", uri, "").await;
        assert_eq!(s, StatusCode::OK, "GET {uri}: {v}");
        v
    }

    async fn submit(&self, spec: &str) -> Value {
        let (s, v) = self.call("POST", "/api/jobs", spec).await;
        assert_eq!(s, StatusCode::ACCEPTED, "POST /api/jobs {spec}: {v}");
        v
    }

    /// Poll a job until `done(job)` holds.
    async fn wait_job(&self, id: i64, what: &str, done: impl Fn(&Value) -> bool) -> Value {
        let t = Instant::now();
        loop {
            let j = self.get(&format!("/api/jobs/{id}")).await;
            if done(&j) {
                return j;
            }
            assert!(
                t.elapsed() < WAIT,
                "job {id} not {what} after {WAIT:?}: {}",
                strip_result(&j)
            );
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    async fn wait_finished(&self, id: i64) -> Value {
        self.wait_job(id, "finished", |j| {
            matches!(j["status"].as_str(), Some("done" | "failed" | "cancelled"))
        })
        .await
    }
}

fn strip_result(j: &Value) -> Value {
    let mut j = j.clone();
    j["result"] = json!("...");
    j
}

fn id(v: &Value) -> i64 {
    v["id"].as_i64().unwrap_or_else(|| panic!("no id in {v}"))
}

fn assert_error(v: &Value, code: &str, field: Option<&str>) {
    assert_eq!(v["error"]["code"], code, "{v}");
    assert!(
        v["error"]["message"]
            .as_str()
            .is_some_and(|m| !m.is_empty()),
        "{v}"
    );
    match field {
        Some(f) => assert_eq!(v["error"]["field"], f, "{v}"),
        None => assert!(v["error"].get("field").is_none(), "{v}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn submit_run_fetch_with_progress_events() {
    let s = svc(1);
    let sub = s.submit(SHORT).await;
    assert_eq!(
        (sub["status"].as_str(), sub["cached"].as_bool()),
        (Some("queued"), Some(false)),
        "{sub}"
    );
    let id = id(&sub);

    // watch it live: progress events, then one final `done`, then the stream ends
    let (status, bytes, ctype) = tokio::time::timeout(
        WAIT,
        s.raw("GET", &format!("/api/jobs/{id}/events"), Body::empty()),
    )
    .await
    .expect("event stream ended");
    assert_eq!(status, StatusCode::OK);
    assert!(ctype.starts_with("text/event-stream"), "{ctype}");
    let text = String::from_utf8(bytes).unwrap();
    let events: Vec<(&str, Value)> = text
        .split("\n\n")
        .filter_map(|block| {
            let name = block.lines().find_map(|l| l.strip_prefix("event: "))?;
            let data = block.lines().find_map(|l| l.strip_prefix("data: "))?;
            Some((name, serde_json::from_str(data).unwrap()))
        })
        .collect();
    let (last, rest) = events.split_last().expect("some events");
    assert_eq!(last.0, "done", "{text}");
    assert_eq!(last.1["progress"], 1.0);
    assert!(
        !rest.is_empty() && rest.iter().all(|(n, _)| *n == "progress"),
        "{text}"
    );
    let fractions: Vec<f64> = rest
        .iter()
        .map(|(_, d)| d["progress"].as_f64().unwrap())
        .collect();
    assert!(
        fractions.windows(2).all(|w| w[0] <= w[1]),
        "progress must not go back: {fractions:?}"
    );

    let j = s.get(&format!("/api/jobs/{id}")).await;
    assert_eq!(j["status"], "done", "{}", strip_result(&j));
    assert_eq!(
        (
            j["kind"].as_str(),
            j["progress"].as_f64(),
            j["cached"].as_bool()
        ),
        (Some("simulation"), Some(1.0), Some(false))
    );
    assert_eq!(
        j["spec"],
        serde_json::from_str::<Value>(SHORT).unwrap(),
        "spec is echoed as submitted"
    );
    assert!(j["error"].is_null() && j["sweep_id"].is_null());
    for t in ["created_at", "started_at", "finished_at"] {
        assert!(
            j[t].as_str()
                .is_some_and(|s| s.ends_with('Z') && s.contains('T')),
            "{t}: {}",
            j[t]
        );
    }
    let r = &j["result"];
    let n = r["curve"]["strain"].as_array().unwrap().len();
    assert!(n >= 10, "curve has {n} points");
    for k in ["displacement_mm", "force_n", "stress_mpa"] {
        assert_eq!(r["curve"][k].as_array().unwrap().len(), n, "{k}");
    }
    let last_disp = r["curve"]["displacement_mm"][n - 1].as_f64().unwrap();
    assert!(
        (last_disp - 3.0).abs() < 0.3,
        "the run went to 3 mm, curve ends at {last_disp}"
    );
    assert!(
        r["metrics"]["initial_modulus_mpa"]
            .as_f64()
            .is_some_and(|m| m.is_finite() && m > 0.0),
        "{}",
        r["metrics"]
    );
    assert!(!r["snapshots"].as_array().unwrap().is_empty());

    // listings: filters, totals, no result bodies
    let l = s.get("/api/jobs?status=done&test=mtct&limit=10").await;
    assert_eq!(
        (
            l["total"].as_i64(),
            l["limit"].as_i64(),
            l["offset"].as_i64()
        ),
        (Some(1), Some(10), Some(0)),
        "{l}"
    );
    assert_eq!(l["jobs"][0]["id"], id);
    assert!(l["jobs"][0].get("result").is_none());
    assert_eq!(s.get("/api/jobs?status=queued").await["total"], 0);
    assert_eq!(s.get("/api/jobs?test=ut").await["total"], 0);
    assert_eq!(s.get("/api/jobs?offset=1").await["jobs"], json!([]));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn identical_specs_reuse_the_stored_result() {
    let s = svc(1);
    let first = s.submit(SHORT).await;
    let a = s.wait_finished(id(&first)).await;
    assert_eq!(a["status"], "done");
    // same plan written differently (explicit defaults, other key order): answered at once
    let same = r#"{"displacement_mm": 3, "resolution": "coarse", "test": "mtct", "n50": 45, "cracks": "aligned"}"#;
    let second = s.submit(same).await;
    assert_eq!(
        (second["status"].as_str(), second["cached"].as_bool()),
        (Some("done"), Some(true)),
        "{second}"
    );
    assert_ne!(id(&second), id(&first));
    let b = s.get(&format!("/api/jobs/{}", id(&second))).await;
    assert_eq!(b["status"], "done");
    assert_eq!(b["cached"], true);
    assert_eq!(b["result"], a["result"], "the stored result is returned");
    assert_eq!(
        b["spec"],
        serde_json::from_str::<Value>(same).unwrap(),
        "each job keeps its own spec"
    );
    // a different plan is not a hit
    let other = s
        .submit(r#"{"test": "mtct", "resolution": "coarse", "displacement_mm": 3, "seed": 2}"#)
        .await;
    assert_eq!(
        (other["status"].as_str(), other["cached"].as_bool()),
        (Some("queued"), Some(false))
    );
    let c = s.wait_finished(id(&other)).await;
    assert_eq!(c["status"], "done");
    assert_ne!(
        c["result"]["snapshots"], a["result"]["snapshots"],
        "another seed packs another specimen"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sweep_aggregates_cases_into_modulus_curves_and_curves() {
    let s = svc(1);
    // N50 given descending: modulus_curves must come out ascending
    let grid = json!({"name": "mini", "n50": [45, 10], "cracks": ["aligned", "offset"], "adhesion": ["calibrated"],
                      "base": {"resolution": "coarse", "displacement_mm": 3}});
    let (st, sub) = s.call("POST", "/api/sweeps", &grid.to_string()).await;
    assert_eq!(st, StatusCode::ACCEPTED, "{sub}");
    assert_eq!(
        (sub["cases"].as_u64(), sub["jobs"].as_array().map(Vec::len)),
        (Some(4), Some(4)),
        "{sub}"
    );
    let sid = id(&sub);
    let t = Instant::now();
    let sw = loop {
        let sw = s.get(&format!("/api/sweeps/{sid}")).await;
        if sw["counts"]["done"] == 4 {
            break sw;
        }
        assert!(sw["counts"]["failed"] == 0 && t.elapsed() < WAIT, "{sw}");
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    assert_eq!(sw["name"], "mini");
    assert_eq!(sw["progress"], 1.0);
    assert_eq!(
        sw["counts"],
        json!({"queued": 0, "running": 0, "done": 4, "failed": 0, "cancelled": 0})
    );
    let cases = sw["cases"].as_array().unwrap();
    let coords: Vec<(f64, &str, &str)> = cases
        .iter()
        .map(|c| {
            (
                c["n50"].as_f64().unwrap(),
                c["cracks"].as_str().unwrap(),
                c["adhesion"].as_str().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        coords,
        vec![
            (45.0, "aligned", "calibrated"),
            (45.0, "offset", "calibrated"),
            (10.0, "aligned", "calibrated"),
            (10.0, "offset", "calibrated")
        ]
    );

    let mc = sw["modulus_curves"].as_array().unwrap();
    assert_eq!(mc.len(), 2, "one entry per (cracks, adhesion) pair: {mc:?}");
    for (curve, cracks) in mc.iter().zip(["aligned", "offset"]) {
        assert_eq!(
            (curve["cracks"].as_str(), curve["adhesion"].as_str()),
            (Some(cracks), Some("calibrated"))
        );
        assert_eq!(curve["n50"], json!([10.0, 45.0]));
        // each point is its case's initial modulus, as stored with the job's own result
        for (k, n50) in [10.0, 45.0].iter().enumerate() {
            let case = cases
                .iter()
                .find(|c| c["n50"] == *n50 && c["cracks"] == cracks)
                .unwrap();
            let job = s.get(&format!("/api/jobs/{}", case["job_id"])).await;
            assert_eq!(job["sweep_id"], sid);
            assert_eq!(
                curve["initial_modulus_mpa"][k],
                job["result"]["metrics"]["initial_modulus_mpa"]
            );
            assert_eq!(case["metrics"], job["result"]["metrics"]);
        }
    }

    let curves = s.get(&format!("/api/sweeps/{sid}/curves")).await;
    let curves = curves["curves"].as_array().unwrap();
    assert_eq!(curves.len(), 4);
    for c in curves {
        let n = c["strain"].as_array().unwrap().len();
        assert!(
            n >= 10 && c["stress_mpa"].as_array().unwrap().len() == n,
            "{}",
            c["job_id"]
        );
    }
    assert_eq!(
        s.get(&format!("/api/jobs?sweep_id={sid}")).await["total"],
        4
    );
    let list = s.get("/api/sweeps").await;
    assert_eq!(list["sweeps"][0]["id"], sid);
    assert_eq!(list["sweeps"][0]["cases"], 4);

    // the same sweep again: every case from the cache, done at once
    let (st, again) = s.call("POST", "/api/sweeps", &grid.to_string()).await;
    assert_eq!(st, StatusCode::ACCEPTED);
    assert_eq!(again["cached"], 4, "{again}");
    let sw2 = s.get(&format!("/api/sweeps/{}", id(&again))).await;
    assert_eq!(sw2["counts"]["done"], 4);
    assert_eq!(sw2["modulus_curves"], sw["modulus_curves"]);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancel_running_and_queued_jobs() {
    let s = svc(1);
    let long = id(&s.submit(LONG).await);
    let queued = id(&s
        .submit(r#"{"test": "mtct", "resolution": "coarse", "displacement_mm": 3, "seed": 7}"#)
        .await);
    let j = s
        .wait_job(long, "running with progress", |j| {
            j["status"] == "running" && j["progress"].as_f64().unwrap() > 0.0
        })
        .await;
    assert!(
        j["progress"].as_f64().unwrap() < 0.9,
        "the long job must still be mid-run: {}",
        strip_result(&j)
    );

    // a queued job: cancelled at once, never runs
    let (st, v) = s
        .call("POST", &format!("/api/jobs/{queued}/cancel"), "")
        .await;
    assert_eq!(
        (st, v),
        (StatusCode::OK, json!({"id": queued, "status": "cancelled"}))
    );
    // the running one: stops mid-run and frees the worker
    let t = Instant::now();
    let (st, v) = s
        .call("POST", &format!("/api/jobs/{long}/cancel"), "")
        .await;
    assert_eq!(
        (st, v),
        (StatusCode::OK, json!({"id": long, "status": "cancelled"}))
    );
    let next = id(&s.submit(SHORT).await);
    let n = s.wait_finished(next).await;
    assert_eq!(
        n["status"], "done",
        "the worker runs the next job after a cancel"
    );
    let freed_s = t.elapsed().as_secs_f64();

    let l = s.get(&format!("/api/jobs/{long}")).await;
    assert_eq!(
        l["status"], "cancelled",
        "a cancelled job is not overwritten by its worker"
    );
    assert!(
        l["result"].is_null() && l["progress"].as_f64().unwrap() < 1.0,
        "{}",
        strip_result(&l)
    );
    let q = s.get(&format!("/api/jobs/{queued}")).await;
    assert_eq!(
        (q["status"].as_str(), q["started_at"].is_null()),
        (Some("cancelled"), true),
        "{q}"
    );
    // cancelling again conflicts
    let (st, v) = s
        .call("POST", &format!("/api/jobs/{long}/cancel"), "")
        .await;
    assert_eq!(st, StatusCode::CONFLICT);
    assert_error(&v, "conflict", None);
    eprintln!("cancel -> next job done in {freed_s:.2} s");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_failing_job_stores_its_error_and_the_worker_goes_on() {
    let s = svc(1);
    // valid spec, but the engine refuses the time step: the job fails with the engine's message
    let bad = id(&s
        .submit(r#"{"test": "mtct", "resolution": "coarse", "displacement_mm": 3, "dt_s": 0.5}"#)
        .await);
    let good = id(&s.submit(SHORT).await);
    let b = s.wait_finished(bad).await;
    assert_eq!(b["status"], "failed");
    assert!(
        b["error"].as_str().is_some_and(|e| e.contains("time step")),
        "{b}"
    );
    assert!(b["result"].is_null());
    assert_eq!(s.wait_finished(good).await["status"], "done");
    // an unknown job kind (enqueued by code, not by the API) fails the same way
    // (as another fraglam version sharing the database would write it)
    let db = rusqlite::Connection::open(s.state.store().path()).unwrap();
    db.execute(
        "INSERT INTO jobs (kind, payload) VALUES ('no_such_kind', '{}')",
        [],
    )
    .unwrap();
    let odd = db.last_insert_rowid();
    s.state.wake_workers();
    let t = Instant::now();
    let (status, error) = loop {
        let row: (String, Option<String>) = db
            .query_row("SELECT status, error FROM jobs WHERE id = ?1", [odd], |r| {
                Ok((r.get(0)?, r.get(1)?))
            })
            .unwrap();
        if row.0 != "queued" && row.0 != "running" {
            break row;
        }
        assert!(t.elapsed() < WAIT, "unknown-kind job not finished");
        tokio::time::sleep(Duration::from_millis(50)).await;
    };
    assert_eq!(status, "failed");
    assert!(error.unwrap().contains("unknown job kind"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_input_gets_a_4xx_naming_the_problem() {
    let s = svc(1);
    let post = |uri: &'static str, body: String| {
        let s = &s;
        async move { s.call("POST", uri, &body).await }
    };
    // malformed JSON: 400 with line and column
    let (st, v) = post("/api/jobs", r#"{"test": "mtct",,}"#.into()).await;
    assert_eq!(st, StatusCode::BAD_REQUEST);
    assert_error(&v, "malformed_json", None);
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .contains("line 1, column"),
        "{v}"
    );
    let (st, v) = post("/api/jobs", String::new()).await;
    assert_eq!(st, StatusCode::BAD_REQUEST);
    assert_error(&v, "malformed_json", None);
    // unknown field, out-of-range N50, absurd size: 422 naming the field
    for (spec, field) in [
        (json!({"test": "mtct", "bogus": 1}), "bogus"),
        (json!({"test": "mtct", "n50": 0}), "n50"),
        (json!({"test": "mtct", "n50": -5}), "n50"),
        (
            json!({"test": "tct", "length_mm": 1900, "width_mm": 40, "interlayer_mm": 40}),
            "length_mm",
        ),
        (
            json!({"test": "mtct", "curve_points": 100000000}),
            "curve_points",
        ),
    ] {
        let (st, v) = post("/api/jobs", spec.to_string()).await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{spec}: {v}");
        assert_error(&v, "invalid_spec", Some(field));
    }
    // sweeps: the failing case is named, and nothing is stored
    for (grid, field) in [
        (
            json!({"n50": [10, -1], "base": {"resolution": "coarse"}}),
            "n50[1]",
        ),
        (json!({"cracks": ["aligned", "sideways"]}), "cracks[1]"),
        (
            json!({"n50": [10], "base": {"resolution": "coarse", "nope": 1}}),
            "base.nope",
        ),
        (json!({"n50": [10], "grid": {}}), "grid"),
    ] {
        let (st, v) = post("/api/sweeps", grid.to_string()).await;
        assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY, "{grid}: {v}");
        assert_error(&v, "invalid_spec", Some(field));
    }
    assert_eq!(s.get("/api/sweeps").await["sweeps"], json!([]));
    assert_eq!(
        s.get("/api/jobs").await["total"],
        0,
        "rejected requests store nothing"
    );
    // oversize body: 413
    let big = format!(r#"{{"test": "mtct", "pad": "{}"}}"#, "x".repeat(3 << 20));
    let (st, v) = post("/api/jobs", big).await;
    assert_eq!(st, StatusCode::PAYLOAD_TOO_LARGE);
    assert_error(&v, "payload_too_large", None);
    // unknown ids: 404
    for uri in [
        "/api/jobs/999",
        "/api/jobs/abc",
        "/api/jobs/999/events",
        "/api/sweeps/999",
        "/api/sweeps/999/curves",
        "/api/nothing/here",
    ] {
        let (st, v) = s.call("GET", uri, "").await;
        assert_eq!(st, StatusCode::NOT_FOUND, "{uri}: {v}");
        assert_error(&v, "not_found", None);
    }
    let (st, _) = post("/api/jobs/999/cancel", String::new()).await;
    assert_eq!(st, StatusCode::NOT_FOUND);
    // bad query parameters: 400 naming the parameter
    for (uri, field) in [
        ("/api/jobs?status=bogus", "status"),
        ("/api/jobs?limit=0", "limit"),
        ("/api/jobs?limit=x", "limit"),
        ("/api/jobs?stauts=done", "stauts"),
    ] {
        let (st, v) = s.call("GET", uri, "").await;
        assert_eq!(st, StatusCode::BAD_REQUEST, "{uri}: {v}");
        assert_error(&v, "bad_query", Some(field));
    }
    // cancelling a finished job: 409
    let done = id(&s.submit(SHORT).await);
    assert_eq!(s.wait_finished(done).await["status"], "done");
    let (st, v) = s
        .call("POST", &format!("/api/jobs/{done}/cancel"), "")
        .await;
    assert_eq!(st, StatusCode::CONFLICT, "{v}");
    assert_error(&v, "conflict", None);
    assert_eq!(s.get(&format!("/api/jobs/{done}")).await["status"], "done");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn openapi_documents_routes_that_exist_and_static_page_is_served() {
    let s = svc(0);
    let doc = s.get("/api/openapi.json").await;
    assert!(doc["openapi"].as_str().unwrap().starts_with("3.1"));
    let paths = doc["paths"].as_object().unwrap();
    for p in [
        "/api/jobs",
        "/api/jobs/{id}",
        "/api/jobs/{id}/cancel",
        "/api/jobs/{id}/events",
        "/api/sweeps",
        "/api/sweeps/{id}",
        "/api/sweeps/{id}/curves",
        "/api/effects",
        "/api/openapi.json",
    ] {
        assert!(paths.contains_key(p), "{p} is not documented");
    }
    // every documented route and method is routed (an unrouted one gets the API 404 or a 405)
    for (path, ops) in paths {
        for method in ops.as_object().unwrap().keys() {
            let uri = path.replace("{id}", "1");
            // a non-object body: rejected by every POST route, so nothing is queued
            let (st, bytes, _) = s.raw(&method.to_uppercase(), &uri, "[]").await;
            let text = String::from_utf8_lossy(&bytes);
            assert!(
                st != StatusCode::METHOD_NOT_ALLOWED && !text.contains("no API route"),
                "{method} {path} is documented but not routed: {st} {text}"
            );
        }
    }
    let eff = s.get("/api/effects").await;
    assert!(
        eff["effects"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e["name"] == "edge_debond"),
        "{eff}"
    );
    // the results page, read from static/ on each request
    let (st, bytes, ctype) = s.raw("GET", "/", Body::empty()).await;
    assert_eq!(st, StatusCode::OK);
    assert!(ctype.starts_with("text/html"), "{ctype}");
    assert!(String::from_utf8_lossy(&bytes)
        .to_lowercase()
        .contains("<html"));
}

impl Svc {
    /// GET with an Accept header: (status, body text, content type).
    async fn get_accept(&self, uri: &str, accept: &str) -> (StatusCode, String, String) {
        let req = Request::builder()
            .uri(uri)
            .header("accept", accept)
            .body(Body::empty())
            .unwrap();
        let resp = self.app.clone().oneshot(req).await.unwrap();
        let status = resp.status();
        let ctype = resp
            .headers()
            .get("content-type")
            .map(|v| v.to_str().unwrap().to_string())
            .unwrap_or_default();
        let bytes = resp.into_body().collect().await.unwrap().to_bytes();
        (status, String::from_utf8_lossy(&bytes).into_owned(), ctype)
    }
}

/// Issue 15, API polish: a 405 has the error shape, an Allow header and names the methods;
/// type errors are in words; near-miss field names get a suggestion.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn errors_405_type_words_and_did_you_mean() {
    let s = svc(0);
    for (method, uri, allow) in [
        ("DELETE", "/api/jobs/1", "GET,HEAD"),
        ("PUT", "/api/jobs", "GET,HEAD,POST"),
        ("POST", "/api/effects", "GET,HEAD"),
        ("DELETE", "/api/sweeps/1", "GET,HEAD"),
    ] {
        let req = Request::builder()
            .method(method)
            .uri(uri)
            .body(Body::empty())
            .unwrap();
        let resp = s.app.clone().oneshot(req).await.unwrap();
        assert_eq!(
            resp.status(),
            StatusCode::METHOD_NOT_ALLOWED,
            "{method} {uri}"
        );
        let got = resp.headers()["allow"].to_str().unwrap().to_string();
        let mut got_set: Vec<&str> = got.split(',').map(str::trim).collect();
        got_set.sort();
        assert_eq!(got_set.join(","), allow, "{method} {uri}: Allow {got}");
        let bytes = resp.into_body().collect().await.unwrap().to_bytes();
        let v: Value = serde_json::from_slice(&bytes).unwrap();
        assert_error(&v, "method_not_allowed", None);
        let msg = v["error"]["message"].as_str().unwrap();
        assert!(msg.contains(method) && msg.contains("GET"), "{v}");
    }
    let (st, v) = s
        .call(
            "POST",
            "/api/jobs",
            r#"{"test": "mtct", "displacement_mm": "5"}"#,
        )
        .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    assert_error(&v, "invalid_spec", Some("displacement_mm"));
    assert_eq!(
        v["error"]["message"], "must be a number, got the string \"5\"",
        "{v}"
    );
    let (st, v) = s
        .call("POST", "/api/jobs", r#"{"test": "mtct", "n5O": 10}"#)
        .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    assert_error(&v, "invalid_spec", Some("n5O"));
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .contains("did you mean `n50`"),
        "{v}"
    );
    let (st, v) = s
        .call(
            "POST",
            "/api/sweeps",
            r#"{"n50": [10], "base": {"resolutoin": "coarse"}}"#,
        )
        .await;
    assert_eq!(st, StatusCode::UNPROCESSABLE_ENTITY);
    assert_error(&v, "invalid_spec", Some("base.resolutoin"));
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .contains("resolution"),
        "{v}"
    );
}

/// Issue 15: `Accept: text/csv` and `?format=csv` on the result routes themselves; JSON stays
/// the default; a bad format is a 400 naming `format`; unknown ids stay 404 in the shape.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn result_routes_negotiate_csv() {
    let s = svc(1);
    let (st, v) = s
        .call(
            "POST",
            "/api/sweeps",
            r#"{"n50": [10], "cracks": ["aligned", "offset"], "base": {"resolution": "coarse", "displacement_mm": 3}}"#,
        )
        .await;
    assert_eq!(st, StatusCode::ACCEPTED, "{v}");
    let sweep = id(&v);
    let t = Instant::now();
    while s.get(&format!("/api/sweeps/{sweep}")).await["counts"]["done"] != 2 {
        assert!(t.elapsed() < WAIT, "sweep not done");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    let job = s.get(&format!("/api/sweeps/{sweep}")).await["cases"][0]["job_id"]
        .as_i64()
        .unwrap();
    for (uri, header) in [
        (
            format!("/api/jobs/{job}"),
            "displacement_mm,force_n,strain,stress_mpa",
        ),
        (format!("/api/sweeps/{sweep}"), "initial_modulus_mpa"),
        (
            format!("/api/sweeps/{sweep}/curves"),
            "displacement_mm,force_n",
        ),
    ] {
        for (u, accept) in [
            (uri.clone(), "text/csv"),
            (format!("{uri}?format=csv"), "*/*"),
            (uri.clone(), "application/json;q=0.5, text/csv"),
        ] {
            let (st, body, ctype) = s.get_accept(&u, accept).await;
            assert_eq!(st, StatusCode::OK, "{u} {accept}: {body}");
            assert!(ctype.starts_with("text/csv"), "{u} {accept}: {ctype}");
            let head = body.lines().next().unwrap_or("");
            assert!(head.contains(header), "{u}: header {head}");
            assert!(body.lines().count() > 1, "{u}: no rows");
        }
        // JSON by default and when preferred
        for (u, accept) in [
            (uri.clone(), "*/*"),
            (format!("{uri}?format=json"), "text/csv"),
            (uri.clone(), "application/json, text/csv"),
        ] {
            let (st, body, ctype) = s.get_accept(&u, accept).await;
            assert_eq!(st, StatusCode::OK, "{u}");
            assert!(
                ctype.starts_with("application/json"),
                "{u} {accept}: {ctype}"
            );
            let v: Value = serde_json::from_str(&body).unwrap();
            assert!(
                v.get("columns").is_none(),
                "{u} {accept}: the resource, not a table"
            );
        }
        let (st, body, _) = s.get_accept(&format!("{uri}?format=xml"), "*/*").await;
        assert_eq!(st, StatusCode::BAD_REQUEST, "{body}");
        assert_error(
            &serde_json::from_str(&body).unwrap(),
            "bad_query",
            Some("format"),
        );
    }
    for uri in ["/api/jobs/999", "/api/sweeps/999", "/api/studies/999"] {
        let (st, body, _) = s.get_accept(uri, "text/csv").await;
        assert_eq!(st, StatusCode::NOT_FOUND, "{uri}: {body}");
        assert_error(&serde_json::from_str(&body).unwrap(), "not_found", None);
    }
}

/// Issue 15, post-failure honesty: a tearing run's curve ends at the failure point (the
/// recoil after it rings through negative forces and is left out, counted in `curve_end`).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_torn_specimen_curve_ends_at_failure() {
    let s = svc(1);
    let spec = r#"{"test": "mtct", "n50": 45, "cracks": "aligned", "adhesion": "shared_nodes", "resolution": "coarse", "displacement_mm": 20}"#;
    let j = id(&s.submit(spec).await);
    let job = s.wait_finished(j).await;
    assert_eq!(job["status"], "done", "{}", strip_result(&job));
    let r = &job["result"];
    assert_eq!(
        r["metrics"]["failure_mode"], "interlayer_tearing",
        "{}",
        r["metrics"]
    );
    let end = &r["curve_end"];
    assert_eq!(end["reason"], "failure", "{end}");
    let strain: Vec<f64> = serde_json::from_value(r["curve"]["strain"].clone()).unwrap();
    let fail = r["metrics"]["failure_strain"].as_f64().unwrap();
    assert!(
        (strain.last().unwrap() - fail).abs() < 1e-12,
        "curve ends at {:?}, failure {fail}",
        strain.last()
    );
    assert_eq!(end["strain"].as_f64().unwrap(), fail);
    assert!(end["dropped_points"].as_u64().unwrap() > 0, "{end}");
    // the left-out recoil does swing negative: that is why it is left out
    assert!(end["dropped_min_force_n"].as_f64().unwrap() < 0.0, "{end}");
    let d = &r["diagnostics"];
    let (p95, max) = (
        d["kinetic_to_strain_energy_p95"].as_f64().unwrap(),
        d["kinetic_to_strain_energy_max"].as_f64().unwrap(),
    );
    assert!(p95 > 0.0 && p95 <= max, "{d}");
    assert!(
        d["kinetic_to_strain_energy_max_strain"].as_f64().unwrap() < fail,
        "{d}"
    );
}

/// Issue 15, exports: the job list as CSV (`?format=csv` or `Accept: text/csv`), one row per
/// job with units in the header, the same jobs and values as the JSON page; filters and paging
/// apply; JSON stays the default; a bad format is a 400 naming `format`.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn job_list_negotiates_csv() {
    let s = svc(1);
    let a = id(&s.submit(SHORT).await);
    let other = r#"{"test": "mtct", "resolution": "coarse", "displacement_mm": 3, "seed": 2}"#;
    let b = id(&s.submit(other).await);
    for j in [a, b] {
        s.wait_finished(j).await;
    }
    let json_page = s.get("/api/jobs").await;
    let header = fraglam::service::jobs::LIST_CSV_COLUMNS.join(",");
    for (uri, accept) in [
        ("/api/jobs?format=csv", "*/*"),
        ("/api/jobs", "text/csv"),
        ("/api/jobs", "application/json;q=0.5, text/csv"),
    ] {
        let (st, body, ctype) = s.get_accept(uri, accept).await;
        assert_eq!(st, StatusCode::OK, "{uri} {accept}: {body}");
        assert!(ctype.starts_with("text/csv"), "{uri} {accept}: {ctype}");
        let mut r = csv::Reader::from_reader(body.as_bytes());
        let head: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
        assert_eq!(head.join(","), header);
        assert!(
            head.contains(&"displacement_mm".to_string()) && head.contains(&"force_n".to_string())
        );
        let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
        assert_eq!(rows.len(), 2, "{body}");
        let col = |name: &str| head.iter().position(|h| h == name).unwrap();
        for (row, j) in rows.iter().zip(json_page["jobs"].as_array().unwrap()) {
            assert_eq!(&row[col("id")], j["id"].to_string());
            assert_eq!(&row[col("status")], "done");
            assert_eq!(&row[col("kind")], "simulation");
            assert_eq!(&row[col("test")], "mtct");
            assert_eq!(&row[col("sweep_id")], "");
            let d: f64 = row[col("displacement_mm")].parse().unwrap();
            assert_eq!(Some(d), j["displacement_mm"].as_f64());
            let f: f64 = row[col("force_n")].parse().unwrap();
            assert_eq!(Some(f), j["force_n"].as_f64());
            let spec: Value = serde_json::from_str(&row[col("spec")]).unwrap();
            assert_eq!(spec, j["spec"]);
        }
        // newest first, as the JSON page
        assert_eq!(rows[0][col("id")], *b.to_string());
    }
    // filters and paging apply to the CSV too
    let (_, body, _) = s
        .get_accept("/api/jobs?format=csv&limit=1&offset=1", "*/*")
        .await;
    assert_eq!(body.lines().count(), 2, "{body}");
    assert!(
        body.lines().nth(1).unwrap().starts_with(&format!("{a},")),
        "{body}"
    );
    let (_, body, _) = s
        .get_accept("/api/jobs?format=csv&status=failed", "*/*")
        .await;
    assert_eq!(body.lines().count(), 1, "header only: {body}");
    // JSON by default and when preferred
    for (uri, accept) in [
        ("/api/jobs", "*/*"),
        ("/api/jobs?format=json", "text/csv"),
        ("/api/jobs", "application/json, text/csv"),
    ] {
        let (st, body, ctype) = s.get_accept(uri, accept).await;
        assert_eq!(st, StatusCode::OK, "{uri}");
        assert!(
            ctype.starts_with("application/json"),
            "{uri} {accept}: {ctype}"
        );
        let v: Value = serde_json::from_str(&body).unwrap();
        assert_eq!(v["total"], 2, "{v}");
    }
    let (st, body, _) = s.get_accept("/api/jobs?format=xml", "*/*").await;
    assert_eq!(st, StatusCode::BAD_REQUEST, "{body}");
    assert_error(
        &serde_json::from_str(&body).unwrap(),
        "bad_query",
        Some("format"),
    );
}
