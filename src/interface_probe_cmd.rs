//! `fraglam interface-probe`: the effective traction-separation law per unit area of the bumpy
//! and the smooth glass-PVB interface, by the virtual interface test of
//! `engine::scenario::interface_probe` (mode I pull and mode II shear of a short laminate,
//! several packing seeds), as JSON: stiffness, peak traction, energy to separation per mode and
//! interface (mean and sample sd over seeds, and per seed), and the bumpy / smooth ratios that
//! homogenise the bumpy interface onto the smooth wall (`glass_wall::HOMOGENISED`).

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
    /// Print the recorded curves too.
    #[arg(long)]
    curves: bool,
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
        for mode in [Mode::Normal, Mode::Shear] {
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
            let key = match mode {
                Mode::Normal => "mode_i",
                Mode::Shear => "mode_ii",
            };
            means.insert((name.to_string(), key), s.clone());
            per_mode.insert(key.into(), s);
        }
        out.insert(name.to_string(), serde_json::Value::Object(per_mode));
    }
    if faces.len() == 2 {
        // bumpy / smooth in the same probe: the factors that homogenise the bumpy interface onto
        // the smooth wall
        let mut h = serde_json::Map::new();
        for key in ["mode_i", "mode_ii"] {
            let b = &means[&("bumpy".to_string(), key)];
            let s = &means[&("smooth".to_string(), key)];
            let r = |q: &str| {
                b[q]["mean"].as_f64().unwrap_or(f64::NAN)
                    / s[q]["mean"].as_f64().unwrap_or(f64::NAN)
            };
            h.insert(
                key.into(),
                json!({"stiffness": r("stiffness_n_mm3"), "contact_stiffness": r("contact_stiffness_n_mm3"), "peak": r("peak_mpa"), "energy": r("energy_n_mm"), "work": r("work_n_mm")}),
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
