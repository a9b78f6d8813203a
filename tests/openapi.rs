//! The OpenAPI document (`GET /api/openapi.json`) against the running router (issue 15, "API and
//! CLI polish"): the real `service::app` on a temporary database, called in-process.
//!
//! - Every documented path and method is routed: asked with an unknown id (and, for a POST, a
//!   JSON body that is not an object, which every body route refuses before doing anything),
//!   it answers neither 405 nor the `/api/{*rest}` fallback's 404 (whose message starts with
//!   `no API route`); a 404 is the handler's own `not_found` naming the id; the status it
//!   answers is one the operation documents, and an error body has the documented shape.
//! - Every route registered in the source (`.route("/api...", get(..).post(..))` in
//!   `src/service/**.rs`) is in the document with the same methods, and the document has no
//!   others; no method the document leaves out is answered on a documented path (405).
//! - The spec schema is the one generated from the field table, and every `$ref` resolves.
//! - Every JSON request and answer schema is a `$ref` to a schema derived from a Rust type
//!   (`utoipa::ToSchema`) or to one of the few written by hand (`openapi::HAND_SCHEMAS`).
//! - The answers of a running server (a finished job, a sweep, a study with its comparison,
//!   the lists, error bodies) validate against their schemas in the document (JSON Schema
//!   2020-12, the `jsonschema` crate), and the spec schema accepts valid specs and refuses
//!   invalid ones as the spec parser does.

use axum::body::Body;
use axum::http::{Request, StatusCode};
use axum::Router;
use fraglam::service::{app, AppState, ServiceOptions};
use http_body_util::BodyExt;
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::Path;
use tower::ServiceExt;

/// An id no resource has in a fresh database.
const UNKNOWN_ID: &str = "987654";

const METHODS: [&str; 5] = ["get", "post", "put", "delete", "patch"];

/// The fallback's message (src/service/mod.rs, `api_not_found`).
const FALLBACK: &str = "no API route";

struct Answer {
    status: StatusCode,
    content_type: String,
    body: Vec<u8>,
}

impl Answer {
    fn json(&self) -> Value {
        serde_json::from_slice(&self.body).unwrap_or(Value::Null)
    }
    fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }
}

async fn call(app: &Router, method: &str, uri: &str, body: &str) -> Answer {
    let req = Request::builder()
        .method(method.to_uppercase().as_str())
        .uri(uri)
        .header("content-type", "application/json")
        .body(Body::from(body.to_string()))
        .unwrap();
    let resp = app.clone().oneshot(req).await.unwrap();
    let status = resp.status();
    let content_type = resp
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    let body = resp
        .into_body()
        .collect()
        .await
        .unwrap()
        .to_bytes()
        .to_vec();
    Answer {
        status,
        content_type,
        body,
    }
}

/// Whether the answer is the `/api/{*rest}` fallback's 404 (same code as a handler's
/// `not_found`, told apart by its message).
fn is_fallback(a: &Answer) -> bool {
    a.status == StatusCode::NOT_FOUND
        && a.json()["error"]["message"]
            .as_str()
            .is_some_and(|m| m.starts_with(FALLBACK))
}

fn service() -> (tempfile::TempDir, AppState, Router) {
    let dir = tempfile::tempdir().unwrap();
    let opts = ServiceOptions {
        static_dir: Path::new(env!("CARGO_MANIFEST_DIR")).join("static"),
        ..Default::default()
    };
    let state = AppState::open(&dir.path().join("t.db"), opts).unwrap();
    let router = app(state.clone());
    (dir, state, router)
}

/// (path, method) of every operation in the document.
fn documented(doc: &Value) -> BTreeSet<(String, String)> {
    let mut out = BTreeSet::new();
    for (path, item) in doc["paths"].as_object().expect("paths") {
        for m in METHODS {
            if item.get(m).is_some() {
                out.insert((path.clone(), m.to_string()));
            }
        }
    }
    out
}

/// Every `.rs` file under `dir`.
fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The `/api` routes registered in `text`: `.route("<path>", <method>(..).<method>(..))`, the
/// fallbacks (`any`) left out. Comment lines are skipped.
fn routes_in(text: &str) -> Vec<(String, String)> {
    let code: String = text
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n");
    let mut out = vec![];
    let mut rest = code.as_str();
    while let Some(k) = rest.find(".route(") {
        rest = &rest[k + ".route(".len()..];
        let args = rest.trim_start();
        let Some(lit) = args.strip_prefix('"') else {
            continue;
        };
        let Some(end) = lit.find('"') else { break };
        let path = &lit[..end];
        // the call's arguments up to its closing parenthesis
        let mut depth = 1;
        let mut stop = lit.len();
        for (i, c) in lit[end + 1..].char_indices() {
            match c {
                '(' => depth += 1,
                ')' => depth -= 1,
                _ => {}
            }
            if depth == 0 {
                stop = end + 1 + i;
                break;
            }
        }
        let call = &lit[end + 1..stop];
        if !path.starts_with("/api") {
            continue;
        }
        let bytes = call.as_bytes();
        for m in METHODS.iter().chain(["any"].iter()) {
            let pat = format!("{m}(");
            for (i, _) in call.match_indices(&pat) {
                let before = if i == 0 { b' ' } else { bytes[i - 1] };
                let word = before.is_ascii_alphanumeric() || before == b'_' || before == b':';
                if !word && *m != "any" {
                    out.push((path.to_string(), m.to_string()));
                }
            }
        }
    }
    out
}

/// Every `/api` route registered under src/service, with its methods.
fn registered() -> BTreeSet<(String, String)> {
    let mut files = vec![];
    rust_files(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("src/service"),
        &mut files,
    );
    files
        .iter()
        .flat_map(|f| routes_in(&std::fs::read_to_string(f).unwrap()))
        .collect()
}

/// Every `$ref` in `v` (JSON pointers into the document).
fn refs(v: &Value, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                match (k.as_str(), x) {
                    ("$ref", Value::String(s)) => out.push(s.clone()),
                    _ => refs(x, out),
                }
            }
        }
        Value::Array(a) => a.iter().for_each(|x| refs(x, out)),
        _ => {}
    }
}

/// The operation's documented answer for `status` (resolving a shared response).
fn documented_answer<'a>(doc: &'a Value, op: &'a Value, status: StatusCode) -> Option<&'a Value> {
    let r = op["responses"].get(status.as_str())?;
    match r["$ref"].as_str() {
        Some(p) => doc.pointer(p.trim_start_matches('#')),
        None => Some(r),
    }
}

#[test]
fn route_scanner_reads_chained_and_multiline_routes() {
    let src = r#"
        // .route("/api/commented", get(x))
        Router::new()
            .route("/api/a", post(m::post).get(m::list))
            .route(
                "/api/b/{id}",
                get(b::get),
            )
            .route("/api/{*rest}", any(api_not_found))
            .route("/static", get(page))
    "#;
    let r: BTreeSet<_> = routes_in(src).into_iter().collect();
    let want: BTreeSet<(String, String)> = [
        ("/api/a", "get"),
        ("/api/a", "post"),
        ("/api/b/{id}", "get"),
    ]
    .iter()
    .map(|(p, m)| (p.to_string(), m.to_string()))
    .collect();
    assert_eq!(r, want);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn document_matches_the_router() {
    let (_dir, _state, router) = service();
    let got = call(&router, "get", "/api/openapi.json", "").await;
    assert_eq!(got.status, StatusCode::OK, "{}", got.text());
    let doc = got.json();
    assert!(doc["openapi"].as_str().unwrap().starts_with("3.1"));

    // the spec schema is the generated one (in the 3.1 dialect), used by the job route and
    // (test optional) the sweep base
    let schemas = &doc["components"]["schemas"];
    assert_eq!(
        schemas["Spec"],
        fraglam::service::openapi::json_schema_2020(&fraglam::input::spec_json_schema())
    );
    assert_eq!(
        doc["paths"]["/api/jobs"]["post"]["requestBody"]["content"]["application/json"]["schema"]
            ["$ref"],
        "#/components/schemas/Spec"
    );
    assert_eq!(
        schemas["SweepRequest"]["properties"]["base"]["$ref"],
        "#/components/schemas/SweepBase"
    );
    assert_eq!(
        schemas["SweepBase"]["properties"],
        schemas["Spec"]["properties"]
    );
    let mut all = vec![];
    refs(&doc, &mut all);
    assert!(all.len() > 50, "{} refs", all.len());
    for r in &all {
        assert!(
            r.starts_with("#/") && doc.pointer(&r[1..]).is_some(),
            "dangling $ref {r}"
        );
    }

    let docs = documented(&doc);
    // (a) every documented operation is answered by its handler with a documented status
    for (path, method) in &docs {
        let op = &doc["paths"][path][method];
        let uri = path.replace("{id}", UNKNOWN_ID);
        // not an object: every body route refuses it (422) before storing anything
        let body = if method == "post" { "[]" } else { "" };
        let a = call(&router, method, &uri, body).await;
        let text: String = a.text().chars().take(300).collect();
        let what = format!("{} {path}: {} {text}", method.to_uppercase(), a.status);
        assert_ne!(
            a.status,
            StatusCode::METHOD_NOT_ALLOWED,
            "not routed: {what}"
        );
        assert!(
            !is_fallback(&a),
            "answered by the /api fallback, not routed: {what}"
        );
        let answer = documented_answer(&doc, op, a.status)
            .unwrap_or_else(|| panic!("status not documented: {what}"));
        let ctype = a.content_type.split(';').next().unwrap_or("").trim();
        assert!(
            answer["content"].get(ctype).is_some(),
            "content type {ctype} not documented: {what}"
        );
        if a.status.is_client_error() {
            let e = &a.json()["error"];
            assert!(
                e["code"].is_string() && e["message"].is_string(),
                "error shape: {what}"
            );
        }
        if a.status == StatusCode::NOT_FOUND {
            let e = &a.json()["error"];
            assert_eq!(e["code"], "not_found", "{what}");
            assert!(
                e["message"].as_str().unwrap_or("").contains(UNKNOWN_ID),
                "a 404 that does not name the unknown id: {what}"
            );
        }
        if a.status.is_success() {
            assert!(!path.contains("{id}"), "an unknown id answered 2xx: {what}");
        }
    }

    // (b) the source's routes are exactly the documented ones
    let source = registered();
    assert!(
        source.len() >= 30,
        "the route scanner found only {source:?}"
    );
    let missing: Vec<_> = source.difference(&docs).collect();
    let extra: Vec<_> = docs.difference(&source).collect();
    assert!(missing.is_empty(), "routed but not documented: {missing:?}");
    assert!(
        extra.is_empty(),
        "documented but not routed in the source: {extra:?}"
    );

    // no method the document leaves out is answered on a documented path
    let paths: BTreeSet<&String> = docs.iter().map(|(p, _)| p).collect();
    for path in paths {
        let uri = path.replace("{id}", UNKNOWN_ID);
        for m in METHODS {
            if docs.contains(&(path.clone(), m.to_string())) {
                continue;
            }
            let a = call(&router, m, &uri, "").await;
            assert_eq!(
                a.status,
                StatusCode::METHOD_NOT_ALLOWED,
                "{} {path} is answered but not documented: {}",
                m.to_uppercase(),
                a.text()
            );
            assert_eq!(a.json()["error"]["code"], "method_not_allowed");
        }
    }

    // the fallback is told apart: an undocumented /api path gets its 404
    let a = call(&router, "get", "/api/no-such-route", "").await;
    assert_eq!(a.status, StatusCode::NOT_FOUND);
    assert!(is_fallback(&a), "{}", a.text());
}

/// The shared error answers carry the documented shape and codes on the routes.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn documented_error_answers() {
    let (_dir, _state, router) = service();
    let doc = call(&router, "get", "/api/openapi.json", "").await.json();
    let post_jobs = &doc["paths"]["/api/jobs"]["post"];
    for (status, body, code) in [
        (StatusCode::BAD_REQUEST, "{", "malformed_json"),
        (
            StatusCode::UNPROCESSABLE_ENTITY,
            r#"{"test": "mtct", "n50": -1}"#,
            "invalid_spec",
        ),
        (
            StatusCode::UNPROCESSABLE_ENTITY,
            r#"{"test": "mtct", "resolution": "coarse", "displacement_mm": 50, "speed_mm_s": 0.0001}"#,
            "over_limit",
        ),
    ] {
        let a = call(&router, "post", "/api/jobs", body).await;
        assert_eq!(a.status, status, "{body}: {}", a.text());
        assert_eq!(a.json()["error"]["code"], code, "{}", a.text());
        assert!(documented_answer(&doc, post_jobs, status).is_some());
    }
    let a = call(&router, "post", "/api/jobs/1/cancel", "").await;
    assert_eq!(a.status, StatusCode::NOT_FOUND, "{}", a.text());
    // 415: a body that is not JSON
    let req = Request::builder()
        .method("POST")
        .uri("/api/sweeps")
        .header("content-type", "text/plain")
        .header("content-length", "6")
        .body(Body::from("n50=10"))
        .unwrap();
    let resp = router.clone().oneshot(req).await.unwrap();
    assert_eq!(resp.status(), StatusCode::UNSUPPORTED_MEDIA_TYPE);
    assert!(doc["paths"]["/api/sweeps"]["post"]["responses"]["415"].is_object());
    // 421: a foreign Host
    let req = Request::builder()
        .uri("/api/jobs")
        .header("host", "evil.example")
        .body(Body::empty())
        .unwrap();
    let resp = router.clone().oneshot(req).await.unwrap();
    assert_eq!(resp.status(), StatusCode::MISDIRECTED_REQUEST);
    assert!(doc["paths"]["/api/jobs"]["get"]["responses"]["421"].is_object());
}

/// Every operation has a schema for each answer it documents with a body, every POST that
/// reads a body has a request schema for each content type it takes (the bodyless ones are the
/// cancel and resubmit actions, which must then document no body), and the result routes that
/// negotiate CSV document it (issue 15).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_operation_has_request_and_response_schemas() {
    let (_dir, _state, router) = service();
    let doc = call(&router, "get", "/api/openapi.json", "").await.json();
    let resolve = |v: &Value| -> Value {
        match v["$ref"].as_str() {
            Some(r) => doc.pointer(&r[1..]).cloned().unwrap_or(Value::Null),
            None => v.clone(),
        }
    };
    let mut checked = 0;
    for (path, method) in documented(&doc) {
        let op = &doc["paths"][&path][&method];
        let what = format!("{} {path}", method.to_uppercase());
        let responses = op["responses"].as_object().unwrap();
        assert!(
            responses.keys().any(|k| k.starts_with('2')),
            "{what}: no success answer"
        );
        for (code, r) in responses {
            let r = resolve(r);
            let content = r["content"].as_object();
            if code.starts_with('2') {
                assert!(
                    content.is_some_and(|c| !c.is_empty()),
                    "{what} {code}: no content"
                );
            }
            for (ctype, c) in content.into_iter().flatten() {
                assert!(c["schema"].is_object(), "{what} {code} {ctype}: no schema");
            }
        }
        if method == "post" {
            let bodyless = path.ends_with("/cancel") || path.ends_with("/resubmit");
            let body = &op["requestBody"];
            if bodyless {
                assert!(
                    body.is_null(),
                    "{what}: an action without a body documents one"
                );
            } else {
                let content = resolve(body)["content"].as_object().cloned();
                let content = content.unwrap_or_else(|| panic!("{what}: no request schema"));
                assert!(!content.is_empty(), "{what}: empty request content");
                for (ctype, c) in &content {
                    assert!(c["schema"].is_object(), "{what} {ctype}: no request schema");
                }
            }
        }
        checked += 1;
    }
    assert!(checked >= 30, "only {checked} operations");
    for (path, table) in fraglam::service::openapi::NEGOTIATED {
        let op = &doc["paths"][path]["get"];
        assert!(
            op["responses"]["200"]["content"]["text/csv"]["schema"].is_object(),
            "{path}: CSV answer not documented"
        );
        assert!(
            op["parameters"]
                .as_array()
                .unwrap()
                .iter()
                .any(|p| p["name"] == "format"),
            "{path}: no format parameter"
        );
        assert!(doc["paths"][table]["get"].is_object(), "{table} missing");
        // the live route: CSV asked for an unknown id is the documented 404 in the error shape
        let uri = format!("{}?format=csv", path.replace("{id}", UNKNOWN_ID));
        let a = call(&router, "get", &uri, "").await;
        assert_eq!(a.status, StatusCode::NOT_FOUND, "{uri}: {}", a.text());
        assert!(
            a.json()["error"]["code"] == "not_found",
            "{uri}: {}",
            a.text()
        );
        let a = call(
            &router,
            "get",
            &format!("{}?format=xml", path.replace("{id}", "1")),
            "",
        )
        .await;
        assert_eq!(a.status, StatusCode::BAD_REQUEST, "{path}: {}", a.text());
        assert!(
            documented_answer(&doc, op, a.status).is_some(),
            "{path}: 400 not documented"
        );
    }
}

// ---- derived schemas and validation of live answers ----

/// The `$ref` target name of `#/components/schemas/<name>`.
fn ref_name(v: &Value) -> Option<&str> {
    v["$ref"].as_str()?.strip_prefix("#/components/schemas/")
}

/// Every JSON request body and answer schema of an operation is a named schema that is derived
/// from a type or on the short hand-written list; the components are exactly those two sets.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn every_json_schema_is_derived_or_on_the_hand_list() {
    let (_dir, _state, router) = service();
    let doc = call(&router, "get", "/api/openapi.json", "").await.json();
    let derived = fraglam::service::openapi::derived_schemas().expect("no two types share a name");
    let hand: BTreeSet<&str> = fraglam::service::openapi::HAND_SCHEMAS
        .iter()
        .map(|(n, _)| *n)
        .collect();
    for n in derived.keys() {
        assert!(
            !hand.contains(n.as_str()),
            "{n} is both derived and hand-written"
        );
    }
    let components: BTreeSet<&str> = doc["components"]["schemas"]
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    let expected: BTreeSet<&str> = derived
        .keys()
        .map(String::as_str)
        .chain(hand.clone())
        .collect();
    assert_eq!(components, expected);
    // the derived ones are the types' own, unchanged
    for (n, s) in &derived {
        assert_eq!(&doc["components"]["schemas"][n], s, "{n}");
    }
    for must in [
        "Job",
        "RunResult",
        "Sweep",
        "Study",
        "Error",
        "Diagnosis",
        "Comparison",
    ] {
        assert!(derived.contains_key(must), "{must} is not derived");
    }
    let mut seen = 0;
    for (path, method) in documented(&doc) {
        let op = &doc["paths"][&path][&method];
        let mut json_schemas = vec![];
        if let Some(s) = op["requestBody"]["content"].get("application/json") {
            json_schemas.push(("request".to_string(), s["schema"].clone()));
        }
        for (code, r) in op["responses"].as_object().unwrap() {
            let r = match ref_name(r).or_else(|| {
                r["$ref"]
                    .as_str()
                    .and_then(|x| x.strip_prefix("#/components/responses/"))
            }) {
                Some(name) if r["$ref"].as_str().unwrap().contains("/responses/") => {
                    doc["components"]["responses"][name].clone()
                }
                _ => r.clone(),
            };
            if let Some(s) = r["content"].get("application/json") {
                json_schemas.push((code.clone(), s["schema"].clone()));
            }
        }
        for (what, s) in json_schemas {
            let name = ref_name(&s).unwrap_or_else(|| {
                panic!(
                    "{} {path} {what}: an inline schema {s}",
                    method.to_uppercase()
                )
            });
            assert!(
                derived.contains_key(name) || hand.contains(name),
                "{} {path} {what}: {name} is neither derived nor on the hand list",
                method.to_uppercase()
            );
            seen += 1;
        }
    }
    assert!(seen > 100, "only {seen} JSON schemas");
}

/// Validate `instance` against `#/components/schemas/<name>` of `doc`.
fn validate(doc: &Value, name: &str, instance: &Value) {
    let schema = serde_json::json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$ref": format!("#/components/schemas/{name}"),
        "components": doc["components"],
    });
    let v = jsonschema::draft202012::new(&schema)
        .unwrap_or_else(|e| panic!("schema {name} does not compile: {e}"));
    let errors: Vec<String> = v
        .iter_errors(instance)
        .take(8)
        .map(|e| format!("{e} (at {})", e.instance_path()))
        .collect();
    let text: String = instance.to_string().chars().take(400).collect();
    assert!(
        errors.is_empty(),
        "{name}: {} errors:\n{}\ninstance: {text}",
        errors.len(),
        errors.join("\n")
    );
}

/// A schema that refuses `instance` (the validator can fail).
fn refuses(doc: &Value, name: &str, instance: &Value) -> bool {
    let schema = serde_json::json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$ref": format!("#/components/schemas/{name}"),
        "components": doc["components"],
    });
    !jsonschema::draft202012::new(&schema)
        .unwrap()
        .is_valid(instance)
}

/// Poll `uri` until `done` holds (60 s at most).
async fn wait_for(app: &Router, uri: &str, done: impl Fn(&Value) -> bool) -> Value {
    let t = std::time::Instant::now();
    loop {
        let a = call(app, "get", uri, "").await;
        assert_eq!(a.status, StatusCode::OK, "{uri}: {}", a.text());
        let v = a.json();
        if done(&v) {
            return v;
        }
        assert!(t.elapsed().as_secs() < 60, "{uri} not finished: {v}");
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    }
}

fn finished(v: &Value) -> bool {
    ["done", "failed", "cancelled"].contains(&v["status"].as_str().unwrap_or(""))
}

/// The answers of a running server (workers on) validate against their documented schemas.
/// Coarse MTCT runs to 2-3 mm, one seed: a few seconds in all.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn live_answers_validate_against_their_schemas() {
    let (_dir, state, router) = service();
    let workers = fraglam::service::worker::start(&state, 2);
    let doc = call(&router, "get", "/api/openapi.json", "").await.json();
    validate(&doc, "OpenApiDocument", &doc);
    // a simulation
    let a = call(
        &router,
        "post",
        "/api/jobs",
        r#"{"test": "mtct", "resolution": "coarse", "displacement_mm": 3}"#,
    )
    .await;
    assert_eq!(a.status, StatusCode::ACCEPTED, "{}", a.text());
    validate(&doc, "JobSubmitted", &a.json());
    let id = a.json()["id"].as_i64().unwrap();
    let job = wait_for(&router, &format!("/api/jobs/{id}"), finished).await;
    assert_eq!(job["status"], "done", "{}", job["error"]);
    validate(&doc, "Job", &job);
    validate(&doc, "RunResult", &job["result"]);
    // the schema can fail: a result without its curve, a job with a status it cannot have
    let mut broken = job.clone();
    broken["result"]["curve"] = Value::Null;
    assert!(refuses(&doc, "Job", &broken));
    let mut broken = job.clone();
    broken["status"] = "finished".into();
    assert!(refuses(&doc, "Job", &broken));
    // a sweep of two cases
    let a = call(
        &router,
        "post",
        "/api/sweeps",
        r#"{"name": "s", "base": {"resolution": "coarse", "displacement_mm": 2}, "n50": [10, 45]}"#,
    )
    .await;
    assert_eq!(a.status, StatusCode::ACCEPTED, "{}", a.text());
    validate(&doc, "SweepSubmitted", &a.json());
    let sid = a.json()["id"].as_i64().unwrap();
    let sweep = wait_for(&router, &format!("/api/sweeps/{sid}"), |v| {
        v["counts"]["done"].as_i64().unwrap_or(0) + v["counts"]["failed"].as_i64().unwrap_or(0) == 2
    })
    .await;
    assert_eq!(sweep["counts"]["done"], 2, "{sweep}");
    validate(&doc, "Sweep", &sweep);
    let mut broken = sweep.clone();
    broken["cases"][0]["metrics"]["initial_modulus_mpa"] = "high".into();
    assert!(refuses(&doc, "Sweep", &broken));
    for (uri, name) in [
        (format!("/api/sweeps/{sid}/curves"), "Curves"),
        ("/api/sweeps".to_string(), "SweepList"),
        ("/api/jobs".to_string(), "JobList"),
        (format!("/api/jobs?sweep_id={sid}"), "JobList"),
        ("/api/effects".to_string(), "Effects"),
    ] {
        let a = call(&router, "get", &uri, "").await;
        assert_eq!(a.status, StatusCode::OK, "{uri}: {}", a.text());
        validate(&doc, name, &a.json());
    }
    // a study: a measurement, a model, its comparison (one seed)
    let a = call(&router, "post", "/api/measurements", r#"{"name": "m", "conditions": {"test": "mtct", "n50": 20, "displacement_mm": 2, "resolution": "coarse"},
        "columns": {"displacement_mm": [0.5, 1.0, 1.5, 2.0], "force_n": [10, 20, 30, 40]}, "uncertainty": 1.0}"#).await;
    assert_eq!(a.status, StatusCode::CREATED, "{}", a.text());
    validate(&doc, "MeasurementSummary", &a.json());
    let mid = a.json()["id"].as_i64().unwrap();
    let a = call(
        &router,
        "post",
        "/api/models",
        r#"{"name": "base", "effects": []}"#,
    )
    .await;
    assert_eq!(a.status, StatusCode::CREATED, "{}", a.text());
    validate(&doc, "Model", &a.json());
    let model = a.json()["id"].as_i64().unwrap();
    let body =
        format!(r#"{{"name": "st", "measurements": [{mid}], "models": [{model}], "seeds": 1}}"#);
    let a = call(&router, "post", "/api/studies", &body).await;
    assert_eq!(a.status, StatusCode::CREATED, "{}", a.text());
    validate(&doc, "StudyCreated", &a.json());
    let study = a.json()["id"].as_i64().unwrap();
    let cmp = a.json()["comparisons"][0].as_i64().unwrap();
    let c = wait_for(&router, &format!("/api/comparisons/{cmp}"), finished).await;
    assert_eq!(c["status"], "done", "{}", c["error"]);
    validate(&doc, "AnalysisJob", &c);
    validate(&doc, "Comparison", &c["result"]);
    let s = wait_for(&router, &format!("/api/studies/{study}"), |_| true).await;
    assert!(s["versions"][0]["error"].is_number(), "{s}");
    assert_eq!(
        s["measurements"][0]["versions"].as_array().unwrap().len(),
        1
    );
    validate(&doc, "Study", &s);
    for (uri, name) in [
        (format!("/api/measurements/{mid}"), "MeasurementRecord"),
        (format!("/api/models/{model}"), "Model"),
        ("/api/measurements".to_string(), "MeasurementList"),
        ("/api/models".to_string(), "ModelList"),
        ("/api/studies".to_string(), "StudyList"),
    ] {
        let a = call(&router, "get", &uri, "").await;
        assert_eq!(a.status, StatusCode::OK, "{uri}: {}", a.text());
        validate(&doc, name, &a.json());
    }
    // error bodies: 400, 404, 405, 409, 422 (with and without a field)
    for (method, uri, body, status) in [
        ("post", "/api/jobs", "{", StatusCode::BAD_REQUEST),
        ("get", "/api/jobs/987654", "", StatusCode::NOT_FOUND),
        ("get", "/api/no-such-route", "", StatusCode::NOT_FOUND),
        ("delete", "/api/jobs/1", "", StatusCode::METHOD_NOT_ALLOWED),
        (
            "post",
            &format!("/api/jobs/{id}/cancel"),
            "",
            StatusCode::CONFLICT,
        ),
        (
            "post",
            "/api/jobs",
            r#"{"test": "mtct", "n50": -1}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
        ),
        ("post", "/api/jobs", "[]", StatusCode::UNPROCESSABLE_ENTITY),
    ] {
        let a = call(&router, method, uri, body).await;
        assert_eq!(a.status, status, "{method} {uri}: {}", a.text());
        validate(&doc, "Error", &a.json());
    }
    assert!(refuses(
        &doc,
        "Error",
        &serde_json::json!({"error": {"message": "no code"}})
    ));
    state.begin_shutdown();
    workers.join();
}

/// The spec schema accepts the specs the parser accepts and refuses those it refuses, for a few
/// of each kind (it cannot say which fields apply to which test: the parser checks that).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn spec_schema_accepts_valid_and_refuses_invalid_specs() {
    let (_dir, _state, router) = service();
    let doc = call(&router, "get", "/api/openapi.json", "").await.json();
    let valid = [
        r#"{"test": "mtct"}"#,
        r#"{"test": "mtct", "n50": 45, "cracks": "offset", "adhesion": "shared_nodes", "resolution": "coarse", "displacement_mm": 5}"#,
        r#"{"test": "tct", "speed_mm_s": 100, "temperature_c": 40, "seed": 3}"#,
        r#"{"test": "ut", "resolution": "coarse"}"#,
        r#"{"test": "mtct", "n50": null}"#,
        r#"{"test": "mtct", "effects": [{"name": "edge_debond", "length_mm": 2}]}"#,
    ];
    for s in valid {
        let v: Value = serde_json::from_str(s).unwrap();
        assert!(fraglam::input::parse_spec(&v).is_ok(), "parser refuses {s}");
        validate(&doc, "Spec", &v);
        let mut base = v.clone();
        base.as_object_mut().unwrap().remove("test");
        validate(&doc, "SweepBase", &base);
    }
    let invalid = [
        r#"{}"#,
        r#"{"test": "bend"}"#,
        r#"{"test": "mtct", "n50": -1}"#,
        r#"{"test": "mtct", "n50": 0}"#,
        r#"{"test": "mtct", "n5O": 10}"#,
        r#"{"test": "mtct", "displacement_mm": "5"}"#,
        r#"{"test": "mtct", "cracks": "diagonal"}"#,
        r#"{"test": "mtct", "effects": [{"name": "no_such_effect"}]}"#,
        r#"[]"#,
    ];
    for s in invalid {
        let v: Value = serde_json::from_str(s).unwrap();
        assert!(
            fraglam::input::parse_spec(&v).is_err(),
            "parser accepts {s}"
        );
        assert!(refuses(&doc, "Spec", &v), "the spec schema accepts {s}");
    }
}
