//! Downloads: every job result, sweep and study as CSV or JSON, and a sweep as one zip archive.
//!
//! Tables are long-form with units in the column names (`displacement_mm,force_n,strain,
//! stress_mpa`): curves one row per recorded point, metrics one row per case. The format is
//! `?format=csv|json`, else `Accept: text/csv` gives CSV, else JSON (`{"columns", "rows"}`).
//! A sweep's archive holds what reproduces and re-plots it: every case's spec (`fraglam run
//! specs/job_N.json`), full results, the two tables and SVG figures (stress-strain per case,
//! initial modulus against N50). Only existing [`Store`] reads are used; the study tables are the
//! study as `GET /api/studies/{id}` answers it, reshaped.

use super::error::ApiError;
use super::extract::{Id, QueryParams};
use super::job_types::{JobKind, JobStatus};
use super::store::{JobRecord, Store};
use super::{blocking, AppState};
use crate::engine::metrics::MODULUS_WINDOWS_STRAIN;
use axum::body::Body;
use axum::extract::State;
use axum::http::{header, HeaderMap, Request, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use serde_json::{json, Value};
use std::io::Write;

/// The export routes (merged into [`super::app`]).
pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/api/jobs/{id}/export/curve", get(job_curve))
        .route("/api/jobs/{id}/export/metrics", get(job_metrics))
        .route("/api/sweeps/{id}/export/curves", get(sweep_curves))
        .route("/api/sweeps/{id}/export/metrics", get(sweep_metrics))
        .route("/api/sweeps/{id}/export/archive", get(sweep_archive))
        .route("/api/studies/{id}/export/errors", get(study_errors))
        .route("/api/studies/{id}/export/curves", get(study_curves))
}

/// Curve columns in this order first; any other array in the curve follows.
const CURVE_COLUMNS: [&str; 4] = ["displacement_mm", "force_n", "strain", "stress_mpa"];

/// A table: column names (with units) and rows of JSON scalars.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Table {
    pub columns: Vec<String>,
    pub rows: Vec<Vec<Value>>,
}

impl Table {
    /// Append a row given as (column, value) pairs; new columns are added on first sight and
    /// earlier rows read them as empty.
    fn push(&mut self, cells: Vec<(String, Value)>) {
        let mut row = vec![Value::Null; self.columns.len()];
        for (name, v) in cells {
            let k = match self.columns.iter().position(|c| *c == name) {
                Some(k) => k,
                None => {
                    self.columns.push(name);
                    row.push(Value::Null);
                    self.columns.len() - 1
                }
            };
            row[k] = v;
        }
        self.rows.push(row);
    }

    /// RFC 4180 CSV (quoted where needed), one header row.
    pub fn to_csv(&self) -> String {
        let mut w = csv::Writer::from_writer(Vec::new());
        // writing to a Vec cannot fail
        let _ = w.write_record(&self.columns);
        for r in &self.rows {
            let cells = (0..self.columns.len()).map(|k| cell(r.get(k).unwrap_or(&Value::Null)));
            let _ = w.write_record(cells);
        }
        String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
    }

    pub fn to_json(&self) -> Value {
        let rows: Vec<Value> = self
            .rows
            .iter()
            .map(|r| {
                let mut r = r.clone();
                r.resize(self.columns.len(), Value::Null);
                Value::Array(r)
            })
            .collect();
        json!({"columns": self.columns, "rows": rows})
    }
}

fn cell(v: &Value) -> String {
    match v {
        Value::Null => String::new(),
        Value::String(s) => s.clone(),
        Value::Number(n) => n.to_string(),
        Value::Bool(b) => b.to_string(),
        other => other.to_string(),
    }
}

/// Scalars of a JSON object as (dotted name, value); arrays and objects of arrays are left to
/// the curve table, except short lists (effects) which become JSON text.
fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let name = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&name, x, out);
            }
        }
        Value::Array(a) if a.iter().all(|x| x.is_number()) && a.len() > 8 => {}
        Value::Array(_) => out.push((prefix.to_string(), Value::String(v.to_string()))),
        _ => out.push((prefix.to_string(), v.clone())),
    }
}

/// Long-form rows of a curve object of equal-length arrays, each row prefixed by `ident`.
fn curve_rows(table: &mut Table, ident: &[(String, Value)], curve: &Value) {
    let Some(obj) = curve.as_object() else {
        return;
    };
    let mut names: Vec<&str> = CURVE_COLUMNS
        .iter()
        .copied()
        .filter(|c| obj.contains_key(*c))
        .collect();
    names.extend(
        obj.iter()
            .filter(|(k, v)| v.is_array() && !CURVE_COLUMNS.contains(&k.as_str()))
            .map(|(k, _)| k.as_str()),
    );
    let n = names
        .iter()
        .filter_map(|c| obj[*c].as_array().map(Vec::len))
        .max()
        .unwrap_or(0);
    for i in 0..n {
        let mut cells = ident.to_vec();
        for c in &names {
            cells.push((
                c.to_string(),
                obj[*c].get(i).cloned().unwrap_or(Value::Null),
            ));
        }
        table.push(cells);
    }
}

/// Requested format: `?format=` wins, then `Accept: text/csv`, else JSON.
fn wants_csv(headers: &HeaderMap, q: &QueryParams) -> Result<bool, ApiError> {
    q.only(&["format"])?;
    if let Some(f) = q.one_of("format", &["csv", "json"])? {
        return Ok(f == "csv");
    }
    let accept = headers
        .get(header::ACCEPT)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    Ok(accept.contains("text/csv"))
}

fn download(content_type: &str, filename: &str, body: impl Into<Body>) -> Response {
    (
        StatusCode::OK,
        [
            (header::CONTENT_TYPE, content_type.to_string()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"{filename}\""),
            ),
        ],
        body.into(),
    )
        .into_response()
}

fn table_response(t: &Table, csv: bool, stem: &str) -> Response {
    if csv {
        download(
            "text/csv; charset=utf-8",
            &format!("{stem}.csv"),
            t.to_csv(),
        )
    } else {
        download(
            "application/json",
            &format!("{stem}.json"),
            t.to_json().to_string(),
        )
    }
}

/// A job's spec and result JSON (null while unfinished).
pub struct Finished {
    pub job_id: i64,
    pub status: JobStatus,
    pub spec: Value,
    pub result: Value,
}

fn parse_stored(text: &str, job: i64, what: &str) -> Result<Value, ApiError> {
    serde_json::from_str(text)
        .map_err(|e| ApiError::internal(format!("job {job}: stored {what} is unreadable: {e}")))
}

fn finished(j: JobRecord) -> Result<Finished, ApiError> {
    Ok(Finished {
        job_id: j.id,
        status: j.status,
        spec: parse_stored(&j.payload, j.id, "spec")?,
        result: match &j.result {
            Some(t) => parse_stored(t, j.id, "result")?,
            None => Value::Null,
        },
    })
}

fn load_job(store: &Store, id: i64) -> Result<Finished, ApiError> {
    let j = store
        .job(id, true)?
        .ok_or_else(|| ApiError::not_found("job", id))?;
    if j.status != JobStatus::Done || j.result.is_none() {
        return Err(ApiError::conflict(format!(
            "job {id} is {}: only finished jobs have a result to export",
            j.status
        )));
    }
    if j.kind != JobKind::Simulation {
        return Err(ApiError::conflict(format!(
            "job {id} is a {} job; curves and metrics are exported for simulations (studies: /api/studies/{{id}}/export/...)",
            j.kind
        )));
    }
    finished(j)
}

/// The sweep's cases in submission order (unfinished ones with a null result).
fn load_sweep(store: &Store, id: i64) -> Result<(Value, Vec<Finished>), ApiError> {
    let (sweep, cases) = store
        .sweep(id)?
        .ok_or_else(|| ApiError::not_found("sweep", id))?;
    let mut out = Vec::with_capacity(cases.len());
    for c in &cases {
        if let Some(j) = store.job(c.job_id, true)? {
            out.push(finished(j)?);
        }
    }
    let header = json!({"id": sweep.id, "name": sweep.name, "created_at": sweep.created_at});
    Ok((header, out))
}

/// Spec fields (flattened) whose values differ between cases: the sweep's grid axes.
fn varying_fields(cases: &[Finished]) -> Vec<String> {
    let flat: Vec<Vec<(String, Value)>> = cases
        .iter()
        .map(|c| {
            let mut v = vec![];
            flatten("", &c.spec, &mut v);
            v
        })
        .collect();
    let mut names: Vec<String> = vec![];
    for f in &flat {
        for (k, _) in f {
            if !names.contains(k) {
                names.push(k.clone());
            }
        }
    }
    let get =
        |f: &Vec<(String, Value)>, k: &str| f.iter().find(|(n, _)| n == k).map(|p| p.1.clone());
    let mut out: Vec<String> = names
        .into_iter()
        .filter(|k| flat.iter().any(|f| get(f, k) != get(&flat[0], k)) || k == "test")
        .collect();
    out.sort_by_key(|k| k != "test"); // the test first, then the axes in name order
    out
}

/// Identity columns of a case: job id and the varying spec fields (`case.` in front where a
/// name would collide with a curve or metric column, e.g. the run's `displacement_mm`).
fn ident(c: &Finished, fields: &[String]) -> Vec<(String, Value)> {
    let mut flat = vec![];
    flatten("", &c.spec, &mut flat);
    let mut out = vec![("job_id".to_string(), json!(c.job_id))];
    for f in fields {
        let v = flat
            .iter()
            .find(|(n, _)| n == f)
            .map_or(Value::Null, |p| p.1.clone());
        let name = if CURVE_COLUMNS.contains(&f.as_str()) || metric_names(&c.result).contains(f) {
            format!("case.{f}")
        } else {
            f.clone()
        };
        out.push((name, v));
    }
    out
}

fn metric_cells(result: &Value) -> Vec<(String, Value)> {
    let mut out = vec![];
    let mut metrics = result["metrics"].clone();
    let windows = metrics
        .as_object_mut()
        .and_then(|m| m.remove("initial_modulus_by_window"));
    flatten("", &metrics, &mut out);
    if !metrics.is_null() {
        out.extend(window_cells(windows.as_ref()));
    }
    for k in ["debonded_length_mm", "engine_version"] {
        if let Some(v) = result.get(k) {
            out.push((k.to_string(), v.clone()));
        }
    }
    out
}

/// E0 per fitting window as one column each, `initial_modulus_window_<w>_mpa` (w the window's
/// upper strain), empty where the curve did not reach the window.
fn window_cells(rows: Option<&Value>) -> Vec<(String, Value)> {
    let rows = rows.and_then(Value::as_array);
    MODULUS_WINDOWS_STRAIN
        .iter()
        .map(|&w| {
            let v = rows
                .into_iter()
                .flatten()
                .find(|r| r["window_strain"].as_f64() == Some(w))
                .map_or(Value::Null, |r| r["initial_modulus_mpa"].clone());
            (format!("initial_modulus_window_{w}_mpa"), v)
        })
        .collect()
}

/// The references of an MTCT case: the shear lag (`analysis::shear_lag`) and the plane-stress
/// continuum (`sweep::stats::continuum_reference`), each as its layout's modulus and the
/// offset/aligned ratio, empty where the spec has no measured packing constants (and, for the
/// continuum, for shared nodes).
fn shear_lag_cells(spec: &Value) -> Vec<(String, Value)> {
    let plan = crate::input::parse_spec(spec).ok();
    let r = plan
        .as_ref()
        .and_then(crate::analysis::shear_lag::mtct_reference);
    let c = plan
        .as_ref()
        .and_then(super::sweep::stats::continuum_reference);
    let offset = plan
        .as_ref()
        .is_some_and(|p| p.cracks == crate::input::Cracks::Offset);
    let own = |a: f64, o: f64| if offset { o } else { a };
    vec![
        (
            "shear_lag_initial_modulus_mpa".into(),
            json!(r.map(|r| own(r.aligned_mpa, r.offset_mpa))),
        ),
        (
            "shear_lag_offset_over_aligned".into(),
            json!(r.map(|r| r.ratio)),
        ),
        (
            "continuum_initial_modulus_mpa".into(),
            json!(c.map(|c| own(c.aligned_mpa, c.offset_mpa))),
        ),
        (
            "continuum_offset_over_aligned".into(),
            json!(c.map(|c| c.ratio)),
        ),
    ]
}

fn metric_names(result: &Value) -> Vec<String> {
    metric_cells(result).into_iter().map(|p| p.0).collect()
}

/// Curves of finished cases, long-form.
pub fn curves_table(cases: &[Finished], fields: &[String]) -> Table {
    let mut t = Table::default();
    for c in cases.iter().filter(|c| !c.result.is_null()) {
        curve_rows(&mut t, &ident(c, fields), &c.result["curve"]);
    }
    t
}

/// One row per case: identity, status, metrics (empty while unfinished).
pub fn metrics_table(cases: &[Finished], fields: &[String]) -> Table {
    let mut t = Table::default();
    for c in cases {
        let mut cells = ident(c, fields);
        cells.push(("status".into(), json!(c.status)));
        cells.extend(metric_cells(&c.result));
        if c.spec["test"] == "mtct" {
            cells.extend(shear_lag_cells(&c.spec));
        }
        t.push(cells);
    }
    t
}

async fn job_curve(
    State(state): State<AppState>,
    Id(id): Id,
    headers: HeaderMap,
    q: QueryParams,
) -> Result<Response, ApiError> {
    let csv = wants_csv(&headers, &q)?;
    let c = blocking(&state, move |st| load_job(st.store(), id)).await?;
    let t = curves_table(std::slice::from_ref(&c), &["test".into()]);
    Ok(table_response(&t, csv, &format!("job-{id}-curve")))
}

async fn job_metrics(
    State(state): State<AppState>,
    Id(id): Id,
    headers: HeaderMap,
    q: QueryParams,
) -> Result<Response, ApiError> {
    let csv = wants_csv(&headers, &q)?;
    let c = blocking(&state, move |st| load_job(st.store(), id)).await?;
    let t = metrics_table(std::slice::from_ref(&c), &["test".into()]);
    Ok(table_response(&t, csv, &format!("job-{id}-metrics")))
}

async fn sweep_curves(
    State(state): State<AppState>,
    Id(id): Id,
    headers: HeaderMap,
    q: QueryParams,
) -> Result<Response, ApiError> {
    let csv = wants_csv(&headers, &q)?;
    let (_, cases) = blocking(&state, move |st| load_sweep(st.store(), id)).await?;
    let t = curves_table(&cases, &varying_fields(&cases));
    Ok(table_response(&t, csv, &format!("sweep-{id}-curves")))
}

async fn sweep_metrics(
    State(state): State<AppState>,
    Id(id): Id,
    headers: HeaderMap,
    q: QueryParams,
) -> Result<Response, ApiError> {
    let csv = wants_csv(&headers, &q)?;
    let (_, cases) = blocking(&state, move |st| load_sweep(st.store(), id)).await?;
    let t = metrics_table(&cases, &varying_fields(&cases));
    Ok(table_response(&t, csv, &format!("sweep-{id}-metrics")))
}

async fn sweep_archive(
    State(state): State<AppState>,
    Id(id): Id,
    q: QueryParams,
) -> Result<Response, ApiError> {
    q.only(&[])?;
    let (header, cases) = blocking(&state, move |st| load_sweep(st.store(), id)).await?;
    let bytes = archive(&header, &cases).map_err(|e| ApiError::internal(format!("zip: {e}")))?;
    Ok(download(
        "application/zip",
        &format!("sweep-{id}.zip"),
        bytes,
    ))
}

/// The zip of a sweep: README, sweep.json, specs/, results/, metrics.csv, curves.csv, figures/.
pub fn archive(header: &Value, cases: &[Finished]) -> Result<Vec<u8>, zip::result::ZipError> {
    let fields = varying_fields(cases);
    let mut z = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated);
    let mut put = |name: &str, body: &[u8]| -> Result<(), zip::result::ZipError> {
        z.start_file(name, opts)?;
        z.write_all(body)?;
        Ok(())
    };
    let engine = cases
        .iter()
        .find_map(|c| c.result["engine_version"].as_str())
        .unwrap_or("unknown");
    let summary = json!({
        "sweep": header,
        "engine_version": engine,
        "cases": cases.iter().map(|c| json!({"job_id": c.job_id, "status": c.status, "spec": c.spec,
            "metrics": c.result.get("metrics")})).collect::<Vec<_>>(),
    });
    let readme = format!(
        "fraglam sweep {} ({}), {} cases, engine {engine}\n\n\
         sweep.json          every case: job id, status, spec, metrics\n\
         specs/job_N.json    the spec of case N; `fraglam run specs/job_N.json` reruns it\n\
         results/job_N.json  the full result (curve, metrics, broken bonds, diagnostics, snapshots)\n\
         metrics.csv         one row per case, units in the column names\n\
         curves.csv          every recorded point of every finished case, long-form\n\
         figures/*.svg       stress-strain per case and initial modulus against N50\n",
        header["id"],
        header["name"].as_str().unwrap_or("unnamed"),
        cases.len()
    );
    put("README.txt", readme.as_bytes())?;
    put("sweep.json", pretty(&summary).as_bytes())?;
    for c in cases {
        put(
            &format!("specs/job_{}.json", c.job_id),
            pretty(&c.spec).as_bytes(),
        )?;
        if !c.result.is_null() {
            put(
                &format!("results/job_{}.json", c.job_id),
                c.result.to_string().as_bytes(),
            )?;
        }
    }
    put(
        "metrics.csv",
        metrics_table(cases, &fields).to_csv().as_bytes(),
    )?;
    put(
        "curves.csv",
        curves_table(cases, &fields).to_csv().as_bytes(),
    )?;
    put(
        "figures/stress_strain.svg",
        stress_strain_svg(cases, &fields).as_bytes(),
    )?;
    put("figures/modulus_n50.svg", modulus_svg(cases).as_bytes())?;
    Ok(z.finish()?.into_inner())
}

fn pretty(v: &Value) -> String {
    serde_json::to_string_pretty(v).unwrap_or_default()
}

/// Okabe-Ito colours (distinguishable with the common colour-vision deficiencies).
const PALETTE: [&str; 8] = [
    "#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00", "#F0E442", "#000000",
];
const DASHES: [&str; 4] = ["", "6 3", "2 2", "8 3 2 3"];

/// A line plot as SVG: axes with ticks at the ends, one polyline per series, a legend.
fn svg_plot(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> String {
    let (w, h, l, r, t, b) = (720.0, 440.0, 70.0, 200.0, 40.0, 50.0);
    let pts = series
        .iter()
        .flat_map(|s| s.1.iter())
        .filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, 0.0f64, f64::MIN);
    for &(x, y) in pts {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if x0 >= x1 {
        (x0, x1) = (0.0, 1.0);
    }
    if y0 >= y1 {
        y1 = y0 + 1.0;
    }
    let sx = |x: f64| l + (x - x0) / (x1 - x0) * (w - l - r);
    let sy = |y: f64| h - b - (y - y0) / (y1 - y0) * (h - t - b);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"12\">\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\
         <text x=\"{l}\" y=\"24\" font-size=\"14\">{}</text>\
         <line x1=\"{l}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\
         <line x1=\"{l}\" y1=\"{t}\" x2=\"{l}\" y2=\"{}\" stroke=\"black\"/>\
         <text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\
         <text transform=\"translate(18 {}) rotate(-90)\" text-anchor=\"middle\">{}</text>",
        esc(title), h - b, w - r, h - b, h - b, (l + w - r) / 2.0, h - 12.0, esc(xlabel), (t + h - b) / 2.0, esc(ylabel)
    );
    for (v, x) in [(x0, sx(x0)), (x1, sx(x1))] {
        s += &format!(
            "<text x=\"{x}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
            h - b + 16.0,
            fmt_tick(v)
        );
    }
    for (v, y) in [(y0, sy(y0)), (y1, sy(y1))] {
        s += &format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>",
            l - 4.0,
            y + 4.0,
            fmt_tick(v)
        );
    }
    for (k, (label, p)) in series.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        let dash = DASHES[(k / PALETTE.len()) % DASHES.len()];
        let path: Vec<String> = p
            .iter()
            .filter(|q| q.0.is_finite() && q.1.is_finite())
            .map(|&(x, y)| format!("{:.1},{:.1}", sx(x), sy(y)))
            .collect();
        s += &format!("<polyline fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.5\" stroke-dasharray=\"{dash}\" points=\"{}\"/>", path.join(" "));
        let ly = t + 16.0 * k as f64;
        s += &format!(
            "<line x1=\"{}\" y1=\"{ly}\" x2=\"{}\" y2=\"{ly}\" stroke=\"{colour}\" stroke-width=\"2\" stroke-dasharray=\"{dash}\"/>\
             <text x=\"{}\" y=\"{}\">{}</text>",
            w - r + 10.0, w - r + 40.0, w - r + 46.0, ly + 4.0, esc(label)
        );
    }
    s + "</svg>\n"
}

fn fmt_tick(v: f64) -> String {
    if v.abs() >= 100.0 || v == 0.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.3}")
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn label_of(c: &Finished, fields: &[String]) -> String {
    let parts: Vec<String> = ident(c, fields)
        .into_iter()
        .skip(1)
        .filter(|(k, _)| k != "test")
        .map(|(k, v)| format!("{k} {}", cell(&v)))
        .collect();
    if parts.is_empty() {
        format!("job {}", c.job_id)
    } else {
        parts.join(", ")
    }
}

fn stress_strain_svg(cases: &[Finished], fields: &[String]) -> String {
    let series: Vec<(String, Vec<(f64, f64)>)> = cases
        .iter()
        .filter(|c| !c.result.is_null())
        .map(|c| {
            let col = |k: &str| -> Vec<f64> {
                c.result["curve"][k]
                    .as_array()
                    .map(|a| a.iter().map(|v| v.as_f64().unwrap_or(f64::NAN)).collect())
                    .unwrap_or_default()
            };
            (
                label_of(c, fields),
                col("strain").into_iter().zip(col("stress_mpa")).collect(),
            )
        })
        .collect();
    svg_plot(
        "Stress-strain per case",
        "strain (-)",
        "stress (MPa)",
        &series,
    )
}

/// Initial modulus against N50, one series per combination of the other varying fields.
fn modulus_svg(cases: &[Finished]) -> String {
    let fields: Vec<String> = varying_fields(cases)
        .into_iter()
        .filter(|f| f != "n50")
        .collect();
    let mut series: Vec<(String, Vec<(f64, f64)>)> = vec![];
    for c in cases {
        let (Some(n50), Some(e)) = (
            c.spec["n50"].as_f64(),
            c.result["metrics"]["initial_modulus_mpa"].as_f64(),
        ) else {
            continue;
        };
        let label = label_of(c, &fields);
        match series.iter_mut().find(|s| s.0 == label) {
            Some(s) => s.1.push((n50, e)),
            None => series.push((label, vec![(n50, e)])),
        }
    }
    for s in &mut series {
        s.1.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    svg_plot(
        "Initial modulus against N50",
        "N50 (fragments per 50 mm)",
        "initial modulus (MPa)",
        &series,
    )
}

/// The study as `GET /api/studies/{id}` answers it (validation routes own that JSON).
async fn study_json(state: &AppState, id: i64) -> Result<Value, ApiError> {
    use tower::ServiceExt;
    let req = Request::get(format!("/api/studies/{id}"))
        .body(Body::empty())
        .map_err(|e| ApiError::internal(e.to_string()))?;
    let resp = super::validation::routes()
        .with_state(state.clone())
        .oneshot(req)
        .await
        .map_err(|e| ApiError::internal(e.to_string()))?;
    let status = resp.status();
    let bytes = axum::body::to_bytes(resp.into_body(), usize::MAX)
        .await
        .map_err(|e| ApiError::internal(e.to_string()))?;
    let v: Value = serde_json::from_slice(&bytes).map_err(|e| ApiError::internal(e.to_string()))?;
    if !status.is_success() {
        let msg = v["error"]["message"]
            .as_str()
            .unwrap_or("study not readable");
        return Err(ApiError::new(status, "not_found", msg.to_string()));
    }
    Ok(v)
}

/// Error per (measurement, version): the study's headline table.
pub fn study_errors_table(study: &Value) -> Table {
    let mut t = Table::default();
    let versions = study["versions"].as_array().cloned().unwrap_or_default();
    for m in study["measurements"].as_array().into_iter().flatten() {
        for v in m["versions"].as_array().into_iter().flatten() {
            let k = v["version"].as_u64().unwrap_or(0) as usize;
            let ver = versions
                .get(k.wrapping_sub(1))
                .cloned()
                .unwrap_or(Value::Null);
            t.push(vec![
                ("measurement_id".into(), m["id"].clone()),
                ("measurement".into(), m["name"].clone()),
                ("version".into(), v["version"].clone()),
                ("model".into(), ver["model_name"].clone()),
                ("effects".into(), Value::String(ver["effects"].to_string())),
                ("normalised_error".into(), v["normalised_error"].clone()),
                ("reduced_chi2".into(), v["reduced_chi2"].clone()),
                ("summary".into(), v["summary"].clone()),
            ]);
        }
    }
    t
}

/// Measured points with each version's model value and residual, long-form; the x and y
/// column names are the measurement's own (with units), e.g. `displacement_mm`, `force_n`.
pub fn study_curves_table(study: &Value) -> Table {
    let mut t = Table::default();
    for m in study["measurements"].as_array().into_iter().flatten() {
        let xn = m["x_name"].as_str().unwrap_or("x").to_string();
        let yn = m["y_name"].as_str().unwrap_or("y").to_string();
        let xs = m["x"].as_array().cloned().unwrap_or_default();
        let at = |key: &str, i: usize| m[key].get(i).cloned().unwrap_or(Value::Null);
        let versions = m["versions"].as_array().cloned().unwrap_or_default();
        for (i, x) in xs.iter().enumerate() {
            let base = vec![
                ("measurement_id".to_string(), m["id"].clone()),
                (xn.clone(), x.clone()),
                (format!("measured_{yn}"), at("measured", i)),
                (format!("sd_{yn}"), at("sd", i)),
            ];
            if versions.is_empty() {
                t.push(base);
                continue;
            }
            for v in &versions {
                let mut row = base.clone();
                row.push(("version".into(), v["version"].clone()));
                row.push((
                    format!("model_{yn}"),
                    v["model"].get(i).cloned().unwrap_or(Value::Null),
                ));
                row.push((
                    format!("residual_{yn}"),
                    v["residual"].get(i).cloned().unwrap_or(Value::Null),
                ));
                t.push(row);
            }
        }
    }
    t
}

async fn study_errors(
    State(state): State<AppState>,
    Id(id): Id,
    headers: HeaderMap,
    q: QueryParams,
) -> Result<Response, ApiError> {
    let csv = wants_csv(&headers, &q)?;
    let s = study_json(&state, id).await?;
    Ok(table_response(
        &study_errors_table(&s),
        csv,
        &format!("study-{id}-errors"),
    ))
}

async fn study_curves(
    State(state): State<AppState>,
    Id(id): Id,
    headers: HeaderMap,
    q: QueryParams,
) -> Result<Response, ApiError> {
    let csv = wants_csv(&headers, &q)?;
    let s = study_json(&state, id).await?;
    Ok(table_response(
        &study_curves_table(&s),
        csv,
        &format!("study-{id}-curves"),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(id: i64, n50: f64, cracks: &str) -> Finished {
        Finished {
            job_id: id,
            status: JobStatus::Done,
            spec: json!({"test": "mtct", "n50": n50, "cracks": cracks, "displacement_mm": 3, "resolution": "coarse"}),
            result: json!({"engine_version": "e1", "debonded_length_mm": 1.5,
                "metrics": {"initial_modulus_mpa": 40.0 + n50, "failure_mode": "delamination"},
                "curve": {"displacement_mm": [0.0, 1.0], "force_n": [0.0, 10.0], "strain": [0.0, 0.01], "stress_mpa": [0.0, 2.0]}}),
        }
    }

    #[test]
    fn tables_are_long_form_with_units_and_varying_fields() {
        let cases = [case(1, 10.0, "aligned"), case(2, 45.0, "aligned")];
        let fields = varying_fields(&cases);
        assert_eq!(fields, vec!["test".to_string(), "n50".to_string()]);
        let t = curves_table(&cases, &fields);
        assert_eq!(
            t.columns,
            [
                "job_id",
                "test",
                "n50",
                "displacement_mm",
                "force_n",
                "strain",
                "stress_mpa"
            ]
        );
        assert_eq!(t.rows.len(), 4, "two points per case");
        let csv = t.to_csv();
        assert!(
            csv.starts_with("job_id,test,n50,displacement_mm,force_n,strain,stress_mpa\n"),
            "{csv}"
        );
        assert!(csv.contains("\n2,mtct,45.0,1.0,10.0,0.01,2.0\n"), "{csv}");
        let m = metrics_table(&cases, &fields);
        assert_eq!(m.rows.len(), 2);
        assert!(m.columns.contains(&"initial_modulus_mpa".to_string()));
        let e = m
            .columns
            .iter()
            .position(|c| c == "initial_modulus_mpa")
            .unwrap();
        assert_eq!(m.rows[1][e], json!(85.0));
    }

    #[test]
    fn metrics_table_has_one_column_per_window_and_the_shear_lag_reference() {
        let mut a = case(1, 10.0, "aligned");
        a.result["metrics"]["initial_modulus_by_window"] = json!([
            {"window_strain": 0.002, "initial_modulus_mpa": 120.0},
            {"window_strain": 0.01, "initial_modulus_mpa": 110.0}
        ]);
        let cases = [a, case(2, 10.0, "offset")];
        let m = metrics_table(&cases, &varying_fields(&cases));
        let col = |name: &str| {
            m.columns
                .iter()
                .position(|c| c == name)
                .unwrap_or_else(|| panic!("no column {name}: {:?}", m.columns))
        };
        assert_eq!(
            m.rows[0][col("initial_modulus_window_0.01_mpa")],
            json!(110.0)
        );
        assert_eq!(
            m.rows[0][col("initial_modulus_window_0.06_mpa")],
            Value::Null
        );
        assert_eq!(
            m.rows[1][col("initial_modulus_window_0.002_mpa")],
            Value::Null
        );
        assert!(!m.columns.iter().any(|c| c == "initial_modulus_by_window"));
        // coarse default packing: the reference with the measured constants
        let plan = crate::input::parse_spec(&cases[1].spec).unwrap();
        let r = crate::analysis::shear_lag::mtct_reference(&plan).unwrap();
        assert_eq!(
            m.rows[1][col("shear_lag_initial_modulus_mpa")],
            json!(r.offset_mpa)
        );
        assert_eq!(
            m.rows[0][col("shear_lag_initial_modulus_mpa")],
            json!(r.aligned_mpa)
        );
        assert_eq!(
            m.rows[0][col("shear_lag_offset_over_aligned")],
            json!(r.ratio)
        );
        let c = crate::analysis::shear_lag::continuum::mtct_continuum(
            &plan,
            crate::analysis::shear_lag::continuum::DEFAULT_NY,
        )
        .unwrap();
        assert_eq!(
            m.rows[1][col("continuum_initial_modulus_mpa")],
            json!(c.offset_mpa)
        );
        assert_eq!(
            m.rows[0][col("continuum_initial_modulus_mpa")],
            json!(c.aligned_mpa)
        );
        assert_eq!(
            m.rows[0][col("continuum_offset_over_aligned")],
            json!(c.ratio)
        );
        // shared nodes: the shear lag applies, the continuum does not
        let mut s = case(3, 10.0, "aligned");
        s.spec["adhesion"] = json!("shared_nodes");
        let m = metrics_table(std::slice::from_ref(&s), &[]);
        let col = |name: &str| m.columns.iter().position(|c| c == name).unwrap();
        assert!(m.rows[0][col("shear_lag_initial_modulus_mpa")].is_number());
        assert_eq!(m.rows[0][col("continuum_initial_modulus_mpa")], Value::Null);
        assert_eq!(m.rows[0][col("continuum_offset_over_aligned")], Value::Null);
    }

    #[test]
    fn a_varying_run_displacement_does_not_collide_with_the_curve_column() {
        let mut b = case(2, 10.0, "aligned");
        b.spec["displacement_mm"] = json!(5);
        let cases = [case(1, 10.0, "aligned"), b];
        let t = curves_table(&cases, &varying_fields(&cases));
        assert!(
            t.columns.contains(&"case.displacement_mm".to_string()),
            "{:?}",
            t.columns
        );
        assert_eq!(
            t.columns.iter().filter(|c| *c == "displacement_mm").count(),
            1
        );
    }

    #[test]
    fn csv_quotes_cells_with_separators() {
        let mut t = Table::default();
        t.push(vec![(
            "effects".into(),
            json!("[{\"name\":\"a\",\"x\":1}]"),
        )]);
        assert_eq!(
            t.to_csv(),
            "effects\n\"[{\"\"name\"\":\"\"a\"\",\"\"x\"\":1}]\"\n"
        );
    }

    #[test]
    fn archive_holds_specs_results_tables_and_figures() {
        let cases = [case(1, 10.0, "aligned"), case(2, 45.0, "offset")];
        let bytes = archive(&json!({"id": 7, "name": "t"}), &cases).unwrap();
        let mut z = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
        let names: Vec<String> = z.file_names().map(|n| n.unwrap().to_string()).collect();
        for want in [
            "README.txt",
            "sweep.json",
            "specs/job_1.json",
            "results/job_2.json",
            "metrics.csv",
            "curves.csv",
            "figures/stress_strain.svg",
            "figures/modulus_n50.svg",
        ] {
            assert!(
                names.iter().any(|n| n == want),
                "{want} missing from {names:?}"
            );
        }
        let mut spec = String::new();
        std::io::Read::read_to_string(&mut z.by_name("specs/job_2.json").unwrap(), &mut spec)
            .unwrap();
        let spec: Value = serde_json::from_str(&spec).unwrap();
        assert_eq!(spec, cases[1].spec, "the spec reruns the case as submitted");
        let mut svg = String::new();
        std::io::Read::read_to_string(&mut z.by_name("figures/modulus_n50.svg").unwrap(), &mut svg)
            .unwrap();
        assert_eq!(
            svg.matches("<polyline").count(),
            2,
            "one series per crack layout: {svg}"
        );
    }

    #[test]
    fn study_tables_follow_the_measurement_names() {
        let s = json!({"versions": [{"version": 1, "model_name": "base", "effects": []}],
            "measurements": [{"id": 3, "name": "m", "x_name": "displacement_mm", "y_name": "force_n",
                "x": [0.5, 1.0], "measured": [10, 20], "sd": [1, 1],
                "versions": [{"version": 1, "model": [9, 22], "residual": [-1, 2], "normalised_error": 0.1, "reduced_chi2": 2.5}]}]});
        let e = study_errors_table(&s);
        assert_eq!(e.rows.len(), 1);
        let c = study_curves_table(&s);
        assert!(
            c.columns.contains(&"model_force_n".to_string()),
            "{:?}",
            c.columns
        );
        assert_eq!(c.rows.len(), 2);
    }
}
