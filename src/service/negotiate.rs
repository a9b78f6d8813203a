//! Content negotiation on the result routes: `GET /api/jobs/{id}`, `/api/sweeps/{id}`,
//! `/api/sweeps/{id}/curves` and `/api/studies/{id}` answer CSV when asked with `?format=csv`
//! or `Accept: text/csv` (preferred over `application/json`), by handing the request to the
//! table under `export/` (README, Service, Downloads):
//!
//! | route | CSV |
//! |---|---|
//! | `/api/jobs/{id}` | `/api/jobs/{id}/export/curve` (the curve, one row per point) |
//! | `/api/sweeps/{id}` | `/api/sweeps/{id}/export/metrics` (one row per case) |
//! | `/api/sweeps/{id}/curves` | `/api/sweeps/{id}/export/curves` (long form) |
//! | `/api/studies/{id}` | `/api/studies/{id}/export/errors` (per measurement and version) |
//!
//! The rewrite runs before routing (this layer wraps the whole router), so the export handler
//! validates `format` and answers unknown values with 400 naming the field.
//!
//! The job list, `GET /api/jobs`, has no export route: its handler asks [`wants_csv`] and
//! writes the CSV itself (one row per job).

use super::error::ApiError;
use super::extract::QueryParams;
use axum::extract::Request;
use axum::http::{header, HeaderMap, Method, Uri};
use axum::middleware::Next;
use axum::response::Response;

/// The export path for a result path, if it has one.
pub fn export_path(path: &str) -> Option<String> {
    let parts: Vec<&str> = path.trim_end_matches('/').split('/').collect();
    let id_ok = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    match parts.as_slice() {
        ["", "api", "jobs", id] if id_ok(id) => Some(format!("/api/jobs/{id}/export/curve")),
        ["", "api", "sweeps", id] if id_ok(id) => Some(format!("/api/sweeps/{id}/export/metrics")),
        ["", "api", "sweeps", id, "curves"] if id_ok(id) => {
            Some(format!("/api/sweeps/{id}/export/curves"))
        }
        ["", "api", "studies", id] if id_ok(id) => Some(format!("/api/studies/{id}/export/errors")),
        _ => None,
    }
}

/// The value of `format` in a query string, if given (the last one wins, as in the extractor).
fn format_param(query: Option<&str>) -> Option<String> {
    query?
        .split('&')
        .rev()
        .map(|kv| kv.split_once('=').unwrap_or((kv, "")))
        .find(|(k, _)| *k == "format")
        .map(|(_, v)| v.to_ascii_lowercase())
}

/// Does the Accept header prefer `text/csv` to `application/json`? Media ranges are compared
/// by their q value, ties by order; `*/*` and absent headers mean JSON.
pub fn accept_prefers_csv(headers: &HeaderMap) -> bool {
    let Some(accept) = headers.get(header::ACCEPT).and_then(|v| v.to_str().ok()) else {
        return false;
    };
    let mut csv: Option<(f64, usize)> = None;
    let mut json: Option<(f64, usize)> = None;
    for (pos, range) in accept.split(',').enumerate() {
        let mut it = range.split(';');
        let media = it.next().unwrap_or("").trim().to_ascii_lowercase();
        let q = it
            .filter_map(|p| p.trim().strip_prefix("q="))
            .filter_map(|v| v.trim().parse::<f64>().ok())
            .next()
            .unwrap_or(1.0);
        match media.as_str() {
            "text/csv" => csv = Some((q, pos)),
            "application/json" => json = Some((q, pos)),
            _ => {}
        }
    }
    match (csv, json) {
        (Some((qc, _)), None) => qc > 0.0,
        (Some((qc, pc)), Some((qj, pj))) => qc > qj || (qc == qj && qc > 0.0 && pc < pj),
        _ => false,
    }
}

/// Does a request for a route that answers both ask for CSV? `?format=csv|json` wins (any other
/// value is a 400 naming `format`), then an `Accept` header preferring `text/csv`, else JSON.
pub fn wants_csv(q: &QueryParams, headers: &HeaderMap) -> Result<bool, ApiError> {
    match q.one_of("format", &["csv", "json"])? {
        Some(f) => Ok(f == "csv"),
        None => Ok(accept_prefers_csv(headers)),
    }
}

/// Middleware: send a CSV request for a result route to its export table.
pub async fn negotiate(mut req: Request, next: Next) -> Response {
    if matches!(*req.method(), Method::GET | Method::HEAD) {
        if let Some(target) = export_path(req.uri().path()) {
            let format = format_param(req.uri().query());
            let to_export = match format.as_deref() {
                Some("json") | Some("") => false,
                // csv, or a value the export handler will refuse with the field named
                Some(_) => true,
                None => accept_prefers_csv(req.headers()),
            };
            if to_export {
                let pq = match req.uri().query() {
                    Some(q) => format!("{target}?{q}"),
                    None => target,
                };
                if let Ok(uri) = pq.parse::<Uri>() {
                    *req.uri_mut() = uri;
                }
            }
        }
    }
    next.run(req).await
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::http::HeaderValue;

    fn accept(v: &str) -> HeaderMap {
        let mut h = HeaderMap::new();
        h.insert(header::ACCEPT, HeaderValue::from_str(v).unwrap());
        h
    }

    #[test]
    fn result_paths_map_to_their_tables() {
        assert_eq!(
            export_path("/api/jobs/7").as_deref(),
            Some("/api/jobs/7/export/curve")
        );
        assert_eq!(
            export_path("/api/sweeps/3/curves").as_deref(),
            Some("/api/sweeps/3/export/curves")
        );
        assert_eq!(
            export_path("/api/studies/2").as_deref(),
            Some("/api/studies/2/export/errors")
        );
        assert_eq!(export_path("/api/jobs"), None);
        assert_eq!(export_path("/api/jobs/x"), None);
        assert_eq!(export_path("/api/jobs/7/events"), None);
    }

    #[test]
    fn accept_header_preference() {
        assert!(accept_prefers_csv(&accept("text/csv")));
        assert!(accept_prefers_csv(&accept("text/csv, application/json")));
        assert!(!accept_prefers_csv(&accept("application/json, text/csv")));
        assert!(accept_prefers_csv(&accept(
            "application/json;q=0.5, text/csv"
        )));
        assert!(!accept_prefers_csv(&accept("text/csv;q=0")));
        assert!(!accept_prefers_csv(&accept("*/*")));
        assert!(!accept_prefers_csv(&HeaderMap::new()));
        assert_eq!(format_param(Some("a=1&format=CSV")).as_deref(), Some("csv"));
        assert_eq!(format_param(Some("a=1")), None);
        assert_eq!(
            format_param(Some("format=json&format=csv")).as_deref(),
            Some("csv")
        );
    }
}
