//! `fraglam packing-constants`: E, nu and G of the bonded PVB packing by virtual small-strain
//! tests (`engine::scenario::elastic_probe`), over several packing seeds, as JSON on stdout,
//! with the first-order shear-lag MTCT moduli (`analysis::shear_lag`) those constants give and
//! the plane-stress continuum reference (`analysis::shear_lag::continuum`, calibrated adhesion,
//! rigid glass, measured E and G): the limit the DEM converges to under PVB refinement.

use clap::Args;
use fraglam::analysis::shear_lag::continuum::{self, DEFAULT_NY};
use fraglam::analysis::shear_lag::{shear_lag_modulus_mpa, ShearLagInputs};
use fraglam::engine::scenario::elastic_probe::{self, ProbeOptions};
use fraglam::input::Cracks;
use serde_json::json;

#[derive(Args)]
pub struct ProbeArgs {
    /// Particle resolution: paper or coarse.
    #[arg(long, default_value = "paper")]
    resolution: String,
    /// Number of packing seeds (1..=N).
    #[arg(long, default_value_t = 3)]
    seeds: u64,
    /// Soft-bond normal-to-shear stiffness ratio [default: the spec default].
    #[arg(long)]
    kratio: Option<f64>,
    /// Bond gap, fraction of the smaller radius [default: the scenarios' value].
    #[arg(long)]
    bond_gap: Option<f64>,
    /// Target packing porosity [default: the spec default].
    #[arg(long)]
    porosity: Option<f64>,
    /// Soft-bond effective modulus E*, MPa [default: the spec default].
    #[arg(long)]
    emod_mpa: Option<f64>,
    /// Sample length, mm.
    #[arg(long, default_value_t = 12.0)]
    length_mm: f64,
    /// Sample width, mm.
    #[arg(long, default_value_t = 6.0)]
    width_mm: f64,
}

pub fn main(a: ProbeArgs) -> Result<(), String> {
    if a.seeds == 0 || a.seeds > 100 {
        return Err(format!("--seeds must be 1..=100, got {}", a.seeds));
    }
    if !(a.length_mm > 1.0 && a.width_mm > 1.0 && a.length_mm * a.width_mm <= 2000.0) {
        return Err("--length-mm and --width-mm must be > 1 mm with an area <= 2000 mm^2".into());
    }
    let mut pvb = serde_json::Map::new();
    if let Some(k) = a.kratio {
        pvb.insert("kratio".into(), json!(k));
    }
    if let Some(p) = a.porosity {
        pvb.insert("porosity".into(), json!(p));
    }
    if let Some(e) = a.emod_mpa {
        pvb.insert("emod_mpa".into(), json!(e));
    }
    let spec = json!({"test": "ut", "resolution": a.resolution, "pvb": pvb});
    let plan = fraglam::input::parse_spec(&spec).map_err(|e| e.to_string())?;
    let bond_gap = a.bond_gap.unwrap_or(ProbeOptions::default().bond_gap);
    if !(bond_gap.is_finite() && (0.0..=1.0).contains(&bond_gap)) {
        return Err(format!("--bond-gap must be in 0..1, got {bond_gap}"));
    }
    let opts = ProbeOptions {
        length_mm: a.length_mm,
        width_mm: a.width_mm,
        bond_gap,
    };
    let seeds: Vec<u64> = (1..=a.seeds).collect();
    let ens = elastic_probe::ensemble(&plan, &seeds, &opts);
    let out = json!({
        "constants": ens,
        "shear_lag": shear_lag_table(ens.e_mpa.mean, ens.g_mpa.mean)?,
    });
    println!(
        "{}",
        serde_json::to_string_pretty(&out).map_err(|e| e.to_string())?
    );
    Ok(())
}

/// Shear-lag MTCT initial moduli (default MTCT geometry) against N50, with the interlayer
/// modulus `e` and shear modulus `g` measured, and with G = E / 3 (incompressible PVB); and the
/// continuum reference with the measured pair (calibrated adhesion's interface, Table 2).
fn shear_lag_table(e: f64, g: f64) -> Result<serde_json::Value, String> {
    let mut rows = Vec::new();
    for n50 in [10.0, 45.0, 80.0, 115.0, 150.0] {
        let plan = fraglam::input::parse_spec(&json!({"test": "mtct", "n50": n50}))
            .map_err(|e| e.to_string())?;
        let mut row = serde_json::Map::new();
        row.insert("n50".into(), json!(n50));
        row.insert("fragment_mm".into(), json!(plan.fragment_length_mm()));
        for (gname, gv) in [("g_measured", g), ("g_e_over_3", e / 3.0)] {
            for (glass, rigid) in [("rigid", true), ("elastic", false)] {
                let inp = ShearLagInputs::from_plan(&plan, e, rigid);
                let al = shear_lag_modulus_mpa(&inp, gv, Cracks::Aligned);
                let of = shear_lag_modulus_mpa(&inp, gv, Cracks::Offset);
                row.insert(
                    format!("{gname}_{glass}"),
                    json!({"g_mpa": gv, "aligned_mpa": al, "offset_mpa": of, "ratio": of / al}),
                );
            }
        }
        let c = continuum::reference_for(&plan, e, g, DEFAULT_NY);
        let (al, of) = (c.aligned_mpa, c.offset_mpa);
        row.insert(
            "continuum".into(),
            json!({"g_mpa": g, "aligned_mpa": al, "offset_mpa": of, "ratio": of / al}),
        );
        rows.push(serde_json::Value::Object(row));
    }
    Ok(serde_json::Value::Array(rows))
}
