//! The paper's targets (Wang et al. 2022), checked at resolutions CI can afford. Each test states
//! the paper's claim; the figures measured at paper resolution are in the README, including the
//! targets the model misses (those are not asserted here, and not tuned for).

use fraglam::engine::result::{FailureMode, RunResult};
use fraglam::engine::{run, Silent};
use fraglam::input::parse_spec;
use serde_json::{json, Value};

fn sim(spec: Value) -> RunResult {
    run(&parse_spec(&spec).expect("valid spec"), &mut Silent).expect("run")
}

/// Mean force over the second half of the run (the steady-state estimate, robust to DEM noise).
fn steady_force(r: &RunResult) -> f64 {
    let f = &r.curve.force_n;
    let h = &f[f.len() / 2..];
    h.iter().sum::<f64>() / h.len() as f64
}

/// Paper 2.2: TCT (125 x 40 mm, 5 / 1.34 / 5 mm) delaminates at a steady force of about 300 N.
/// On the default bumpy interface; the smooth wall (`interface.shape` smooth) misses it,
/// 228 +- 27 N at mass_scale 40 (docs/fidelity.md, section 6).
#[test]
fn tct_steady_delamination_force_is_about_300_n() {
    let a = sim(json!({"test": "tct", "snapshots": 0}));
    let fa = steady_force(&a);
    assert!(
        (240.0..=360.0).contains(&fa),
        "steady TCT force {fa:.0} N (paper ~300 N +-20 %)"
    );
}

/// TCT delaminates with a plateau, and the quasi-static check: halving the mass-scaling factor
/// changes the steady force by < 3 % (default bumpy interface; the smooth wall is not
/// quasi-static at 160: 209 N, 270 N at 80, 258 N at 40, 252 N at 20; docs/fidelity.md, section 6).
#[test]
fn tct_delaminates_with_a_plateau_and_mass_scaling_converged() {
    let a = sim(json!({"test": "tct", "snapshots": 0}));
    let fa = steady_force(&a);
    assert_eq!(a.metrics.failure_mode, FailureMode::Delamination);
    assert!(a.metrics.plateau_force_n.is_some(), "TCT shows a plateau");
    let b = sim(json!({"test": "tct", "snapshots": 0, "mass_scale": 80}));
    let fb = steady_force(&b);
    let change = (fa - fb).abs() / fb;
    assert!(
        change < 0.03,
        "mass scale 160 -> 80 changes the steady force {fa:.1} -> {fb:.1} N ({:.1} %)",
        100.0 * change
    );
}

fn modulus(n50: f64, cracks: &str) -> f64 {
    sim(json!({"test": "mtct", "n50": n50, "cracks": cracks, "displacement_mm": 1.5, "snapshots": 0})).metrics.initial_modulus_mpa
}

/// Paper 3.2 / Fig. 7: offset cracks stiffen the laminate (tension stiffening); the gain over
/// aligned cracks falls as fragments get smaller (N50 up).
#[test]
fn offset_over_aligned_initial_modulus_ratio_falls_with_n50() {
    let ratio = |n| modulus(n, "offset") / modulus(n, "aligned");
    let (r10, r45, r150) = (ratio(10.0), ratio(45.0), ratio(150.0));
    assert!(r10 > 1.3, "N50 = 10: ratio {r10:.2}");
    assert!(
        r10 > r45 && r45 > r150,
        "ratio must fall with N50: {r10:.2}, {r45:.2}, {r150:.2}"
    );
}

/// Paper Fig. 5(c) / 6(c): aligned cracks with shared nodes fail by interlayer tearing with a
/// brittle drop, and smaller fragments give a lower failure strength.
#[test]
fn aligned_shared_nodes_tears_and_smaller_fragments_fail_lower() {
    let big = sim(json!({"test": "mtct", "n50": 10, "adhesion": "shared_nodes", "snapshots": 0}));
    let small =
        sim(json!({"test": "mtct", "n50": 150, "adhesion": "shared_nodes", "snapshots": 0}));
    for r in [&big, &small] {
        assert_eq!(r.metrics.failure_mode, FailureMode::InterlayerTearing);
        assert!(r.broken_bonds.pvb_pvb_tension > 0, "the PVB itself breaks");
        assert_eq!(r.diagnostics.stop_reason, "failure");
    }
    assert!(
        small.metrics.peak_stress_mpa < big.metrics.peak_stress_mpa,
        "failure strength N50 150: {:.1} MPa, N50 10: {:.1} MPa",
        small.metrics.peak_stress_mpa,
        big.metrics.peak_stress_mpa
    );
}

/// Paper Fig. 5(d) / 6(d): with offset cracks and shared nodes the interlayer does not tear
/// (checked at N50 = 150, where the paper sees no local cracks either) and the laminate is much
/// stronger than with aligned cracks.
#[test]
fn offset_shared_nodes_does_not_tear_and_is_stronger() {
    let off = sim(
        json!({"test": "mtct", "n50": 150, "cracks": "offset", "adhesion": "shared_nodes", "snapshots": 0}),
    );
    assert_ne!(off.metrics.failure_mode, FailureMode::InterlayerTearing);
    let al = sim(json!({"test": "mtct", "n50": 150, "adhesion": "shared_nodes", "snapshots": 0}));
    assert!(off.metrics.peak_stress_mpa > 1.5 * al.metrics.peak_stress_mpa);
}

/// Paper Fig. 6(a): calibrated adhesion delaminates progressively with a stress plateau.
#[test]
fn calibrated_adhesion_delaminates_with_a_plateau() {
    let r = sim(json!({"test": "mtct", "n50": 10, "snapshots": 0}));
    assert_eq!(r.metrics.failure_mode, FailureMode::Delamination);
    let p = r.metrics.plateau_stress_mpa.expect("a plateau");
    assert!(p > 0.5 * r.metrics.peak_stress_mpa);
    assert!(
        r.debonded_length_mm > 10.0,
        "debonded {:.1} mm",
        r.debonded_length_mm
    );
}

/// Rigid fragments (fast) and bonded-disk fragments (faithful) agree (glass is ~1e4 times stiffer
/// than PVB). Low mass scaling, because bonded glass disks carry the scaled mass.
#[test]
fn rigid_and_bonded_glass_agree() {
    let base = json!({"test": "mtct", "resolution": "coarse", "n50": 10, "cracks": "offset", "displacement_mm": 1.25, "mass_scale": 10, "snapshots": 0});
    let mut bonded = base.clone();
    bonded["glass_model"] = json!("bonded");
    let (r, b) = (sim(base), sim(bonded));
    let (er, eb) = (r.metrics.initial_modulus_mpa, b.metrics.initial_modulus_mpa);
    assert!(
        (er - eb).abs() < 0.05 * er,
        "rigid {er:.0} MPa vs bonded {eb:.0} MPa"
    );
    assert!(b.diagnostics.rigid_bodies == 0 && r.diagnostics.rigid_bodies > 0);
}

/// Paper 2.1 / issue: the calibrated PVB shows large-strain, strain-hardening behaviour and fails
/// at a true strain of order 1 (soft-bond mode B, the default chosen by this calibration).
#[test]
fn ut_pvb_hardens_and_fails_at_true_strain_of_order_one() {
    let r = sim(json!({"test": "ut", "resolution": "coarse", "snapshots": 0}));
    let c = &r.curve;
    let at = |e: f64| {
        let k = c.strain.iter().position(|&s| s >= e).unwrap();
        c.stress_mpa[k]
    };
    // secant stiffness over [0.5, 0.7] exceeds that over [0.1, 0.3]: hardening
    assert!(at(0.7) - at(0.5) > at(0.3) - at(0.1), "no strain hardening");
    assert_eq!(r.metrics.failure_mode, FailureMode::InterlayerTearing);
    let ef = r.metrics.failure_strain.unwrap();
    assert!((0.5..2.0).contains(&ef), "true failure strain {ef:.2}");
}

/// Mean initial modulus (MPa) over packing seeds 1..=`seeds` of an MTCT spec (1.5 mm of travel
/// covers the 0.01 strain window of the 125 mm specimen).
fn ensemble_modulus(mut spec: Value, seeds: u64) -> f64 {
    spec["displacement_mm"] = json!(1.5);
    spec["snapshots"] = json!(0);
    let sum: f64 = (1..=seeds)
        .map(|s| {
            spec["seed"] = json!(s);
            sim(spec.clone()).metrics.initial_modulus_mpa
        })
        .sum();
    sum / seeds as f64
}

/// Issue 14, coarse 2-seed ensemble on the smooth wall: offset cracks stiffen (ratio > 1) and the gain falls with
/// N50 (paper Fig. 7), on ensemble means rather than one packing.
#[test]
fn coarse_ensemble_offset_over_aligned_ratio_is_above_one_and_falls() {
    let ratio = |n50: f64| {
        let base = json!({"test": "mtct", "resolution": "coarse", "n50": n50,
            "interface": {"shape": "smooth"}});
        let mut off = base.clone();
        off["cracks"] = json!("offset");
        ensemble_modulus(off, 2) / ensemble_modulus(base, 2)
    };
    let (r10, r45, r150) = (ratio(10.0), ratio(45.0), ratio(150.0));
    assert!(r150 > 1.0, "N50 = 150: ratio {r150:.2}");
    assert!(
        r10 > r45 && r45 > r150,
        "ratio must fall with N50: {r10:.2}, {r45:.2}, {r150:.2}"
    );
}

/// Issue 14: the smooth-wall interface does not depend on the glass disk radius: halving it (0.5 -> 0.25
/// mm) changes the aligned N50 10 initial modulus by < 5 % (coarse, 2 seeds).
#[test]
fn coarse_ensemble_modulus_does_not_depend_on_the_glass_disk_radius() {
    let e = |r: f64| {
        ensemble_modulus(
            json!({"test": "mtct", "resolution": "coarse", "n50": 10,
                "interface": {"shape": "smooth"}, "glass": {"disk_radius_mm": r}}),
            2,
        )
    };
    let (small, big) = (e(0.25), e(0.5));
    assert!(
        (big / small - 1.0).abs() < 0.05,
        "glass disk radius 0.25 -> 0.5 mm: {small:.0} -> {big:.0} MPa"
    );
}

/// Issue 14 (docs/fidelity.md, section 7): at small strain (0.25 mm at 20 mm/s, before the
/// soft bonds harden at the crack corners) the smooth-wall DEM aligned N50 10 modulus is the
/// plane-stress continuum's with the packing's E, G and Table 2 (`shear_lag::continuum`), not the
/// membrane shear lag's, which is about half of it. Coarse, seeds 1-2.
#[test]
fn coarse_smooth_aligned_modulus_meets_the_continuum_reference() {
    use fraglam::analysis::shear_lag::{continuum, mtct_reference};
    let spec = json!({"test": "mtct", "resolution": "coarse", "n50": 10, "cracks": "aligned",
        "interface": {"shape": "smooth"}, "displacement_mm": 0.25, "speed_mm_s": 20, "snapshots": 0});
    let plan = parse_spec(&spec).unwrap();
    let fe = continuum::mtct_continuum(&plan, continuum::DEFAULT_NY).unwrap();
    let sl = mtct_reference(&plan).unwrap();
    let dem = (1..=2)
        .map(|s| {
            let mut v = spec.clone();
            v["seed"] = json!(s);
            sim(v).metrics.initial_modulus_mpa
        })
        .sum::<f64>()
        / 2.0;
    assert!(
        (dem / fe.aligned_mpa - 1.0).abs() < 0.15,
        "DEM {dem:.1} MPa vs continuum {:.1} MPa",
        fe.aligned_mpa
    );
    assert!(
        dem > 1.5 * sl.aligned_mpa,
        "DEM {dem:.1} vs shear lag {:.1}",
        sl.aligned_mpa
    );
}
