//! A sweep request as a parameter table: a base spec plus either a grid (every combination of
//! the listed values of any spec fields) or rows (one case per row, as yade-batch tables are
//! written: JSON objects or CSV text with field paths in the header), optionally times a seed
//! ensemble. Every case is validated by `crate::input::parse_spec`; errors name the grid entry
//! (`grid.n50[2]`), the row (`rows[3].seed`) or the base field (`base.resolution`).
//!
//! Field paths: a spec field (`speed_mm_s`), a nested one (`pvb.kratio`), or an effect
//! parameter `effects.<name>.<param>` (the effect is added to the base's `effects` if absent).
//! The paper's grid `{"n50": [..], "cracks": [..], "adhesion": [..]}` at the top level is kept
//! as shorthand for the same three grid fields (errors then read `n50[2]`, as before).

use crate::input::{parse_spec, Plan, SpecError};
use serde_json::{json, Map, Value};

/// Largest number of cases one sweep may expand to (seeds included).
pub const MAX_CASES: usize = 1000;

/// Largest ensemble size of `"seeds": k`.
pub const MAX_SEEDS: u64 = 100;

/// The top-level shorthand axes, in expansion order (outermost first).
pub const SHORTHAND: [&str; 3] = ["n50", "cracks", "adhesion"];

/// Top-level keys of a sweep request.
const KNOWN: [&str; 11] = [
    "name", "base", "grid", "rows", "table", "seeds", "executor", "slurm", "n50", "cracks",
    "adhesion",
];

/// One case of a sweep: the spec it runs, its plan, and its coordinates.
#[derive(Debug, Clone)]
pub struct Case {
    pub spec: Value,
    pub plan: Plan,
    /// The varied fields and this case's values (seed included when it varies).
    pub params: Map<String, Value>,
    /// The varied fields and values, seed included: `n50 10, cracks offset, seed 2`.
    pub label: String,
    /// The label without the seed: the ensemble group the case belongs to.
    pub group: String,
}

/// A validated, expanded sweep request (executor settings are read by the caller).
#[derive(Debug, Clone)]
pub struct Expanded {
    pub name: Option<String>,
    /// The varied field paths, in expansion order.
    pub varied: Vec<String>,
    pub cases: Vec<Case>,
}

/// One axis of a grid: a field path, its values and how errors name an entry.
struct Axis {
    path: String,
    values: Vec<Value>,
    /// `n50` (shorthand) or `grid.n50`.
    display: String,
}

/// Validate and expand a sweep request (see the module header).
pub fn expand(body: &Value) -> Result<Expanded, SpecError> {
    let obj = request_object(body)?;
    let name = match obj.get("name") {
        None | Some(Value::Null) => None,
        Some(Value::String(s)) => Some(s.clone()),
        Some(_) => return Err(SpecError::new("name", "must be a string")),
    };
    let mut base = match obj.get("base") {
        None | Some(Value::Null) => Map::new(),
        Some(Value::Object(m)) => m.clone(),
        Some(_) => return Err(SpecError::new("base", "must be an object of spec fields")),
    };
    base.entry("test").or_insert_with(|| json!("mtct"));

    let axes = grid_axes(obj)?;
    let rows = table_rows(obj)?;
    check_grid_or_rows(obj, &axes, &rows)?;
    let seeds = seed_count(obj)?;
    check_cases(obj, &axes, &rows, seeds)?;

    let (mut combos, mut varied) = combinations(&axes, &rows);
    if let Some(k) = seeds {
        combos = with_seeds(combos, &base, k)?;
        varied.push("seed".into());
    }

    let mut cases = Vec::with_capacity(combos.len());
    for combo in combos {
        cases.push(build_case(&base, &combo)?);
    }
    Ok(Expanded {
        name,
        varied,
        cases,
    })
}

/// The request as a JSON object with only known top-level fields.
fn request_object(body: &Value) -> Result<&Map<String, Value>, SpecError> {
    let obj = body.as_object().ok_or_else(|| {
        SpecError::new(
            "",
            "a sweep is a JSON object {name, base, grid | rows | table, seeds, executor}",
        )
    })?;
    if let Some(k) = obj.keys().find(|k| !KNOWN.contains(&k.as_str())) {
        return Err(SpecError::new(
            k.clone(),
            format!("unknown field; known: {}", KNOWN.join(", ")),
        ));
    }
    Ok(obj)
}

/// A grid or rows (a table), not both.
fn check_grid_or_rows(
    obj: &Map<String, Value>,
    axes: &[Axis],
    rows: &Option<Vec<Map<String, Value>>>,
) -> Result<(), SpecError> {
    if rows.is_some() && !axes.is_empty() {
        let k = if obj.contains_key("grid") {
            "grid"
        } else {
            &axes[0].display
        };
        return Err(SpecError::new(
            k,
            "give either a grid or rows (a table), not both",
        ));
    }
    Ok(())
}

/// `seeds` not together with a varied `seed`, and at most `MAX_CASES` cases; the error names
/// the field to change.
fn check_cases(
    obj: &Map<String, Value>,
    axes: &[Axis],
    rows: &Option<Vec<Map<String, Value>>>,
    seeds: Option<u64>,
) -> Result<(), SpecError> {
    if seeds.is_some() {
        let seed_varied = axes.iter().any(|a| a.path == "seed")
            || rows.iter().flatten().any(|r| r.contains_key("seed"));
        if seed_varied {
            return Err(SpecError::new(
                "seeds",
                "seeds and a varied `seed` field both set the packing seed: give one",
            ));
        }
    }
    let n_seeds = seeds.unwrap_or(1) as usize;
    let count = match rows {
        Some(r) => r.len(),
        None => axes.iter().map(|a| a.values.len()).product(),
    } * n_seeds;
    if count > MAX_CASES {
        let field = match (rows, axes.iter().max_by_key(|a| a.values.len())) {
            (Some(_), _) if obj.contains_key("rows") => "rows",
            (Some(_), _) => "table",
            (None, Some(a)) => a.display.as_str(),
            (None, None) => "seeds",
        };
        return Err(SpecError::new(
            field,
            format!("the sweep has {count} cases, more than the limit of {MAX_CASES}"),
        ));
    }
    Ok(())
}

/// One combination: (field path, value, how an error names it) per varied field.
type Combo = Vec<(String, Value, String)>;

/// Each combination of the rows or the grid as (field path, value, how an error names it), and
/// the varied field paths in first-seen order.
fn combinations(
    axes: &[Axis],
    rows: &Option<Vec<Map<String, Value>>>,
) -> (Vec<Combo>, Vec<String>) {
    let combos: Vec<Combo> = match rows {
        Some(rows) => rows
            .iter()
            .enumerate()
            .map(|(i, r)| {
                r.iter()
                    .map(|(k, v)| (k.clone(), v.clone(), format!("rows[{i}].{k}")))
                    .collect()
            })
            .collect(),
        None => cartesian(axes),
    };
    let varied: Vec<String> = match rows {
        Some(rows) => {
            let mut v: Vec<String> = Vec::new();
            for k in rows.iter().flat_map(|r| r.keys()) {
                if !v.contains(k) {
                    v.push(k.clone());
                }
            }
            v
        }
        None => axes.iter().map(|a| a.path.clone()).collect(),
    };
    (combos, varied)
}

/// Repeat every combination for `k` packing seeds counted up from `base.seed` (default 1).
fn with_seeds(
    combos: Vec<Combo>,
    base: &Map<String, Value>,
    k: u64,
) -> Result<Vec<Combo>, SpecError> {
    let first = match base.get("seed") {
        None => 1,
        Some(v) => v
            .as_u64()
            .ok_or_else(|| SpecError::new("base.seed", "must be a non-negative integer"))?,
    };
    Ok(combos
        .into_iter()
        .flat_map(|c| {
            (0..k).map(move |s| {
                let mut c = c.clone();
                c.push(("seed".into(), json!(first + s), "seeds".into()));
                c
            })
        })
        .collect())
}

/// Apply one combination to the base, validate it, and label it.
fn build_case(
    base: &Map<String, Value>,
    combo: &[(String, Value, String)],
) -> Result<Case, SpecError> {
    let mut spec = base.clone();
    // (where parse_spec reports the field, how we name it)
    let mut names: Vec<(String, String)> = Vec::with_capacity(combo.len());
    for (path, value, display) in combo {
        let at = set_path(&mut spec, path, value.clone())
            .map_err(|m| SpecError::new(display.clone(), m))?;
        names.push((at, display.clone()));
    }
    let spec = Value::Object(spec);
    let plan = parse_spec(&spec).map_err(|e| {
        let hit = names.iter().find(|(at, _)| {
            e.field == *at
                || e.field.starts_with(&format!("{at}."))
                || e.field.starts_with(&format!("{at}["))
        });
        let field = match hit {
            Some((_, display)) => display.clone(),
            None if e.field.is_empty() => "base".to_string(),
            None => format!("base.{}", e.field),
        };
        SpecError::new(field, e.message)
    })?;
    let params: Map<String, Value> = combo
        .iter()
        .map(|(p, v, _)| (p.clone(), v.clone()))
        .collect();
    let label_of = |with_seed: bool| {
        let parts: Vec<String> = combo
            .iter()
            .filter(|(p, _, _)| with_seed || p != "seed")
            .map(|(p, v, _)| format!("{p} {}", value_text(v)))
            .collect();
        if parts.is_empty() {
            plan.test.as_str().to_string()
        } else {
            parts.join(", ")
        }
    };
    Ok(Case {
        label: label_of(true),
        group: label_of(false),
        spec,
        plan,
        params,
    })
}

/// A value as a label shows it: strings bare, numbers and the rest as JSON.
pub fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        v => v.to_string(),
    }
}

/// Grid axes: the shorthand first (n50, cracks, adhesion), then `grid` (fields in
/// alphabetical order, the first outermost).
fn grid_axes(obj: &Map<String, Value>) -> Result<Vec<Axis>, SpecError> {
    let mut axes = Vec::new();
    for key in SHORTHAND {
        if let Some(values) = axis_values(obj.get(key), key)? {
            axes.push(Axis {
                path: key.into(),
                values,
                display: key.into(),
            });
        }
    }
    match obj.get("grid") {
        None | Some(Value::Null) => {}
        Some(Value::Object(g)) if g.is_empty() => {
            return Err(SpecError::new("grid", "must name at least one field"))
        }
        Some(Value::Object(g)) => {
            for (path, v) in g {
                let display = format!("grid.{path}");
                if axes.iter().any(|a| a.path == *path) {
                    return Err(SpecError::new(
                        display,
                        format!("`{path}` is also given at the top level; give it once"),
                    ));
                }
                check_path(path).map_err(|m| SpecError::new(&display, m))?;
                let values = axis_values(Some(v), &display)?.unwrap_or_default();
                axes.push(Axis {
                    path: path.clone(),
                    values,
                    display,
                });
            }
        }
        Some(_) => {
            return Err(SpecError::new(
                "grid",
                "must be an object {field path: [values]}",
            ))
        }
    }
    Ok(axes)
}

fn axis_values(v: Option<&Value>, display: &str) -> Result<Option<Vec<Value>>, SpecError> {
    match v {
        None | Some(Value::Null) => Ok(None),
        Some(Value::Array(a)) if a.is_empty() => {
            Err(SpecError::new(display, "must list at least one value"))
        }
        Some(Value::Array(a)) => Ok(Some(a.clone())),
        Some(_) => Err(SpecError::new(display, "must be an array of values")),
    }
}

/// Every combination of the axes' values, the first axis outermost; entries named
/// `grid.n50[2]` (or `n50[2]` for the shorthand).
fn cartesian(axes: &[Axis]) -> Vec<Vec<(String, Value, String)>> {
    let mut out: Vec<Vec<(String, Value, String)>> = vec![vec![]];
    for a in axes {
        out = out
            .into_iter()
            .flat_map(|prefix| {
                a.values.iter().enumerate().map(move |(i, v)| {
                    let mut c = prefix.clone();
                    c.push((a.path.clone(), v.clone(), format!("{}[{i}]", a.display)));
                    c
                })
            })
            .collect();
    }
    out
}

/// `"seeds": k` (1..=MAX_SEEDS) if given.
fn seed_count(obj: &Map<String, Value>) -> Result<Option<u64>, SpecError> {
    match obj.get("seeds") {
        None | Some(Value::Null) => Ok(None),
        Some(v) => match v.as_u64() {
            Some(k) if (1..=MAX_SEEDS).contains(&k) => Ok(Some(k)),
            _ => Err(SpecError::new(
                "seeds",
                format!("must be a whole number of packing seeds in [1, {MAX_SEEDS}], got {v}"),
            )),
        },
    }
}

/// Rows from `rows` (JSON objects) or `table` (CSV text), None if neither is given.
fn table_rows(obj: &Map<String, Value>) -> Result<Option<Vec<Map<String, Value>>>, SpecError> {
    let rows = match (obj.get("rows"), obj.get("table")) {
        (Some(_), Some(_)) => {
            return Err(SpecError::new(
                "table",
                "give either rows (JSON) or table (CSV), not both",
            ))
        }
        (Some(Value::Array(rows)), None) => rows
            .iter()
            .enumerate()
            .map(|(i, r)| match r {
                Value::Object(m) => Ok(m.clone()),
                _ => Err(SpecError::new(
                    format!("rows[{i}]"),
                    "must be an object {field path: value}",
                )),
            })
            .collect::<Result<Vec<_>, _>>()?,
        (Some(_), None) => {
            return Err(SpecError::new(
                "rows",
                "must be an array of objects {field path: value}",
            ))
        }
        (None, Some(Value::String(text))) => parse_csv(text)?,
        (None, Some(_)) => {
            return Err(SpecError::new(
                "table",
                "must be CSV text: a header of field paths, one case per line",
            ))
        }
        (None, None) => return Ok(None),
    };
    let field = if obj.contains_key("rows") {
        "rows"
    } else {
        "table"
    };
    if rows.is_empty() {
        return Err(SpecError::new(field, "must have at least one row"));
    }
    for (i, r) in rows.iter().enumerate() {
        for k in r.keys() {
            check_path(k).map_err(|m| SpecError::new(format!("rows[{i}].{k}"), m))?;
        }
    }
    Ok(Some(rows))
}

/// A CSV parameter table: the header names field paths, each further line is one case; a cell
/// is a number, `true`/`false`, or else a string; an empty cell leaves the base value.
/// Lines starting with `#` are comments (yade-batch tables use them).
pub fn parse_csv(text: &str) -> Result<Vec<Map<String, Value>>, SpecError> {
    let mut rd = csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .from_reader(text.trim_start_matches('\u{feff}').as_bytes());
    let header: Vec<String> = rd
        .headers()
        .map_err(|e| SpecError::new("table", format!("unreadable header: {e}")))?
        .iter()
        .map(str::to_string)
        .collect();
    if let Some((j, _)) = header.iter().enumerate().find(|(_, h)| h.is_empty()) {
        return Err(SpecError::new(
            "table",
            format!(
                "header column {} is empty: every column names a field",
                j + 1
            ),
        ));
    }
    let mut rows = Vec::new();
    for (i, rec) in rd.records().enumerate() {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            SpecError::new(format!("rows[{i}]"), format!("CSV line {line}: {e}"))
        })?;
        let mut row = Map::new();
        for (h, cell) in header.iter().zip(rec.iter()) {
            if cell.is_empty() {
                continue;
            }
            let v = match serde_json::from_str::<Value>(cell) {
                // a quoted `[20, 45, 70]` cell is a list-valued field (`crack_positions_mm`)
                Ok(v @ (Value::Number(_) | Value::Bool(_) | Value::Array(_))) => v,
                _ => Value::String(cell.to_string()),
            };
            row.insert(h.clone(), v);
        }
        rows.push(row);
    }
    Ok(rows)
}

/// A field path is dot-separated names; `effects` paths are `effects.<name>.<param>`.
fn check_path(path: &str) -> Result<(), String> {
    let parts: Vec<&str> = path.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!("`{path}` is not a field path (e.g. `pvb.kratio`)"));
    }
    if parts[0] == "effects" && parts.len() != 3 {
        return Err(format!(
            "an effect parameter is `effects.<name>.<param>` (e.g. `effects.edge_debond.length_mm`), got `{path}`"
        ));
    }
    if parts[0] == "test" {
        return Err("the test kind is set in base, not varied".into());
    }
    Ok(())
}

/// Set `path` in a spec; returns the path at which `parse_spec` reports errors about it
/// (`effects[1].length_mm` for effect parameters).
pub fn set_path(spec: &mut Map<String, Value>, path: &str, value: Value) -> Result<String, String> {
    check_path(path)?;
    let parts: Vec<&str> = path.split('.').collect();
    if parts[0] == "effects" {
        let (name, param) = (parts[1], parts[2]);
        let list = spec.entry("effects").or_insert_with(|| json!([]));
        let Value::Array(list) = list else {
            return Err("base.effects must be an array to vary an effect parameter".into());
        };
        let k = match list.iter().position(|e| e["name"] == name) {
            Some(k) => k,
            None => {
                list.push(json!({ "name": name }));
                list.len() - 1
            }
        };
        match &mut list[k] {
            Value::Object(e) => {
                e.insert(param.to_string(), value);
            }
            _ => return Err(format!("base.effects[{k}] must be an object")),
        }
        return Ok(format!("effects[{k}].{param}"));
    }
    let mut at = spec;
    for (d, p) in parts[..parts.len() - 1].iter().enumerate() {
        let next = at.entry(p.to_string()).or_insert_with(|| json!({}));
        at = match next {
            Value::Object(m) => m,
            _ => {
                return Err(format!(
                    "`{}` is not an object in the base spec",
                    parts[..=d].join(".")
                ))
            }
        };
    }
    at.insert(parts[parts.len() - 1].to_string(), value);
    Ok(path.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::{Adhesion, Cracks, TestKind};

    fn field(v: Value) -> String {
        expand(&v).unwrap_err().field
    }

    #[test]
    fn shorthand_expands_the_papers_grid_in_order() {
        let g = expand(&json!({"n50": [10, 45], "cracks": ["aligned", "offset"], "adhesion": ["calibrated", "shared_nodes"],
                                "base": {"resolution": "coarse"}}))
        .unwrap();
        assert_eq!(g.cases.len(), 8);
        assert_eq!(g.cases[0].plan.test, TestKind::Mtct);
        assert_eq!((g.cases[0].plan.n50, g.cases[7].plan.n50), (10.0, 45.0));
        assert_eq!(g.cases[1].plan.adhesion, Adhesion::SharedNodes);
        assert_eq!(g.cases[2].plan.cracks, Cracks::Offset);
        assert_eq!(
            g.cases[2].label,
            "n50 10, cracks offset, adhesion calibrated"
        );
        assert_eq!(g.varied, ["n50", "cracks", "adhesion"]);
        // a missing axis takes the base value
        let g = expand(&json!({"n50": [80], "base": {"cracks": "offset"}})).unwrap();
        assert_eq!(g.cases.len(), 1);
        assert_eq!(g.cases[0].plan.cracks, Cracks::Offset);
    }

    #[test]
    fn grid_over_any_field_nested_and_effect_parameters() {
        let g = expand(&json!({"base": {"test": "tct", "resolution": "coarse"},
            "grid": {"speed_mm_s": [100, 200], "pvb.kratio": [3, 14],
                     "effects.edge_debond.length_mm": [1, 2], "temperature_c": [20]}}))
        .unwrap();
        assert_eq!(g.cases.len(), 8);
        // alphabetical: effects.., pvb.kratio, speed_mm_s, temperature_c
        let c = &g.cases[3];
        assert_eq!(c.plan.test, TestKind::Tct);
        assert_eq!(c.plan.effects[0].name, "edge_debond");
        assert_eq!(c.plan.effects[0].get("length_mm"), 1.0);
        assert_eq!((c.plan.pvb.kratio, c.plan.speed_mm_s), (14.0, 200.0));
        assert_eq!(
            c.label,
            "effects.edge_debond.length_mm 1, pvb.kratio 14, speed_mm_s 200, temperature_c 20"
        );
        assert!(!c.label.contains("N50") && !c.label.contains("aligned"));
        // an effect already in the base gets its parameter set, not a second copy
        let g = expand(
            &json!({"base": {"test": "tct", "effects": [{"name": "edge_debond", "length_mm": 5}]},
            "grid": {"effects.edge_debond.length_mm": [1]}}),
        )
        .unwrap();
        assert_eq!(g.cases[0].plan.effects.len(), 1);
        assert_eq!(g.cases[0].plan.effects[0].get("length_mm"), 1.0);
    }

    #[test]
    fn seeds_make_ensembles_grouped_by_the_other_fields() {
        let g = expand(&json!({"n50": [10, 45], "seeds": 3, "base": {"seed": 7}})).unwrap();
        assert_eq!(g.cases.len(), 6);
        let seeds: Vec<u64> = g.cases.iter().map(|c| c.plan.seed).collect();
        assert_eq!(seeds, [7, 8, 9, 7, 8, 9]);
        assert_eq!(g.cases[1].group, "n50 10");
        assert_eq!(g.cases[1].label, "n50 10, seed 8");
        // a seed grid is an ensemble too
        let g = expand(&json!({"grid": {"seed": [1, 2]}})).unwrap();
        assert_eq!(g.cases[0].group, g.cases[1].group);
        assert_eq!(field(json!({"grid": {"seed": [1]}, "seeds": 2})), "seeds");
        assert_eq!(field(json!({"seeds": 0})), "seeds");
        assert_eq!(field(json!({"seeds": 2.5})), "seeds");
    }

    #[test]
    fn rows_and_csv_tables_one_case_per_row() {
        let g = expand(&json!({"base": {"resolution": "coarse"},
            "rows": [{"n50": 10, "cracks": "offset"}, {"n50": 45, "pvb.kratio": 3}]}))
        .unwrap();
        assert_eq!(g.cases.len(), 2);
        assert_eq!(
            (g.cases[0].plan.n50, g.cases[0].plan.cracks),
            (10.0, Cracks::Offset)
        );
        assert_eq!(
            (g.cases[1].plan.n50, g.cases[1].plan.pvb.kratio),
            (45.0, 3.0)
        );
        assert_eq!(g.varied, ["cracks", "n50", "pvb.kratio"]);
        let csv = "\u{feff}# a yade-batch style table\nn50,cracks,seed,interlayer_mm\n10,aligned,1,0.76\n\"45\",offset,2,\n";
        let g = expand(&json!({"table": csv})).unwrap();
        assert_eq!(g.cases.len(), 2);
        assert_eq!((g.cases[1].plan.n50, g.cases[1].plan.seed), (45.0, 2));
        assert_eq!(
            g.cases[1].plan.interlayer_mm, 0.76,
            "an empty cell keeps the base"
        );
        assert_eq!(g.cases[0].group, g.cases[0].label.replace(", seed 1", ""));
        let csv = "cracks,crack_positions_mm\noffset,\"[40, 60, 85]\"\n";
        let g = expand(&json!({"table": csv, "base": {"test": "mtct"}})).unwrap();
        assert_eq!(
            g.cases[0].plan.crack_positions_mm.as_deref(),
            Some(&[40.0, 60.0, 85.0][..]),
            "a quoted list cell is a list"
        );
    }

    #[test]
    fn errors_name_the_entry_row_or_base_field() {
        assert_eq!(field(json!({"n50": [10, 45, -1]})), "n50[2]");
        assert_eq!(field(json!({"n50": [10, "x"]})), "n50[1]");
        assert_eq!(
            field(json!({"cracks": ["aligned", "diagonal"]})),
            "cracks[1]"
        );
        assert_eq!(field(json!({"adhesion": []})), "adhesion");
        assert_eq!(
            field(json!({"base": {"resolution": "fine"}})),
            "base.resolution"
        );
        assert_eq!(field(json!({"base": {"bogus": 1}})), "base.bogus");
        assert_eq!(field(json!({"n5O": [1]})), "n5O");
        assert_eq!(field(json!({"n50": vec![10; 1001]})), "n50");
        assert_eq!(field(json!({"n50": [10], "grid": {}})), "grid");
        assert_eq!(field(json!({"grid": {"n50": [10, 0]}})), "grid.n50[1]");
        assert_eq!(
            field(json!({"grid": {"pvb.kratio": [1, -3]}})),
            "grid.pvb.kratio[1]"
        );
        assert_eq!(
            field(json!({"grid": {"pvb.nope": [1]}})),
            "grid.pvb.nope[0]"
        );
        assert_eq!(
            field(json!({"grid": {"effects.edge_debond.length_mm": [-1]}})),
            "grid.effects.edge_debond.length_mm[0]"
        );
        assert_eq!(
            field(json!({"grid": {"effects.edge_debond": [1]}})),
            "grid.effects.edge_debond"
        );
        assert_eq!(
            field(json!({"n50": [10], "grid": {"n50": [45]}})),
            "grid.n50"
        );
        assert_eq!(
            field(json!({"rows": [{"n50": 10}, {}, {}, {"seed": -1}]})),
            "rows[3].seed"
        );
        assert_eq!(
            field(json!({"rows": [{"seed": 1}], "grid": {"n50": [1]}})),
            "grid"
        );
        assert_eq!(field(json!({"table": "n50\n10\nten\n"})), "rows[1].n50");
        assert_eq!(field(json!({"rows": []})), "rows");
        assert_eq!(
            field(json!({"grid": {"seed": (0..1001).collect::<Vec<_>>()}})),
            "grid.seed"
        );
    }
}
