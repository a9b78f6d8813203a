//! The validation loop end to end through the API, on data with a hidden effect.
//!
//! Synthetic "measurements" are made with the engine plus an effect the baseline model lacks,
//! with seeded Gaussian noise (3 % of the curve's peak force), and uploaded as CSV. Then: the
//! baseline comparison must show an error well above the noise; the diagnosis must rank the hidden
//! effect first and recover its parameter within 25 %; enabling it (a new model version) must cut
//! the error by at least 60 % to about the noise level; a control data set without a hidden effect
//! must get no significant effect. Two different hidden effects (`edge_debond`, `adhesion_loss`).
//!
//! Observables a real experimenter would use: MTCT force-displacement curves at three fragment
//! densities (N50 = 10, 20, 40), to 4 mm (past the start of delamination), coarse resolution so CI
//! can afford it. Bounds of two candidates are narrowed to plausible ranges (a calibration
//! temperature of 10-30 degC; crack-face contact at most 1 % of the lattice stiffness) because
//! their extreme values make one run take 10-30 s; the other candidates use the registry bounds.

use axum::body::Body;
use axum::http::{Request, StatusCode};
use fraglam::service::{app, worker, AppState, ServiceOptions};
use fraglam::spec::parse_spec;
use http_body_util::BodyExt;
use serde_json::{json, Value};
use std::time::{Duration, Instant};
use tower::ServiceExt;

const N50S: [f64; 3] = [10.0, 20.0, 40.0];
const DISPLACEMENT_MM: f64 = 4.0;
const NOISE: f64 = 0.03;

struct App {
    _dir: tempfile::TempDir,
    state: AppState,
    router: axum::Router,
}

fn start() -> (App, worker::Workers) {
    let dir = tempfile::tempdir().unwrap();
    let state = AppState::open(&dir.path().join("v.db"), ServiceOptions::default()).unwrap();
    let workers = worker::start(&state, 1);
    let router = app(state.clone());
    (
        App {
            _dir: dir,
            state,
            router,
        },
        workers,
    )
}

async fn call(
    a: &App,
    method: &str,
    uri: &str,
    body: Option<(&str, String)>,
) -> (StatusCode, Value) {
    let mut req = Request::builder().method(method).uri(uri);
    let body = match body {
        Some((ct, b)) => {
            req = req.header("content-type", ct);
            Body::from(b)
        }
        None => Body::empty(),
    };
    let resp = a
        .router
        .clone()
        .oneshot(req.body(body).unwrap())
        .await
        .unwrap();
    let status = resp.status();
    let bytes = resp.into_body().collect().await.unwrap().to_bytes();
    let v = serde_json::from_slice(&bytes)
        .unwrap_or_else(|_| json!({"raw": String::from_utf8_lossy(&bytes)}));
    (status, v)
}

async fn post(a: &App, uri: &str, v: Value) -> (StatusCode, Value) {
    call(a, "POST", uri, Some(("application/json", v.to_string()))).await
}

/// Poll a job view until it is done (panics on failure or timeout).
async fn wait(a: &App, uri: &str) -> Value {
    let t0 = Instant::now();
    loop {
        let (s, v) = call(a, "GET", uri, None).await;
        assert_eq!(s, StatusCode::OK, "{v}");
        match v["status"].as_str() {
            Some("done") => return v["result"].clone(),
            Some("failed") | Some("cancelled") => panic!("{uri}: {v}"),
            _ => {}
        }
        assert!(
            t0.elapsed() < Duration::from_secs(900),
            "{uri} did not finish: {v}"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

/// splitmix64 + Box-Muller: seeded standard normal numbers.
struct Normal(u64);

impl Normal {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn sample(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

fn conditions(n50: f64) -> Value {
    json!({"test": "mtct", "resolution": "coarse", "displacement_mm": DISPLACEMENT_MM, "n50": n50})
}

/// A synthetic measurement CSV: the engine with `hidden` effects, sampled every 0.1 mm, noise
/// of NOISE x peak force, the uncertainty column saying so.
fn synthetic_csv(a: &App, n50: f64, hidden: &Value, seed: u64) -> String {
    let mut spec = conditions(n50);
    spec["effects"] = hidden.clone();
    spec["snapshots"] = json!(0);
    let plan = parse_spec(&spec).unwrap();
    let (r, _) = worker::run_cached(a.state.store(), &plan, &mut fraglam::engine::Silent).unwrap();
    let (xs, fs) = (&r.curve.displacement_mm, &r.curve.force_n);
    let peak = fs.iter().cloned().fold(0.0, f64::max);
    let sd = NOISE * peak;
    let mut rng = Normal(seed);
    let mut csv = String::from("displacement_mm,force_n,force_sd_n\n");
    for k in 1..=40 {
        let x = k as f64 * DISPLACEMENT_MM / 40.0;
        let j = xs.partition_point(|&v| v <= x).clamp(1, xs.len() - 1);
        let f = fs[j - 1] + (fs[j] - fs[j - 1]) * (x - xs[j - 1]) / (xs[j] - xs[j - 1]);
        csv.push_str(&format!("{x:.4},{:.4},{sd:.4}\n", f + sd * rng.sample()));
    }
    csv
}

struct Case {
    label: &'static str,
    hidden: Value,
    /// (effect, parameter, true value) of the hidden effect, None for the control
    truth: Option<(&'static str, &'static str, f64)>,
    seed: u64,
}

async fn run_case(a: &App, baseline: i64, c: &Case) {
    let t0 = Instant::now();
    let mut ids = vec![];
    for (k, &n50) in N50S.iter().enumerate() {
        let csv = synthetic_csv(a, n50, &c.hidden, c.seed + k as u64);
        let uri = format!("/api/measurements?name={}-n50-{n50}&test=mtct&resolution=coarse&displacement_mm={DISPLACEMENT_MM}&n50={n50}", c.label);
        let (s, v) = call(a, "POST", &uri, Some(("text/csv", csv))).await;
        assert_eq!(s, StatusCode::CREATED, "{v}");
        assert_eq!(v["uncertainty_source"], "column");
        ids.push(v["id"].as_i64().unwrap());
    }
    let (s, study) = post(
        a,
        "/api/studies",
        json!({"name": c.label, "measurements": ids, "models": [baseline]}),
    )
    .await;
    assert_eq!(s, StatusCode::CREATED, "{study}");
    let sid = study["id"].as_i64().unwrap();
    let base = wait(a, &format!("/api/comparisons/{}", study["comparisons"][0])).await;
    let (e0, noise, rc0) = (
        base["normalised_error"].as_f64().unwrap(),
        base["noise_level"].as_f64().unwrap(),
        base["reduced_chi2"].as_f64().unwrap(),
    );
    eprintln!(
        "[{}] baseline: error {:.2} % (noise {:.2} %), reduced chi2 {rc0:.2}; {}",
        c.label,
        100.0 * e0,
        100.0 * noise,
        base["verdict"]
    );

    let (s, d) = post(
        a,
        "/api/diagnoses",
        json!({"study_id": sid, "model_id": baseline, "grid_points": 5, "refine_iterations": 7, "refine_top": 2,
               "bounds": {"temperature": {"reference_c": [10, 30]}, "glass_contact": {"stiffness_factor": [1e-4, 1e-2]}}}),
    )
    .await;
    assert_eq!(s, StatusCode::ACCEPTED, "{d}");
    let did = d["id"].as_i64().unwrap();
    let diag = wait(a, &format!("/api/diagnoses/{did}")).await;
    eprintln!(
        "[{}] diagnosis ({} simulations): {}",
        c.label, diag["simulations"], diag["verdict"]
    );
    for cand in diag["candidates"].as_array().unwrap() {
        eprintln!(
            "  #{} {:<22} fitted {} chi2 {:.1} error left {:.2} % dBIC {:.1} share {:.2} significant {}",
            cand["rank"],
            cand["effect"].as_str().unwrap(),
            cand["fitted"].as_array().unwrap().iter().map(|f| format!("{}={:.4}", f["name"].as_str().unwrap(), f["value"].as_f64().unwrap())).collect::<Vec<_>>().join(","),
            cand["chi2"].as_f64().unwrap(),
            100.0 * cand["error_left"].as_f64().unwrap_or(f64::NAN),
            cand["delta_bic"].as_f64().unwrap_or(f64::NAN),
            cand["share_of_misfit"].as_f64().unwrap(),
            cand["significant"]
        );
    }
    match c.truth {
        None => {
            // a model that is right within the noise: nothing to add
            assert!(
                rc0 < 2.0,
                "control baseline should fit within the noise, reduced chi2 {rc0}"
            );
            assert!(
                diag["best"].is_null(),
                "control data got a significant effect: {}",
                diag["verdict"]
            );
            assert!(
                diag["verdict"]
                    .as_str()
                    .unwrap()
                    .starts_with("no effect explains this better than noise"),
                "{}",
                diag["verdict"]
            );
            let (s, v) = post(
                a,
                &format!("/api/studies/{sid}/versions"),
                json!({"from_diagnosis": did}),
            )
            .await;
            assert_eq!(s, StatusCode::CONFLICT, "{v}");
        }
        Some((effect, param, truth)) => {
            assert!(
                rc0 > 10.0,
                "baseline error should be well above the noise: reduced chi2 {rc0}"
            );
            assert!(e0 > 3.0 * noise, "baseline error {e0} vs noise {noise}");
            let top = &diag["candidates"][0];
            assert_eq!(
                top["effect"], effect,
                "hidden effect not ranked first: {}",
                diag["verdict"]
            );
            assert_eq!(top["significant"], true);
            assert_eq!(diag["best"], effect);
            let fitted = top["fitted"]
                .as_array()
                .unwrap()
                .iter()
                .find(|f| f["name"] == param)
                .unwrap()["value"]
                .as_f64()
                .unwrap();
            assert!(
                (fitted - truth).abs() <= 0.25 * truth,
                "{effect}.{param}: fitted {fitted}, hidden {truth}"
            );

            // add it and watch the error fall
            let (s, v) = post(
                a,
                &format!("/api/studies/{sid}/versions"),
                json!({"from_diagnosis": did}),
            )
            .await;
            assert_eq!(s, StatusCode::ACCEPTED, "{v}");
            assert_eq!(v["version"], 2);
            wait(a, &format!("/api/comparisons/{}", v["comparison_id"])).await;
            let (s, st) = call(a, "GET", &format!("/api/studies/{sid}"), None).await;
            assert_eq!(s, StatusCode::OK);
            let vers = st["versions"].as_array().unwrap();
            assert_eq!(vers.len(), 2);
            let (e1, rc1) = (
                vers[1]["error"].as_f64().unwrap(),
                vers[1]["reduced_chi2"].as_f64().unwrap(),
            );
            eprintln!("[{}] version 2 ({}): error {:.2} % (noise {:.2} %), reduced chi2 {rc1:.2}; fall {:.0} %", c.label, vers[1]["model_name"], 100.0 * e1, 100.0 * noise, 100.0 * (1.0 - e1 / e0));
            assert!(e1 <= 0.4 * e0, "error fell only from {e0} to {e1}");
            // "about the noise level": within twice the noise. The fitted value is never exactly the
            // hidden one, and the DEM's bond-breaking sequence is chaotic in bond strengths, so a
            // value 1 % off gives a different realisation of the force fluctuations: that
            // variability floor (a few per cent of the peak force) adds to the measurement noise.
            assert!(
                rc1 < 5.0 && e1 < 2.0 * noise,
                "error {e1} (reduced chi2 {rc1}) is not at the noise level {noise}"
            );
            // the overlay: each measurement has both versions' model values and residuals
            let m0 = &st["measurements"][0];
            assert_eq!(m0["versions"].as_array().unwrap().len(), 2);
            assert_eq!(
                m0["versions"][1]["residual"].as_array().unwrap().len(),
                m0["x"].as_array().unwrap().len()
            );
            assert!(!m0["versions"][0]["model_curve_x"]
                .as_array()
                .unwrap()
                .is_empty());
        }
    }
    eprintln!("[{}] {:.0} s", c.label, t0.elapsed().as_secs_f64());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hidden_effects_are_found_and_the_error_falls_while_clean_data_gets_none() {
    let (a, workers) = start();
    let (s, m) = post(
        &a,
        "/api/models",
        json!({"name": "paper baseline", "effects": []}),
    )
    .await;
    assert_eq!(s, StatusCode::CREATED, "{m}");
    let baseline = m["id"].as_i64().unwrap();
    let cases = [
        Case {
            label: "control",
            hidden: json!([]),
            truth: None,
            seed: 100,
        },
        Case {
            label: "edge_debond",
            hidden: json!([{"name": "edge_debond", "length_mm": 3.0}]),
            truth: Some(("edge_debond", "length_mm", 3.0)),
            seed: 200,
        },
        Case {
            label: "adhesion_loss",
            hidden: json!([{"name": "adhesion_loss", "factor": 0.4}]),
            truth: Some(("adhesion_loss", "factor", 0.4)),
            seed: 300,
        },
    ];
    for c in &cases {
        run_case(&a, baseline, c).await;
    }
    a.state.begin_shutdown();
    tokio::task::spawn_blocking(move || workers.join())
        .await
        .unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_uploads_name_line_and_column() {
    let (a, workers) = start();
    let uri = "/api/measurements?name=x&test=mtct&n50=20";
    let (s, v) = call(
        &a,
        "POST",
        uri,
        Some((
            "text/csv",
            "displacement_mm,force_n\n0.5,10\n1.0,12\n1.5,1e\n".into(),
        )),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert_eq!(v["error"]["code"], "invalid_csv");
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .starts_with("line 4, column 2:"),
        "{v}"
    );
    let (s, v) = call(
        &a,
        "POST",
        uri,
        Some(("text/csv", "time_s,force_n\n0.5,10\n".into())),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .starts_with("line 1, column 1:"),
        "{v}"
    );
    let (s, v) = call(
        &a,
        "POST",
        "/api/measurements?name=x&test=mtct&n50=-2",
        Some((
            "text/csv",
            "displacement_mm,force_n\n0.5,10\n1,2\n2,3\n".into(),
        )),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(v["error"]["field"], "conditions.n50", "{v}");
    let (s, v) = call(
        &a,
        "POST",
        "/api/measurements",
        Some(("application/json", "{\"name\": \"x\",".into())),
    )
    .await;
    assert_eq!(s, StatusCode::BAD_REQUEST);
    assert!(
        v["error"]["message"]
            .as_str()
            .unwrap()
            .contains("line 1, column"),
        "{v}"
    );
    // JSON columns and a table of the initial modulus against N50 are accepted
    let (s, v) = post(&a, "/api/measurements", json!({"name": "k", "conditions": {"test": "mtct", "displacement_mm": 3, "resolution": "coarse"}, "csv": "n50,initial_modulus_mpa,initial_modulus_sd_mpa\n10,60,3\n45,40,2\n"})).await;
    assert_eq!(s, StatusCode::CREATED, "{v}");
    assert_eq!(v["kind"], "table");
    let (s, v) = post(&a, "/api/measurements", json!({"name": "j", "conditions": {"test": "tct", "temperature": 30}, "columns": {"strain": [0.01, 0.02, 0.03], "stress_mpa": [1, 2, "x"]}, "uncertainty": 0.1})).await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(v["error"]["field"], "columns.stress_mpa[2]", "{v}");
    // models are checked against the registry
    let (s, v) = post(
        &a,
        "/api/models",
        json!({"name": "m", "effects": [{"name": "edge_debond", "length_mm": 99}]}),
    )
    .await;
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(v["error"]["field"], "effects[0].length_mm", "{v}");
    let (s, _) = call(&a, "GET", "/api/studies/999", None).await;
    assert_eq!(s, StatusCode::NOT_FOUND);
    a.state.begin_shutdown();
    tokio::task::spawn_blocking(move || workers.join())
        .await
        .unwrap();
}

/// The custom-effect tutorial: its code block is the real file, and the effect it builds runs and
/// softens the laminate as it should.
#[test]
fn tutorial_effect_is_the_shipped_file_and_softens_the_laminate() {
    let doc = include_str!("../docs/custom-effect.md");
    let file = include_str!("../src/engine/effects/crack_band_softening.rs");
    let start = doc
        .find("```rust\n//! `crack_band_softening`")
        .expect("tutorial code block")
        + "```rust\n".len();
    let block = &doc[start..start + doc[start..].find("```").unwrap()];
    assert_eq!(
        block, file,
        "docs/custom-effect.md code block differs from src/engine/effects/crack_band_softening.rs"
    );
    assert!(fraglam::engine::effects::registry()
        .iter()
        .any(|r| r.name == "crack_band_softening"));
    let run = |effects: Value| {
        let plan = parse_spec(&json!({"test": "mtct", "resolution": "coarse", "displacement_mm": 3, "n50": 20, "snapshots": 0, "effects": effects})).unwrap();
        fraglam::engine::run(&plan, &mut fraglam::engine::Silent).unwrap()
    };
    let base = run(json!([]));
    let soft = run(json!([{"name": "crack_band_softening", "factor": 0.3, "band_mm": 2}]));
    let mean_force = |r: &fraglam::engine::RunResult| {
        r.curve.force_n.iter().sum::<f64>() / r.curve.force_n.len() as f64
    };
    eprintln!(
        "initial modulus {:.1} -> {:.1} MPa; mean force {:.1} -> {:.1} N",
        base.metrics.initial_modulus_mpa,
        soft.metrics.initial_modulus_mpa,
        mean_force(&base),
        mean_force(&soft)
    );
    assert!(soft.metrics.initial_modulus_mpa < 0.95 * base.metrics.initial_modulus_mpa);
    assert!(mean_force(&soft) < 0.95 * mean_force(&base));
    // factor 1 is the baseline exactly
    let same = run(json!([{"name": "crack_band_softening", "factor": 1.0}]));
    assert_eq!(same.curve.force_n, base.curve.force_n);
}
