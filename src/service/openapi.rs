//! `GET /api/openapi.json`: the OpenAPI 3.0 description of every route of `service::app`.
//!
//! The spec's schema (`components/schemas/Spec`, the body of `POST /api/jobs` and, without the
//! required `test`, a sweep's `base`) is generated from the field table (`input::fields`,
//! [`crate::input::spec_json_schema`]), so a field's unit, default, bounds and description are
//! written once. The routes, their request bodies (the typed request structs of
//! `service::validation` and the sweep request of `service::sweep::table`) and their answers
//! are written here. The error answers every route shares (the guard's 401/403/421, 405, 500;
//! 400/413/415/422 where a body is read; 507 where something is stored) are added to every
//! operation by [`add_shared_errors`], all with the one shape `{"error": {"code", "message",
//! "field"?}}`. `tests/openapi.rs` checks the document against the running router: every
//! documented path and method is routed and answers a documented status, every route
//! registered in the source is documented, and no undocumented method is answered.

use serde_json::{json, Map, Value};
use std::borrow::Cow;
use utoipa::openapi::schema::{AnyOfBuilder, ObjectBuilder, Ref, Schema, Type};
use utoipa::openapi::RefOr;
use utoipa::{PartialSchema, ToSchema};

/// `{"$ref": "#/components/schemas/<name>"}`.
fn schema(name: &str) -> Value {
    json!({"$ref": format!("#/components/schemas/{name}")})
}

/// A JSON answer with a named schema.
fn ok(description: &str, name: &str) -> Value {
    json!({"description": description, "content": {"application/json": {"schema": schema(name)}}})
}

/// A shared error answer (`components/responses`).
fn err(name: &str) -> Value {
    json!({"$ref": format!("#/components/responses/{name}")})
}

/// An error answer specific to one operation (its description says when).
fn err_because(description: &str) -> Value {
    json!({"description": description, "content": {"application/json": {"schema": schema("Error")}}})
}

fn id_param(what: &str) -> Value {
    json!({"name": "id", "in": "path", "required": true, "description": format!("{what} id"),
        "schema": {"type": "integer", "format": "int64"}})
}

fn query(name: &str, description: &str, s: Value) -> Value {
    json!({"name": name, "in": "query", "required": false, "description": description, "schema": s})
}

fn page_params(default: i64) -> Vec<Value> {
    vec![
        query(
            "limit",
            &format!("Page size, 1..1000 (default {default})"),
            json!({"type": "integer", "minimum": 1, "maximum": 1000, "default": default}),
        ),
        query(
            "offset",
            "Entries to skip (default 0)",
            json!({"type": "integer", "minimum": 0, "default": 0}),
        ),
    ]
}

fn body(name: &str) -> Value {
    json!({"required": true, "content": {"application/json": {"schema": schema(name)}}})
}

fn status_enum() -> Value {
    json!({"type": "string", "enum": ["queued", "running", "done", "failed", "cancelled"]})
}

/// The document.
pub fn document() -> Value {
    let mut paths = Map::new();
    for group in [
        job_paths(),
        sweep_paths(),
        export_paths(),
        validation_paths(),
        registry_paths(),
    ] {
        if let Value::Object(g) = group {
            paths.extend(g);
        }
    }
    let mut paths = Value::Object(paths);
    add_csv_negotiation(&mut paths);
    add_shared_errors(&mut paths);
    json!({
        "openapi": "3.1.0",
        "info": {"title": "fraglam", "version": crate::engine::ENGINE_VERSION,
            "description": "Local job service of fraglam, a 2D bonded-particle DEM of fractured laminated glass (Wang et al. 2022). Every error, the server's own 404/405/408/413 included, is {\"error\": {\"code\", \"message\", \"field\"?}} (schema Error). Any method not listed for a path is answered 405 with that shape and an Allow header; a path not listed under /api is answered 404 with code not_found by the /api fallback, whose message names the path and points here."},
        "paths": paths,
        "components": {"schemas": schemas(), "responses": shared_responses()}
    })
}

/// The result routes that also answer CSV (src/service/negotiate.rs), with the table they give.
pub const NEGOTIATED: [(&str, &str); 4] = [
    ("/api/jobs/{id}", "/api/jobs/{id}/export/curve"),
    ("/api/sweeps/{id}", "/api/sweeps/{id}/export/metrics"),
    ("/api/sweeps/{id}/curves", "/api/sweeps/{id}/export/curves"),
    ("/api/studies/{id}", "/api/studies/{id}/export/errors"),
];

/// `?format=csv` and `Accept: text/csv` on the result routes: the `format` parameter, the CSV
/// answer and the 400 of a bad format.
fn add_csv_negotiation(paths: &mut Value) {
    for (path, table) in NEGOTIATED {
        let Some(op) = paths.get_mut(path).and_then(|p| p.get_mut("get")) else {
            continue;
        };
        let note = format!(
            " With `?format=csv`, or `Accept: text/csv` preferred to application/json, the answer is the CSV table of `GET {table}` instead (`?format=json` or no preference: this JSON)."
        );
        let d = op["description"].as_str().unwrap_or("").to_string();
        op["description"] = json!(format!("{d}{note}").trim_start());
        let params = op["parameters"].as_array().cloned().unwrap_or_default();
        let mut params = params;
        params.push(query(
            "format",
            "json (default) or csv",
            json!({"type": "string", "enum": ["csv", "json"]}),
        ));
        op["parameters"] = Value::Array(params);
        op["responses"]["200"]["content"]["text/csv"] = json!({"schema": {"type": "string",
            "description": format!("RFC 4180, one header row: the table of GET {table}")}});
        op["responses"]["400"] = err_because("`bad_query`: `format` is neither csv nor json");
    }
}

/// Operations (method keys) of a path item.
const METHODS: [&str; 5] = ["get", "post", "put", "delete", "patch"];

/// Add the error answers every operation can give (unless the operation documents its own):
/// the guard's 401/403/421, 405 and 500 everywhere; 400 where query parameters or a body are
/// read; 413, 415 and 422 where a body is read; 507 on every POST (it stores something).
pub fn add_shared_errors(paths: &mut Value) {
    let Some(paths) = paths.as_object_mut() else {
        return;
    };
    for item in paths.values_mut() {
        for m in METHODS {
            let Some(op) = item.get_mut(m) else { continue };
            let has_body = op.get("requestBody").is_some();
            let has_query = op["parameters"]
                .as_array()
                .is_some_and(|p| p.iter().any(|p| p["in"] == "query"));
            let mut shared = vec![
                ("401", "Unauthorized"),
                ("403", "Forbidden"),
                ("405", "MethodNotAllowed"),
                ("408", "RequestTimeout"),
                ("421", "MisdirectedRequest"),
                ("500", "Internal"),
            ];
            if has_body || has_query {
                shared.push(("400", "BadRequest"));
            }
            if has_body {
                shared.extend([
                    ("413", "PayloadTooLarge"),
                    ("415", "UnsupportedMediaType"),
                    ("422", "Unprocessable"),
                ]);
            }
            if m == "post" {
                shared.push(("507", "StorageFull"));
            }
            if let Some(r) = op["responses"].as_object_mut() {
                for (code, name) in shared {
                    r.entry(code).or_insert_with(|| err(name));
                }
            }
        }
    }
}

/// The shared error answers, all of schema `Error`.
fn shared_responses() -> Value {
    let e = |description: &str| err_because(description);
    let mut unprocessable = e("Valid JSON that is not a valid request: `invalid_spec` (`field` is the JSON path of the offending field, e.g. `n50`, `grid.n50[2]`, `rows[3].seed`, `base.resolution`, `models[1]`), `invalid_measurement` / `invalid_csv` (the message names line and column), or `over_limit`: the work asked for is over this server's admission limits (--max-job-core-s, --max-sims-per-study, --max-study-core-s, 5e7 steps); the message gives the estimate (core-seconds, particles, steps or simulations) and nothing was queued.");
    unprocessable["content"]["application/json"]["examples"] = json!({
        "invalid_spec": {"value": {"error": {"code": "invalid_spec", "message": "must be > 0, got -1", "field": "n50"}}},
        "over_limit": {"value": {"error": {"code": "over_limit", "message": "this run is estimated at 5400 core-s (about 120000 particles x 6.75e5 steps), more than this server's limit of 1800 core-s (--max-job-core-s); use the coarse resolution, a higher speed_mm_s, a shorter displacement_mm or a smaller specimen"}}}
    });
    json!({
        "BadRequest": e("`malformed_json` (the message names line and column), `bad_query` (`field` names the query parameter), `bad_body` or `bad_path`"),
        "Unauthorized": e("`unauthorized`: the server was started with --token and the request lacks `Authorization: Bearer <token>`"),
        "Forbidden": e("`forbidden_origin`: the request's Origin is not the server's own page"),
        "NotFound": e("`not_found`: no resource with this id (the message names the kind and the id)"),
        "MethodNotAllowed": e("`method_not_allowed`: this path does not take this method; the Allow header lists those it takes"),
        "RequestTimeout": e("`request_timeout`: the request took longer than --request-timeout-s"),
        "Conflict": e("`conflict`: the request conflicts with the resource's state"),
        "PayloadTooLarge": e("`payload_too_large`: the body is larger than 2 MiB"),
        "UnsupportedMediaType": e("`unsupported_media_type`: a body that is not `Content-Type: application/json` (measurements also take text/csv and .xlsx)"),
        "MisdirectedRequest": e("`misdirected_request`: the Host header does not name this server (start it with --allowed-host to add one)"),
        "Unprocessable": unprocessable,
        "Internal": e("`internal`: a failure on the server's side (logged)"),
        "StorageFull": e("`storage_full`: the server's disk is full; nothing was stored")
    })
}

/// `/api/jobs...`: one simulation each (and the listing of every job kind).
fn job_paths() -> Value {
    let mut list_params = vec![
        query("status", "Only jobs in this state", status_enum()),
        query(
            "kind",
            "Only jobs of this kind",
            json!({"type": "string", "enum": ["simulation", "comparison", "diagnosis"]}),
        ),
        query(
            "test",
            "Only simulations of this test",
            json!({"type": "string", "enum": ["ut", "tct", "mtct"]}),
        ),
        query(
            "sweep_id",
            "Only cases of this sweep",
            json!({"type": "integer"}),
        ),
    ];
    list_params.extend(page_params(50));
    list_params.push(query(
        "format",
        "json (default) or csv",
        json!({"type": "string", "enum": ["csv", "json"]}),
    ));
    let mut list_answer = ok("A page of jobs", "JobList");
    list_answer["content"]["text/csv"] = json!({"schema": {"type": "string",
        "description": format!("RFC 4180, one header row ({}), one row per job of the page; spec is the submitted JSON text", crate::service::jobs::LIST_CSV_COLUMNS.join(","))}});
    json!({
        "/api/jobs": {
            "post": {
                "summary": "Submit one simulation",
                "description": "Validates the spec (schema Spec, generated from the field table) and queues it, after admission control. An identical spec (same canonical plan, same engine version) reuses the stored result: the job is done at once with cached = true.",
                "requestBody": body("Spec"),
                "responses": {"202": ok("Queued (or answered from the cache)", "JobSubmitted")}
            },
            "get": {
                "summary": "List jobs, newest first (without results)",
                "description": "With `?format=csv`, or `Accept: text/csv` preferred to application/json, the page is a CSV table, one row per job (`?format=json` or no preference: JSON).",
                "parameters": list_params,
                "responses": {"200": list_answer}
            }
        },
        "/api/jobs/{id}": {"get": {
            "summary": "One job: status, progress, spec, result when done",
            "parameters": [id_param("Job")],
            "responses": {"200": ok("The job", "Job"), "404": err("NotFound")}
        }},
        "/api/jobs/{id}/cancel": {"post": {
            "summary": "Cancel a queued or running job",
            "parameters": [id_param("Job")],
            "responses": {"200": ok("Cancelled", "JobCancelled"),
                "404": err("NotFound"), "409": err_because("`conflict`: the job already finished")}
        }},
        "/api/jobs/{id}/events": {"get": {
            "summary": "Progress as server-sent events",
            "description": "Events named `progress` with data {status, progress, displacement_mm, force_n} while the job changes, then one final event named `done`, `failed` (data also has `error`) or `cancelled`; the stream then ends.",
            "parameters": [id_param("Job")],
            "responses": {"200": {"description": "An event stream", "content": {"text/event-stream": {"schema": {"type": "string"}}}},
                "404": err("NotFound")}
        }}
    })
}

/// `/api/sweeps...`: parameter tables of simulations.
fn sweep_paths() -> Value {
    json!({
        "/api/sweeps": {
            "post": {
                "summary": "Submit a sweep: a base spec plus a grid or a table of cases",
                "description": "Cases are every combination of `grid` (or of the paper's shorthand axes n50 x cracks x adhesion, n50 outermost), or one per row of `rows` / `table`, each times `seeds` packing seeds, applied to `base` (base.test defaults to mtct). Every case is validated and the whole sweep admitted before anything is stored; errors name the entry (`grid.n50[2]`, `rows[3].seed`, `base.resolution`).",
                "requestBody": body("SweepRequest"),
                "responses": {"202": ok("Queued", "SweepSubmitted")}
            },
            "get": {
                "summary": "List sweeps, newest first",
                "parameters": page_params(100),
                "responses": {"200": ok("Sweeps", "SweepList")}
            }
        },
        "/api/sweeps/{id}": {"get": {
            "summary": "A sweep: counts, progress, cases with metrics, ensemble groups, initial modulus against N50 (Fig. 7)",
            "parameters": [id_param("Sweep")],
            "responses": {"200": ok("The sweep", "Sweep"), "404": err("NotFound")}
        }},
        "/api/sweeps/{id}/curves": {"get": {
            "summary": "Stress-strain curves of the finished cases (the paper's Fig. 6)",
            "parameters": [id_param("Sweep")],
            "responses": {"200": ok("Curves", "Curves"), "404": err("NotFound")}
        }},
        "/api/sweeps/{id}/cancel": {"post": {
            "summary": "Cancel every unfinished case of a sweep (a Slurm sweep's arrays with scancel)",
            "parameters": [id_param("Sweep")],
            "responses": {"200": ok("The jobs and arrays cancelled", "SweepCancelled"),
                "404": err("NotFound")}
        }},
        "/api/sweeps/{id}/resubmit": {"post": {
            "summary": "Run the failed and cancelled cases of a sweep again, with the sweep's executor",
            "description": "Only those cases; a case whose result is meanwhile in the cache is done at once. No body.",
            "parameters": [id_param("Sweep")],
            "responses": {"200": ok("The jobs queued again", "SweepResubmitted"),
                "404": err("NotFound"), "409": err_because("`conflict`: a Slurm array of this sweep is still running")}
        }}
    })
}

/// One download of a table: JSON `{columns, rows}` or CSV (`?format=csv` or `Accept: text/csv`).
fn table_download(summary: &str, what: &str) -> Value {
    json!({
        "summary": summary,
        "description": "`?format=csv|json` wins, then `Accept: text/csv` gives CSV, else JSON. Columns carry their units in their names (displacement_mm, force_n, strain, stress_mpa, initial_modulus_mpa, ...). Sent as an attachment (Content-Disposition).",
        "parameters": [id_param(what), query("format", "csv or json", json!({"type": "string", "enum": ["csv", "json"]}))],
        "responses": {
            "200": {"description": "The table", "content": {
                "application/json": {"schema": schema("Table")},
                "text/csv": {"schema": {"type": "string", "description": "RFC 4180, one header row"}}}},
            "404": err("NotFound")
        }
    })
}

/// `/api/{jobs,sweeps,studies}/{id}/export/...`: tables and a sweep's archive.
fn export_paths() -> Value {
    let mut job_curve = table_download("A finished simulation's curve, one row per point", "Job");
    let mut job_metrics = table_download("A finished simulation's metrics, one row", "Job");
    for op in [&mut job_curve, &mut job_metrics] {
        op["responses"]["409"] =
            err_because("`conflict`: the job is not finished, or is not a simulation");
    }
    json!({
        "/api/jobs/{id}/export/curve": {"get": job_curve},
        "/api/jobs/{id}/export/metrics": {"get": job_metrics},
        "/api/sweeps/{id}/export/curves": {"get": table_download("Every finished case's curve, long-form, with the varied fields as columns", "Sweep")},
        "/api/sweeps/{id}/export/metrics": {"get": table_download("One row per case: varied fields, status, metrics", "Sweep")},
        "/api/sweeps/{id}/export/archive": {"get": {
            "summary": "The sweep as one zip: README.txt, sweep.json, specs/job_N.json (rerun with `fraglam run`), results/job_N.json, metrics.csv, curves.csv, figures/*.svg",
            "parameters": [id_param("Sweep")],
            "responses": {"200": {"description": "The archive (attachment sweep-<id>.zip)",
                "content": {"application/zip": {"schema": {"type": "string", "format": "binary"}}}},
                "400": err("BadRequest"), "404": err("NotFound")}
        }},
        "/api/studies/{id}/export/errors": {"get": table_download("A study's error per model version and measurement", "Study")},
        "/api/studies/{id}/export/curves": {"get": table_download("A study's overlay: measured points and every version's model values, long-form", "Study")}
    })
}

/// `/api/effects` and this document.
fn registry_paths() -> Value {
    json!({
        "/api/effects": {"get": {
            "summary": "The registry of physical effects (name, description, parameters with units, defaults, bounds, literature)",
            "responses": {"200": ok("Effects", "Effects")}
        }},
        "/api/openapi.json": {"get": {
            "summary": "This document",
            "responses": {"200": ok("OpenAPI 3.1 document", "OpenApiDocument")}
        }}
    })
}

/// A listing of stored documents (measurements, models, studies).
fn doc_list(summary: &str, name: &str) -> Value {
    json!({
        "summary": summary,
        "parameters": page_params(100),
        "responses": {"200": ok("Newest first", name)}
    })
}

/// A read of one stored document or analysis job.
fn read_one(summary: &str, what: &str, name: &str) -> Value {
    json!({
        "summary": summary,
        "parameters": [id_param(what)],
        "responses": {"200": ok("Found", name), "404": err("NotFound")}
    })
}

/// The upload of a measurement: JSON, or a CSV / .xlsx body with the conditions in the query.
fn measurement_upload() -> Value {
    let table = json!({"type": "string", "description": "Header row with units: displacement_mm,force_n[,force_sd_n] | strain,stress_mpa[,stress_sd_mpa] | n50,initial_modulus_mpa[,initial_modulus_sd_mpa]; `;` with decimal commas, a units row and a preamble are read too"});
    json!({
        "summary": "Upload a measurement",
        "description": "A JSON body (MeasurementUpload), or the table itself (Content-Type text/csv, or an .xlsx workbook) with `name`, `uncertainty` and the conditions (test, n50, cracks, adhesion, speed_mm_s, temperature_c, ...) as query parameters. Errors name line and column (`invalid_csv`).",
        "parameters": [
            query("name", "Name of the measurement (table uploads)", json!({"type": "string", "maxLength": 200})),
            query("uncertainty", "Standard deviation of every point, in the y column's unit (table uploads)", json!({"type": "number"})),
            {"name": "conditions", "in": "query", "required": false, "style": "form", "explode": true,
                "description": "Every other query parameter is a condition of a table upload: test=mtct&n50=20&...",
                "schema": {"type": "object", "additionalProperties": true}}
        ],
        "requestBody": {"required": true, "content": {
            "application/json": {"schema": schema("MeasurementUpload")},
            "text/csv": {"schema": table},
            (crate::service::guard::XLSX): {"schema": {"type": "string", "format": "binary"}}}},
        "responses": {"201": ok("Stored", "MeasurementSummary")}
    })
}

/// The validation loop's routes (`service::validation`).
fn validation_paths() -> Value {
    json!({
        "/api/measurements": {"post": measurement_upload(), "get": doc_list("List measurements", "MeasurementList")},
        "/api/measurements/{id}": {"get": read_one("One measurement: conditions, points and uncertainty", "Measurement", "MeasurementRecord")},
        "/api/models": {
            "post": {
                "summary": "Create a model: a named set of enabled effects (a version of the physics)",
                "description": "Effects are checked against the registry (names, parameters, bounds); errors name `effects[k].<param>`; `parent` must be a model.",
                "requestBody": body("ModelRequest"),
                "responses": {"201": ok("Created", "Model")}
            },
            "get": doc_list("List models", "ModelList")
        },
        "/api/models/{id}": {"get": read_one("One model", "Model", "Model")},
        "/api/studies": {
            "post": {
                "summary": "Create a study; a comparison job is queued per model",
                "requestBody": body("StudyRequest"),
                "responses": {"201": ok("Created", "StudyCreated")}
            },
            "get": doc_list("List studies", "StudyList")
        },
        "/api/studies/{id}": {"get": read_one("A study: every model version with its error, the overlay of model and measured curves, residuals, and the diagnoses", "Study", "Study")},
        "/api/studies/{id}/versions": {"post": {
            "summary": "Add a model version to a study and queue its comparison",
            "description": "Exactly one of {model_id}, {name, effects, parent?} (a new model) or {from_diagnosis, effect?} (the diagnosis's model plus its top significant effect, or `effect`, at the fitted values).",
            "parameters": [id_param("Study")],
            "requestBody": body("VersionRequest"),
            "responses": {"202": ok("Queued", "VersionAdded"), "404": err("NotFound"),
                "409": err_because("`conflict`: the diagnosis is not done, or found no significant effect and none was named")}
        }},
        "/api/comparisons": {"post": {
            "summary": "Compare a model with measurements: a queued job of kind comparison",
            "requestBody": body("ComparisonRequest"),
            "responses": {"202": ok("Queued", "AnalysisQueued")}
        }},
        "/api/comparisons/{id}": {"get": read_one("A comparison job: status, progress and, when done, RMSE, normalised error, chi2, residuals and where it fails, per measurement and overall", "Comparison", "AnalysisJob")},
        "/api/diagnoses": {"post": {
            "summary": "Diagnose the missing effect: a queued job of kind diagnosis",
            "requestBody": body("DiagnosisRequest"),
            "responses": {"202": ok("Queued", "AnalysisQueued")}
        }},
        "/api/diagnoses/{id}": {"get": read_one("A diagnosis job: ranked candidates (effects and inputs apart) with fitted values and 95 % intervals, error left, share of the misfit explained, dAIC/dBIC, significance (p_value, p_null against the null calibrated on control pseudo-measurements, null_scale, null_samples) and against the best alternative (best_alternative, delta_bic_vs_best_alternative, significant_vs_best_alternative); null_seeds, null_baseline_chi2; a verdict", "Diagnosis", "AnalysisJob")}
    })
}

// ---- components ----

/// The schemas written here by hand, each because no Rust type carries the shape; every other
/// schema in `components/schemas` is derived from the type the handler serialises or the
/// request struct it reads (`utoipa::ToSchema`, [`derived_schemas`]). `tests/openapi.rs` checks
/// that every JSON request and answer of the document uses one or the other.
pub const HAND_SCHEMAS: [(&str, &str); 8] = [
    (
        "Spec",
        "generated from the spec field table (input::spec_json_schema)",
    ),
    ("SweepBase", "Spec without the required test"),
    (
        "Effect",
        "one effect entry of Spec, from the effect registry",
    ),
    (
        "SweepRequest",
        "read as JSON by sweep::table::expand (any spec field path as a key)",
    ),
    (
        "MeasurementUpload",
        "read as JSON by analysis::measurement::parse_upload_json",
    ),
    (
        "Table",
        "export::Table, written as {columns, rows} of scalars",
    ),
    (
        "Effects",
        "the engine's effect registry (src/engine/effects), not a service type",
    ),
    ("OpenApiDocument", "this document"),
];

/// `Option<T>` where T is a named schema: the field is the schema or null (serde writes None
/// as null; derived `Option` fields of a struct type get this shape from utoipa too).
fn ref_or_null(names: &[&str]) -> RefOr<Schema> {
    let mut any = AnyOfBuilder::new();
    for n in names {
        any = any.item(Ref::from_schema_name(*n));
    }
    any.item(ObjectBuilder::new().schema_type(Type::Null))
        .into()
}

/// `Job.result`: a simulation's RunResult, a comparison or a diagnosis, or null before done.
pub fn job_result_schema() -> RefOr<Schema> {
    ref_or_null(&["RunResult", "Comparison", "Diagnosis"])
}

/// `AnalysisJob.result`: the comparison or the diagnosis, or null before done.
pub fn analysis_result_schema() -> RefOr<Schema> {
    ref_or_null(&["Comparison", "Diagnosis"])
}

/// An effect entry of a request: the `Effect` schema of the field table.
impl PartialSchema for crate::input::EffectSpec {
    fn schema() -> RefOr<Schema> {
        Ref::from_schema_name("Effect").into()
    }
}
impl ToSchema for crate::input::EffectSpec {
    fn name() -> Cow<'static, str> {
        Cow::Borrowed("Effect")
    }
}

/// A request's name ([`crate::service::extract::Name`]).
impl PartialSchema for crate::service::extract::Name {
    fn schema() -> RefOr<Schema> {
        ObjectBuilder::new()
            .schema_type(Type::String)
            .min_length(Some(1))
            .max_length(Some(crate::service::extract::MAX_NAME_CHARS))
            .description(Some("Blanks around it are removed"))
            .into()
    }
}
impl ToSchema for crate::service::extract::Name {}

/// Add `T`'s schema and every schema it refers to.
fn collect<T: ToSchema>(out: &mut Vec<(String, RefOr<Schema>)>) {
    out.push((T::name().into_owned(), T::schema()));
    T::schemas(out);
}

/// Every derived schema by name: the answer types (`service::answers`), the results they carry
/// (`engine::RunResult`, the comparison and the diagnosis) and the request structs. Two types
/// with one name but different schemas would overwrite each other: the second is returned in
/// `Err` (checked by the test).
pub fn derived_schemas() -> Result<Map<String, Value>, String> {
    use crate::service::answers as a;
    use crate::service::validation::{analyses, models, studies};
    let mut all = vec![];
    collect::<a::ErrorBody>(&mut all);
    collect::<a::JobSubmitted>(&mut all);
    collect::<a::JobSummary>(&mut all);
    collect::<a::Job>(&mut all);
    collect::<a::JobList>(&mut all);
    collect::<a::JobCancelled>(&mut all);
    collect::<crate::engine::RunResult>(&mut all);
    collect::<a::SweepSubmitted>(&mut all);
    collect::<a::SweepResubmitted>(&mut all);
    collect::<a::SweepCancelled>(&mut all);
    collect::<a::SweepSummary>(&mut all);
    collect::<a::SweepList>(&mut all);
    collect::<a::Sweep>(&mut all);
    collect::<a::Curves>(&mut all);
    collect::<a::MeasurementList>(&mut all);
    collect::<a::ModelList>(&mut all);
    collect::<a::StudyList>(&mut all);
    collect::<a::MeasurementSummary>(&mut all);
    collect::<a::MeasurementView>(&mut all);
    collect::<a::Model>(&mut all);
    collect::<a::StudyCreated>(&mut all);
    collect::<a::VersionAdded>(&mut all);
    collect::<a::AnalysisQueued>(&mut all);
    collect::<a::AnalysisJob>(&mut all);
    collect::<a::Study>(&mut all);
    collect::<crate::analysis::compare::Comparison>(&mut all);
    collect::<crate::analysis::diagnose::Diagnosis>(&mut all);
    collect::<models::ModelRequest>(&mut all);
    collect::<studies::StudyRequest>(&mut all);
    collect::<studies::VersionRequest>(&mut all);
    collect::<analyses::ComparisonRequest>(&mut all);
    collect::<analyses::DiagnosisRequest>(&mut all);
    let mut out = Map::new();
    for (name, s) in all {
        if name == "Effect" {
            continue; // the field table's (HAND_SCHEMAS)
        }
        let v = serde_json::to_value(&s).map_err(|e| e.to_string())?;
        match out.get(&name) {
            Some(old) if *old != v => return Err(format!("two schemas named {name}")),
            _ => {
                out.insert(name, v);
            }
        }
    }
    Ok(out)
}

/// The spec schema of the field table (written in the OpenAPI 3.0 dialect) in the JSON Schema
/// 2020-12 dialect of OpenAPI 3.1 that the derived schemas use: `nullable: true` becomes a
/// `null` type, a boolean `exclusiveMinimum` the number it excludes. Nothing else changes.
pub fn json_schema_2020(v: &Value) -> Value {
    match v {
        Value::Object(o) => {
            let mut out: Map<String, Value> = o
                .iter()
                .map(|(k, x)| (k.clone(), json_schema_2020(x)))
                .collect();
            if out.remove("nullable") == Some(Value::Bool(true)) {
                match out.get("type").cloned() {
                    Some(Value::String(t)) => {
                        out.insert("type".into(), json!([t, "null"]));
                    }
                    Some(Value::Array(mut ts)) => {
                        ts.push(json!("null"));
                        out.insert("type".into(), Value::Array(ts));
                    }
                    _ => {
                        // a typeless schema (e.g. an enum): add null to its values
                        if let Some(Value::Array(e)) = out.get_mut("enum") {
                            e.push(Value::Null);
                        }
                    }
                }
            }
            if out.get("exclusiveMinimum") == Some(&Value::Bool(true)) {
                if let Some(m) = out.remove("minimum") {
                    out.insert("exclusiveMinimum".into(), m);
                }
            } else if out.get("exclusiveMinimum") == Some(&Value::Bool(false)) {
                out.remove("exclusiveMinimum");
            }
            Value::Object(out)
        }
        Value::Array(a) => Value::Array(a.iter().map(json_schema_2020).collect()),
        x => x.clone(),
    }
}

/// `components/schemas`: the derived ones and [`HAND_SCHEMAS`].
fn schemas() -> Value {
    let spec = json_schema_2020(&crate::input::spec_json_schema());
    // a sweep's base: the same fields, `test` optional (it defaults to mtct)
    let mut base = spec.clone();
    if let Some(o) = base.as_object_mut() {
        o.remove("required");
        o.insert("title".into(), json!("Sweep base spec"));
        o.insert("description".into(), json!("The spec every case starts from: the fields of Spec (same table, same bounds), all optional; test defaults to mtct. Fields that do not apply to the test are rejected."));
    }
    let effect = spec["properties"]["effects"]["items"].clone();
    // a name clash is a programming error the test reports; the document stays servable
    let mut out = derived_schemas().unwrap_or_default();
    out.insert("Spec".into(), spec);
    out.insert("SweepBase".into(), base);
    out.insert("Effect".into(), effect);
    out.insert("SweepRequest".into(), sweep_request_schema());
    out.insert("MeasurementUpload".into(), measurement_upload_schema());
    out.insert("Table".into(), json!({"type": "object", "required": ["columns", "rows"], "description": "An export table: column names with units, rows of scalars (null = empty)",
        "properties": {"columns": {"type": "array", "items": {"type": "string"}},
            "rows": {"type": "array", "items": {"type": "array", "items": {"type": ["string", "number", "integer", "boolean", "null"]}}}}}));
    out.insert("Effects".into(), json!({"type": "object", "required": ["effects"], "properties": {"effects": {"type": "array",
        "description": "One entry per effect: name, description, class, parameters (name, unit, default, bounds), literature",
        "items": {"type": "object", "required": ["name"], "properties": {"name": {"type": "string"}}}}}}));
    out.insert(
        "OpenApiDocument".into(),
        json!({"type": "object", "required": ["openapi", "paths"]}),
    );
    Value::Object(out)
}

/// The sweep request, read as JSON by `service::sweep::table::expand` and `parse_request`.
fn sweep_request_schema() -> Value {
    let values =
        json!({"type": "array", "minItems": 1, "items": {}, "description": "Values of one field"});
    let row = json!({"type": "object", "description": "One case: field path -> value", "additionalProperties": true});
    json!({"type": "object", "additionalProperties": false,
        "description": "A base spec plus a grid (every combination of the listed values of any spec field: `seed`, `speed_mm_s`, `temperature_c`, `pvb.kratio`, `effects.<name>.<param>`, ...) or a table (`rows` as JSON objects or `table` as CSV text, one case per row), optionally times `seeds` packing seeds; at most 1000 cases. Give a grid or a table, not both; `seeds` and a varied `seed`, not both.",
        "properties": {
            "name": {"type": "string", "maxLength": 200},
            "base": schema("SweepBase"),
            "grid": {"type": "object", "minProperties": 1, "description": "Field path -> values (fields in name order, the first outermost)", "additionalProperties": values},
            "rows": {"type": "array", "minItems": 1, "items": row},
            "table": {"type": "string", "description": "CSV: a header of field paths, one case per line; empty cells keep the base value; `#` lines are comments"},
            "seeds": {"type": "integer", "minimum": 1, "maximum": 100, "description": "Ensemble size: each case runs with packing seeds base.seed (default 1), +1, ..."},
            "executor": {"type": "string", "enum": ["local", "slurm"], "default": "local"},
            "slurm": {"type": "object", "additionalProperties": false, "description": "Only with executor slurm (docs/slurm.md)", "properties": {
                "partition": {"type": "string"}, "time": {"type": "string", "description": "Slurm time limit, e.g. 01:00:00"},
                "cpus_per_task": {"type": "integer", "minimum": 1, "maximum": 100000},
                "max_parallel": {"type": "integer", "minimum": 1, "maximum": 100000},
                "sbatch_args": {"type": "array", "items": {"type": "string", "pattern": "^-"}}}},
            "n50": {"type": "array", "minItems": 1, "items": {"type": "number"}, "description": "Shorthand for grid.n50"},
            "cracks": {"type": "array", "minItems": 1, "items": {"type": "string", "enum": ["aligned", "offset"]}, "description": "Shorthand for grid.cracks"},
            "adhesion": {"type": "array", "minItems": 1, "items": {"type": "string", "enum": ["calibrated", "shared_nodes"]}, "description": "Shorthand for grid.adhesion"}}})
}

/// The JSON upload of a measurement, read by `analysis::measurement::parse_upload_json`.
fn measurement_upload_schema() -> Value {
    json!({"type": "object", "required": ["name", "conditions"], "additionalProperties": false,
        "description": "Exactly one of csv or columns",
        "properties": {"name": {"type": "string", "minLength": 1, "maxLength": 200},
            "conditions": {"type": "object", "additionalProperties": true, "description": "The test's conditions: test, n50, cracks, adhesion, speed_mm_s, temperature_c, ... (spec field names)"},
            "csv": {"type": "string", "description": "CSV text, header row with units (see POST /api/measurements)"},
            "columns": {"type": "object", "additionalProperties": {"type": "array", "items": {"type": "number"}}, "description": "Column name with unit -> values"},
            "uncertainty": {"type": ["number", "null"], "description": "Standard deviation of every point, in the y column's unit"}}})
}
