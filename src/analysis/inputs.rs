//! Uncertain inputs: specimen dimensions and calibrated constants a researcher may have wrong.
//! A misfit can come from a missing effect or from a wrong input (the interlayer after lamination
//! is often thinner than the nominal sheet). The diagnosis fits these as a separate class, each
//! within its own plausible range around the nominal value of the measurement's conditions, and
//! reports them as "check the specimen", never as missing physics.
//!
//! An input is applied by overriding the measurement's condition (a spec field such as
//! `interlayer_mm`, or a nested one such as `pvb.emod_mpa`) and re-validating the plan, so every
//! value goes through the same checks as a user's spec.
//!
//! Paired packings: the interlayer thickness is the one input that changes the PVB packing (the
//! band it fills). A trial value is applied with `packing_interlayer_mm` pinned to the nominal
//! thickness, so the trial is the nominal specimen (its packing and bond network) mapped onto
//! the trial thickness (`engine/packing/mapped.rs`), not a new specimen: the change a trial makes
//! is the input's effect alone and continuous in the value. The field is set on trials only
//! (a measurement's own conditions, and so the baseline, pack at their interlayer as before), and
//! a trial at the nominal value is the fresh packing bit for bit (map = identity).
//!
//! Each input belongs to some specimens: the laminate's dimensions and its interface to the
//! laminated tests (TCT, MTCT), the PVB modulus to every test of that material. A PVB-only
//! uniaxial tension (UT) film is a separate sample of the sheet, not laminated, cut on its own,
//! so a wrong interlayer, width or glass thickness of the laminates leaves it as it is.

use super::measurement::Measurement;
use crate::input::Plan;
use serde_json::{Map, Value};

/// One uncertain input.
#[derive(Debug, Clone, Copy)]
pub struct InputInfo {
    /// Spec field, dotted for nested ones (`pvb.emod_mpa`).
    pub name: &'static str,
    pub unit: &'static str,
    pub description: &'static str,
    /// Plausible range as factors of the nominal value.
    pub lo_factor: f64,
    pub hi_factor: f64,
    pub source: &'static str,
    /// The tests whose specimens have this input (`TestKind::as_str`).
    pub tests: &'static [&'static str],
    /// The spec field that pins the packing to the nominal value, for an input that would
    /// otherwise repack the specimen (module header).
    pub paired_by: Option<&'static str>,
}

const LAMINATES: &[&str] = &["tct", "mtct"];

/// The registry of uncertain inputs.
pub const INPUTS: &[InputInfo] = &[
    InputInfo {
        name: "interlayer_mm",
        unit: "mm",
        description: "interlayer thickness after lamination",
        lo_factor: 0.8,
        hi_factor: 1.05,
        source: "lamination squeezes the interlayer: the paper's TCT specimens, nominal 1.52 mm, measured about 1.34 mm (-12 %) (Wang et al. 2022)",
        tests: LAMINATES,
        paired_by: Some("packing_interlayer_mm"),
    },
    InputInfo {
        name: "glass_mm",
        unit: "mm",
        description: "glass sheet thickness",
        lo_factor: 0.95,
        hi_factor: 1.05,
        source: "float glass thickness tolerance +-0.2 mm for 4-6 mm sheets (EN 572-2)",
        tests: LAMINATES,
        paired_by: None,
    },
    InputInfo {
        name: "width_mm",
        unit: "mm",
        description: "specimen width (the out-of-plane thickness of the 2D model)",
        lo_factor: 0.97,
        hi_factor: 1.03,
        source: "cutting tolerance about +-1 mm on a 40 mm wide specimen (our estimate)",
        tests: LAMINATES,
        paired_by: None,
    },
    InputInfo {
        name: "pvb.emod_mpa",
        unit: "MPa",
        description: "calibrated PVB soft-bond modulus",
        lo_factor: 0.6,
        hi_factor: 1.5,
        source: "PVB products and batches differ in stiffness by tens of percent at room temperature (Hooper, Blackman & Dear 2012); our range",
        tests: &["ut", "tct", "mtct"],
        paired_by: None,
    },
    InputInfo {
        name: "interface.kn_n_mm3",
        unit: "N/mm3",
        description: "calibrated glass-PVB interface normal stiffness",
        lo_factor: 0.5,
        hi_factor: 2.0,
        source: "calibrated, not measured (the paper's Table 2); a factor of 2 either way (our estimate)",
        tests: LAMINATES,
        paired_by: None,
    },
];

/// Look an input up by name.
pub fn input(name: &str) -> Option<&'static InputInfo> {
    INPUTS.iter().find(|i| i.name == name)
}

/// The nominal value of an input in a plan.
pub fn nominal(info: &InputInfo, plan: &Plan) -> f64 {
    match info.name {
        "interlayer_mm" => plan.interlayer_mm,
        "glass_mm" => plan.glass_mm,
        "width_mm" => plan.width_mm,
        "pvb.emod_mpa" => plan.pvb.emod_mpa,
        "interface.kn_n_mm3" => plan.interface.kn_n_mm3,
        _ => f64::NAN,
    }
}

/// The measurement with the input set to `factor` times its nominal value (the conditions get the
/// field; nested fields merge into their object); a measurement whose test does not have the
/// input comes back unchanged.
pub fn apply(info: &InputInfo, m: &Measurement, factor: f64) -> Result<Measurement, String> {
    let base = m
        .plan(&[], 0)
        .map_err(|e| format!("measurement `{}`: {}: {}", m.name, e.field, e.message))?;
    if !info.tests.contains(&base.test.as_str()) {
        return Ok(m.clone());
    }
    let value = nominal(info, &base) * factor;
    let mut out = m.clone();
    if let Some(field) = info.paired_by {
        // the nominal specimen mapped onto the trial value (a given reference is kept)
        let pinned = base.packing_interlayer_mm.unwrap_or(nominal(info, &base));
        out.conditions.insert(field.into(), Value::from(pinned));
    }
    match info.name.split_once('.') {
        None => {
            out.conditions.insert(info.name.into(), Value::from(value));
        }
        Some((group, field)) => {
            let obj = out
                .conditions
                .entry(group.to_string())
                .or_insert_with(|| Value::Object(Map::new()));
            match obj.as_object_mut() {
                Some(o) => {
                    o.insert(field.into(), Value::from(value));
                }
                None => return Err(format!("conditions.{group} is not an object")),
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::measurement::test_curve;
    use serde_json::json;

    #[test]
    fn applying_an_input_changes_only_that_field_of_the_plan() {
        let m = test_curve("m", &json!({"test": "mtct", "n50": 20}));
        let p0 = m.plan(&[], 0).unwrap();
        for info in INPUTS {
            let p = apply(info, &m, 0.9).unwrap().plan(&[], 0).unwrap();
            let (a, b) = (nominal(info, &p0), nominal(info, &p));
            assert!((b / a - 0.9).abs() < 1e-12, "{}: {a} -> {b}", info.name);
            assert!(info.lo_factor < 1.0 && info.hi_factor > 1.0);
        }
        // the nominal MTCT interlayer is the paper's 0.76 mm
        assert!((nominal(&INPUTS[0], &p0) - 0.76).abs() < 1e-12);
        // a trial thickness is the nominal packing mapped onto it (paired); other inputs and the
        // measurement itself pack as before
        for info in INPUTS {
            let p = apply(info, &m, 0.9).unwrap().plan(&[], 0).unwrap();
            let want = (info.name == "interlayer_mm").then_some(0.76);
            assert_eq!(p.packing_interlayer_mm, want, "{}", info.name);
        }
        assert_eq!(p0.packing_interlayer_mm, None);
        // a UT film is not laminated: only the PVB modulus reaches it
        let ut = test_curve("ut", &json!({"test": "ut"}));
        for info in INPUTS {
            let a = apply(info, &ut, 0.9).unwrap();
            assert_eq!(a == ut, info.name != "pvb.emod_mpa", "{}", info.name);
            assert!(a.plan(&[], 0).is_ok(), "{}", info.name);
        }
    }
}
