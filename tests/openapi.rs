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
    assert!(doc["openapi"].as_str().unwrap().starts_with("3.0"));

    // the spec schema is the generated one, used by the job route and (test optional) the sweep base
    let schemas = &doc["components"]["schemas"];
    assert_eq!(schemas["Spec"], fraglam::input::spec_json_schema());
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
