//! From a spec read against the field table ([`super::read::Input`]) to a complete
//! [`Plan`]: each field's default and bounds come from the table; the steps here check what
//! one field's bounds cannot (a field against another, the specimen against the particle
//! size), resolve the effects against the registry, and cap the specimen's size.

use std::collections::BTreeMap;

use super::fields::{did_you_mean, num, Bounds};
use super::read::Input;
use super::{EffectSpec, SpecError, MAX_PARTICLES};
use crate::engine::config::{
    EffectPlan, GlassParams, InterfaceParams, InterfaceShape, Plan, PvbParams, Sizes, TestKind,
};
use crate::engine::effects::registry;
use crate::engine::scenario::crack_layout;

/// The validated plan of a read spec.
pub(super) fn plan(input: &Input) -> Result<Plan, SpecError> {
    let sizes = sizes(input)?;
    let geometry = geometry(input, &sizes)?;
    let crack_positions_mm = crack_positions(input, &sizes, geometry.length_mm)?;
    let plan = Plan {
        test: input.test,
        n50: fragment_count(input, &sizes, crack_positions_mm.as_deref())?,
        cracks: input.choice("cracks"),
        crack_positions_mm,
        adhesion: input.choice("adhesion"),
        resolution: input.resolution,
        glass_model: input.choice("glass_model"),
        effects: effects(input)?,
        seed: input.int("seed")?,
        speed_mm_s: input.num("speed_mm_s")?,
        displacement_mm: geometry.displacement_mm,
        length_mm: geometry.length_mm,
        width_mm: geometry.width_mm,
        interlayer_mm: geometry.interlayer_mm,
        // (inputs helper, issue 13: paired packings of the interlayer thickness)
        packing_interlayer_mm: packing_interlayer(input, geometry.interlayer_mm)?,
        glass_mm: geometry.glass_mm,
        crack_x_mm: geometry.crack_x_mm,
        temperature_c: input.num("temperature_c")?,
        mass_scale: input.num("mass_scale")?,
        damping: input.num("damping")?,
        dt_safety: input.num("dt_safety")?,
        dt_s: input.opt_num("dt_s")?,
        modulus_window_strain: input.opt_num("modulus_window_strain")?,
        curve_points: input.int("curve_points")? as usize,
        snapshots: input.int("snapshots")? as usize,
        pvb: pvb(input)?,
        interface: interface(input)?,
        glass: glass(input, &sizes)?,
        sizes,
    };
    check_size(&plan)?;
    check_interface(&plan)?;
    Ok(plan)
}

/// `packing_interlayer_mm` (paired packings, `engine/packing/mapped.rs`): within a factor 0.5-2
/// of `interlayer_mm` (the map compresses or stretches the band by that factor) and only with the
/// bumpy interface (the smooth wall finds its first PVB layer at the built geometry, which the
/// map does not carry over). (inputs helper, issue 13.)
fn packing_interlayer(input: &Input, interlayer_mm: f64) -> Result<Option<f64>, SpecError> {
    let Some(t_ref) = input.opt_num("packing_interlayer_mm")? else {
        return Ok(None);
    };
    let ratio = interlayer_mm / t_ref;
    if !(0.5..=2.0).contains(&ratio) {
        return Err(SpecError::new(
            "packing_interlayer_mm",
            format!(
                "interlayer_mm {} is {} x packing_interlayer_mm {}: the packing map needs 0.5-2",
                num(interlayer_mm),
                num(ratio),
                num(t_ref)
            ),
        ));
    }
    if input.choice::<InterfaceShape>("interface.shape") == InterfaceShape::Smooth {
        return Err(SpecError::new(
            "packing_interlayer_mm",
            "a mapped packing needs `interface.shape` `bumpy`".to_string(),
        ));
    }
    Ok(Some(t_ref))
}

/// The smooth glass wall keeps anchor members that reach over a crack line into the next
/// fragment's crack-face disks, so glass-glass contact there would push the fragments apart
/// with the lattice stiffness (docs/fidelity.md, section 6): the two are not combined.
fn check_interface(plan: &Plan) -> Result<(), SpecError> {
    if plan.interface.shape == InterfaceShape::Smooth && plan.has_effect("glass_contact") {
        return Err(SpecError::new(
            "interface.shape",
            "`smooth` cannot be combined with glass-glass contact (`glass_contact`): use `bumpy`"
                .to_string(),
        ));
    }
    Ok(())
}

/// Particle radii of the resolution (times `pvb.radius_scale`) and the glass disk radius.
fn sizes(input: &Input) -> Result<Sizes, SpecError> {
    let (pvb_r_min_mm, pvb_r_max_mm) = input.resolution.pvb_radii_mm();
    let scale = input.num("pvb.radius_scale")?;
    Ok(Sizes {
        pvb_r_min_mm: pvb_r_min_mm * scale,
        pvb_r_max_mm: pvb_r_max_mm * scale,
        glass_r_mm: input.num("glass.disk_radius_mm")?,
    })
}

/// Specimen dimensions, mm.
struct Geometry {
    length_mm: f64,
    width_mm: f64,
    interlayer_mm: f64,
    glass_mm: f64,
    crack_x_mm: f64,
    displacement_mm: f64,
}

/// Dimensions within their bounds and consistent with the particle sizes: the interlayer at
/// least one PVB particle thick, a UT strip at least two particles wide, a glass sheet at least
/// one disk thick, the crack two disk radii inside the specimen, the grip travel at most ten
/// specimen lengths.
fn geometry(input: &Input, sizes: &Sizes) -> Result<Geometry, SpecError> {
    let laminate = input.test != TestKind::Ut;
    let length_mm = input.num("length_mm")?;
    let width_mm = input.num("width_mm")?;
    let interlayer_mm = input.num("interlayer_mm")?;
    let glass_mm = input.num("glass_mm")?;
    let glass_r = sizes.glass_r_mm;
    let rmax = sizes.pvb_r_max_mm;
    if laminate && interlayer_mm < 2.0 * rmax {
        return Err(SpecError::new(
            "interlayer_mm",
            format!(
                "interlayer {interlayer_mm} mm is thinner than one PVB particle ({} mm) at this resolution",
                num(2.0 * rmax)
            ),
        ));
    }
    if !laminate && width_mm < 4.0 * rmax {
        return Err(SpecError::new(
            "width_mm",
            format!(
                "UT width {width_mm} mm is below two particle diameters ({} mm)",
                num(4.0 * rmax)
            ),
        ));
    }
    if laminate && glass_mm < 2.0 * glass_r {
        return Err(SpecError::new(
            "glass_mm",
            format!(
                "glass sheet {glass_mm} mm is thinner than one glass disk ({} mm)",
                num(2.0 * glass_r)
            ),
        ));
    }
    let crack_x_mm = input.num_or("crack_x_mm", length_mm / 2.0)?;
    let inside = Bounds {
        min: 2.0 * glass_r,
        min_exclusive: false,
        max: length_mm - 2.0 * glass_r,
    };
    if laminate && !inside.contains(crack_x_mm) {
        return Err(SpecError::new(
            "crack_x_mm",
            format!(
                "the crack must lie {} (two disk radii inside the specimen), got {}",
                inside.describe("mm"),
                num(crack_x_mm)
            ),
        ));
    }
    let displacement_mm = input.num("displacement_mm")?;
    if displacement_mm > 10.0 * length_mm {
        return Err(SpecError::new(
            "displacement_mm",
            format!(
                "must be at most 10 x length_mm = {} mm, got {}",
                num(10.0 * length_mm),
                num(displacement_mm)
            ),
        ));
    }
    Ok(Geometry {
        length_mm,
        width_mm,
        interlayer_mm,
        glass_mm,
        crack_x_mm,
        displacement_mm,
    })
}

/// Explicit MTCT crack positions of the top sheet (`crack_positions_mm`, read only for MTCT),
/// each finite, strictly increasing, and every fragment, the end ones included, at least
/// `crack_layout::MIN_FRAGMENT_RADII` glass disk radii (two disk diameters) long. Why two
/// diameters: each fragment is tiled by n = round(l / 2 r) disks of radius l / (2 n), so from two
/// disks on the tiled radius stays within 25 % of the nominal one (the interface row's bond
/// areas and the glass-contact columns are those of the rest of the specimen) and every
/// fragment has crack-face columns of its own at both cracks; shorter fragments would be one
/// disk whose radius is half the fragment. It is the same floor as for `n50` (the equal
/// layout's fragments, and its dropping of cracks near the ends).
fn crack_positions(
    input: &Input,
    sizes: &Sizes,
    length_mm: f64,
) -> Result<Option<Vec<f64>>, SpecError> {
    const F: &str = "crack_positions_mm";
    let Some(x) = input.nums(F) else {
        return Ok(None);
    };
    let m = crack_layout::margin_mm(sizes.glass_r_mm);
    let at = |k: usize, message: String| SpecError::new(format!("{F}[{k}]"), message);
    for (k, &v) in x.iter().enumerate() {
        if !v.is_finite() {
            return Err(at(k, format!("must be a finite number, got {}", num(v))));
        }
        if v < m || v > length_mm - m {
            return Err(at(
                k,
                format!(
                    "must lie in [{}, {}] mm (4 glass disk radii, {} mm, inside the {} mm specimen), got {}",
                    num(m),
                    num(length_mm - m),
                    num(m),
                    num(length_mm),
                    num(v)
                ),
            ));
        }
        let Some(&prev) = k.checked_sub(1).map(|j| &x[j]) else {
            continue;
        };
        if v <= prev {
            return Err(at(
                k,
                format!(
                    "must be greater than {F}[{}] = {} (positions strictly increasing), got {}",
                    k - 1,
                    num(prev),
                    num(v)
                ),
            ));
        }
        if v - prev < m {
            return Err(at(
                k,
                format!(
                    "is {} mm from {F}[{}] = {}: neighbouring cracks must be at least 4 glass disk radii ({} mm) apart",
                    num(v - prev),
                    k - 1,
                    num(prev),
                    num(m)
                ),
            ));
        }
    }
    Ok(Some(x))
}

/// Relative tolerance within which a given `n50` must agree with the N50 of the given crack
/// positions (a spec may state both; they describe one specimen).
pub const N50_AGREEMENT: f64 = 0.01;

/// N50: from explicit crack positions (`crack_layout::n50_of`, within the field's bounds and
/// agreeing with a given `n50`), else the field, with MTCT fragments (50 / sqrt(N50) mm) at
/// least two glass disks long.
fn fragment_count(
    input: &Input,
    sizes: &Sizes,
    positions: Option<&[f64]>,
) -> Result<f64, SpecError> {
    if let Some(x) = positions {
        return derived_n50(input, x);
    }
    let n50 = input.num("n50")?;
    let fragment_mm = 50.0 / n50.sqrt();
    let shortest_mm = 4.0 * sizes.glass_r_mm;
    if input.test == TestKind::Mtct && fragment_mm < shortest_mm {
        return Err(SpecError::new(
            "n50",
            format!(
                "N50 = {n50} gives fragments of {fragment_mm:.3} mm, shorter than two glass disks ({} mm)",
                num(shortest_mm)
            ),
        ));
    }
    Ok(n50)
}

/// The N50 of explicit crack positions (read as at least two, checked by `crack_positions`).
fn derived_n50(input: &Input, x: &[f64]) -> Result<f64, SpecError> {
    let spacing = crack_layout::mean_spacing_mm(x).unwrap_or(f64::NAN);
    let n50 = crack_layout::n50_of(x).unwrap_or(f64::NAN);
    let b = super::fields::field("n50")
        .and_then(|f| f.bounds)
        .expect("n50 has bounds");
    if !b.contains(n50) {
        return Err(SpecError::new(
            "crack_positions_mm",
            format!(
                "the mean crack spacing {} mm gives N50 = (50 / spacing)^2 = {}, outside n50's bounds ({})",
                num(spacing),
                num(n50),
                b.describe("-")
            ),
        ));
    }
    if input.given("n50") {
        let given = input.num("n50")?;
        if (given - n50).abs() > N50_AGREEMENT * n50 {
            return Err(SpecError::new(
                "n50",
                format!(
                    "n50 = {} disagrees with crack_positions_mm, whose mean crack spacing {} mm gives N50 = (50 / spacing)^2 = {}; leave n50 out (it is derived) or give one within {} % of it",
                    num(given),
                    num(spacing),
                    num(n50),
                    num(100.0 * N50_AGREEMENT)
                ),
            ));
        }
    }
    Ok(n50)
}

fn pvb(input: &Input) -> Result<PvbParams, SpecError> {
    Ok(PvbParams {
        emod_mpa: input.num("pvb.emod_mpa")?,
        kratio: input.num("pvb.kratio")?,
        tensile_strength_mpa: input.num("pvb.tensile_strength_mpa")?,
        cohesion_mpa: input.num("pvb.cohesion_mpa")?,
        friction_angle_deg: input.num("pvb.friction_angle_deg")?,
        soft_factor: input.num("pvb.soft_factor")?,
        cut_factor: input.num("pvb.cut_factor")?,
        soft_mode: input.choice("pvb.soft_mode"),
        moment_factor: input.num("pvb.moment_factor")?,
        friction: input.num("pvb.friction")?,
        density_kg_m3: input.num("pvb.density_kg_m3")?,
        porosity: input.num("pvb.porosity")?,
    })
}

fn interface(input: &Input) -> Result<InterfaceParams, SpecError> {
    Ok(InterfaceParams {
        kn_n_mm3: input.num("interface.kn_n_mm3")?,
        ks_n_mm3: input.num("interface.ks_n_mm3")?,
        tensile_strength_mpa: input.num("interface.tensile_strength_mpa")?,
        cohesion_mpa: input.num("interface.cohesion_mpa")?,
        friction_angle_deg: input.num("interface.friction_angle_deg")?,
        friction: input.num("interface.friction")?,
        shape: input.choice("interface.shape"),
    })
}

fn glass(input: &Input, sizes: &Sizes) -> Result<GlassParams, SpecError> {
    Ok(GlassParams {
        young_mpa: input.num("glass.young_mpa")?,
        poisson: input.num("glass.poisson")?,
        density_kg_m3: input.num("glass.density_kg_m3")?,
        tensile_strength_mpa: input.num("glass.tensile_strength_mpa")?,
        disk_radius_mm: Some(sizes.glass_r_mm),
    })
}

/// The effect list resolved against the registry, plus the `glass_contact` effect when the
/// `glass_contact` flag asks for it and the list lacks it. The flag has always meant full
/// lattice stiffness (`stiffness_factor` 1) with friction 0.7, so it keeps that meaning rather
/// than the effect's default (0.1, the diagnosis's rough crack faces).
fn effects(input: &Input) -> Result<Vec<EffectPlan>, SpecError> {
    let mut out = resolve_effects(&input.effects)?;
    if input.flag("glass_contact") && !out.iter().any(|e| e.name == "glass_contact") {
        out.extend(resolve_effects(&[EffectSpec {
            name: "glass_contact".into(),
            params: BTreeMap::from([
                ("stiffness_factor".to_string(), 1.0),
                ("friction".to_string(), 0.7),
            ]),
        }])?);
    }
    Ok(out)
}

/// Resolve effect specs against the registry: known name, known parameters, bounds, defaults.
pub fn resolve_effects(specs: &[EffectSpec]) -> Result<Vec<EffectPlan>, SpecError> {
    let mut out: Vec<EffectPlan> = Vec::with_capacity(specs.len());
    for (k, e) in specs.iter().enumerate() {
        let row = registry()
            .iter()
            .find(|r| r.name == e.name)
            .ok_or_else(|| {
                let names: Vec<&str> = registry().iter().map(|r| r.name).collect();
                let hint = match did_you_mean(&e.name, names.iter().copied()) {
                    Some(m) => format!("did you mean `{m}`?"),
                    None => format!("known: {}", names.join(", ")),
                };
                SpecError::new(
                    format!("effects[{k}].name"),
                    format!("unknown effect `{}`; {hint}", super::read::short(&e.name)),
                )
            })?;
        if out.iter().any(|o| o.name == e.name) {
            return Err(SpecError::new(
                format!("effects[{k}].name"),
                format!("effect `{}` given twice", e.name),
            ));
        }
        for key in e.params.keys() {
            if !row.params.iter().any(|p| p.name == key) {
                let names: Vec<&str> = row.params.iter().map(|p| p.name).collect();
                let hint = match did_you_mean(key, names.iter().copied()) {
                    Some(m) => format!("did you mean `{m}`?"),
                    None => format!("known: {}", names.join(", ")),
                };
                return Err(SpecError::new(
                    format!("effects[{k}].{}", super::read::short(key)),
                    format!("unknown parameter of `{}`; {hint}", e.name),
                ));
            }
        }
        let mut params = BTreeMap::new();
        for p in row.params {
            let v = e.params.get(p.name).copied().unwrap_or(p.default);
            let b = Bounds {
                min: p.min,
                min_exclusive: false,
                max: p.max,
            };
            if !v.is_finite() || !b.contains(v) {
                return Err(SpecError::new(
                    format!("effects[{k}].{}", p.name),
                    format!("must be {}, got {}", b.describe(p.unit), num(v)),
                ));
            }
            params.insert(p.name.to_string(), v);
        }
        out.push(EffectPlan {
            name: e.name.clone(),
            params,
        });
    }
    Ok(out)
}

/// Reject specimens beyond [`MAX_PARTICLES`] (memory and run-time guard).
fn check_size(plan: &Plan) -> Result<(), SpecError> {
    let n = plan.estimated_particles();
    if n > MAX_PARTICLES {
        return Err(SpecError::new(
            "length_mm",
            format!("this specimen needs about {n:.0} particles, more than the limit of {MAX_PARTICLES:.0}; use a smaller specimen or the coarse resolution"),
        ));
    }
    Ok(())
}
