//! Reading a spec's JSON against the field table, before any value is checked against another:
//! objects only (no positional arrays), known names only (with "did you mean" for near misses),
//! fields that apply to the spec's test only, and each value of the right JSON type. Errors say
//! what was expected and what came, in words (`must be a number, got the string "5"`).
//!
//! Serde's derived `Deserialize` accepts a sequence in place of a struct (`["mtct", 45]`), which
//! is why the spec is walked as a `serde_json::Value` map here instead.

use serde::de::DeserializeOwned;
use serde_json::{Map, Value};
use std::collections::BTreeMap;

use super::fields::{
    did_you_mean, field, members, num, DefaultValue, Field, Kind, MAX_LIST_NUMBERS,
};
use super::{EffectSpec, SpecError};
use crate::engine::config::{Resolution, TestKind};

/// Longest name (field, effect, parameter) quoted back in an error or accepted as an effect name.
pub const MAX_NAME_CHARS: usize = 64;

/// Most effects one spec may list (each may appear once; the registry is far smaller).
pub const MAX_EFFECTS: usize = 32;

/// A spec read against the table: the test, the resolution and every given value by field
/// path, each already of its field's JSON type.
pub(super) struct Input<'a> {
    pub test: TestKind,
    pub resolution: Resolution,
    given: BTreeMap<&'static str, &'a Value>,
    pub effects: Vec<EffectSpec>,
}

impl<'a> Input<'a> {
    pub fn read(v: &'a Value) -> Result<Self, SpecError> {
        let obj = v.as_object().ok_or_else(|| {
            SpecError::new(
                "",
                format!(
                    "a spec must be a JSON object of named fields such as {{\"test\": \"mtct\"}}, got {}",
                    describe(v)
                ),
            )
        })?;
        let test_field = field("test").expect("table has `test`");
        let test_value = obj.get("test").ok_or_else(|| {
            SpecError::new(
                "test",
                format!("missing: every spec names its test, {}", one_of(test_field)),
            )
        })?;
        check_type(test_field, test_value, "test")?;
        let test: TestKind = from_choice(test_value);
        let mut given = BTreeMap::new();
        read_members(obj, None, test, &mut given)?;
        let effects = match given.get("effects") {
            Some(v) => read_effects(v)?,
            None => vec![],
        };
        let resolution = given
            .get("resolution")
            .map(|v| from_choice(v))
            .unwrap_or(Resolution::Paper);
        Ok(Input {
            test,
            resolution,
            given,
            effects,
        })
    }

    fn paper(&self) -> bool {
        self.resolution == Resolution::Paper
    }

    /// A number field: the given value or its default, within its bounds.
    pub fn num(&self, name: &str) -> Result<f64, SpecError> {
        let f = row(name);
        let v = match self.given.get(f.name).and_then(|v| v.as_f64()) {
            Some(v) => v,
            None => f
                .default_num(self.test, self.paper())
                .unwrap_or_else(|| panic!("`{name}` has no numeric default")),
        };
        in_bounds(f, v)
    }

    /// A number field whose default another step computes (`DefaultValue::Derived`).
    pub fn num_or(&self, name: &str, derived: f64) -> Result<f64, SpecError> {
        let f = row(name);
        let v = self
            .given
            .get(f.name)
            .and_then(|v| v.as_f64())
            .unwrap_or(derived);
        in_bounds(f, v)
    }

    /// A number field without default (`DefaultValue::Absent`).
    pub fn opt_num(&self, name: &str) -> Result<Option<f64>, SpecError> {
        let f = row(name);
        match self.given.get(f.name).and_then(|v| v.as_f64()) {
            Some(v) => in_bounds(f, v).map(Some),
            None => Ok(None),
        }
    }

    /// A whole-number field: the given value or its default, within its bounds.
    pub fn int(&self, name: &str) -> Result<u64, SpecError> {
        let f = row(name);
        let v = match self.given.get(f.name).and_then(|v| v.as_u64()) {
            Some(v) => v,
            None => f.default_num(self.test, self.paper()).unwrap_or(0.0) as u64,
        };
        in_bounds(f, v as f64)?;
        Ok(v)
    }

    /// A choice field as its enum: the given string or the default.
    pub fn choice<T: DeserializeOwned>(&self, name: &str) -> T {
        let f = row(name);
        match (self.given.get(f.name), f.default) {
            (Some(v), _) => from_choice(v),
            (None, DefaultValue::Choice(c)) => from_choice(&Value::from(c)),
            (None, d) => panic!("`{name}` has no choice default ({d:?})"),
        }
    }

    /// Whether the spec gives this field (a null counts as not given).
    pub fn given(&self, name: &str) -> bool {
        self.given.contains_key(row(name).name)
    }

    /// A list-of-numbers field (`Kind::Numbers`), if given; each entry already a number.
    pub fn nums(&self, name: &str) -> Option<Vec<f64>> {
        let v = self.given.get(row(name).name)?.as_array()?;
        Some(v.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
    }

    /// A flag field: the given value or the default.
    pub fn flag(&self, name: &str) -> bool {
        let f = row(name);
        match (self.given.get(f.name).and_then(|v| v.as_bool()), f.default) {
            (Some(b), _) => b,
            (None, DefaultValue::Bool(b)) => b,
            (None, _) => false,
        }
    }
}

/// The table row the validation code asks for by name (a typo there is a programming error).
fn row(name: &str) -> &'static Field {
    field(name).unwrap_or_else(|| panic!("no spec field `{name}` in the table"))
}

fn in_bounds(f: &Field, v: f64) -> Result<f64, SpecError> {
    let b = f.bounds.expect("numeric fields have bounds");
    if !v.is_finite() || !b.contains(v) {
        let what = if f.kind == Kind::Integer {
            "an integer "
        } else {
            ""
        };
        return Err(SpecError::new(
            f.name,
            format!("must be {what}{}, got {}", b.describe(f.unit), num(v)),
        ));
    }
    Ok(v)
}

/// Parse a string already checked against the field's choices into its enum.
fn from_choice<T: DeserializeOwned>(v: &Value) -> T {
    serde_json::from_value(v.clone()).expect("the table's choices are the enum's serde names")
}

/// Walk the members of one object (the spec, or a group such as `pvb`).
fn read_members<'a>(
    obj: &'a Map<String, Value>,
    group: Option<&'static Field>,
    test: TestKind,
    given: &mut BTreeMap<&'static str, &'a Value>,
) -> Result<(), SpecError> {
    let group_name = group.map(|g| g.name);
    for (key, v) in obj {
        let path = match group_name {
            Some(g) => format!("{g}.{}", short(key)),
            None => short(key),
        };
        let f = match group_name {
            Some(g) => field(&format!("{g}.{key}")),
            None => field(key),
        }
        .filter(|f| f.group() == group_name)
        .ok_or_else(|| unknown_field(&path, key, group_name))?;
        if !f.applies_to(test) {
            return Err(SpecError::new(
                path,
                format!(
                    "applies only to {} (this spec's test is {})",
                    f.tests_text(),
                    test.as_str()
                ),
            ));
        }
        if v.is_null() && is_scalar(f) {
            continue; // null stands for "the default", as an omitted field
        }
        check_type(f, v, &path)?;
        match (f.kind, v.as_object()) {
            (Kind::Group, Some(inner)) => read_members(inner, Some(f), test, given)?,
            _ => {
                given.insert(f.name, v);
            }
        }
    }
    Ok(())
}

/// A field holding one value (not `test`, a group or the effect list).
fn is_scalar(f: &Field) -> bool {
    f.name != "test" && !matches!(f.kind, Kind::Group | Kind::Effects)
}

fn unknown_field(path: &str, key: &str, group: Option<&str>) -> SpecError {
    let names: Vec<&str> = members(group)
        .map(|f| f.name.rsplit('.').next().unwrap_or(f.name))
        .collect();
    let place = group.map(|g| format!(" of `{g}`")).unwrap_or_default();
    let message = match did_you_mean(key, names.iter().copied()) {
        Some(m) => format!("unknown field{place}; did you mean `{m}`?"),
        None => format!("unknown field{place}; known: {}", names.join(", ")),
    };
    SpecError::new(path, message)
}

/// Check that a value has its field's JSON type.
fn check_type(f: &Field, v: &Value, path: &str) -> Result<(), SpecError> {
    if let (Kind::Numbers, Some(list)) = (f.kind, v.as_array()) {
        if let Some((k, e)) = list.iter().enumerate().find(|(_, e)| !e.is_number()) {
            return Err(SpecError::new(
                format!("{path}[{k}]"),
                format!("must be a number ({}), got {}", f.unit, describe(e)),
            ));
        }
    }
    let ok = match f.kind {
        Kind::Number => v.is_number(),
        Kind::Integer => v.is_u64(),
        Kind::Choice(c) => v.as_str().is_some_and(|s| c.contains(&s)),
        Kind::Bool => v.is_boolean(),
        Kind::Effects => v.as_array().is_some_and(|a| a.len() <= MAX_EFFECTS),
        Kind::Numbers => v
            .as_array()
            .is_some_and(|a| (2..=MAX_LIST_NUMBERS).contains(&a.len())),
        Kind::Group => v.is_object(),
    };
    if ok {
        return Ok(());
    }
    let expected = match f.kind {
        Kind::Number => "must be a number".to_string(),
        Kind::Integer if v.is_number() => "must be a whole number >= 0".to_string(),
        Kind::Integer => "must be a whole number".to_string(),
        Kind::Choice(_) => format!("must be {}", one_of(f)),
        Kind::Bool => "must be true or false".to_string(),
        Kind::Effects if v.is_array() => format!("may list at most {MAX_EFFECTS} effects"),
        Kind::Numbers if v.is_array() => {
            format!("must list 2 to {MAX_LIST_NUMBERS} numbers ({})", f.unit)
        }
        Kind::Numbers => format!(
            "must be a list of numbers ({}) such as [20, 45.5, 80]",
            f.unit
        ),
        Kind::Effects => {
            "must be a list of effects such as [{\"name\": \"edge_debond\"}]".to_string()
        }
        Kind::Group => {
            let first = members(Some(f.name)).next().map(|m| m.name).unwrap_or("");
            let first = first.rsplit('.').next().unwrap_or(first);
            format!("must be an object of named fields such as {{\"{first}\": ...}}")
        }
    };
    Err(SpecError::new(
        path,
        format!("{expected}, got {}", describe(v)),
    ))
}

/// `one of `ut`, `tct`, `mtct``
fn one_of(f: &Field) -> String {
    match f.kind {
        Kind::Choice(c) => {
            let names: Vec<String> = c.iter().map(|s| format!("`{s}`")).collect();
            format!("one of {}", names.join(", "))
        }
        _ => String::new(),
    }
}

/// Read the effect list: each entry an object with a string `name` and numeric parameters.
/// Names and parameters are resolved against the registry later.
fn read_effects(v: &Value) -> Result<Vec<EffectSpec>, SpecError> {
    let list = v.as_array().map(Vec::as_slice).unwrap_or(&[]);
    let mut out = Vec::with_capacity(list.len());
    for (k, e) in list.iter().enumerate() {
        let obj = e.as_object().ok_or_else(|| {
            SpecError::new(
                format!("effects[{k}]"),
                format!(
                    "each effect must be an object such as {{\"name\": \"edge_debond\", \"length_mm\": 2}}, got {}",
                    describe(e)
                ),
            )
        })?;
        let name = match obj.get("name") {
            Some(Value::String(s)) if s.chars().count() <= MAX_NAME_CHARS => s.clone(),
            Some(Value::String(s)) => {
                return Err(SpecError::new(
                    format!("effects[{k}].name"),
                    format!(
                        "must be at most {MAX_NAME_CHARS} characters, got {}",
                        s.chars().count()
                    ),
                ))
            }
            Some(other) => {
                return Err(SpecError::new(
                    format!("effects[{k}].name"),
                    format!("must be an effect name, got {}", describe(other)),
                ))
            }
            None => {
                return Err(SpecError::new(
                    format!("effects[{k}].name"),
                    "missing: every effect names itself, see GET /api/effects",
                ))
            }
        };
        let mut params = BTreeMap::new();
        for (key, pv) in obj.iter().filter(|(key, _)| *key != "name") {
            let value = pv.as_f64().ok_or_else(|| {
                SpecError::new(
                    format!("effects[{k}].{}", short(key)),
                    format!("must be a number, got {}", describe(pv)),
                )
            })?;
            params.insert(key.clone(), value);
        }
        out.push(EffectSpec { name, params });
    }
    Ok(out)
}

/// A JSON value in words: `the string "5"`, `the number 5`, `an array`.
pub fn describe(v: &Value) -> String {
    match v {
        Value::Null => "null".into(),
        Value::Bool(b) => format!("the boolean {b}"),
        Value::Number(n) => format!("the number {n}"),
        Value::String(s) => format!(
            "the string {}",
            serde_json::to_string(&short(s)).unwrap_or_default()
        ),
        Value::Array(a) if a.len() == 1 => "an array of 1 value".into(),
        Value::Array(a) => format!("an array of {} values", a.len()),
        Value::Object(_) => "an object".into(),
    }
}

/// A user-given name or string cut to [`MAX_NAME_CHARS`] for quoting it back.
pub fn short(s: &str) -> String {
    if s.chars().count() <= MAX_NAME_CHARS {
        s.to_string()
    } else {
        let cut: String = s.chars().take(MAX_NAME_CHARS).collect();
        format!("{cut}...")
    }
}
