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

/// `{"$ref": "#/components/schemas/<name>"}`.
fn schema(name: &str) -> Value {
    json!({"$ref": format!("#/components/schemas/{name}")})
}

/// A JSON answer with a named schema.
fn ok(description: &str, name: &str) -> Value {
    ok_inline(description, schema(name))
}

/// A JSON answer with an inline schema.
fn ok_inline(description: &str, s: Value) -> Value {
    json!({"description": description, "content": {"application/json": {"schema": s}}})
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

fn ints() -> Value {
    json!({"type": "array", "items": {"type": "integer", "format": "int64"}})
}

fn nums() -> Value {
    json!({"type": "array", "items": {"type": "number"}})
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
        "openapi": "3.0.3",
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
                "parameters": list_params,
                "responses": {"200": ok("A page of jobs", "JobList")}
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
            "responses": {"200": ok_inline("Cancelled", json!({"type": "object", "required": ["id", "status"],
                "properties": {"id": {"type": "integer"}, "status": {"type": "string", "enum": ["cancelled"]}}})),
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
            "responses": {"200": ok_inline("The jobs and arrays cancelled", json!({"type": "object", "properties": {
                "id": {"type": "integer"}, "cancelled": ints(),
                "slurm_arrays_cancelled": {"type": "array", "items": {"type": "object"}},
                "errors": {"type": "array", "items": {"type": "string"}, "description": "scancel failures"}}})),
                "404": err("NotFound")}
        }},
        "/api/sweeps/{id}/resubmit": {"post": {
            "summary": "Run the failed and cancelled cases of a sweep again, with the sweep's executor",
            "description": "Only those cases; a case whose result is meanwhile in the cache is done at once. No body.",
            "parameters": [id_param("Sweep")],
            "responses": {"200": ok_inline("The jobs queued again", json!({"type": "object", "properties": {
                "id": {"type": "integer"}, "resubmitted": ints(),
                "cached": {"type": "integer", "description": "Cases answered from the cache"},
                "executor": {"type": "string", "enum": ["local", "slurm"]}}})),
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
            "responses": {"200": ok_inline("Effects", json!({"type": "object", "required": ["effects"],
                "properties": {"effects": {"type": "array", "items": {"type": "object"}}}}))}
        }},
        "/api/openapi.json": {"get": {
            "summary": "This document",
            "responses": {"200": ok_inline("OpenAPI 3.0 document", json!({"type": "object"}))}
        }}
    })
}

/// A listing of stored documents (measurements, models, studies).
fn doc_list(summary: &str, key: &str) -> Value {
    json!({
        "summary": summary,
        "parameters": page_params(100),
        "responses": {"200": ok_inline("Newest first", json!({"type": "object", "required": [key],
            "properties": {key: {"type": "array", "items": schema("DocumentSummary")}}}))}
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
        "/api/measurements": {"post": measurement_upload(), "get": doc_list("List measurements", "measurements")},
        "/api/measurements/{id}": {"get": read_one("One measurement: conditions, points and uncertainty", "Measurement", "Measurement")},
        "/api/models": {
            "post": {
                "summary": "Create a model: a named set of enabled effects (a version of the physics)",
                "description": "Effects are checked against the registry (names, parameters, bounds); errors name `effects[k].<param>`; `parent` must be a model.",
                "requestBody": body("ModelRequest"),
                "responses": {"201": ok("Created", "Model")}
            },
            "get": doc_list("List models", "models")
        },
        "/api/models/{id}": {"get": read_one("One model", "Model", "Model")},
        "/api/studies": {
            "post": {
                "summary": "Create a study; a comparison job is queued per model",
                "requestBody": body("StudyRequest"),
                "responses": {"201": ok("Created", "StudyCreated")}
            },
            "get": doc_list("List studies", "studies")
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

/// `components/schemas`: the generated spec, then the request and answer shapes.
fn schemas() -> Value {
    let spec = crate::input::spec_json_schema();
    // a sweep's base: the same fields, `test` optional (it defaults to mtct)
    let mut base = spec.clone();
    if let Some(o) = base.as_object_mut() {
        o.remove("required");
        o.insert("title".into(), json!("Sweep base spec"));
        o.insert("description".into(), json!("The spec every case starts from: the fields of Spec (same table, same bounds), all optional; test defaults to mtct. Fields that do not apply to the test are rejected."));
    }
    let effect = spec["properties"]["effects"]["items"].clone();
    let mut out = Map::new();
    out.insert("Error".into(), error_schema());
    out.insert("Spec".into(), spec);
    out.insert("SweepBase".into(), base);
    out.insert("Effect".into(), effect);
    for group in [job_schemas(), sweep_schemas(), validation_schemas()] {
        if let Value::Object(g) = group {
            out.extend(g);
        }
    }
    Value::Object(out)
}

fn error_schema() -> Value {
    json!({"type": "object", "required": ["error"], "additionalProperties": false, "properties": {"error": {
        "type": "object", "required": ["code", "message"], "additionalProperties": false, "properties": {
            "code": {"type": "string", "description": "Stable snake_case code: bad_request, malformed_json, bad_query, bad_body, bad_path, unauthorized, forbidden_origin, not_found, method_not_allowed, request_timeout, conflict, payload_too_large, unsupported_media_type, misdirected_request, invalid_spec, invalid_measurement, invalid_csv, over_limit, internal, storage_full"},
            "message": {"type": "string"},
            "field": {"type": "string", "description": "JSON path of the offending field or the query parameter"}}}}})
}

/// Jobs and results (shape of `service::jobs::job_json` and `engine::RunResult`).
fn job_schemas() -> Value {
    json!({
        "JobSubmitted": {"type": "object", "required": ["id", "status", "cached"], "properties": {"id": {"type": "integer"},
            "status": {"type": "string", "enum": ["queued", "done"]}, "cached": {"type": "boolean"}}},
        "JobSummary": {"type": "object", "properties": {
            "id": {"type": "integer"}, "kind": {"type": "string", "enum": ["simulation", "comparison", "diagnosis"]}, "status": status_enum(),
            "progress": {"type": "number", "minimum": 0, "maximum": 1},
            "displacement_mm": {"type": "number", "nullable": true}, "force_n": {"type": "number", "nullable": true},
            "spec": {"type": "object", "description": "The payload as submitted"},
            "error": {"type": "string", "nullable": true}, "cached": {"type": "boolean"},
            "sweep_id": {"type": "integer", "nullable": true}, "attempts": {"type": "integer"},
            "created_at": {"type": "string", "format": "date-time"},
            "started_at": {"type": "string", "format": "date-time", "nullable": true},
            "finished_at": {"type": "string", "format": "date-time", "nullable": true}}},
        "Job": {"allOf": [schema("JobSummary"), {"type": "object", "properties": {
            "result": {"nullable": true, "allOf": [schema("RunResult")],
                "description": "When done: the RunResult of a simulation, the output of other kinds"}}}]},
        "JobList": {"type": "object", "properties": {"jobs": {"type": "array", "items": schema("JobSummary")},
            "total": {"type": "integer"}, "limit": {"type": "integer"}, "offset": {"type": "integer"}}},
        "RunResult": {"type": "object", "description": "Result of one simulation (src/engine/result.rs)", "properties": {
            "engine_version": {"type": "string"}, "test": {"type": "string"},
            "curve": schema("Curve"), "metrics": schema("Metrics"),
            "broken_bonds": {"type": "object"}, "debonded_length_mm": {"type": "number"}, "diagnostics": {"type": "object"},
            "snapshots": {"type": "array", "items": {"type": "object", "properties": {
                "displacement_mm": {"type": "number"}, "x_mm": nums(), "y_mm": nums(), "r_mm": nums(),
                "material": {"type": "array", "items": {"type": "integer"}, "description": "0 glass, 1 PVB"},
                "broken": {"type": "array", "items": nums()}, "broken_kind": {"type": "array", "items": {"type": "integer"}},
                "fragments": {"type": "array", "items": nums()}}}}}},
        "Curve": {"type": "object", "properties": {"displacement_mm": nums(), "force_n": nums(), "strain": nums(), "stress_mpa": nums()}},
        "Metrics": {"type": "object", "properties": {
            "initial_modulus_mpa": {"type": "number"}, "peak_stress_mpa": {"type": "number"},
            "plateau_stress_mpa": {"type": "number", "nullable": true}, "plateau_force_n": {"type": "number", "nullable": true},
            "failure_mode": {"type": "string", "enum": ["delamination", "interlayer_tearing", "none"]},
            "initial_modulus_criterion": {"type": "string", "description": "How E0 was fitted (README, Modelling conventions)"},
            "initial_modulus_event_strain": {"type": "number", "nullable": true, "description": "Strain of the first bond broken during loading"},
            "initial_modulus_by_window": {"type": "array", "items": {"type": "object", "properties": {
                "window_strain": {"type": "number"}, "initial_modulus_mpa": {"type": "number"}}}}}},
        "Table": {"type": "object", "required": ["columns", "rows"], "description": "An export table: column names with units, rows of scalars (null = empty)",
            "properties": {"columns": {"type": "array", "items": {"type": "string"}},
                "rows": {"type": "array", "items": {"type": "array", "items": {"nullable": true}}}}}
    })
}

/// The sweep request (`service::sweep::table::expand`, `parse_request`) and its answers.
fn sweep_schemas() -> Value {
    let values =
        json!({"type": "array", "minItems": 1, "items": {}, "description": "Values of one field"});
    let row = json!({"type": "object", "description": "One case: field path -> value", "additionalProperties": true});
    json!({
        "SweepRequest": {"type": "object", "additionalProperties": false,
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
                "adhesion": {"type": "array", "minItems": 1, "items": {"type": "string", "enum": ["calibrated", "shared_nodes"]}, "description": "Shorthand for grid.adhesion"}}},
        "SweepSubmitted": {"type": "object", "properties": {"id": {"type": "integer"}, "jobs": ints(), "cases": {"type": "integer"},
            "cached": {"type": "integer", "description": "Cases answered from the cache"}, "executor": {"type": "string", "enum": ["local", "slurm"]}}},
        "SweepSummary": {"type": "object", "properties": {"id": {"type": "integer"}, "name": {"type": "string", "nullable": true},
            "created_at": {"type": "string", "format": "date-time"}, "cases": {"type": "integer"}, "counts": schema("StatusCounts")}},
        "StatusCounts": {"type": "object", "properties": {"queued": {"type": "integer"}, "running": {"type": "integer"},
            "done": {"type": "integer"}, "failed": {"type": "integer"}, "cancelled": {"type": "integer"}}},
        "SweepList": {"type": "object", "properties": {"sweeps": {"type": "array", "items": schema("SweepSummary")},
            "limit": {"type": "integer"}, "offset": {"type": "integer"}}},
        "Summary": {"type": "object", "description": "Mean, sample standard deviation (null for one value), range and count", "properties": {
            "mean": {"type": "number"}, "sd": {"type": "number", "nullable": true}, "min": {"type": "number"}, "max": {"type": "number"}, "n": {"type": "integer"}}},
        "Sweep": {"allOf": [schema("SweepSummary"), {"type": "object", "properties": {
            "executor": {"type": "string", "enum": ["local", "slurm"]}, "progress": {"type": "number", "minimum": 0, "maximum": 1},
            "cases": {"type": "array", "items": {"type": "object", "properties": {
                "job_id": {"type": "integer"}, "label": {"type": "string"}, "group": {"type": "string", "description": "The label without the seed"},
                "params": {"type": "object", "description": "The varied fields and this case's values"},
                "test": {"type": "string"}, "seed": {"type": "integer"},
                "n50": {"type": "number"}, "cracks": {"type": "string"}, "adhesion": {"type": "string"},
                "status": status_enum(), "progress": {"type": "number"},
                "metrics": {"nullable": true, "allOf": [schema("Metrics")]},
                "error": {"type": "string", "nullable": true}}}},
            "groups": {"type": "array", "description": "Ensemble groups: cases that differ only in seed", "items": {"type": "object", "properties": {
                "label": {"type": "string"}, "params": {"type": "object"}, "seeds": ints(), "cases": {"type": "integer"}, "done": {"type": "integer"},
                "metrics": {"type": "object", "additionalProperties": schema("Summary")}}}},
            "modulus_curves": {"type": "array", "description": "Initial modulus against N50 per (cracks, adhesion, other varied fields) series; MTCT cases only, N50 ascending (the paper's Fig. 7)",
                "items": {"type": "object", "properties": {"cracks": {"type": "string"}, "adhesion": {"type": "string"}, "series": {"type": "string"},
                    "n50": nums(), "initial_modulus_mpa": nums(),
                    "initial_modulus_sd_mpa": {"type": "array", "items": {"type": "number", "nullable": true}},
                    "n": ints()}}},
            "modulus_ratios": {"type": "array", "description": "Offset/aligned initial-modulus ratio per adhesion series and N50: ratio of the means, mean +- sd of per-seed ratios, the shear-lag ratio, and the same per fitting window", "items": {"type": "object"}},
            "slurm_arrays": {"type": "array", "description": "Slurm sweeps only", "items": {"type": "object", "properties": {
                "job_id": {"type": "string"}, "dir": {"type": "string"}, "state": {"type": "string"}}}}}}]},
        "Curves": {"type": "object", "properties": {"curves": {"type": "array", "items": {"type": "object", "properties": {
            "job_id": {"type": "integer"}, "n50": {"type": "number"}, "cracks": {"type": "string"}, "adhesion": {"type": "string"},
            "label": {"type": "string", "nullable": true}, "group": {"type": "string", "nullable": true},
            "strain": nums(), "stress_mpa": nums(), "displacement_mm": nums(), "force_n": nums()}}}}}
    })
}

/// The validation loop's request structs (`service::validation`) and answers.
fn validation_schemas() -> Value {
    let name = json!({"type": "string", "minLength": 1, "maxLength": 200});
    let id = json!({"type": "integer", "format": "int64"});
    json!({
        "DocumentSummary": {"type": "object", "properties": {"id": id, "name": {"type": "string"},
            "created_at": {"type": "string", "format": "date-time"}, "updated_at": {"type": "string", "format": "date-time"}}},
        "MeasurementUpload": {"type": "object", "required": ["name", "conditions"], "additionalProperties": false,
            "description": "Exactly one of csv or columns",
            "properties": {"name": name,
                "conditions": {"type": "object", "additionalProperties": true, "description": "The test's conditions: test, n50, cracks, adhesion, speed_mm_s, temperature_c, ... (spec field names)"},
                "csv": {"type": "string", "description": "CSV text, header row with units (see POST /api/measurements)"},
                "columns": {"type": "object", "additionalProperties": nums(), "description": "Column name with unit -> values"},
                "uncertainty": {"type": "number", "nullable": true, "description": "Standard deviation of every point, in the y column's unit"}}},
        "MeasurementSummary": {"type": "object", "properties": {"id": id, "name": {"type": "string"},
            "kind": {"type": "string"}, "x_name": {"type": "string"}, "y_name": {"type": "string"}, "points": {"type": "integer"},
            "uncertainty_source": {"type": "string"}, "conditions": {"type": "object"}}},
        "Measurement": {"type": "object", "properties": {"id": id, "name": {"type": "string"}, "conditions": {"type": "object"},
            "kind": {"type": "string"}, "x_name": {"type": "string"}, "y_name": {"type": "string"},
            "x": nums(), "y": nums(), "sd": nums(), "uncertainty_source": {"type": "string"}}},
        "ModelRequest": {"type": "object", "required": ["name"], "additionalProperties": false, "properties": {
            "name": name, "effects": {"type": "array", "items": schema("Effect"), "default": []},
            "parent": {"type": "integer", "nullable": true, "description": "The model this one is a version of"}}},
        "Model": {"type": "object", "properties": {"id": id, "name": {"type": "string"},
            "effects": {"type": "array", "items": schema("Effect")}, "parent": {"type": "integer", "nullable": true},
            "origin": {"type": "string", "nullable": true, "description": "e.g. `diagnosis 7: edge_debond`"}}},
        "StudyRequest": {"type": "object", "required": ["name", "measurements"], "additionalProperties": false, "properties": {
            "name": name, "measurements": {"type": "array", "minItems": 1, "items": id},
            "models": {"type": "array", "items": id, "default": [], "description": "A comparison is queued per model"},
            "seeds": {"type": "integer", "minimum": 1, "maximum": 16, "description": "Packing seeds per prediction (ensemble size), default 3; used by the study's comparisons and diagnoses"},
            "first_seed": {"type": "integer", "minimum": 0, "description": "First packing seed of the ensemble"}}},
        "StudyCreated": {"type": "object", "properties": {"id": id, "name": {"type": "string"}, "measurements": ints(),
            "comparisons": {"type": "array", "items": id, "description": "Ids of the comparison jobs queued"}}},
        "Study": {"type": "object", "properties": {"id": id, "name": {"type": "string"},
            "seeds": {"type": "integer", "description": "The study's ensemble size"}, "first_seed": {"type": "integer"},
            "measurements": {"type": "array", "description": "Measured points with uncertainty and, per version, the model on those points, its whole curve and the residuals", "items": {"type": "object"}},
            "versions": {"type": "array", "items": {"type": "object", "properties": {
                "version": {"type": "integer"}, "model_id": id, "model_name": {"type": "string", "nullable": true},
                "comparison_id": id, "status": status_enum(), "progress": {"type": "number", "nullable": true},
                "error": {"type": "number", "nullable": true, "description": "Normalised error once the comparison is done"},
                "chi2": {"type": "number", "nullable": true}, "reduced_chi2": {"type": "number", "nullable": true},
                "verdict": {"type": "string", "nullable": true}}}},
            "diagnoses": {"type": "array", "items": {"type": "object"}}}},
        "VersionRequest": {"type": "object", "additionalProperties": false,
            "description": "Exactly one of {model_id}, {name, effects, parent?} or {from_diagnosis, effect?}",
            "properties": {"model_id": id, "from_diagnosis": id,
                "effect": {"type": "string", "description": "With from_diagnosis: the candidate to add instead of the top significant one"},
                "name": name, "effects": {"type": "array", "items": schema("Effect")}, "parent": id}},
        "VersionAdded": {"type": "object", "properties": {"study_id": id, "model_id": id, "comparison_id": id,
            "version": {"type": "integer", "nullable": true}}},
        "ComparisonRequest": {"type": "object", "required": ["model_id"], "additionalProperties": false,
            "description": "model_id with either study_id or measurements",
            "properties": {"model_id": id, "study_id": id, "measurements": {"type": "array", "minItems": 1, "items": id},
            "seeds": {"type": "integer", "minimum": 1, "maximum": 16, "description": "Packing seeds per prediction (ensemble size)"},
            "first_seed": {"type": "integer", "minimum": 0, "description": "First packing seed of the ensemble"}}},
        "DiagnosisRequest": {"type": "object", "required": ["study_id", "model_id"], "additionalProperties": false, "properties": {
            "study_id": id, "model_id": id,
            "candidates": {"type": "array", "items": {"type": "string"}, "description": "Effect names (default: every registry effect the model lacks)"},
            "bounds": {"type": "object", "description": "effect -> parameter -> [min, max]", "additionalProperties": {"type": "object",
                "additionalProperties": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}}},
            "grid_points": {"type": "integer", "minimum": 0}, "refine_iterations": {"type": "integer", "minimum": 0},
            "refine_top": {"type": "integer", "minimum": 0},
            "inputs": {"type": "array", "items": {"type": "string"}, "description": "Input parameters to test as the missing cause"},
            "seeds": {"type": "integer", "minimum": 0, "description": "Packing seeds per prediction"},
            "first_seed": {"type": "integer", "minimum": 0}, "screen_seeds": {"type": "integer", "minimum": 0},
            "step_budget_factor": {"type": "number"}, "false_alarm": {"type": "number"},
            "discriminate": {"type": "boolean"},
            "null_seeds": {"type": "integer", "minimum": 2, "maximum": 32, "description": "Control pseudo-measurements (baseline on other packing seeds plus noise) that calibrate the null distribution of each candidate's improvement (default 8)"}}},
        "AnalysisQueued": {"type": "object", "properties": {"id": id,
            "kind": {"type": "string", "enum": ["comparison", "diagnosis"]}, "status": {"type": "string", "enum": ["queued"]}}},
        "AnalysisJob": {"type": "object", "properties": {"id": id,
            "kind": {"type": "string", "enum": ["comparison", "diagnosis"]}, "status": status_enum(),
            "progress": {"type": "number"}, "request": {"type": "object"},
            "result": {"type": "object", "nullable": true, "description": "When done: the comparison or the diagnosis"},
            "error": {"type": "string", "nullable": true},
            "created_at": {"type": "string"}, "started_at": {"type": "string", "nullable": true}, "finished_at": {"type": "string", "nullable": true}}}
    })
}
