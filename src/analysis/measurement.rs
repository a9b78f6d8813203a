//! Measurements a user uploads to validate the model against: a curve (`displacement_mm,force_n`
//! or `strain,stress_mpa`, optionally with a per-point uncertainty column such as `force_sd_n`)
//! or a table of a scalar metric against a test condition (`n50,initial_modulus_mpa`), together
//! with the test conditions under which it was measured (spec fields: test, n50, cracks,
//! adhesion, geometry, speed, temperature, ...).
//!
//! Files are read as labs write them ([`parse_csv`] with the `csv` crate, [`parse_xlsx`] with
//! `calamine`): byte-order mark, CRLF, quoted fields, `;` separators with decimal commas, units in
//! the names, in brackets or in a units row, a testing machine's preamble above the header.
//! Parsing is strict and every error names where the problem is: `line 7, column 2` for CSV
//! (sheet row and column for .xlsx), a JSON path (`conditions.n50`, `columns.force_n[3]`) for JSON. [`Measurement::plan`] turns a
//! measurement plus a model's effects into the engine [`Plan`] that reproduces its conditions.
//!
//! Uncertainty: a per-point column (absolute, in the measured quantity's unit), else a scalar
//! `uncertainty`, else an estimate from the scatter of the data itself: for a smooth curve with
//! independent noise of standard deviation s, the second difference y[k-1] - 2 y[k] + y[k+1] has
//! variance 6 s^2, so s^2 ~ mean(second difference^2) / 6 (a standard difference-based noise
//! estimator, e.g. Gasser, Sroka & Jennen-Steinmetz 1986). The source is recorded.

use crate::input::{parse_spec, EffectSpec, Plan, SpecError};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

/// Curve abscissae we accept (column names carry the unit).
pub const CURVE_X: &[&str] = &["displacement_mm", "strain"];
/// Curve ordinates we accept.
pub const CURVE_Y: &[&str] = &["force_n", "stress_mpa"];
/// Test conditions that may vary row by row in a table (numeric spec fields).
pub const TABLE_X: &[&str] = &[
    "n50",
    "temperature_c",
    "speed_mm_s",
    "interlayer_mm",
    "glass_mm",
    "length_mm",
    "width_mm",
];
/// Scalar results a table may hold (fields of the result metrics, plus the debonded length).
pub const TABLE_Y: &[&str] = &[
    "initial_modulus_mpa",
    "peak_stress_mpa",
    "peak_force_n",
    "peak_strain",
    "plateau_stress_mpa",
    "plateau_force_n",
    "failure_strain",
    "debonded_length_mm",
];

/// What was measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum MeasuredKind {
    /// A load curve: `y` against `x` along one test.
    Curve,
    /// One scalar per row, each row a test at a different value of the condition `x`.
    Table,
}

/// Where the per-point uncertainty came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum UncertaintySource {
    /// A per-point column of the upload.
    Column,
    /// A scalar `uncertainty` given with the upload.
    Given,
    /// Estimated from the scatter of the data (second differences).
    Estimated,
}

/// A validated measurement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Measurement {
    pub name: String,
    /// Spec fields of the test conditions (normalised names; no `effects`).
    pub conditions: Map<String, Value>,
    pub kind: MeasuredKind,
    /// Name of the abscissa column (e.g. `displacement_mm`, `n50`).
    pub x_name: String,
    /// Name of the measured quantity (e.g. `force_n`, `initial_modulus_mpa`).
    pub y_name: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Standard uncertainty of each `y`, same unit, > 0.
    pub sd: Vec<f64>,
    pub uncertainty_source: UncertaintySource,
}

/// A parse error with its location: `line`/`column` for CSV (1-based), `field` for JSON.
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
#[error("{}{message}", location(.line, .column, .field))]
pub struct MeasurementError {
    pub line: Option<usize>,
    pub column: Option<usize>,
    pub field: Option<String>,
    pub message: String,
}

fn location(line: &Option<usize>, column: &Option<usize>, field: &Option<String>) -> String {
    match (line, column, field) {
        (Some(l), Some(c), _) => format!("line {l}, column {c}: "),
        (Some(l), None, _) => format!("line {l}: "),
        (None, _, Some(f)) if !f.is_empty() => format!("{f}: "),
        _ => String::new(),
    }
}

impl MeasurementError {
    fn at(line: usize, column: Option<usize>, message: impl Into<String>) -> Self {
        MeasurementError {
            line: Some(line),
            column,
            field: None,
            message: message.into(),
        }
    }
    fn field(field: impl Into<String>, message: impl Into<String>) -> Self {
        MeasurementError {
            line: None,
            column: None,
            field: Some(field.into()),
            message: message.into(),
        }
    }
}

/// Column layout found in a header.
struct Layout {
    kind: MeasuredKind,
    x: (usize, String),
    y: (usize, String),
    sd: Option<usize>,
}

/// Names accepted for the uncertainty of `y` (`force_n` -> `force_sd_n`, `force_n_sd`, `sd`).
fn sd_names(y: &str) -> Vec<String> {
    let mut v = vec![
        format!("{y}_sd"),
        "sd".to_string(),
        "uncertainty".to_string(),
    ];
    if let Some(pos) = y.rfind('_') {
        let (base, unit) = (&y[..pos], &y[pos + 1..]);
        v.insert(0, format!("{base}_sd_{unit}"));
    } else {
        v.insert(0, format!("{y}_sd"));
    }
    v
}

/// Find x, y and the optional uncertainty column among the header names.
fn layout(names: &[String]) -> Result<Layout, (usize, String)> {
    let find = |set: &[&str]| names.iter().position(|n| set.contains(&n.as_str()));
    let (kind, xi, yi) = if let (Some(xi), Some(yi)) = (find(CURVE_X), find(CURVE_Y)) {
        (MeasuredKind::Curve, xi, yi)
    } else if let (Some(xi), Some(yi)) = (find(TABLE_X), find(TABLE_Y)) {
        (MeasuredKind::Table, xi, yi)
    } else {
        return Err((
            0,
            format!(
                "header must name an abscissa and a measured quantity with units: a curve ({} with {}) or a table ({} with {}); got {}",
                CURVE_X.join("|"),
                CURVE_Y.join("|"),
                TABLE_X.join("|"),
                TABLE_Y.join("|"),
                names.join(",")
            ),
        ));
    };
    let y = names[yi].clone();
    let sd = sd_names(&y)
        .iter()
        .find_map(|s| names.iter().position(|n| n == s));
    for (k, n) in names.iter().enumerate() {
        if k != xi && k != yi && Some(k) != sd {
            return Err((
                k,
                format!(
                    "unexpected column `{n}`; expected {}, {} and optionally {}",
                    names[xi],
                    y,
                    sd_names(&y)[0]
                ),
            ));
        }
    }
    Ok(Layout {
        kind,
        x: (xi, names[xi].clone()),
        y: (yi, y),
        sd,
    })
}

/// Columns parsed from CSV or JSON, before conditions are attached.
#[derive(Debug, Clone)]
pub struct Columns {
    pub kind: MeasuredKind,
    pub x_name: String,
    pub y_name: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub sd: Option<Vec<f64>>,
}

/// One row of cells as read from a file: its 1-based line (CSV) or sheet row (spreadsheet), the
/// 1-based column of its first cell, and the cells, trimmed.
struct RawRow {
    line: usize,
    col0: usize,
    cells: Vec<String>,
}

impl RawRow {
    fn err(&self, cell: Option<usize>, message: impl Into<String>) -> MeasurementError {
        MeasurementError::at(self.line, cell.map(|k| self.col0 + k), message)
    }
    fn is_blank(&self) -> bool {
        self.cells.iter().all(|c| c.is_empty())
    }
    /// Cells without the trailing empty ones (spreadsheet exports often end rows with `;`).
    fn trimmed(&self) -> &[String] {
        let n = self
            .cells
            .iter()
            .rposition(|c| !c.is_empty())
            .map_or(0, |k| k + 1);
        &self.cells[..n]
    }
}

/// Header spellings of testing-machine exports mapped to our names (after units are attached).
const ALIASES: &[(&str, &str)] = &[
    ("load_n", "force_n"),
    ("standard_force_n", "force_n"),
    ("extension_mm", "displacement_mm"),
    ("standard_travel_mm", "displacement_mm"),
    ("crosshead_displacement_mm", "displacement_mm"),
];

/// Normalise a unit as written in a header or units row: `[N]`, `(mm)`, `MPa`, `N/mm²`, `-`.
fn norm_unit(u: &str) -> String {
    let u = u
        .trim()
        .trim_matches(|c| "()[]{}".contains(c))
        .trim()
        .to_lowercase();
    match u.as_str() {
        "" | "-" | "1" | "mm/mm" => String::new(),
        "n/mm²" | "n/mm2" | "n/mm^2" => "mpa".into(),
        "°c" | "degc" | "deg c" | "celsius" => "c".into(),
        "%" => "pct".into(),
        _ => snake(&u),
    }
}

/// Lower-case, non-alphanumeric runs to `_`, trimmed of `_`.
fn snake(s: &str) -> String {
    let mut out = String::new();
    for ch in s.trim().to_lowercase().chars() {
        if ch.is_alphanumeric() {
            out.push(ch);
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    out.trim_matches('_').to_string()
}

/// Split a header cell into (name, unit given in brackets): `Force (N)` -> (`force`, Some(`n`)).
fn split_header_cell(cell: &str) -> (String, Option<String>) {
    let c = cell.trim();
    if let Some(close) = c.chars().last().filter(|ch| *ch == ')' || *ch == ']') {
        let open = if close == ')' { '(' } else { '[' };
        if let Some(p) = c.rfind(open) {
            return (snake(&c[..p]), Some(norm_unit(&c[p..])));
        }
    }
    (snake(c), None)
}

fn is_known(name: &str) -> bool {
    CURVE_X.contains(&name)
        || CURVE_Y.contains(&name)
        || TABLE_X.contains(&name)
        || TABLE_Y.contains(&name)
}

fn alias(name: String) -> String {
    ALIASES
        .iter()
        .find(|(from, _)| *from == name)
        .map_or(name, |(_, to)| to.to_string())
}

/// A units row: at least one non-empty cell and no cell that reads as a number.
fn is_units_row(row: &RawRow, decimal_comma: bool) -> bool {
    !row.is_blank()
        && row
            .cells
            .iter()
            .all(|c| c.is_empty() || parse_number(c, decimal_comma).is_none())
}

/// Column names of a header row, with units taken from brackets in the header or from the units
/// row below it. Returns the names, whether the next row is a units row, and the first
/// contradiction between a unit already in a header name and the units row (an error only if
/// this row turns out to be the header).
fn header_names(
    rows: &[RawRow],
    i: usize,
    decimal_comma: bool,
) -> (Vec<String>, bool, Option<MeasurementError>) {
    let head = &rows[i];
    let units = rows.get(i + 1).filter(|r| is_units_row(r, decimal_comma));
    let mut conflict = None;
    let mut names = Vec::new();
    for (k, cell) in head.trimmed().iter().enumerate() {
        let (base, bracket) = split_header_cell(cell);
        let row_unit = units
            .and_then(|u| u.cells.get(k).map(|c| (u, c)))
            .map(|(u, c)| (u, c, norm_unit(c)))
            .filter(|(_, _, n)| !n.is_empty());
        let name = match (bracket, row_unit) {
            (Some(b), _) if !b.is_empty() => format!("{base}_{b}"),
            // the header already names its unit (`force_n`): the units row must agree
            (_, Some((u_row, raw, u))) if is_known(&alias(base.clone())) => {
                if !base.ends_with(&format!("_{u}")) && conflict.is_none() {
                    conflict = Some(u_row.err(
                        Some(k),
                        format!(
                            "units row says `{raw}` but the header `{cell}` is in {}",
                            base.rsplit('_').next().unwrap_or("")
                        ),
                    ));
                }
                base
            }
            (_, Some((_, _, u))) => format!("{base}_{u}"),
            _ => base,
        };
        names.push(alias(name));
    }
    (names, units.is_some(), conflict)
}

/// A number as labs write it: `1.5`, `1,5` when the separator is not a comma, `1e-3`.
fn parse_number(cell: &str, decimal_comma: bool) -> Option<f64> {
    let c = cell.trim();
    if let Ok(v) = c.parse::<f64>() {
        return Some(v);
    }
    if decimal_comma && c.matches(',').count() == 1 && !c.contains('.') {
        return c.replace(',', ".").parse().ok();
    }
    None
}

/// The header: the first row whose names form a valid layout (rows above it are a preamble,
/// where testing machines write the specimen, date and speed - even `Temperature (°C);23`); when
/// no row does, the first row naming any known column, so its error can be reported. Returns its
/// index, names, whether a units row follows it, and whether the layout is valid.
type Header = (usize, Vec<String>, bool, bool);
fn find_header(rows: &[RawRow], decimal_comma: bool) -> Result<Option<Header>, MeasurementError> {
    let mut first_known = None;
    for i in 0..rows.len() {
        let (names, units, conflict) = header_names(rows, i, decimal_comma);
        if layout(&names).is_ok() {
            return match conflict {
                Some(e) => Err(e),
                None => Ok(Some((i, names, units, true))),
            };
        }
        if first_known.is_none() && names.iter().any(|n| is_known(n)) {
            first_known = Some((i, names, units, false));
        }
    }
    Ok(first_known)
}

/// Parse rows of cells (from CSV or a spreadsheet): any preamble, a header row of names with
/// units (in the names, in brackets, or in a units row below), then numeric rows.
fn parse_rows(rows: Vec<RawRow>, decimal_comma: bool) -> Result<Columns, MeasurementError> {
    let rows: Vec<RawRow> = rows.into_iter().filter(|r| !r.is_blank()).collect();
    if rows.is_empty() {
        return Err(MeasurementError::at(
            1,
            None,
            "empty file: expected a header row such as `displacement_mm,force_n`",
        ));
    }
    let (hi, names, has_units, _) = match find_header(&rows, decimal_comma)? {
        Some(h) => h,
        // no row names a known column: report the first row's names against the expected ones
        None => (0, header_names(&rows, 0, decimal_comma).0, false, false),
    };
    let hrow = &rows[hi];
    let lay = layout(&names).map_err(|(c, m)| hrow.err(Some(c), m))?;
    let data = &rows[hi + 1 + usize::from(has_units)..];
    let (mut x, mut y, mut sd) = (vec![], vec![], vec![]);
    for row in data {
        let cells = row.trimmed();
        if cells.len() != names.len() {
            return Err(row.err(
                None,
                format!("expected {} values, found {}", names.len(), cells.len()),
            ));
        }
        let num = |k: usize| -> Result<f64, MeasurementError> {
            let v = parse_number(&cells[k], decimal_comma).ok_or_else(|| {
                row.err(
                    Some(k),
                    format!("`{}` is not a number (column {})", cells[k], names[k]),
                )
            })?;
            if !v.is_finite() {
                return Err(row.err(Some(k), format!("{} must be finite", names[k])));
            }
            Ok(v)
        };
        x.push(num(lay.x.0)?);
        y.push(num(lay.y.0)?);
        if let Some(s) = lay.sd {
            let v = num(s)?;
            if v <= 0.0 {
                return Err(row.err(
                    Some(s),
                    format!("uncertainty {} must be > 0, got {v}", names[s]),
                ));
            }
            sd.push(v);
        }
    }
    finish_columns(lay, x, y, sd).map_err(|(k, m)| {
        // report the line of the offending data row (the header's when there is none)
        data.get(k).unwrap_or(hrow).err(None, m)
    })
}

/// Read CSV records with one delimiter; `#` lines are comments, fields are trimmed.
fn csv_rows(text: &str, delimiter: u8) -> Result<Vec<RawRow>, MeasurementError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .delimiter(delimiter)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    // Lines from byte offsets: after a CRLF the reader's record position sits on the `\n` (and
    // its own line counter lags), so skip line ends before counting the newlines above.
    let bytes = text.as_bytes();
    let line_at = |byte: u64| {
        let mut b = (byte as usize).min(bytes.len());
        while b < bytes.len() && (bytes[b] == b'\r' || bytes[b] == b'\n') {
            b += 1;
        }
        1 + bytes[..b].iter().filter(|&&c| c == b'\n').count()
    };
    let mut rows = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(1, |p| line_at(p.byte()));
            MeasurementError::at(line, None, format!("unreadable CSV: {e}"))
        })?;
        let line = rec.position().map_or(rows.len() + 1, |p| line_at(p.byte()));
        rows.push(RawRow {
            line,
            col0: 1,
            cells: rec.iter().map(str::to_string).collect(),
        });
    }
    Ok(rows)
}

/// Parse CSV text as labs write it: an optional byte-order mark, LF or CRLF line ends, quoted
/// fields, `,` `;` or tab separators (with `;` or tab, decimal commas such as `0,5` are read as
/// 0.5), an optional preamble above the header (testing-machine exports), units in the header
/// names (`force_n`), in brackets (`Force [N]`) or in a units row under the header, blank lines
/// and `#` comment lines skipped. Errors give the file's line and column.
pub fn parse_csv(text: &str) -> Result<Columns, MeasurementError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    // The separator is the one under which a header naming the most known columns is found
    // (a `;` file read with `,` leaves its header in one cell, which names nothing).
    let mut best: Option<(usize, u8)> = None;
    for delim in [b',', b';', b'\t'] {
        let rows: Vec<RawRow> = csv_rows(text, delim)?
            .into_iter()
            .filter(|r| !r.is_blank())
            .collect();
        // a valid layout outranks any count of known names
        let known = match find_header(&rows, delim != b',') {
            Ok(Some((_, _, _, true))) => usize::MAX,
            Ok(Some((_, names, _, false))) => names.iter().filter(|n| is_known(n)).count(),
            Ok(None) => 0,
            Err(_) => 1, // a header was found, its units row disagrees: reported below
        };
        if best.is_none_or(|(n, _)| known > n) {
            best = Some((known, delim));
        }
    }
    let delim = best.map_or(b',', |(_, d)| d);
    parse_rows(csv_rows(text, delim)?, delim != b',')
}

/// Parse the first worksheet of an `.xlsx` workbook, laid out as a CSV file would be (preamble,
/// header, optional units row, numbers). Errors give the sheet's row and column (1-based).
pub fn parse_xlsx(bytes: &[u8]) -> Result<Columns, MeasurementError> {
    use calamine::{Data, Reader, Xlsx};
    let file_err = |m: String| MeasurementError::field("file", m);
    let mut wb = Xlsx::new(std::io::Cursor::new(bytes))
        .map_err(|e| file_err(format!("not a readable .xlsx workbook: {e}")))?;
    let range = wb
        .worksheet_range_at(0)
        .ok_or_else(|| file_err("the workbook has no worksheet".into()))?
        .map_err(|e| file_err(format!("cannot read the first worksheet: {e}")))?;
    let (r0, c0) = range.start().unwrap_or((0, 0));
    let rows = range
        .rows()
        .enumerate()
        .map(|(i, cells)| RawRow {
            line: r0 as usize + i + 1,
            col0: c0 as usize + 1,
            cells: cells
                .iter()
                .map(|c| match c {
                    Data::Int(v) => v.to_string(),
                    Data::Float(v) => v.to_string(),
                    Data::String(s) => s.trim().to_string(),
                    Data::Bool(b) => b.to_string(),
                    Data::Empty => String::new(),
                    other => other.to_string(),
                })
                .collect(),
        })
        .collect();
    parse_rows(rows, true)
}

/// Parse an uploaded file: `.xlsx` when it starts with the zip signature, else UTF-8 CSV.
pub fn parse_bytes(bytes: &[u8]) -> Result<Columns, MeasurementError> {
    if bytes.starts_with(b"PK\x03\x04") {
        return parse_xlsx(bytes);
    }
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = 1 + bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        MeasurementError::at(
            line,
            None,
            format!("the file is not UTF-8 text ({e}); save it as CSV UTF-8 or .xlsx"),
        )
    })?;
    parse_csv(text)
}

/// Parse JSON columns: `{"displacement_mm": [..], "force_n": [..], "force_sd_n": [..]?}`.
pub fn parse_json_columns(v: &Value, path: &str) -> Result<Columns, MeasurementError> {
    let obj = v.as_object().ok_or_else(|| {
        MeasurementError::field(path, "must be an object of equal-length number arrays")
    })?;
    let names: Vec<String> = obj.keys().cloned().collect();
    let lay = layout(&names).map_err(|(c, m)| {
        MeasurementError::field(
            format!("{path}.{}", names.get(c).cloned().unwrap_or_default()),
            m,
        )
    })?;
    let col = |name: &str| -> Result<Vec<f64>, MeasurementError> {
        let arr = obj[name].as_array().ok_or_else(|| {
            MeasurementError::field(format!("{path}.{name}"), "must be an array of numbers")
        })?;
        arr.iter()
            .enumerate()
            .map(|(k, e)| {
                e.as_f64().filter(|f| f.is_finite()).ok_or_else(|| {
                    MeasurementError::field(
                        format!("{path}.{name}[{k}]"),
                        format!("must be a finite number, got {e}"),
                    )
                })
            })
            .collect()
    };
    let x = col(&lay.x.1)?;
    let y = col(&lay.y.1)?;
    let sd = match lay.sd {
        Some(s) => {
            let c = col(&names[s])?;
            if let Some(k) = c.iter().position(|&v| v <= 0.0) {
                return Err(MeasurementError::field(
                    format!("{path}.{}[{k}]", names[s]),
                    "uncertainty must be > 0",
                ));
            }
            c
        }
        None => vec![],
    };
    if x.len() != y.len() || (!sd.is_empty() && sd.len() != x.len()) {
        return Err(MeasurementError::field(
            path,
            format!(
                "columns differ in length ({} {}, {} {})",
                x.len(),
                lay.x.1,
                y.len(),
                lay.y.1
            ),
        ));
    }
    let xn = lay.x.1.clone();
    finish_columns(lay, x, y, sd)
        .map_err(|(row, m)| MeasurementError::field(format!("{path}.{xn}[{row}]"), m))
}

/// Checks shared by both formats; errors carry the data-row index.
fn finish_columns(
    lay: Layout,
    x: Vec<f64>,
    y: Vec<f64>,
    sd: Vec<f64>,
) -> Result<Columns, (usize, String)> {
    let min_rows = if lay.kind == MeasuredKind::Curve {
        3
    } else {
        1
    };
    if x.len() < min_rows {
        return Err((
            x.len().saturating_sub(1),
            format!("need at least {min_rows} data rows, found {}", x.len()),
        ));
    }
    if lay.kind == MeasuredKind::Curve {
        if let Some(k) = x.iter().position(|&v| v < 0.0) {
            return Err((k, format!("{} must be >= 0, got {}", lay.x.1, x[k])));
        }
        if let Some(k) = (1..x.len()).find(|&k| x[k] <= x[k - 1]) {
            return Err((
                k,
                format!(
                    "{} must increase from row to row ({} after {})",
                    lay.x.1,
                    x[k],
                    x[k - 1]
                ),
            ));
        }
    }
    Ok(Columns {
        kind: lay.kind,
        x_name: lay.x.1,
        y_name: lay.y.1,
        x,
        y,
        sd: if sd.is_empty() { None } else { Some(sd) },
    })
}

/// Normalise and validate the test conditions: aliases (`speed` -> `speed_mm_s`, `temperature`
/// -> `temperature_c`, `geometry` {length_mm, width_mm, interlayer_mm, glass_mm} flattened), then
/// the spec parser checks every field. Errors carry `conditions.<field>`.
pub fn normalise_conditions(v: &Value) -> Result<Map<String, Value>, MeasurementError> {
    let obj = v.as_object().ok_or_else(|| {
        MeasurementError::field(
            "conditions",
            "must be an object of spec fields, e.g. {\"test\": \"mtct\", \"n50\": 45}",
        )
    })?;
    let mut out = Map::new();
    for (k, val) in obj {
        match k.as_str() {
            "speed" => {
                out.insert("speed_mm_s".into(), val.clone());
            }
            "temperature" => {
                out.insert("temperature_c".into(), val.clone());
            }
            "geometry" => {
                let g = val.as_object().ok_or_else(|| {
                    MeasurementError::field(
                        "conditions.geometry",
                        "must be an object: length_mm, width_mm, interlayer_mm, glass_mm",
                    )
                })?;
                for (gk, gv) in g {
                    if ![
                        "length_mm",
                        "width_mm",
                        "interlayer_mm",
                        "glass_mm",
                        "crack_x_mm",
                    ]
                    .contains(&gk.as_str())
                    {
                        return Err(MeasurementError::field(format!("conditions.geometry.{gk}"), "unknown geometry field; known: length_mm, width_mm, interlayer_mm, glass_mm, crack_x_mm"));
                    }
                    out.insert(gk.clone(), gv.clone());
                }
            }
            "effects" => {
                return Err(MeasurementError::field(
                    "conditions.effects",
                    "effects belong to the model, not to the measurement conditions",
                ))
            }
            _ => {
                out.insert(k.clone(), val.clone());
            }
        }
    }
    if !out.contains_key("test") {
        return Err(MeasurementError::field(
            "conditions.test",
            "missing: the test (\"ut\", \"tct\" or \"mtct\")",
        ));
    }
    parse_spec(&Value::Object(out.clone())).map_err(|e| {
        MeasurementError::field(
            format!("conditions.{}", e.field).trim_end_matches('.'),
            e.message,
        )
    })?;
    Ok(out)
}

impl Measurement {
    /// Attach conditions and uncertainty to parsed columns.
    pub fn new(
        name: &str,
        conditions: Map<String, Value>,
        cols: Columns,
        uncertainty: Option<f64>,
    ) -> Result<Self, MeasurementError> {
        let name = name.trim();
        if name.is_empty() {
            return Err(MeasurementError::field("name", "must not be empty"));
        }
        if cols.kind == MeasuredKind::Table && conditions.contains_key(&cols.x_name) {
            return Err(MeasurementError::field(
                format!("conditions.{}", cols.x_name),
                "varies row by row in the table; do not give it in the conditions",
            ));
        }
        let (sd, src) = match (cols.sd, uncertainty) {
            (Some(s), _) => (s, UncertaintySource::Column),
            (None, Some(u)) if u.is_finite() && u > 0.0 => {
                (vec![u; cols.y.len()], UncertaintySource::Given)
            }
            (None, Some(u)) => {
                return Err(MeasurementError::field(
                    "uncertainty",
                    format!("must be a finite number > 0, got {u}"),
                ))
            }
            (None, None) => {
                let s = scatter_sd(&cols.y).ok_or_else(|| {
                    MeasurementError::field("uncertainty", "cannot estimate the uncertainty from fewer than 5 points or from noise-free data; give an uncertainty column or a scalar `uncertainty`")
                })?;
                (vec![s; cols.y.len()], UncertaintySource::Estimated)
            }
        };
        let m = Measurement {
            name: name.to_string(),
            conditions,
            kind: cols.kind,
            x_name: cols.x_name,
            y_name: cols.y_name,
            x: cols.x,
            y: cols.y,
            sd,
            uncertainty_source: src,
        };
        // every row must give a valid plan (e.g. a table's n50 values in range)
        for row in 0..m.rows() {
            m.plan(&[], row).map_err(|e| {
                MeasurementError::field(
                    format!("row {} ({}): {}", row + 1, m.x_name, e.field),
                    e.message,
                )
            })?;
        }
        Ok(m)
    }

    /// Number of simulations needed: 1 for a curve, one per row for a table.
    pub fn rows(&self) -> usize {
        match self.kind {
            MeasuredKind::Curve => 1,
            MeasuredKind::Table => self.x.len(),
        }
    }

    /// The engine plan for simulation `row` (0 for a curve) with the model's effects. The run
    /// goes 2 % past the last measured point unless the conditions set `displacement_mm`;
    /// snapshots are off (only the curve is compared).
    pub fn plan(&self, effects: &[EffectSpec], row: usize) -> Result<Plan, SpecError> {
        let mut spec = self.conditions.clone();
        if self.kind == MeasuredKind::Table {
            spec.insert(self.x_name.clone(), Value::from(self.x[row]));
        }
        spec.insert(
            "effects".into(),
            serde_json::to_value(effects).map_err(|e| SpecError::new("effects", e.to_string()))?,
        );
        spec.entry("snapshots").or_insert(Value::from(0));
        if self.kind == MeasuredKind::Curve && !spec.contains_key("displacement_mm") {
            let last = self.x.last().copied().unwrap_or(0.0);
            let disp = if self.x_name == "strain" {
                let probe = parse_spec(&Value::Object(spec.clone()))?;
                // UT strain is true strain ln(L/L0); TCT/MTCT nominal
                if probe.test == crate::input::TestKind::Ut {
                    probe.gauge_length_mm() * last.exp_m1()
                } else {
                    probe.gauge_length_mm() * last
                }
            } else {
                last
            };
            spec.insert(
                "displacement_mm".into(),
                Value::from((disp * 1.02).max(1e-3)),
            );
        }
        parse_spec(&Value::Object(spec))
    }

    /// Short description of the conditions, e.g. `mtct, N50 20, aligned, calibrated`.
    pub fn conditions_label(&self, row: Option<usize>) -> String {
        let mut parts = vec![];
        let get = |k: &str| {
            self.conditions.get(k).map(|v| match v.as_f64() {
                Some(f) => fmt_num(f),
                None => v.to_string().trim_matches('"').to_string(),
            })
        };
        parts.push(get("test").unwrap_or_default());
        let n50 = if self.kind == MeasuredKind::Table && self.x_name == "n50" {
            row.map(|r| fmt_num(self.x[r]))
        } else {
            get("n50")
        };
        if let Some(n) = n50 {
            parts.push(format!("N50 {n}"));
        }
        for k in ["cracks", "adhesion"] {
            if let Some(v) = get(k) {
                parts.push(v);
            }
        }
        if let Some(t) = get("temperature_c") {
            parts.push(format!("{t} degC"));
        }
        if self.kind == MeasuredKind::Table && self.x_name != "n50" {
            if let Some(r) = row {
                parts.push(format!("{} {}", self.x_name, fmt_num(self.x[r])));
            }
        }
        parts.join(", ")
    }
}

pub(crate) fn fmt_num(v: f64) -> String {
    if v == v.round() && v.abs() < 1e9 {
        format!("{v:.0}")
    } else {
        format!("{v:.3}")
    }
}

/// Noise standard deviation from second differences: s^2 = mean((y[k-1] - 2y[k] + y[k+1])^2) / 6.
pub fn scatter_sd(y: &[f64]) -> Option<f64> {
    if y.len() < 5 {
        return None;
    }
    let d2: Vec<f64> = y.windows(3).map(|w| w[0] - 2.0 * w[1] + w[2]).collect();
    let s = (d2.iter().map(|d| d * d).sum::<f64>() / d2.len() as f64 / 6.0).sqrt();
    (s.is_finite() && s > 0.0).then_some(s)
}

/// Parse a whole upload in JSON form:
/// `{"name", "conditions": {...}, "csv": "..."}` or `{"name", "conditions", "columns": {...}}`,
/// with an optional scalar `"uncertainty"`.
pub fn parse_upload_json(v: &Value) -> Result<Measurement, MeasurementError> {
    let obj = v.as_object().ok_or_else(|| {
        MeasurementError::field(
            "",
            "body must be a JSON object with name, conditions and csv or columns",
        )
    })?;
    for k in obj.keys() {
        if !["name", "conditions", "csv", "columns", "uncertainty"].contains(&k.as_str()) {
            return Err(MeasurementError::field(
                k.clone(),
                "unknown field; known: name, conditions, csv, columns, uncertainty",
            ));
        }
    }
    let name = obj
        .get("name")
        .and_then(|n| n.as_str())
        .ok_or_else(|| MeasurementError::field("name", "missing or not a string"))?;
    let cond = normalise_conditions(obj.get("conditions").ok_or_else(|| {
        MeasurementError::field(
            "conditions",
            "missing: the test conditions, e.g. {\"test\": \"mtct\", \"n50\": 45}",
        )
    })?)?;
    let cols = match (obj.get("csv"), obj.get("columns")) {
        (Some(c), None) => parse_csv(
            c.as_str()
                .ok_or_else(|| MeasurementError::field("csv", "must be a string of CSV text"))?,
        )?,
        (None, Some(c)) => parse_json_columns(c, "columns")?,
        _ => {
            return Err(MeasurementError::field(
                "csv",
                "give exactly one of `csv` (text) or `columns` (arrays)",
            ))
        }
    };
    let unc = match obj.get("uncertainty") {
        None | Some(Value::Null) => None,
        Some(u) => Some(
            u.as_f64()
                .ok_or_else(|| MeasurementError::field("uncertainty", "must be a number"))?,
        ),
    };
    Measurement::new(name, cond, cols, unc)
}

/// A three-point force-displacement curve (0.5 / 1 / 1.5 mm, sd 0.1 N) under `conditions`,
/// for the other analysis modules' unit tests.
#[cfg(test)]
pub(crate) fn test_curve(name: &str, conditions: &Value) -> Measurement {
    let cols = Columns {
        kind: MeasuredKind::Curve,
        x_name: "displacement_mm".into(),
        y_name: "force_n".into(),
        x: vec![0.5, 1.0, 1.5],
        y: vec![1.0, 2.0, 3.0],
        sd: Some(vec![0.1; 3]),
    };
    Measurement::new(name, normalise_conditions(conditions).unwrap(), cols, None).unwrap()
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn cond() -> Map<String, Value> {
        normalise_conditions(
            &json!({"test": "mtct", "n50": 20, "resolution": "coarse", "speed": 200}),
        )
        .unwrap()
    }

    #[test]
    fn csv_curve_with_uncertainty() {
        let c = parse_csv("displacement_mm,force_n,force_sd_n\n0.5,10,1\n1.0,20,1\n1.5,25,1.5\n")
            .unwrap();
        assert_eq!(c.kind, MeasuredKind::Curve);
        assert_eq!(c.y, vec![10.0, 20.0, 25.0]);
        let m = Measurement::new("a", cond(), c, None).unwrap();
        assert_eq!(m.uncertainty_source, UncertaintySource::Column);
        let p = m.plan(&[], 0).unwrap();
        assert!((p.displacement_mm - 1.53).abs() < 1e-9);
        assert_eq!(p.speed_mm_s, 200.0);
    }

    #[test]
    fn csv_errors_name_line_and_column() {
        let e = parse_csv("displacement_mm,force_n\n0.5,10\n1.0,abc\n").unwrap_err();
        assert_eq!((e.line, e.column), (Some(3), Some(2)));
        assert!(e.to_string().starts_with("line 3, column 2:"), "{e}");
        let e = parse_csv("displacement_mm,force_n\n0.5,10\n1.0\n").unwrap_err();
        assert_eq!(e.line, Some(3));
        let e = parse_csv("time_s,force_n\n0.5,10\n").unwrap_err();
        assert_eq!((e.line, e.column), (Some(1), Some(1)));
        let e = parse_csv("displacement_mm,force_n,colour\n").unwrap_err();
        assert_eq!(e.column, Some(3));
        let e = parse_csv("displacement_mm,force_n\n0.5,10\n0.4,12\n0.6,13\n").unwrap_err();
        assert_eq!(e.line, Some(3), "{e}");
    }

    #[test]
    fn table_and_conditions() {
        let c = parse_csv("n50;initial_modulus_mpa\n10;60\n45;40\n").unwrap();
        assert_eq!(c.kind, MeasuredKind::Table);
        let m = Measurement::new(
            "t",
            normalise_conditions(&json!({"test": "mtct", "displacement_mm": 3})).unwrap(),
            c,
            Some(2.0),
        )
        .unwrap();
        assert_eq!(m.plan(&[], 1).unwrap().n50, 45.0);
        let e = normalise_conditions(&json!({"test": "mtct", "n50": -1})).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("conditions.n50"));
        let e = normalise_conditions(&json!({"n50": 3})).unwrap_err();
        assert_eq!(e.field.as_deref(), Some("conditions.test"));
        let g = normalise_conditions(
            &json!({"test": "tct", "geometry": {"interlayer_mm": 1.52}, "temperature": 30}),
        )
        .unwrap();
        assert_eq!(g["interlayer_mm"], json!(1.52));
        assert_eq!(g["temperature_c"], json!(30));
    }

    #[test]
    fn csv_bom_crlf_and_quoted_fields() {
        let c = parse_csv(
            "\u{feff}\"displacement_mm\",\"force_n\"\r\n\"0.5\",\"10\"\r\n1.0,20\r\n1.5,25\r\n",
        )
        .unwrap();
        assert_eq!(
            (c.x_name.as_str(), c.y_name.as_str()),
            ("displacement_mm", "force_n")
        );
        assert_eq!(c.x, vec![0.5, 1.0, 1.5]);
        // a quoted preamble cell holding the separator does not shift the columns
        let c = parse_csv("\"Lab, room 2\",x\ndisplacement_mm,force_n\n0.5,10\n1,20\n2,\"30\"\n")
            .unwrap();
        assert_eq!(c.y, vec![10.0, 20.0, 30.0]);
        let e = parse_csv("displacement_mm,force_n\r\n0.5,10\r\n1.0,\"2x\"\r\n").unwrap_err();
        assert_eq!((e.line, e.column), (Some(3), Some(2)), "{e}");
    }

    #[test]
    fn csv_semicolons_with_decimal_commas() {
        let c = parse_csv("displacement_mm;force_n\n0,5;10,25\n1,0;20\n1,5;2,5e1\n").unwrap();
        assert_eq!(c.x, vec![0.5, 1.0, 1.5]);
        assert_eq!(c.y, vec![10.25, 20.0, 25.0]);
        let c = parse_csv("n50\tinitial_modulus_mpa\n10\t60,5\n").unwrap();
        assert_eq!(c.y, vec![60.5]);
        // with a comma separator a comma inside a number is not a decimal mark
        let e = parse_csv("displacement_mm,force_n\n0.5,\"10,5\"\n").unwrap_err();
        assert_eq!((e.line, e.column), (Some(2), Some(2)), "{e}");
        let e = parse_csv("displacement_mm;force_n\n0,5;10\n1,0;1,2,3\n").unwrap_err();
        assert_eq!((e.line, e.column), (Some(3), Some(2)), "{e}");
    }

    #[test]
    fn csv_units_row_and_bracketed_units() {
        let c = parse_csv("Displacement;Force\nmm;N\n0,5;10\n1,0;20\n1,5;25\n").unwrap();
        assert_eq!(
            (c.x_name.as_str(), c.y_name.as_str()),
            ("displacement_mm", "force_n")
        );
        assert_eq!(c.x.len(), 3);
        let c = parse_csv("Strain [-],Stress (N/mm²)\n0.01,1\n0.02,2\n0.03,2.5\n").unwrap();
        assert_eq!(
            (c.x_name.as_str(), c.y_name.as_str()),
            ("strain", "stress_mpa")
        );
        // a units row that agrees with the names is skipped, one that disagrees is an error
        let c = parse_csv("displacement_mm,force_n\nmm,N\n0.5,10\n1,20\n2,30\n").unwrap();
        assert_eq!(c.x, vec![0.5, 1.0, 2.0]);
        let e = parse_csv("displacement_mm,force_n\nmm,kN\n0.5,10\n1,20\n2,30\n").unwrap_err();
        assert_eq!((e.line, e.column), (Some(2), Some(2)), "{e}");
        assert!(e.message.contains("kN"), "{e}");
        // kN is not silently rescaled: it is an unknown column with the accepted names listed
        let e = parse_csv("Displacement;Force\nmm;kN\n0,5;10\n").unwrap_err();
        assert_eq!((e.line, e.column), (Some(1), Some(1)), "{e}");
    }

    #[test]
    fn csv_testing_machine_export_with_preamble() {
        let text = "Test report;MTCT 3\r\nOperator;A. Smith\r\nTemperature (°C);23\r\n\
                    Speed;200;mm/min\r\n\r\nStandard travel;Standard force;\r\nmm;N;\r\n\
                    0,000;0,00;\r\n0,100;12,50;\r\n0,200;24,75;\r\n0,300;x;\r\n";
        let e = parse_csv(text).unwrap_err();
        assert_eq!((e.line, e.column), (Some(11), Some(2)), "{e}");
        let c = parse_csv(&text.replace(";x;", ";30,1;")).unwrap();
        assert_eq!(
            (c.x_name.as_str(), c.y_name.as_str()),
            ("displacement_mm", "force_n")
        );
        assert_eq!(c.x, vec![0.0, 0.1, 0.2, 0.3]);
        assert_eq!(c.y[3], 30.1);
        // a failing row check (x must increase) still points at the file's line
        let e = parse_csv(&text.replace("0,300;x;", "0,150;30;")).unwrap_err();
        assert_eq!(e.line, Some(11), "{e}");
    }

    /// A minimal .xlsx workbook (inline strings, one sheet) written with the zip crate.
    fn xlsx(rows: &[&[&str]]) -> Vec<u8> {
        use std::io::Write;
        let mut sheet = String::from(
            r#"<?xml version="1.0" encoding="UTF-8"?><worksheet xmlns="http://schemas.openxmlformats.org/spreadsheetml/2006/main"><sheetData>"#,
        );
        for (r, row) in rows.iter().enumerate() {
            sheet += &format!(r#"<row r="{}">"#, r + 1);
            for (c, v) in row.iter().enumerate() {
                let cref = format!("{}{}", (b'A' + c as u8) as char, r + 1);
                if v.parse::<f64>().is_ok() {
                    sheet += &format!(r#"<c r="{cref}"><v>{v}</v></c>"#);
                } else if !v.is_empty() {
                    sheet += &format!(r#"<c r="{cref}" t="inlineStr"><is><t>{v}</t></is></c>"#);
                }
            }
            sheet += "</row>";
        }
        sheet += "</sheetData></worksheet>";
        let rel = "http://schemas.openxmlformats.org/officeDocument/2006/relationships";
        let parts = [
            (
                "[Content_Types].xml",
                r#"<?xml version="1.0" encoding="UTF-8"?><Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types"><Default Extension="rels" ContentType="application/vnd.openxmlformats-package.relationships+xml"/><Default Extension="xml" ContentType="application/xml"/><Override PartName="/xl/workbook.xml" ContentType="application/vnd.openxmlformats-officedocument.spreadsheetml.sheet.main+xml"/><Override PartName="/xl/worksheets/sheet1.xml" ContentType="application/vnd.openxmlformats-officedocument.spreadsheetml.worksheet+xml"/></Types>"#
                    .to_string(),
            ),
            (
                "_rels/.rels",
                format!(
                    r#"<?xml version="1.0" encoding="UTF-8"?><Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships"><Relationship Id="rId1" Type="{rel}/officeDocument" Target="xl/workbook.xml"/></Relationships>"#
                ),
            ),
            (
                "xl/workbook.xml",
                format!(
                    r#"<?xml version="1.0" encoding="UTF-8"?><workbook xmlns="http://schemas.openxmlformats.org/spreadsheetml/2006/main" xmlns:r="{rel}"><sheets><sheet name="Sheet1" sheetId="1" r:id="rId1"/></sheets></workbook>"#
                ),
            ),
            (
                "xl/_rels/workbook.xml.rels",
                format!(
                    r#"<?xml version="1.0" encoding="UTF-8"?><Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships"><Relationship Id="rId1" Type="{rel}/worksheet" Target="worksheets/sheet1.xml"/></Relationships>"#
                ),
            ),
            ("xl/worksheets/sheet1.xml", sheet),
        ];
        let mut z = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
        for (name, body) in parts {
            z.start_file(name, zip::write::SimpleFileOptions::default())
                .unwrap();
            z.write_all(body.as_bytes()).unwrap();
        }
        z.finish().unwrap().into_inner()
    }

    #[test]
    fn xlsx_sheet_with_preamble_and_units_row() {
        let book = xlsx(&[
            &["Specimen", "A1"],
            &[],
            &["Displacement", "Force"],
            &["mm", "N"],
            &["0.5", "10"],
            &["1", "20"],
            &["1.5", "25,5"],
        ]);
        let c = parse_bytes(&book).unwrap();
        assert_eq!(
            (c.x_name.as_str(), c.y_name.as_str()),
            ("displacement_mm", "force_n")
        );
        assert_eq!(c.x, vec![0.5, 1.0, 1.5]);
        assert_eq!(c.y, vec![10.0, 20.0, 25.5]);
        let bad = xlsx(&[
            &["displacement_mm", "force_n"],
            &["0.5", "10"],
            &["1", "ten"],
        ]);
        let e = parse_bytes(&bad).unwrap_err();
        assert_eq!((e.line, e.column), (Some(3), Some(2)), "{e}");
        let e = parse_bytes(b"PK\x03\x04 not a workbook").unwrap_err();
        assert_eq!(e.field.as_deref(), Some("file"), "{e}");
        let e = parse_bytes(b"displacement_mm,force_n\n0.5,\xff\n").unwrap_err();
        assert_eq!(e.line, Some(2), "{e}");
    }

    #[test]
    fn scatter_estimate_recovers_noise() {
        // smooth line plus alternating +-1: second differences are +-4, s^2 = 16/6
        let y: Vec<f64> = (0..50)
            .map(|k| 2.0 * k as f64 + if k % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        assert!((scatter_sd(&y).unwrap() - (16.0f64 / 6.0).sqrt()).abs() < 1e-9);
    }
}
