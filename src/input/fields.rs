//! The one table of spec fields: every input field's name, unit, default (per test or per
//! resolution where they differ), bounds, the tests it applies to, and its description, written
//! once. Validation ([`super::parse_spec`]), its error messages, the JSON Schema of the spec
//! ([`spec_json_schema`], for the OpenAPI document) and the README's "Spec fields" table
//! ([`markdown_table`], checked by `tests/spec_fields.rs`) all read [`FIELDS`].
//!
//! Defaults are the paper's (Wang et al. 2022, Tables 1 and 2) where it states them; where it
//! does not, the choice is ours and the description says so.

use serde_json::{json, Map, Value};

use crate::engine::config::TestKind;
use crate::engine::effects::registry;

/// What JSON a field takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A finite number.
    Number,
    /// A whole number >= 0.
    Integer,
    /// One of these strings.
    Choice(&'static [&'static str]),
    Bool,
    /// The list of effects, each `{"name": ..., <param>: number, ...}` (see the effect registry).
    Effects,
    /// A list of 2 to [`MAX_LIST_NUMBERS`] finite numbers in the field's unit (the reading checks
    /// the JSON types and the count; the checks of the values are a validation step of their
    /// own, which the description names).
    Numbers,
    /// An object of named sub-fields (`pvb`, `interface`, `glass`); its members are the table
    /// rows whose name starts with `<group>.`.
    Group,
}

/// Longest list a [`Kind::Numbers`] field takes (`crack_positions_mm`: 1000 cracks, far more
/// than a 2 m specimen cut into fragments of two glass disks at the coarse resolution holds
/// within the particle limit; it keeps the spec and its checks small).
pub const MAX_LIST_NUMBERS: usize = 1000;

/// A field's default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DefaultValue {
    /// The field must be given.
    Required,
    Num(f64),
    /// One value per test: UT, TCT, MTCT.
    ByTest([f64; 3]),
    /// One value per resolution: paper, coarse.
    ByResolution {
        paper: f64,
        coarse: f64,
    },
    Choice(&'static str),
    Bool(bool),
    /// Computed from other fields in a named validation step; the text says how.
    Derived(&'static str),
    /// No value unless given (the field is optional in the plan too).
    Absent,
    /// An empty list.
    Empty,
}

/// Allowed range of a numeric field: `min < v` (exclusive) or `min <= v`, and `v <= max`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub min: f64,
    pub min_exclusive: bool,
    pub max: f64,
}

impl Bounds {
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.min_exclusive {
            v > self.min
        } else {
            v >= self.min
        };
        above && v <= self.max
    }

    /// `> 0 and <= 2000`, `in [0, 1]`.
    pub fn describe(&self, unit: &str) -> String {
        let u = if unit == "-" || unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        if self.min_exclusive {
            format!("> {} and <= {}{u}", num(self.min), num(self.max))
        } else {
            format!("in [{}, {}]{u}", num(self.min), num(self.max))
        }
    }
}

/// One spec field.
#[derive(Debug, Clone, Copy)]
pub struct Field {
    /// JSON path: `n50`, or `pvb.emod_mpa` for a member of a group.
    pub name: &'static str,
    /// Unit (`mm`, `MPa`, `-` for dimensionless or not a quantity).
    pub unit: &'static str,
    pub kind: Kind,
    pub default: DefaultValue,
    /// Range of a number or integer (None for choices, flags, lists and groups).
    pub bounds: Option<Bounds>,
    /// Tests the field applies to; giving it for another test is an error.
    pub tests: &'static [TestKind],
    pub description: &'static str,
}

impl Field {
    /// Whether this is a member of a group (`pvb.emod_mpa`).
    pub fn group(&self) -> Option<&'static str> {
        self.name.split_once('.').map(|(g, _)| g)
    }

    pub fn applies_to(&self, test: TestKind) -> bool {
        self.tests.contains(&test)
    }

    /// `mtct`, `tct and mtct`.
    pub fn tests_text(&self) -> String {
        if self.tests.len() == TestKind::ALL.len() {
            return "all".into();
        }
        let names: Vec<&str> = self.tests.iter().map(|t| t.as_str()).collect();
        match names.as_slice() {
            [one] => one.to_string(),
            [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
            [] => "none".into(),
        }
    }

    /// The numeric default for this test and resolution, if the default is a number.
    pub fn default_num(&self, test: TestKind, paper: bool) -> Option<f64> {
        match self.default {
            DefaultValue::Num(v) => Some(v),
            DefaultValue::ByTest(v) => Some(v[test_index(test)]),
            DefaultValue::ByResolution { paper: p, coarse } => Some(if paper { p } else { coarse }),
            _ => None,
        }
    }

    /// The default as the README shows it.
    pub fn default_text(&self) -> String {
        match self.default {
            DefaultValue::Required => "required".into(),
            DefaultValue::Num(v) => num(v),
            DefaultValue::ByTest(v) => {
                let parts: Vec<String> = TestKind::ALL
                    .iter()
                    .filter(|t| self.applies_to(**t))
                    .map(|t| format!("{} {}", t.as_str().to_uppercase(), num(v[test_index(*t)])))
                    .collect();
                parts.join(", ")
            }
            DefaultValue::ByResolution { paper, coarse } => {
                format!("paper {}, coarse {}", num(paper), num(coarse))
            }
            DefaultValue::Choice(c) => format!("`{c}`"),
            DefaultValue::Bool(b) => b.to_string(),
            DefaultValue::Derived(how) => how.into(),
            DefaultValue::Absent => "none".into(),
            DefaultValue::Empty => "`[]`".into(),
        }
    }

    /// The bounds as the README shows them.
    pub fn bounds_text(&self) -> String {
        match (self.kind, self.bounds) {
            (Kind::Choice(c), _) => c
                .iter()
                .map(|s| format!("`{s}`"))
                .collect::<Vec<_>>()
                .join(", "),
            (Kind::Bool, _) => "`true`, `false`".into(),
            (Kind::Effects, _) => "see `GET /api/effects`".into(),
            (Kind::Numbers, _) => format!("list of 2 to {MAX_LIST_NUMBERS} numbers"),
            (Kind::Group, _) => "object".into(),
            (Kind::Integer, Some(b)) if b.max >= u64::MAX as f64 => {
                format!("integer >= {}", num(b.min))
            }
            (Kind::Integer, Some(b)) => format!("integer {}", b.describe("-")),
            (_, Some(b)) => b.describe("-"),
            (_, None) => "-".into(),
        }
    }
}

fn test_index(t: TestKind) -> usize {
    match t {
        TestKind::Ut => 0,
        TestKind::Tct => 1,
        TestKind::Mtct => 2,
    }
}

/// A number as a person writes it: `45`, `0.76`, `1e5`.
pub fn num(v: f64) -> String {
    if v != 0.0 && (v.abs() >= 1e5 || v.abs() < 1e-3) {
        let s = format!("{v:e}");
        return s;
    }
    let s = format!("{v}");
    if s.len() > 8 {
        format!("{v:.4}")
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        s
    }
}

const ALL: &[TestKind] = &[TestKind::Ut, TestKind::Tct, TestKind::Mtct];
const LAMINATES: &[TestKind] = &[TestKind::Tct, TestKind::Mtct];
const TCT: &[TestKind] = &[TestKind::Tct];
const MTCT: &[TestKind] = &[TestKind::Mtct];

/// `(0, max]`
const fn pos(max: f64) -> Option<Bounds> {
    Some(Bounds {
        min: 0.0,
        min_exclusive: true,
        max,
    })
}

/// `[min, max]`
const fn range(min: f64, max: f64) -> Option<Bounds> {
    Some(Bounds {
        min,
        min_exclusive: false,
        max,
    })
}

const fn number(
    name: &'static str,
    unit: &'static str,
    default: DefaultValue,
    bounds: Option<Bounds>,
    tests: &'static [TestKind],
    description: &'static str,
) -> Field {
    Field {
        name,
        unit,
        kind: Kind::Number,
        default,
        bounds,
        tests,
        description,
    }
}

const fn choice(
    name: &'static str,
    choices: &'static [&'static str],
    default: DefaultValue,
    tests: &'static [TestKind],
    description: &'static str,
) -> Field {
    Field {
        name,
        unit: "-",
        kind: Kind::Choice(choices),
        default,
        bounds: None,
        tests,
        description,
    }
}

const fn group(name: &'static str, tests: &'static [TestKind], description: &'static str) -> Field {
    Field {
        name,
        unit: "-",
        kind: Kind::Group,
        default: DefaultValue::Derived("member defaults"),
        bounds: None,
        tests,
        description,
    }
}

use DefaultValue::{ByResolution, ByTest, Num};

/// Every spec field, top-level fields first, then the members of each group.
pub static FIELDS: &[Field] = &[
    choice("test", &["ut", "tct", "mtct"], DefaultValue::Required, ALL,
        "which test: PVB uniaxial tension (`ut`), through-crack tension (`tct`) or multi-fragment TCT (`mtct`)"),
    number("n50", "-", Num(45.0), pos(10_000.0), MTCT,
        "fragments in 50 x 50 mm; fragment length = 50 / sqrt(N50) mm; with `crack_positions_mm` derived from their mean spacing l as (50 / l)^2, and a given `n50` must agree within 1 %"),
    choice("cracks", &["aligned", "offset"], DefaultValue::Choice("aligned"), MTCT,
        "crack layout: both sheets cracked at the same places, or the bottom sheet's cracks at the middle of the top sheet's fragments (the paper's non-aligned)"),
    Field {
        name: "crack_positions_mm",
        unit: "mm",
        kind: Kind::Numbers,
        default: DefaultValue::Derived("equally spaced from `n50`"),
        bounds: None,
        tests: MTCT,
        description: "top glass sheet's crack positions, mm from the specimen's left (clamped) end, strictly increasing; each crack at least 4 glass disk radii (two disk diameters) from either end and from its neighbours; the bottom sheet follows `cracks` (`offset`: midpoints of neighbouring top cracks, plus half the end spacing beyond the outermost ones); `n50` is then derived from the mean spacing (README, Modelling conventions)",
    },
    choice("adhesion", &["calibrated", "shared_nodes"], DefaultValue::Choice("calibrated"), LAMINATES,
        "glass-PVB adhesion: breakable bonds with the paper's Table 2 values, or PVB particles that touch the glass move with it"),
    choice("resolution", &["paper", "coarse"], DefaultValue::Choice("paper"), ALL,
        "particle size: PVB radii 0.10-0.13 mm as the paper, or 0.15-0.195 mm (coarse, for tests)"),
    choice("glass_model", &["rigid", "bonded"], DefaultValue::Choice("rigid"), LAMINATES,
        "each glass fragment one rigid body, or a block of bonded disks"),
    Field {
        name: "effects",
        unit: "-",
        kind: Kind::Effects,
        default: DefaultValue::Empty,
        bounds: None,
        tests: ALL,
        description: "physical effects added to the paper's model, e.g. `[{\"name\": \"edge_debond\", \"length_mm\": 2}]`",
    },
    Field {
        name: "seed",
        unit: "-",
        kind: Kind::Integer,
        default: Num(1.0),
        bounds: range(0.0, u64::MAX as f64),
        tests: ALL,
        description: "seed of the particle packing",
    },
    number("speed_mm_s", "mm/s", Num(200.0), pos(1e5), ALL, "grip speed (the paper's 0.2 m/s)"),
    number("displacement_mm", "mm", ByTest([60.0, 30.0, 50.0]), pos(20_000.0), ALL,
        "grip travel at which the run stops (it also stops at failure); at most 10 x length_mm"),
    number("length_mm", "mm", ByTest([25.0, 125.0, 125.0]), pos(2000.0), ALL,
        "specimen length (UT: gauge length)"),
    number("width_mm", "mm", ByTest([6.0, 40.0, 40.0]), pos(2000.0), ALL,
        "specimen width: out of plane for TCT/MTCT, in plane for UT"),
    number("interlayer_mm", "mm", ByTest([0.76, 1.34, 0.76]), pos(50.0), ALL,
        "PVB thickness (UT: the film's out-of-plane thickness)"),
    number("packing_interlayer_mm", "mm", DefaultValue::Absent, pos(50.0), LAMINATES,
        "interlayer thickness at which the PVB packing and its bonds are built, then mapped onto interlayer_mm (paired packings: the diagnosis sets it to the nominal thickness so every trial thickness is the same specimen; 0.5-2 x interlayer_mm, bumpy interface only); default: packed at interlayer_mm"),
    number("glass_mm", "mm", Num(5.0), pos(100.0), LAMINATES, "glass sheet thickness"),
    number("crack_x_mm", "mm", DefaultValue::Derived("length_mm / 2"), pos(2000.0), TCT,
        "crack position along the specimen; at least two glass disk radii from either end"),
    number("temperature_c", "degC", Num(20.0), range(-60.0, 150.0), ALL,
        "test temperature (read only by the `temperature` effect)"),
    number("mass_scale", "-", Num(160.0), range(1.0, 1e8), ALL,
        "density scaling of the disks for quasi-static runs (rigid fragments keep their physical mass); 160 makes the PVB time step meet the fragments' own (our choice)"),
    number("damping", "-", Num(0.7), range(0.0, 0.99), ALL, "local (non-viscous) damping alpha"),
    number("dt_safety", "-", Num(0.8), range(1e-4, 1.0), ALL,
        "safety factor on the stiffness-based time step sqrt(m / sum k)"),
    number("dt_s", "s", DefaultValue::Absent, pos(1.0), ALL,
        "fixed time step, overriding dt_safety (rejected if above the stable step)"),
    Field {
        name: "glass_contact",
        unit: "-",
        kind: Kind::Bool,
        default: DefaultValue::Bool(false),
        bounds: None,
        tests: LAMINATES,
        description: "shorthand for the `glass_contact` effect at full lattice stiffness (`stiffness_factor` 1, `friction` 0.7): compressive glass-glass contact; the paper has none",
    },
    number("modulus_window_strain", "-", DefaultValue::Absent, pos(0.5), ALL,
        "fixed strain window of the initial-modulus fit (least-squares slope over [0, window]); default: TCT/MTCT the points before the first bond broken during loading, UT the window 0.01 (README, Modelling conventions)"),
    Field {
        name: "curve_points",
        unit: "-",
        kind: Kind::Integer,
        default: Num(400.0),
        bounds: range(10.0, 20_000.0),
        tests: ALL,
        description: "number of curve points returned",
    },
    Field {
        name: "snapshots",
        unit: "-",
        kind: Kind::Integer,
        default: Num(6.0),
        bounds: range(0.0, 20.0),
        tests: ALL,
        description: "number of specimen snapshots returned",
    },
    group("pvb", ALL, "PVB soft-bond parameters (the paper's Table 1)"),
    group("interface", LAMINATES, "glass-PVB adhesion bond parameters (the paper's Table 2)"),
    group("glass", LAMINATES, "glass parameters"),
    number("pvb.emod_mpa", "MPa", Num(8.0), pos(1e5), ALL, "effective modulus E* of the soft bond (sb_emod)"),
    number("pvb.kratio", "-", Num(14.0), pos(1e4), ALL, "normal-to-shear stiffness ratio (sb_kratio)"),
    number("pvb.tensile_strength_mpa", "MPa", Num(21.0), pos(1e5), ALL,
        "bond tensile strength (sb_ref_str / 2 = 42 / 2)"),
    number("pvb.cohesion_mpa", "MPa", Num(84.0), pos(1e6), ALL,
        "bond cohesion (tensile strength / 0.25, the literal reading of the paper's beta)"),
    number("pvb.friction_angle_deg", "deg", Num(0.0), range(0.0, 89.0), ALL,
        "bond friction angle (sb_fa; not given in the paper)"),
    number("pvb.soft_factor", "-", Num(10.0), range(0.0, 1e4), ALL, "softening factor (sb_soft)"),
    number("pvb.cut_factor", "-", Num(0.1), range(0.0, 1.0), ALL, "softening tensile strength factor (sb_cut)"),
    choice("pvb.soft_mode", &["a", "b"], DefaultValue::Choice("b"), ALL,
        "softening slope kn / sb_soft (`a`) or sb_soft x kn (`b`); `b` chosen by calibration, see docs/physics.md, Soft bond"),
    number("pvb.moment_factor", "-", Num(1.0), range(0.0, 1.0), ALL, "moment-contribution factor (sb_mcf)"),
    number("pvb.friction", "-", Num(0.5), range(0.0, 10.0), ALL,
        "contact friction coefficient once the bond is gone (not given in the paper)"),
    number("pvb.density_kg_m3", "kg/m^3", Num(1070.0), pos(1e5), ALL, "PVB density"),
    number("pvb.radius_scale", "-", Num(1.0), range(0.25, 2.0), ALL,
        "factor on the resolution's PVB particle radii (refinement studies: 0.5 gives about 4x the PVB particles and 2x the steps; docs/fidelity.md, section 7)"),
    number("pvb.porosity", "-", Num(0.16), range(0.10, 0.5), ALL,
        "target 2D porosity of the packing (not given in the paper)"),
    number("interface.kn_n_mm3", "N/mm^3", Num(53.0), pos(1e7), LAMINATES, "normal bond stiffness per area (pb_kn)"),
    number("interface.ks_n_mm3", "N/mm^3", Num(30.0), pos(1e7), LAMINATES, "shear bond stiffness per area (pb_ks)"),
    number("interface.tensile_strength_mpa", "MPa", Num(8.0), pos(1e5), LAMINATES,
        "delamination (tensile) strength (pb_ten)"),
    number("interface.cohesion_mpa", "MPa", Num(6.0), pos(1e5), LAMINATES, "cohesion (pb_coh)"),
    number("interface.friction_angle_deg", "deg", Num(25.0), range(0.0, 89.0), LAMINATES, "friction angle (pb_fa)"),
    number("interface.friction", "-", Num(0.5), range(0.0, 10.0), LAMINATES,
        "friction coefficient of the contact after debonding (not given in the paper)"),
    choice("interface.shape", &["bumpy", "smooth"], DefaultValue::Choice("bumpy"), LAMINATES,
        "glass-PVB interface: the interface row of glass disks carries the adhesion (`bumpy`, the paper's discretisation and TCT calibration) or a flat face per fragment with the bumpy Table 2 interface homogenised per unit area (`smooth`: independent of the glass disk radius; TCT 248 N on seeds 1-3, 268 N on 16, quasi-static at the default mass_scale; docs/fidelity.md, section 8)"),
    number("glass.young_mpa", "MPa", Num(70_000.0), pos(1e7), LAMINATES, "Young's modulus"),
    number("glass.poisson", "-", Num(0.22), range(0.0, 1.0 / 3.0), LAMINATES,
        "Poisson's ratio (the plane-stress hexagonal lattice needs nu <= 1/3)"),
    number("glass.density_kg_m3", "kg/m^3", Num(2500.0), pos(1e5), LAMINATES, "glass density"),
    number("glass.tensile_strength_mpa", "MPa", Num(45.0), pos(1e5), LAMINATES,
        "glass-glass bond tensile strength (bonded glass model)"),
    number("glass.disk_radius_mm", "mm", ByResolution { paper: 0.25, coarse: 0.375 }, pos(5.0), LAMINATES,
        "glass disk radius (our choice; the paper does not state it)"),
];

/// The table row of a field path (`n50`, `pvb.emod_mpa`).
pub fn field(name: &str) -> Option<&'static Field> {
    FIELDS.iter().find(|f| f.name == name)
}

/// The rows directly under `group` (`None`: the top level), in table order.
pub fn members(group: Option<&str>) -> impl Iterator<Item = &'static Field> + '_ {
    FIELDS
        .iter()
        .filter(move |f| match (group, f.name.split_once('.')) {
            (None, None) => true,
            (Some(g), Some((fg, _))) => fg == g,
            _ => false,
        })
}

/// Levenshtein distance (for "did you mean").
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The closest of `candidates` to `given`, if it is a plausible slip: at most a third of the
/// letters changed (at least one), ignoring case, or the name without its unit suffix
/// (`emod` for `emod_mpa`).
pub fn did_you_mean<'a>(
    given: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let g = given.to_lowercase();
    let limit = (g.chars().count() / 3).max(1);
    candidates
        .into_iter()
        .map(|c| {
            let c_low = c.to_lowercase();
            let unit_dropped = g.len() >= 3 && c_low.starts_with(&format!("{g}_"));
            let d = edit_distance(&g, &c_low);
            (if unit_dropped { d.min(limit) } else { d }, c)
        })
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

/// JSON Schema (the OpenAPI 3.0 dialect: `exclusiveMinimum` is a flag) of a job spec, built
/// from [`FIELDS`] and the effect registry. Per-test defaults, which a schema `default` cannot
/// express, are in `x-default-by-test`; units in `x-unit`; the tests a field applies to in
/// `x-tests`.
pub fn spec_json_schema() -> Value {
    let mut schema = object_schema(None);
    schema["title"] = json!("Job spec");
    schema["description"] = json!("A simulation spec: every field is optional except `test`; defaults are the paper's; unknown fields, and fields that do not apply to the test, are rejected with the field's path.");
    schema["required"] = json!(["test"]);
    schema
}

fn object_schema(group: Option<&str>) -> Value {
    let mut props = Map::new();
    for f in members(group) {
        let key = f.name.rsplit('.').next().unwrap_or(f.name);
        let s = if f.kind == Kind::Group {
            let mut s = object_schema(Some(f.name));
            s["description"] = json!(f.description);
            s["x-tests"] = json!(f.tests.iter().map(|t| t.as_str()).collect::<Vec<_>>());
            s
        } else {
            field_schema(f)
        };
        props.insert(key.to_string(), s);
    }
    json!({"type": "object", "additionalProperties": false, "properties": props})
}

/// The JSON Schema of one field. Long because it is one match over every field kind, each arm a
/// few schema keys; split up, the kinds would no longer read side by side.
fn field_schema(f: &Field) -> Value {
    let mut s = Map::new();
    let mut description = f.description.to_string();
    match f.kind {
        Kind::Number => {
            s.insert("type".into(), json!("number"));
        }
        Kind::Integer => {
            s.insert("type".into(), json!("integer"));
        }
        Kind::Choice(c) => {
            s.insert("type".into(), json!("string"));
            s.insert("enum".into(), json!(c));
        }
        Kind::Bool => {
            s.insert("type".into(), json!("boolean"));
        }
        Kind::Effects => {
            s.insert("type".into(), json!("array"));
            s.insert("items".into(), effect_schema());
        }
        Kind::Numbers => {
            s.insert("type".into(), json!("array"));
            s.insert("items".into(), json!({"type": "number"}));
            s.insert("minItems".into(), json!(2));
            s.insert("maxItems".into(), json!(MAX_LIST_NUMBERS));
        }
        Kind::Group => {}
    }
    if let Some(b) = f.bounds {
        s.insert("minimum".into(), json!(b.min));
        if b.min_exclusive {
            s.insert("exclusiveMinimum".into(), json!(true));
        }
        if b.max < u64::MAX as f64 {
            s.insert("maximum".into(), json!(b.max));
        }
    }
    match f.default {
        DefaultValue::Num(v) if f.kind == Kind::Integer => {
            s.insert("default".into(), json!(v as u64));
        }
        DefaultValue::Num(v) => {
            s.insert("default".into(), json!(v));
        }
        DefaultValue::Choice(c) => {
            s.insert("default".into(), json!(c));
        }
        DefaultValue::Bool(b) => {
            s.insert("default".into(), json!(b));
        }
        DefaultValue::Empty => {
            s.insert("default".into(), json!([]));
        }
        DefaultValue::ByTest(v) => {
            let by: Map<String, Value> = TestKind::ALL
                .iter()
                .filter(|t| f.applies_to(**t))
                .map(|t| (t.as_str().to_string(), json!(v[test_index(*t)])))
                .collect();
            s.insert("x-default-by-test".into(), Value::Object(by));
        }
        DefaultValue::ByResolution { paper, coarse } => {
            s.insert(
                "x-default-by-resolution".into(),
                json!({"paper": paper, "coarse": coarse}),
            );
        }
        DefaultValue::Derived(_) | DefaultValue::Absent | DefaultValue::Required => {}
    }
    if !matches!(
        f.default,
        DefaultValue::Num(_) | DefaultValue::Choice(_) | DefaultValue::Bool(_)
    ) {
        description = format!("{description}. Default: {}.", f.default_text());
    }
    s.insert("description".into(), json!(description));
    if f.name != "test" && f.kind != Kind::Effects {
        // null stands for the default (OpenAPI 3.0 spelling)
        s.insert("nullable".into(), json!(true));
    }
    if f.unit != "-" {
        s.insert("x-unit".into(), json!(f.unit));
    }
    s.insert(
        "x-tests".into(),
        json!(f.tests.iter().map(|t| t.as_str()).collect::<Vec<_>>()),
    );
    Value::Object(s)
}

/// One effect entry: one alternative per registry row, with its parameters' bounds.
fn effect_schema() -> Value {
    let alternatives: Vec<Value> = registry()
        .iter()
        .map(|row| {
            let mut props = Map::new();
            props.insert("name".into(), json!({"type": "string", "enum": [row.name]}));
            for p in row.params {
                props.insert(
                    p.name.into(),
                    json!({"type": "number", "minimum": p.min, "maximum": p.max, "default": p.default,
                           "description": p.description, "x-unit": p.unit}),
                );
            }
            json!({"type": "object", "description": row.description, "required": ["name"],
                   "additionalProperties": false, "properties": props})
        })
        .collect();
    json!({"oneOf": alternatives})
}

/// The README's "Spec fields" table, generated from [`FIELDS`].
pub fn markdown_table() -> String {
    let mut out = String::from(
        "| field | unit | default | allowed | tests | meaning |\n|---|---|---|---|---|---|\n",
    );
    for f in FIELDS {
        if f.kind == Kind::Group {
            continue; // its members have rows of their own
        }
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} | {} |\n",
            f.name,
            f.unit,
            f.default_text(),
            f.bounds_text(),
            f.tests_text(),
            f.description.replace('|', "\\|"),
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_field_is_described_with_unit_default_and_bounds() {
        for f in FIELDS {
            assert!(!f.unit.is_empty(), "{}: no unit (use \"-\")", f.name);
            assert!(f.description.len() > 8, "{}: no description", f.name);
            assert!(!f.tests.is_empty(), "{}: applies to no test", f.name);
            match f.kind {
                Kind::Number | Kind::Integer => {
                    assert!(f.bounds.is_some(), "{}: a number needs bounds", f.name)
                }
                _ => assert!(f.bounds.is_none(), "{}: bounds on a non-number", f.name),
            }
            if let Some(g) = f.group() {
                let parent = field(g).unwrap_or_else(|| panic!("{}: no group row", f.name));
                assert_eq!(parent.kind, Kind::Group);
                for t in f.tests {
                    assert!(
                        parent.applies_to(*t),
                        "{}: group does not apply to {t:?}",
                        f.name
                    );
                }
            }
            assert_eq!(
                FIELDS.iter().filter(|o| o.name == f.name).count(),
                1,
                "{} listed twice",
                f.name
            );
        }
    }

    #[test]
    fn defaults_lie_within_bounds_and_choices() {
        for f in FIELDS {
            for test in TestKind::ALL {
                for paper in [true, false] {
                    if let (Some(v), Some(b)) = (f.default_num(test, paper), f.bounds) {
                        assert!(b.contains(v), "{}: default {v} outside {b:?}", f.name);
                        if f.kind == Kind::Integer {
                            assert_eq!(v.fract(), 0.0, "{}", f.name);
                        }
                    }
                }
            }
            match (f.kind, f.default) {
                (Kind::Choice(c), DefaultValue::Choice(d)) => assert!(c.contains(&d), "{}", f.name),
                (Kind::Choice(_), DefaultValue::Required) => {}
                (Kind::Choice(_), d) => panic!("{}: choice with default {d:?}", f.name),
                (Kind::Bool, d) => assert!(matches!(d, DefaultValue::Bool(_)), "{}", f.name),
                (Kind::Number | Kind::Integer, d) => assert!(
                    matches!(
                        d,
                        Num(_)
                            | ByTest(_)
                            | ByResolution { .. }
                            | DefaultValue::Derived(_)
                            | DefaultValue::Absent
                    ),
                    "{}: {d:?}",
                    f.name
                ),
                _ => {}
            }
        }
    }

    #[test]
    fn every_plan_field_comes_from_the_table_and_back() {
        // the plan's serialised keys, nested groups as `group.key`
        let plan = super::super::parse_spec(&serde_json::json!({"test": "mtct"})).unwrap();
        let v = serde_json::to_value(&plan).unwrap();
        let mut keys = vec![];
        for (k, val) in v.as_object().unwrap() {
            match val.as_object() {
                Some(inner) if field(k).map(|f| f.kind) == Some(Kind::Group) => {
                    keys.extend(inner.keys().map(|ik| format!("{k}.{ik}")))
                }
                _ => keys.push(k.clone()),
            }
        }
        // `sizes` is derived from `resolution`, `pvb.radius_scale` and `glass.disk_radius_mm`;
        // `crack_positions_mm` and `packing_interlayer_mm` are left out of the serialised plan
        // when not given (cache keys keep their form)
        let explicit = super::super::parse_spec(&serde_json::json!({
            "test": "mtct", "crack_positions_mm": [40, 60, 80], "packing_interlayer_mm": 0.76
        }))
        .unwrap();
        let v = serde_json::to_value(&explicit).unwrap();
        keys.extend(
            v.as_object()
                .unwrap()
                .keys()
                .filter(|k| !keys.contains(k))
                .cloned()
                .collect::<Vec<_>>(),
        );
        for k in &keys {
            assert!(
                k == "sizes" || field(k).is_some(),
                "plan field `{k}` has no table row"
            );
        }
        for f in FIELDS.iter().filter(|f| f.kind != Kind::Group) {
            // `glass_contact` is input sugar: it becomes an entry of `effects`;
            // `pvb.radius_scale` is folded into `sizes`
            assert!(
                ["glass_contact", "pvb.radius_scale"].contains(&f.name)
                    || keys.iter().any(|k| k == f.name),
                "table row `{}` is not in the plan",
                f.name
            );
        }
    }

    #[test]
    fn did_you_mean_finds_near_misses_only() {
        let top: Vec<&str> = members(None).map(|f| f.name).collect();
        let near = |s: &str| did_you_mean(s, top.iter().copied());
        assert_eq!(near("n5O"), Some("n50"));
        assert_eq!(near("displacment_mm"), Some("displacement_mm"));
        assert_eq!(near("Seed"), Some("seed"));
        assert_eq!(near("frobnicate"), None);
    }

    #[test]
    fn schema_lists_every_field_with_bounds() {
        let s = spec_json_schema();
        assert_eq!(s["required"], json!(["test"]));
        assert_eq!(s["properties"]["n50"]["minimum"], json!(0.0));
        assert_eq!(s["properties"]["n50"]["exclusiveMinimum"], json!(true));
        assert_eq!(s["properties"]["n50"]["default"], json!(45.0));
        assert_eq!(s["properties"]["n50"]["nullable"], json!(true));
        assert_eq!(s["properties"]["test"].get("nullable"), None);
        assert_eq!(
            s["properties"]["displacement_mm"]["x-default-by-test"]["tct"],
            json!(30.0)
        );
        assert_eq!(
            s["properties"]["pvb"]["properties"]["soft_mode"]["enum"],
            json!(["a", "b"])
        );
        assert_eq!(s["properties"]["pvb"]["additionalProperties"], json!(false));
        let n_effects = s["properties"]["effects"]["items"]["oneOf"]
            .as_array()
            .unwrap()
            .len();
        assert_eq!(n_effects, registry().len());
        let top = s["properties"].as_object().unwrap().len();
        assert_eq!(top, members(None).count());
    }
}
