//! `fraglam interface-probe`: the effective traction-separation law per unit area of the bumpy
//! and the smooth glass-PVB interface, by the virtual interface test of
//! `engine::scenario::interface_probe` (mode I pull and mode II shear of a short laminate,
//! several packing seeds), as JSON: stiffness, peak traction, energy to separation per mode and
//! interface (mean and sample sd over seeds, and per seed), and the bumpy / smooth ratios that
//! homogenise the bumpy interface onto the smooth wall (`glass_wall::HOMOGENISED`). With
//! `--account` the interface accounts of a laminate run, with `--lap-shear` those of the
//! single-face lap shear (the steady-front fracture probe), per seed and summarised.

use clap::Args;
use fraglam::engine::scenario::elastic_probe::Spread;
use fraglam::engine::scenario::interface_probe::{self, Mode, ProbeOptions, Response};
use fraglam::engine::scenario::laminate::GlassFace;
use serde_json::json;

#[derive(Args)]
pub struct InterfaceProbeArgs {
    /// Base spec (JSON) of the plan whose packing and interface constants are probed; its
    /// `interface.shape` is ignored (both interfaces are probed).
    #[arg(long, default_value = r#"{"test":"mtct"}"#)]
    spec: String,
    /// Number of packing seeds (1..=N).
    #[arg(long, default_value_t = 3)]
    seeds: u64,
    /// Specimen length, mm.
    #[arg(long, default_value_t = ProbeOptions::default().length_mm)]
    length_mm: f64,
    /// Speed of the moved glass fragment, mm/s.
    #[arg(long, default_value_t = ProbeOptions::default().speed_mm_s)]
    speed_mm_s: f64,
    /// Travel of the moved glass fragment, mm.
    #[arg(long, default_value_t = ProbeOptions::default().travel_mm)]
    travel_mm: f64,
    /// Only this interface (bumpy or smooth) [default: both].
    #[arg(long)]
    only: Option<String>,
    /// Print the recorded curves too (with `--account`: every interface bond broken in the
    /// window, with its loading at the step before).
    #[arg(long)]
    curves: bool,
    /// Also probe mixed-mode loading at these angles from the face, deg (comma-separated; 0 is
    /// mode II, 90 mode I): the top fragment moves along (cos psi, sin psi).
    #[arg(long, value_delimiter = ',')]
    mixed_deg: Vec<f64>,
    /// Only the mixed-mode probes (skip modes I and II).
    #[arg(long)]
    mixed_only: bool,
    /// Instead of the probe: the interface accounts of a laminate run of `--spec` (e.g.
    /// `{"test":"tct","displacement_mm":30}`) on each interface and seed: energy released by the
    /// interface bonds per mode, friction, the rest, per debonded area, over the second half of
    /// the travel, and the loading of the bonds at the step before they broke
    /// (`interface_probe::debond_account`).
    #[arg(long)]
    account: bool,
    /// The steady-front fracture probe: single-face lap shear, the TCT specimen of `--spec` with
    /// the top glass sheet taken away (`interface_probe::lap_shear_account`), on each interface
    /// and seed, with the accounts of `--account` and their mean and spread over the seeds
    /// (docs/fidelity.md, section 10).
    #[arg(long)]
    lap_shear: bool,
}

/// `--account`: the debond accounts of `base` on each interface and seed.
fn accounts(
    a: &InterfaceProbeArgs,
    base: &serde_json::Value,
    faces: &[(&str, GlassFace)],
) -> Result<serde_json::Value, String> {
    let mut out = serde_json::Map::new();
    for (name, _) in faces {
        let mut per_seed = Vec::new();
        for seed in 1..=a.seeds {
            let mut spec = base.clone();
            spec["seed"] = json!(seed);
            if !spec["interface"].is_object() {
                spec["interface"] = json!({});
            }
            spec["interface"]["shape"] = json!(name);
            let plan = fraglam::input::parse_spec(&spec).map_err(|e| e.to_string())?;
            let acc = if a.lap_shear {
                interface_probe::lap_shear_account(&plan, a.curves)
            } else {
                interface_probe::debond_account(&plan, a.curves)
            }
            .map_err(|e| e.to_string())?;
            per_seed.push(acc);
        }
        out.insert(
            name.to_string(),
            json!({"summary": account_summary(&per_seed), "per_seed": per_seed}),
        );
    }
    out.insert("spec".into(), base.clone());
    Ok(serde_json::Value::Object(out))
}

/// Mean and sample sd over the seeds of the accounts' headline figures (per debonded area).
fn account_summary(acc: &[interface_probe::DebondAccount]) -> serde_json::Value {
    use interface_probe::DebondAccount as D;
    let f = |g: &dyn Fn(&D) -> f64| Spread::of(&acc.iter().map(g).collect::<Vec<_>>());
    let damping = |d: &D| d.damping_n_mm.iter().sum::<f64>() / d.debonded_area_mm2.max(1e-300);
    let broken = |d: &D| (d.broken_tension + d.broken_shear).max(1) as f64;
    json!({
        "steady_force_n": f(&|d| d.steady_force_n),
        "force_first_half_n": f(&|d| d.force_halves_n[0]),
        "force_second_half_n": f(&|d| d.force_halves_n[1]),
        "work_of_separation_n_mm": f(&|d| d.per_area_n_mm[5]),
        "separation_first_half_n_mm": f(&|d| d.separation_halves_n_mm[0]),
        "separation_second_half_n_mm": f(&|d| d.separation_halves_n_mm[1]),
        "bond_energy_n_mm": f(&|d| d.per_area_n_mm[0] + d.per_area_n_mm[1]),
        "friction_n_mm": f(&|d| d.per_area_n_mm[2] + d.per_area_n_mm[3]),
        "damping_n_mm": f(&damping),
        "debonded_mm": f(&|d| d.debonded_length_mm[1] - d.debonded_length_mm[0]),
        "broken_shear_share": f(&|d| d.broken_shear as f64 / broken(d)),
        "face_phase_deg_tension": f(&|d| d.mixity_tension.face_phase_deg[0]),
        "face_phase_deg_shear": f(&|d| d.mixity_shear.face_phase_deg[0]),
        "face_phase_deg_all": f(&|d| {
            let (t, s) = (&d.mixity_tension, &d.mixity_shear);
            let n = (t.count + s.count).max(1) as f64;
            let m = |x: f64| if x.is_finite() { x } else { 0.0 };
            (m(t.face_phase_deg[0]) * t.count as f64 + m(s.face_phase_deg[0]) * s.count as f64) / n
        }),
    })
}

fn summary(rs: &[Response]) -> serde_json::Value {
    let f = |g: &dyn Fn(&Response) -> f64| Spread::of(&rs.iter().map(g).collect::<Vec<_>>());
    json!({
        "stiffness_n_mm3": f(&|r| r.stiffness_n_mm3),
        "peak_mpa": f(&|r| r.peak_mpa),
        "contact_stiffness_n_mm3": f(&|r| r.contact_stiffness_n_mm3),
        "energy_n_mm": f(&|r| r.energy_n_mm),
        "work_n_mm": f(&|r| r.work_n_mm),
        "debonded_fraction": f(&|r| r.debonded_fraction),
        "brittle_energy_n_mm": f(&|r| r.brittle_energy_n_mm),
        "residual_ratio": f(&|r| r.residual_ratio),
        "bond_area_ratio": f(&|r| r.bond_area_ratio),
        "kinetic_ratio_max": f(&|r| r.kinetic_ratio_max),
        "dissipation_n_mm": f(&|r| r.dissipation_n_mm),
        "face_phase_deg_tension": f(&|r| r.mixity_tension.face_phase_deg[0]),
        "face_phase_deg_shear": f(&|r| r.mixity_shear.face_phase_deg[0]),
        "broken_shear_share": f(&|r| r.mixity_shear.count as f64 / (r.mixity_shear.count + r.mixity_tension.count).max(1) as f64),
        "per_seed": rs,
    })
}

pub fn main(a: InterfaceProbeArgs) -> Result<(), String> {
    if a.seeds == 0 || a.seeds > 100 {
        return Err(format!("--seeds must be 1..=100, got {}", a.seeds));
    }
    let ok = a.length_mm > 1.0 && a.length_mm <= 200.0 && a.speed_mm_s > 0.0;
    if !(ok && a.travel_mm > 0.0 && a.travel_mm / a.speed_mm_s <= 10.0) {
        return Err("--length-mm in (1, 200], --speed-mm-s > 0, travel / speed <= 10 s".into());
    }
    let base: serde_json::Value =
        serde_json::from_str(&a.spec).map_err(|e| format!("--spec: {e}"))?;
    let faces: Vec<(&str, GlassFace)> = match a.only.as_deref() {
        None => vec![("bumpy", GlassFace::Bumpy), ("smooth", GlassFace::Smooth)],
        Some("bumpy") => vec![("bumpy", GlassFace::Bumpy)],
        Some("smooth") => vec![("smooth", GlassFace::Smooth)],
        Some(o) => return Err(format!("--only must be bumpy or smooth, got {o}")),
    };
    if a.account || a.lap_shear {
        let out = accounts(&a, &base, &faces)?;
        println!(
            "{}",
            serde_json::to_string_pretty(&out).map_err(|e| e.to_string())?
        );
        return Ok(());
    }
    let opts = ProbeOptions {
        length_mm: a.length_mm,
        speed_mm_s: a.speed_mm_s,
        travel_mm: a.travel_mm,
        ..ProbeOptions::default()
    };
    let mut out = serde_json::Map::new();
    let mut means = std::collections::HashMap::new();
    for (name, face) in &faces {
        let mut per_mode = serde_json::Map::new();
        let mut modes: Vec<(String, Mode)> = if a.mixed_only {
            Vec::new()
        } else {
            vec![
                ("mode_i".into(), Mode::Normal),
                ("mode_ii".into(), Mode::Shear),
            ]
        };
        for &angle_deg in &a.mixed_deg {
            if !(0.0..=90.0).contains(&angle_deg) {
                return Err(format!("--mixed-deg must be in [0, 90], got {angle_deg}"));
            }
            modes.push((format!("mixed_{angle_deg}"), Mode::Mixed { angle_deg }));
        }
        for (key, mode) in modes {
            let mut rs = Vec::new();
            let mut curves = Vec::new();
            for seed in 1..=a.seeds {
                let mut spec = base.clone();
                spec["seed"] = json!(seed);
                let plan = fraglam::input::parse_spec(&spec).map_err(|e| e.to_string())?;
                let (r, c) =
                    interface_probe::run(&plan, *face, mode, &opts).map_err(|e| e.to_string())?;
                rs.push(r);
                if a.curves {
                    curves.push(c);
                }
            }
            let mut s = summary(&rs);
            if a.curves {
                s["curves"] = json!(curves);
            }
            means.insert((name.to_string(), key.clone()), s.clone());
            per_mode.insert(key, s);
        }
        out.insert(name.to_string(), serde_json::Value::Object(per_mode));
    }
    if faces.len() == 2 {
        // bumpy / smooth in the same probe: the factors that homogenise the bumpy interface onto
        // the smooth wall
        let mut h = serde_json::Map::new();
        let mut keys: Vec<&String> = means.keys().map(|k| &k.1).collect();
        keys.sort();
        keys.dedup();
        for key in keys {
            let b = &means[&("bumpy".to_string(), key.clone())];
            let s = &means[&("smooth".to_string(), key.clone())];
            let r = |q: &str| {
                b[q]["mean"].as_f64().unwrap_or(f64::NAN)
                    / s[q]["mean"].as_f64().unwrap_or(f64::NAN)
            };
            h.insert(
                key.into(),
                json!({"stiffness": r("stiffness_n_mm3"), "contact_stiffness": r("contact_stiffness_n_mm3"), "peak": r("peak_mpa"), "energy": r("energy_n_mm"), "work": r("work_n_mm"), "dissipation": r("dissipation_n_mm")}),
            );
        }
        out.insert("bumpy_over_smooth".into(), serde_json::Value::Object(h));
    }
    out.insert(
        "probe".into(),
        json!({"spec": base, "length_mm": a.length_mm, "speed_mm_s": a.speed_mm_s, "travel_mm": a.travel_mm, "seeds": a.seeds}),
    );
    println!(
        "{}",
        serde_json::to_string_pretty(&serde_json::Value::Object(out)).map_err(|e| e.to_string())?
    );
    Ok(())
}
