//! What a job asks for: the spec JSON (every field optional except `test`) and its validation
//! into the engine's [`Plan`] with every default filled in, in engine units (N, mm, s, MPa).
//!
//! Parse, don't validate: [`parse_spec`] is the only way to get a [`Plan`]. Every field's unit,
//! default, bounds, the tests it applies to and its description are written once, in
//! [`fields::FIELDS`]; validation, its messages, the JSON Schema ([`spec_json_schema`]) and the
//! README's "Spec fields" table are made from it. Every error carries the path of the offending
//! field (`effects[1].length_mm`) so the CLI and the service can name it.
//!
//! The steps: [`read`] walks the JSON against the table (objects only, known names, applicable
//! fields, JSON types); [`validate`] fills defaults, checks bounds and the checks between fields,
//! and resolves effects against the registry.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

pub mod fields;
mod read;
mod validate;

pub use fields::spec_json_schema;
pub use read::{MAX_EFFECTS, MAX_NAME_CHARS};
pub use validate::resolve_effects;

pub use crate::engine::config::{
    Adhesion, Cracks, EffectPlan, GlassModel, GlassParams, InterfaceParams, InterfaceShape, Plan,
    PvbParams, Resolution, Sizes, SoftMode, TestKind,
};

/// Former names of the parameter groups (kept so existing code compiles).
pub use crate::engine::config::{
    GlassParams as GlassSpec, InterfaceParams as InterfaceSpec, PvbParams as PvbSpec,
};

/// One error in a spec, with the JSON path of the field it concerns (empty for the whole spec).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, thiserror::Error)]
pub struct SpecError {
    /// JSON path of the offending field, e.g. `n50` or `effects[1].length_mm`.
    pub field: String,
    pub message: String,
}

impl std::fmt::Display for SpecError {
    /// `n50: must be > 0 ...`, or only the message when no field is concerned.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "{}: {}", self.field, self.message)
        }
    }
}

impl SpecError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        SpecError {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// One enabled effect as a user writes it: its registry name and its parameters (flattened,
/// with units in their names), e.g. `{"name": "edge_debond", "length_mm": 2}`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EffectSpec {
    pub name: String,
    #[serde(flatten)]
    pub params: BTreeMap<String, f64>,
}

/// Largest particle count a job may ask for (memory and run-time guard).
pub const MAX_PARTICLES: f64 = 400_000.0;

/// Parse a JSON value into a validated plan.
pub fn parse_spec(value: &serde_json::Value) -> Result<Plan, SpecError> {
    let input = read::Input::read(value)?;
    validate::plan(&input)
}

/// Parse JSON text into a validated plan.
pub fn parse_spec_str(text: &str) -> Result<Plan, SpecError> {
    let value: serde_json::Value = serde_json::from_str(text)
        .map_err(|e| SpecError::new("", format!("malformed JSON: {e}")))?;
    parse_spec(&value)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn defaults_are_the_papers() {
        let p = parse_spec(&json!({"test": "mtct"})).unwrap();
        assert_eq!(p.n50, 45.0);
        assert_eq!(p.interlayer_mm, 0.76);
        assert_eq!(p.displacement_mm, 50.0);
        assert_eq!(p.speed_mm_s, 200.0);
        assert_eq!(p.sizes.pvb_r_min_mm, 0.10);
        assert_eq!(p.interface.kn_n_mm3, 53.0);
    }

    #[test]
    fn errors_name_the_field() {
        let e = parse_spec(&json!({"test": "mtct", "n50": -3})).unwrap_err();
        assert_eq!(e.field, "n50");
        let e = parse_spec(&json!({"test": "mtct", "bogus": 1})).unwrap_err();
        assert_eq!(e.field, "bogus");
        let e = parse_spec(&json!({"test": "nope"})).unwrap_err();
        assert_eq!(
            e.message,
            "must be one of `ut`, `tct`, `mtct`, got the string \"nope\""
        );
        assert_eq!(e.field, "test");
        let e = parse_spec(&json!({"test": "mtct", "n50": "many"})).unwrap_err();
        assert_eq!(e.field, "n50");
        let e = parse_spec(&json!({"test": "mtct", "pvb": {"soft_mode": "c"}})).unwrap_err();
        assert_eq!(e.field, "pvb.soft_mode");
        let e = parse_spec(&json!({"test": "mtct", "pvb": {"bogus": 1}})).unwrap_err();
        assert_eq!(e.field, "pvb.bogus");
        let e = parse_spec(&json!({"test": "tct", "pvb": {"emod_mpa": -1}})).unwrap_err();
        assert_eq!(e.field, "pvb.emod_mpa");
        let e = parse_spec(
            &json!({"test": "tct", "length_mm": 1900, "width_mm": 40, "interlayer_mm": 40}),
        )
        .unwrap_err();
        assert_eq!(e.field, "length_mm");
        let e =
            parse_spec(&json!({"test": "tct", "effects": [{"name": "edge_debond", "nope_mm": 1}]}))
                .unwrap_err();
        assert_eq!(e.field, "effects[0].nope_mm");
        let e =
            parse_spec(&json!({"test": "tct", "effects": [{"name": "unheard_of"}]})).unwrap_err();
        assert_eq!(e.field, "effects[0].name");
    }

    #[test]
    fn canonical_json_ignores_omitted_defaults() {
        let a = parse_spec(&json!({"test": "mtct"})).unwrap();
        let b = parse_spec(&json!({"test": "mtct", "n50": 45, "cracks": "aligned"})).unwrap();
        assert_eq!(a.canonical_json(), b.canonical_json());
        let c = parse_spec(&json!({"test": "mtct", "n50": 80})).unwrap();
        assert_ne!(a.canonical_json(), c.canonical_json());
    }

    fn err(v: serde_json::Value) -> SpecError {
        parse_spec(&v).unwrap_err()
    }

    #[test]
    fn type_errors_are_in_words() {
        let e = err(json!({"test": "mtct", "displacement_mm": "5"}));
        assert_eq!(e.field, "displacement_mm");
        assert_eq!(e.message, "must be a number, got the string \"5\"");
        let e = err(json!({"test": "mtct", "seed": 2.5}));
        assert_eq!(
            (e.field.as_str(), e.message.as_str()),
            ("seed", "must be a whole number >= 0, got the number 2.5")
        );
        let e = err(json!({"test": "mtct", "glass_contact": "yes"}));
        assert_eq!(e.message, "must be true or false, got the string \"yes\"");
        let e = err(json!({"test": "mtct", "pvb": {"soft_mode": 1}}));
        assert_eq!(
            (e.field.as_str(), e.message.as_str()),
            ("pvb.soft_mode", "must be one of `a`, `b`, got the number 1")
        );
        let e =
            err(json!({"test": "mtct", "effects": [{"name": "edge_debond", "length_mm": null}]}));
        assert_eq!(
            (e.field.as_str(), e.message.as_str()),
            ("effects[0].length_mm", "must be a number, got null")
        );
        let e = err(json!({"test": "mtct", "n50": 0}));
        assert_eq!(e.message, "must be > 0 and <= 10000, got 0");
        let e = err(json!({"test": "mtct", "curve_points": 100000000}));
        assert_eq!(e.message, "must be an integer in [10, 20000], got 1e8");
        assert_eq!(err(json!({})).field, "test");
    }

    #[test]
    fn near_misses_get_a_suggestion() {
        let e = err(json!({"test": "mtct", "n5O": 10}));
        assert_eq!(
            (e.field.as_str(), e.message.as_str()),
            ("n5O", "unknown field; did you mean `n50`?")
        );
        let e = err(json!({"test": "mtct", "pvb": {"emod": 8}}));
        assert_eq!(
            (e.field.as_str(), e.message.as_str()),
            (
                "pvb.emod",
                "unknown field of `pvb`; did you mean `emod_mpa`?"
            )
        );
        let e = err(json!({"test": "mtct", "frobnicate": 1}));
        assert!(
            e.message.starts_with("unknown field; known: test, n50,"),
            "{}",
            e.message
        );
        let e = err(json!({"test": "tct", "effects": [{"name": "edge_debonding"}]}));
        assert_eq!(
            e.message,
            "unknown effect `edge_debonding`; did you mean `edge_debond`?"
        );
        let e = err(json!({"test": "tct", "effects": [{"name": "edge_debond", "length": 2}]}));
        assert_eq!(e.field, "effects[0].length");
        assert!(
            e.message.ends_with("did you mean `length_mm`?"),
            "{}",
            e.message
        );
        // a member's name at the top level is not a top-level field
        assert_eq!(
            err(json!({"test": "tct", "pvb.emod_mpa": 8})).field,
            "pvb.emod_mpa"
        );
    }

    #[test]
    fn fields_that_do_not_apply_to_the_test_are_rejected() {
        let e = err(json!({"test": "tct", "n50": 10}));
        assert_eq!(
            (e.field.as_str(), e.message.as_str()),
            ("n50", "applies only to mtct (this spec's test is tct)")
        );
        let e = err(json!({"test": "ut", "adhesion": "calibrated"}));
        assert_eq!(
            e.message,
            "applies only to tct and mtct (this spec's test is ut)"
        );
        assert_eq!(
            err(json!({"test": "ut", "interface": {}})).field,
            "interface"
        );
        assert_eq!(
            err(json!({"test": "mtct", "crack_x_mm": 30})).field,
            "crack_x_mm"
        );
        // and the plan of a test still carries the (unused) defaults of the others' fields
        let p = parse_spec(&json!({"test": "ut"})).unwrap();
        assert_eq!(p.n50, 45.0);
    }

    #[test]
    fn positional_arrays_are_not_objects() {
        let e = err(json!(["mtct", 45]));
        assert_eq!(e.field, "");
        assert!(
            e.message.contains("got an array of 2 values"),
            "{}",
            e.message
        );
        assert_eq!(e.to_string(), e.message, "no empty field prefix");
        let e = err(json!({"test": "mtct", "pvb": [1, 2, 3]}));
        assert_eq!(e.field, "pvb");
        assert!(
            e.message.starts_with("must be an object of named fields"),
            "{}",
            e.message
        );
        assert_eq!(
            err(json!({"test": "mtct", "effects": [["edge_debond", 2]]})).field,
            "effects[0]"
        );
        assert_eq!(
            err(json!({"test": "mtct", "effects": {"name": "edge_debond"}})).field,
            "effects"
        );
    }

    #[test]
    fn long_names_are_cut_and_refused() {
        let long = "x".repeat(100_000);
        let e = err(json!({"test": "mtct", long.clone(): 1}));
        assert!(
            e.field.len() < 80 && e.field.ends_with("..."),
            "{}",
            e.field.len()
        );
        let e = err(json!({"test": "mtct", "effects": [{"name": long}]}));
        assert_eq!(e.field, "effects[0].name");
        assert!(e.message.contains("at most 64 characters"), "{}", e.message);
        let e = err(json!({"test": "mtct", "cracks": long}));
        assert!(e.message.len() < 200, "{}", e.message.len());
        let many: Vec<_> = (0..40).map(|_| json!({"name": "edge_debond"})).collect();
        assert_eq!(
            err(json!({"test": "mtct", "effects": many})).field,
            "effects"
        );
    }

    #[test]
    fn the_glass_contact_flag_is_the_glass_contact_effect() {
        // the flag keeps its old meaning: full lattice stiffness, friction 0.7
        let flag = parse_spec(&json!({"test": "mtct", "glass_contact": true})).unwrap();
        let effect = parse_spec(&json!({"test": "mtct", "effects": [
            {"name": "glass_contact", "stiffness_factor": 1.0, "friction": 0.7}]}))
        .unwrap();
        assert_eq!(flag.effects, effect.effects);
        assert_eq!(flag.canonical_json(), effect.canonical_json());
        // an explicit entry wins over the flag's values, and is not doubled
        let both = parse_spec(&json!({"test": "mtct", "glass_contact": true,
            "effects": [{"name": "glass_contact", "stiffness_factor": 0.5}]}))
        .unwrap();
        assert_eq!(both.effects.len(), 1);
        assert_eq!(both.effects[0].get("stiffness_factor"), 0.5);
        let off = parse_spec(&json!({"test": "mtct", "glass_contact": false})).unwrap();
        assert!(off.effects.is_empty());
        assert!(!off.canonical_json().contains("glass_contact"));
    }

    #[test]
    fn the_cache_key_keeps_its_form() {
        // the canonical JSON of the default MTCT plan, field by field (a change here changes
        // every cache key: bump ENGINE_VERSION with it)
        let p = parse_spec(&json!({"test": "mtct"})).unwrap();
        assert_eq!(
            p.canonical_json(),
            r#"{"test":"mtct","n50":45.0,"cracks":"aligned","adhesion":"calibrated","resolution":"paper","glass_model":"rigid","effects":[],"seed":1,"speed_mm_s":200.0,"displacement_mm":50.0,"length_mm":125.0,"width_mm":40.0,"interlayer_mm":0.76,"glass_mm":5.0,"crack_x_mm":62.5,"temperature_c":20.0,"mass_scale":160.0,"damping":0.7,"dt_safety":0.8,"dt_s":null,"modulus_window_strain":null,"curve_points":400,"snapshots":6,"sizes":{"pvb_r_min_mm":0.1,"pvb_r_max_mm":0.13,"glass_r_mm":0.25},"pvb":{"emod_mpa":8.0,"kratio":14.0,"tensile_strength_mpa":21.0,"cohesion_mpa":84.0,"friction_angle_deg":0.0,"soft_factor":10.0,"cut_factor":0.1,"soft_mode":"b","moment_factor":1.0,"friction":0.5,"density_kg_m3":1070.0,"porosity":0.16},"interface":{"kn_n_mm3":53.0,"ks_n_mm3":30.0,"tensile_strength_mpa":8.0,"cohesion_mpa":6.0,"friction_angle_deg":25.0,"friction":0.5,"shape":"bumpy"},"glass":{"young_mpa":70000.0,"poisson":0.22,"density_kg_m3":2500.0,"tensile_strength_mpa":45.0,"disk_radius_mm":0.25}}"#
        );
    }

    #[test]
    fn every_choice_and_every_default_validates() {
        for test in TestKind::ALL {
            for resolution in ["paper", "coarse"] {
                parse_spec(&json!({"test": test.as_str(), "resolution": resolution}))
                    .unwrap_or_else(|e| panic!("{test:?} {resolution}: {e}"));
            }
        }
        // each choice of the table is a serde name of its enum (else reading would panic)
        for f in fields::FIELDS {
            let fields::Kind::Choice(choices) = f.kind else {
                continue;
            };
            let test = f.tests[f.tests.len() - 1].as_str();
            for c in choices {
                let spec = match f.name.split_once('.') {
                    Some((g, m)) => json!({"test": test, g: {m: c}}),
                    None if f.name == "test" => json!({"test": c}),
                    None => json!({"test": test, f.name: c}),
                };
                parse_spec(&spec).unwrap_or_else(|e| panic!("{spec}: {e}"));
            }
        }
    }

    #[test]
    fn null_stands_for_the_default() {
        let a = parse_spec(&json!({"test": "tct"})).unwrap();
        let b = parse_spec(
            &json!({"test": "tct", "dt_s": null, "seed": null, "pvb": {"kratio": null}}),
        )
        .unwrap();
        assert_eq!(a, b);
        assert_eq!(err(json!({"test": null})).field, "test");
        assert_eq!(err(json!({"test": "tct", "pvb": null})).field, "pvb");
    }

    #[test]
    fn the_examples_validate() {
        for name in ["mtct", "tct", "ut"] {
            let path = format!("{}/examples/{name}.json", env!("CARGO_MANIFEST_DIR"));
            let text = std::fs::read_to_string(&path).unwrap();
            parse_spec_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
        }
    }

    #[test]
    fn crack_positions_define_the_top_sheet_and_n50() {
        // spacings 25 mm: N50 = (50 / 25)^2 = 4
        let p =
            parse_spec(&json!({"test": "mtct", "crack_positions_mm": [20, 45, 70, 95]})).unwrap();
        assert_eq!(p.crack_positions_mm, Some(vec![20.0, 45.0, 70.0, 95.0]));
        assert_eq!(p.n50, 4.0);
        assert!(
            p.canonical_json()
                .contains(r#""cracks":"aligned","crack_positions_mm":[20.0,45.0,70.0,95.0],"#),
            "{}",
            p.canonical_json()
        );
        // unequal spacings 10, 30, 35: mean 25 mm, the same N50
        let q =
            parse_spec(&json!({"test": "mtct", "crack_positions_mm": [20, 30, 60, 95]})).unwrap();
        assert_eq!(q.n50, 4.0);
        assert_ne!(p.canonical_json(), q.canonical_json());
        // a given n50 within 1 % is accepted, and the plan keeps the derived value
        let r = parse_spec(
            &json!({"test": "mtct", "n50": 4.03, "crack_positions_mm": [20, 45, 70, 95]}),
        )
        .unwrap();
        assert_eq!(r.canonical_json(), p.canonical_json());
        let e = err(json!({"test": "mtct", "n50": 45, "crack_positions_mm": [20, 45, 70, 95]}));
        assert_eq!(e.field, "n50");
        assert!(
            e.message
                .starts_with("n50 = 45 disagrees with crack_positions_mm")
                && e.message.contains("N50 = (50 / spacing)^2 = 4;"),
            "{}",
            e.message
        );
        // null stands for the default (equally spaced from n50)
        assert_eq!(
            parse_spec(&json!({"test": "mtct", "crack_positions_mm": null}))
                .unwrap()
                .canonical_json(),
            parse_spec(&json!({"test": "mtct"}))
                .unwrap()
                .canonical_json()
        );
    }

    #[test]
    fn bad_crack_positions_name_the_field_and_the_entry() {
        let f = |v: serde_json::Value| {
            let mut spec = json!({"test": "mtct"});
            spec["crack_positions_mm"] = v;
            let e = err(spec);
            (e.field, e.message)
        };
        let cases = [
            (json!([20, "x"]), "crack_positions_mm[1]", "must be a number (mm), got the string \"x\""),
            (json!([20]), "crack_positions_mm", "must list 2 to 1000 numbers (mm), got an array of 1 value"),
            (json!(40), "crack_positions_mm", "must be a list of numbers (mm) such as [20, 45.5, 80], got the number 40"),
            (json!([20, 10]), "crack_positions_mm[1]", "must be greater than crack_positions_mm[0] = 20 (positions strictly increasing), got 10"),
            (json!([20, 30, 30]), "crack_positions_mm[2]", "must be greater than crack_positions_mm[1] = 30 (positions strictly increasing), got 30"),
            // paper glass disks r = 0.25 mm: 1 mm from the ends and between cracks
            (json!([0.5, 20]), "crack_positions_mm[0]", "must lie in [1, 124] mm (4 glass disk radii, 1 mm, inside the 125 mm specimen), got 0.5"),
            (json!([20, 124.5]), "crack_positions_mm[1]", "must lie in [1, 124] mm (4 glass disk radii, 1 mm, inside the 125 mm specimen), got 124.5"),
            (json!([20, 20.5]), "crack_positions_mm[1]", "is 0.5 mm from crack_positions_mm[0] = 20: neighbouring cracks must be at least 4 glass disk radii (1 mm) apart"),
        ];
        for (v, field, message) in cases {
            assert_eq!(
                f(v.clone()),
                (field.to_string(), message.to_string()),
                "{v}"
            );
        }
        // the floor follows the glass disk radius (coarse: 0.375 mm, so 1.5 mm)
        let e =
            err(json!({"test": "mtct", "resolution": "coarse", "crack_positions_mm": [20, 21.2]}));
        assert_eq!(e.field, "crack_positions_mm[1]");
        assert!(parse_spec(&json!({"test": "mtct", "crack_positions_mm": [20, 21.2]})).is_ok());
        // and the specimen length
        let e = err(json!({"test": "mtct", "length_mm": 50, "crack_positions_mm": [20, 60]}));
        assert_eq!(e.field, "crack_positions_mm[1]");
        // too many entries, and the other tests
        let many: Vec<f64> = (0..1001).map(|k| 1.0 + k as f64).collect();
        assert_eq!(
            f(json!(many)),
            (
                "crack_positions_mm".to_string(),
                "must list 2 to 1000 numbers (mm), got an array of 1001 values".to_string()
            )
        );
        for test in ["tct", "ut"] {
            let e = err(json!({"test": test, "crack_positions_mm": [20, 40]}));
            assert_eq!(
                (e.field.as_str(), e.message.as_str()),
                (
                    "crack_positions_mm",
                    format!("applies only to mtct (this spec's test is {test})").as_str()
                )
            );
        }
        // an N50 beyond the field's bounds: tiny disks, cracks 0.1 mm apart (N50 250 000)
        let spaced: Vec<f64> = (0..20).map(|k| 10.0 + 0.1 * k as f64).collect();
        let e = err(
            json!({"test": "mtct", "glass": {"disk_radius_mm": 0.02}, "crack_positions_mm": spaced}),
        );
        assert_eq!(e.field, "crack_positions_mm");
        assert!(e.message.contains("outside n50's bounds"), "{}", e.message);
    }
}
