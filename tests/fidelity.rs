//! Fidelity groundwork: the elastic constants of the bonded PVB packing (virtual tests), the
//! first-order shear-lag reference of the MTCT initial modulus, and the initial-modulus window
//! study. Closed-form checks plus one small coarse probe (fast).

use fraglam::analysis::modulus::{linear_range_modulus, window_study, LINEAR_TOLERANCE};
use fraglam::analysis::shear_lag::{shear_lag_modulus_mpa, ShearLagInputs};
use fraglam::engine::scenario::elastic_probe::{self, hex_network, ProbeOptions};
use fraglam::input::{parse_spec, Cracks};
use serde_json::json;

/// Triangular lattice of equal disks: E = 2 sqrt3 kn (kn + ks) / ((3 kn + ks) t),
/// nu = (kn - ks) / (3 kn + ks), G = sqrt3 (kn + ks) / (4 t).
#[test]
fn hex_lattice_probe_gives_the_lattice_formulas() {
    let (kn, ks) = (800.0, 200.0);
    let c = elastic_probe::constants(&hex_network(40.0, 20.0, 0.25, kn, ks, 5.0));
    let s3 = 3f64.sqrt();
    let e = 2.0 * s3 * kn * (kn + ks) / (3.0 * kn + ks);
    assert!((c.e_mpa / e - 1.0).abs() < 0.01, "E {} vs {e}", c.e_mpa);
    assert!(
        (c.nu - (kn - ks) / (3.0 * kn + ks)).abs() < 0.005,
        "nu {}",
        c.nu
    );
    assert!(
        (c.g_mpa / (s3 * (kn + ks) / 4.0) - 1.0).abs() < 0.01,
        "G {}",
        c.g_mpa
    );
}

/// Coarse PVB packing, 2 seeds: the network is linear in E* (doubling it doubles E and G, nu
/// unchanged), isotropic (mean measured G within 10 % of E / (2 (1 + nu))), and a lower kratio
/// (stiffer shear bonds) lowers nu.
#[test]
fn coarse_pvb_packing_is_linear_isotropic_and_follows_kratio() {
    let plan = |k: f64, e: f64| {
        parse_spec(&json!({"test": "ut", "resolution": "coarse",
            "pvb": {"kratio": k, "emod_mpa": e}}))
        .unwrap()
    };
    let opts = ProbeOptions {
        length_mm: 12.0,
        width_mm: 6.0,
        ..Default::default()
    };
    let a = elastic_probe::ensemble(&plan(14.0, 8.0), &[1, 2], &opts);
    let b = elastic_probe::ensemble(&plan(14.0, 16.0), &[1, 2], &opts);
    assert!((b.e_mpa.mean / a.e_mpa.mean - 2.0).abs() < 1e-6);
    assert!((b.g_mpa.mean / a.g_mpa.mean - 2.0).abs() < 1e-6);
    assert!((b.nu.mean - a.nu.mean).abs() < 1e-9);
    // per seed the shear window holds a few hundred disks (scatter about 10 %): the mean
    let g_iso = a.per_seed.iter().map(|c| c.g_isotropic_mpa).sum::<f64>() / 2.0;
    assert!(
        (a.g_mpa.mean / g_iso - 1.0).abs() < 0.1,
        "G {} vs isotropic {g_iso}",
        a.g_mpa.mean
    );
    let k1 = elastic_probe::ensemble(&plan(1.0, 8.0), &[1, 2], &opts);
    assert!(
        k1.nu.mean + 0.1 < a.nu.mean,
        "{} vs {}",
        k1.nu.mean,
        a.nu.mean
    );
    assert!(k1.g_mpa.mean > a.g_mpa.mean);
}

fn mtct_inputs(n50: f64, rigid: bool) -> ShearLagInputs {
    let p = parse_spec(&json!({"test": "mtct", "n50": n50})).unwrap();
    let mut i = ShearLagInputs::from_plan(&p, 5.0, rigid);
    assert_eq!(i.interface_ks_n_mm3, 30.0, "Table 2");
    i.interface_ks_n_mm3 = f64::INFINITY; // the perfect-bond closed forms
    i
}

/// Shear lag, rigid glass: aligned E0 = E_p x coth(x), x = lambda l / 2, lambda = 2 sqrt(G/E_p)
/// / t; offset = E_p y coth(y) (y = lambda l / 4) + G (l/2)^2 / t^2; the offset/aligned ratio
/// falls with N50; elastic glass is softer than rigid glass.
#[test]
fn shear_lag_rigid_closed_form_and_trend() {
    let g = 5.0 / 3.0;
    let i = mtct_inputs(10.0, true);
    let (t, l) = (i.interlayer_mm, i.fragment_mm);
    let lam = 2.0 * (g / 5.0f64).sqrt() / t;
    let xc = |x: f64| x / x.tanh();
    let al = shear_lag_modulus_mpa(&i, g, Cracks::Aligned);
    let of = shear_lag_modulus_mpa(&i, g, Cracks::Offset);
    assert!((al - 5.0 * xc(0.5 * lam * l)).abs() < 1e-9);
    assert!((of - 5.0 * xc(0.25 * lam * l) - g * 0.25 * l * l / (t * t)).abs() < 1e-9);
    let mut last = f64::INFINITY;
    for n50 in [10.0, 45.0, 80.0, 115.0, 150.0] {
        let (r, e) = (mtct_inputs(n50, true), mtct_inputs(n50, false));
        let ratio = shear_lag_modulus_mpa(&r, g, Cracks::Offset)
            / shear_lag_modulus_mpa(&r, g, Cracks::Aligned);
        assert!(ratio < last && ratio > 1.0, "N50 {n50}: {ratio}");
        last = ratio;
        for c in [Cracks::Aligned, Cracks::Offset] {
            assert!(shear_lag_modulus_mpa(&e, g, c) <= shear_lag_modulus_mpa(&r, g, c));
        }
    }
}

/// A curve linear at 400 MPa to strain 0.015 then at 100 MPa: E0 falls with the window, the
/// linear-range criterion stops at the knee; an offset curve linear at 600 MPa throughout gives
/// a ratio that grows with the window.
#[test]
fn window_study_of_synthetic_curves() {
    let x: Vec<f64> = (0..=500).map(|k| k as f64 * 1.2e-4).collect();
    let knee: Vec<f64> = x
        .iter()
        .map(|&e| {
            if e < 0.015 {
                400.0 * e
            } else {
                6.0 + 100.0 * (e - 0.015)
            }
        })
        .collect();
    let line: Vec<f64> = x.iter().map(|&e| 600.0 * e).collect();
    let (w, e0) = linear_range_modulus(&x, &knee, 0.002, LINEAR_TOLERANCE).unwrap();
    assert!(w > 0.015 && w < 0.022 && e0 > 350.0, "{w} {e0}");
    let s = window_study(
        &[(x.clone(), knee)],
        &[(x.clone(), line)],
        &[0.01, 0.03, 0.06],
        0.002,
        LINEAR_TOLERANCE,
    );
    assert!((s.rows[0].ratio - 1.5).abs() < 1e-6);
    assert!(s.rows[1].ratio > s.rows[0].ratio && s.rows[2].ratio > s.rows[1].ratio);
    assert!((s.offset_linear_mpa.mean - 600.0).abs() < 1e-6);
}

/// A strip of PVB disks of unequal radii and spacing, each touching a clamped smooth glass face
/// (bottom sheet, y = 0, x in [0, 2] mm), bonded by `glass_wall::bond_first_layer`. Returns the
/// world (time step 1e-7 s) and the face length.
fn strip_on_wall(adhesion: &str) -> (fraglam::engine::world::World, f64) {
    use fraglam::engine::scenario::glass_wall::{self, Face};
    use fraglam::engine::world::{Body, Kinematics, Material, World, NO_SHEET};
    let plan = parse_spec(&json!({"test": "mtct", "adhesion": adhesion})).expect("valid spec");
    let mut w = World::new(plan.width_mm);
    w.contact_model = fraglam::engine::scenario::materials::contact_model(&plan);
    w.bodies.push(Body {
        x: 1.0,
        y: -2.5,
        mass: 1.0,
        inertia: 1.0,
        kind: Kinematics::Fixed,
        sheet: 0,
        half: [1.0, 2.5],
        ..Default::default()
    });
    let (xs, rs) = (
        [0.12, 0.35, 0.61, 0.84, 1.1, 1.33, 1.58, 1.86],
        [0.11, 0.12, 0.13, 0.1, 0.125, 0.105, 0.12, 0.13],
    );
    for (&x, &r) in xs.iter().zip(rs.iter()) {
        w.particles.push(
            x,
            r,
            r,
            1e-9,
            1e-12,
            Material::Pvb,
            Kinematics::Dynamic,
            NO_SHEET,
        );
    }
    let face = Face {
        body: 0,
        kind: Kinematics::Fixed,
        sheet: 0,
        xa: 0.0,
        xb: 2.0,
        y: 0.0,
    };
    glass_wall::bond_first_layer(&plan, &mut w, &[face], 0, xs.len());
    w.finalize();
    w.prepare(1e-7);
    (w, face.xb - face.xa)
}

/// Sum of the forces on the PVB disks (the first 8 particles), N.
fn pvb_force(w: &fraglam::engine::world::World) -> (f64, f64) {
    let p = &w.particles;
    (p.fx[..8].iter().sum(), p.fy[..8].iter().sum())
}

/// Smooth wall, calibrated adhesion: a bonded strip lifted by delta carries kn b delta per unit
/// face length, slid by delta ks b delta (the wall's values per unit area, the bumpy Table 2
/// interface homogenised: 53.94 and 63.2 N/mm^3), whatever the disk sizes and spacing; the bond
/// areas sum to the face length x b. Shared nodes: the pin's stiffness.
#[test]
fn bonded_strip_on_a_smooth_wall_has_the_interface_stiffness_per_unit_length() {
    let b = 40.0;
    let delta = 1e-4;
    let plan = parse_spec(&json!({"test": "mtct"})).expect("valid spec");
    let [kn_wall, ks_wall, _, _] = fraglam::engine::scenario::glass_wall::wall_interface(&plan);
    assert!((kn_wall - 53.94).abs() < 1e-9 && (ks_wall - 63.2).abs() < 1e-9);
    for (adhesion, kn, ks) in [
        ("calibrated", kn_wall, ks_wall),
        ("shared_nodes", 8.0 / 0.76 / 0.01, 8.0 / 0.76 / 0.01),
    ] {
        let (mut w, len) = strip_on_wall(adhesion);
        let areas: f64 = w.bonds.ext.iter().map(|e| e.area).sum();
        assert_eq!(w.bonds.len(), 8, "{adhesion}: one bond per disk");
        assert!((areas - len * b).abs() < 1e-9, "{adhesion}: area {areas}");
        // tension: lift every disk by delta
        for k in 0..8 {
            w.particles.y[k] += delta;
        }
        w.compute_forces();
        let (fx, fy) = pvb_force(&w);
        assert!(fx.abs() < 1e-9, "{adhesion}: tension gives no shear ({fx})");
        let per_length = -fy / len;
        assert!(
            (per_length / (kn * b * delta) - 1.0).abs() < 1e-9,
            "{adhesion}: tension {per_length} N/mm vs kn b delta {}",
            kn * b * delta
        );
        // shear: slide every disk by delta in one step (the shear force is incremental)
        let (mut w, _) = strip_on_wall(adhesion);
        for k in 0..8 {
            w.particles.vx[k] = delta / 1e-7;
        }
        w.compute_forces();
        let (fx, fy) = pvb_force(&w);
        assert!(fy.abs() < 1e-9, "{adhesion}: shear gives no tension ({fy})");
        let per_length = -fx / len;
        assert!(
            (per_length / (ks * b * delta) - 1.0).abs() < 1e-9,
            "{adhesion}: shear {per_length} N/mm vs ks b delta {}",
            ks * b * delta
        );
    }
}

/// With the smooth wall the specimen does not depend on the glass disk radius: the same PVB
/// disks, the same wall bonds (coarse MTCT, N50 10, aligned), for glass radii 0.25 and 0.5 mm;
/// and the bonded face area is the whole interface, 2 L b.
#[test]
fn smooth_wall_specimen_is_independent_of_the_glass_disk_radius() {
    use fraglam::engine::world::{BondClass, Material};
    let build = |r: f64| {
        let spec = json!({"test": "mtct", "resolution": "coarse", "n50": 10, "interface": {"shape": "smooth"},
                          "glass": {"disk_radius_mm": r}});
        let plan = parse_spec(&spec).expect("valid spec");
        fraglam::engine::scenario::build(&plan, &|| false).expect("built")
    };
    let (a, b) = (build(0.25), build(0.5));
    let pvb = |s: &fraglam::engine::scenario::Specimen| -> Vec<(f64, f64, f64)> {
        let p = &s.world.particles;
        (0..p.len())
            .filter(|&k| p.material[k] == Material::Pvb)
            .map(|k| (p.x[k], p.y[k], p.radius[k]))
            .collect()
    };
    assert_eq!(pvb(&a), pvb(&b), "same PVB packing");
    let wall = |s: &fraglam::engine::scenario::Specimen| -> Vec<(f64, f64)> {
        let w = &s.world;
        (0..w.bonds.len())
            .filter(|&k| w.bonds.class[k] == BondClass::GlassPvb)
            .map(|k| (w.bonds.ext[k].area, w.bonds.core[k].kn_a))
            .collect()
    };
    let (wa, wb) = (wall(&a), wall(&b));
    assert_eq!(wa.len(), wb.len());
    let area: f64 = wa.iter().map(|x| x.0).sum();
    assert!(
        (area - 2.0 * 125.0 * 40.0).abs() < 1e-6,
        "bonded area {area}"
    );
    let area_b: f64 = wb.iter().map(|x| x.0).sum();
    assert!((area - area_b).abs() < 1e-6);
    assert!(
        (a.pvb_porosity - 0.16).abs() < 0.01,
        "porosity {} against the band L x t_i",
        a.pvb_porosity
    );
}

/// Discretisation study of the MTCT initial modulus (issue 14): the PVB disk radii scaled by
/// `FRAGLAM_STUDY_SCALES` (default "1,0.75,0.5"; 1 = paper resolution, radii [0.10, 0.13] mm),
/// smooth wall, calibrated adhesion, seeds 1-3, N50 10 and 45, aligned and offset, 4 mm of grip
/// travel (`FRAGLAM_STUDY_MM`; E0 before the first broken bond, at a strain of about 0.025) at
/// 200 mm/s (`FRAGLAM_STUDY_SPEED`); also `FRAGLAM_STUDY_N50`, `_SEEDS`, `_CRACKS` (lists). Prints one line per run. Not run in CI (minutes):
///
///     cargo test --release --test fidelity -- --ignored pvb_refinement_study --nocapture
#[test]
#[ignore = "paper-resolution discretisation study, minutes; docs/fidelity.md section 7"]
fn pvb_refinement_study() {
    let env = |k: &str, d: &str| std::env::var(k).unwrap_or_else(|_| d.to_string());
    let list =
        |s: String| -> Vec<f64> { s.split(',').map(|v| v.trim().parse().unwrap()).collect() };
    let scales = list(env("FRAGLAM_STUDY_SCALES", "1,0.75,0.5"));
    let n50s = list(env("FRAGLAM_STUDY_N50", "10,45"));
    let seeds = list(env("FRAGLAM_STUDY_SEEDS", "1,2,3"));
    let cracks = env("FRAGLAM_STUDY_CRACKS", "aligned,offset");
    let travel: f64 = env("FRAGLAM_STUDY_MM", "4").parse().unwrap();
    let speed: f64 = env("FRAGLAM_STUDY_SPEED", "200").parse().unwrap();
    for &scale in &scales {
        for &n50 in &n50s {
            for c in cracks.split(',') {
                for &seed in &seeds {
                    let spec = json!({"test": "mtct", "n50": n50, "cracks": c, "seed": seed as u64,
                        "interface": {"shape": "smooth"}, "displacement_mm": travel, "speed_mm_s": speed, "snapshots": 0});
                    let mut plan = parse_spec(&spec).expect("valid spec");
                    plan.sizes.pvb_r_min_mm *= scale;
                    plan.sizes.pvb_r_max_mm *= scale;
                    let t0 = std::time::Instant::now();
                    let r = fraglam::engine::run(&plan, &mut fraglam::engine::Silent).expect("run");
                    println!(
                        "STUDY scale {scale} n50 {n50} {c} seed {seed}: E0 {:.2} MPa ({}; {:.0} s)",
                        r.metrics.initial_modulus_mpa,
                        r.metrics.initial_modulus_criterion,
                        t0.elapsed().as_secs_f64()
                    );
                }
            }
        }
    }
}

/// The plane-stress continuum reference (`shear_lag::continuum`) beside the shear lag, for the
/// default MTCT geometry and the paper packing's constants; and the same layer with the shear
/// thickness of the DEM band, t - 2 r (the first-layer disk centres sit r from each face and the
/// wall bond ties them to it directly), membrane E t kept, for the refinement levels of
/// `pvb_refinement_study`. Prints tables (docs/fidelity.md, section 7):
///
///     cargo test --release --test fidelity -- --ignored continuum_reference_tables --nocapture
#[test]
#[ignore = "prints the continuum tables of docs/fidelity.md section 7 (about a minute)"]
fn continuum_reference_tables() {
    use fraglam::analysis::shear_lag::continuum::{solve, Cell};
    let (e, g, t) = (4.73, 1.76, 0.76);
    let cell = |l: f64, cracks| Cell {
        fragment_mm: l,
        interlayer_mm: t,
        young_mpa: e,
        shear_mpa: g,
        interface_kn_n_mm3: 53.0,
        interface_ks_n_mm3: 30.0,
        gap_mm: 0.0,
        cracks,
    };
    for n50 in [10.0, 45.0, 80.0, 115.0, 150.0] {
        let l = 50.0 / f64::sqrt(n50);
        let mut row = format!("N50 {n50}: l {l:.2}");
        for cracks in [Cracks::Aligned, Cracks::Offset] {
            let mut i = mtct_inputs(n50, true);
            i.pvb_young_mpa = e;
            let perfect = shear_lag_modulus_mpa(&i, g, cracks);
            i.interface_ks_n_mm3 = 30.0;
            let sl = shear_lag_modulus_mpa(&i, g, cracks);
            let fe: Vec<f64> = [8, 16, 32]
                .iter()
                .map(|&ny| solve(&cell(l, cracks), ny).modulus_mpa)
                .collect();
            row += &format!(
                " | {cracks:?}: shear lag {perfect:.1}, with interface {sl:.1}, FE ny 8/16/32 {:.1}/{:.1}/{:.1}",
                fe[0], fe[1], fe[2]
            );
        }
        println!("{row}");
    }
    // DEM band: shear thickness t - 2 r_mean (r_mean 0.115 mm x scale), membrane E t
    for scale in [1.0, 0.75, 0.5, 0.0] {
        let te = t - 2.0 * 0.115 * scale;
        let mut row = format!("t_eff {te:.3} (scale {scale})");
        for n50 in [10.0, 45.0] {
            let l = 50.0 / f64::sqrt(n50);
            let m: Vec<f64> = [Cracks::Aligned, Cracks::Offset]
                .iter()
                .map(|&c| {
                    let mut k = cell(l, c);
                    k.interlayer_mm = te;
                    k.young_mpa = e * t / te;
                    solve(&k, 16).modulus_mpa * te / t
                })
                .collect();
            row += &format!(
                " | N50 {n50}: aligned {:.1} offset {:.1} ratio {:.2}",
                m[0],
                m[1],
                m[1] / m[0]
            );
        }
        println!("{row}");
    }
    // shared nodes: the smooth wall's pin (100 E* / t_i per area, normal and shear) is nearly a
    // perfect bond, whose crack corner has no mesh limit (E0 grows like ln(t / h))
    let pin = 100.0 * 8.0 / t;
    for n50 in [10.0, 150.0] {
        let l = 50.0 / f64::sqrt(n50);
        let mut row = format!("shared-node pin {pin:.0} N/mm^3, N50 {n50}:");
        for ny in [16, 32, 64] {
            let m: Vec<f64> = [Cracks::Aligned, Cracks::Offset]
                .iter()
                .map(|&c| {
                    let mut k = cell(l, c);
                    k.interface_kn_n_mm3 = pin;
                    k.interface_ks_n_mm3 = pin;
                    solve(&k, ny).modulus_mpa
                })
                .collect();
            row += &format!(" ny {ny}: aligned {:.1} offset {:.1};", m[0], m[1]);
        }
        println!("{row}");
    }
    // sensitivity: crack gap and interface stiffness (N50 10)
    for (gap, kmul) in [(0.1, 1.0), (0.25, 1.0), (0.0, 10.0), (0.0, 0.1)] {
        let l = 50.0 / f64::sqrt(10.0);
        let m: Vec<f64> = [Cracks::Aligned, Cracks::Offset]
            .iter()
            .map(|&c| {
                let mut k = cell(l, c);
                k.gap_mm = gap;
                k.interface_kn_n_mm3 *= kmul;
                k.interface_ks_n_mm3 *= kmul;
                solve(&k, 16).modulus_mpa
            })
            .collect();
        println!(
            "N50 10 gap {gap} interface x{kmul}: aligned {:.1} offset {:.1} ratio {:.2}",
            m[0],
            m[1],
            m[1] / m[0]
        );
    }
}

/// The shear-lag and continuum references read the packing constants from
/// `shear_lag::PACKING_CONSTANTS`; re-measure them (seeds 1-3, the probe's default sample, as
/// `fraglam packing-constants --resolution R --seeds 3`) and fail when a change of the packing
/// defaults left the table stale (1 %: the table holds 3-digit means of deterministic runs).
#[test]
fn packing_constants_table_matches_a_fresh_probe() {
    use fraglam::analysis::shear_lag::PACKING_CONSTANTS;
    for c in PACKING_CONSTANTS {
        let res = format!("{:?}", c.resolution).to_lowercase();
        let plan = parse_spec(&json!({"test": "ut", "resolution": res})).unwrap();
        assert_eq!(
            (plan.sizes.pvb_r_min_mm, plan.sizes.pvb_r_max_mm),
            (c.r_min_mm, c.r_max_mm),
            "{res}: radii"
        );
        let m = elastic_probe::ensemble(&plan, &[1, 2, 3], &ProbeOptions::default());
        for (name, table, fresh) in [("E", c.e_mpa, m.e_mpa.mean), ("G", c.g_mpa, m.g_mpa.mean)] {
            assert!(
                (fresh / table - 1.0).abs() < 0.01,
                "{res}: {name} {fresh:.3} MPa measured, {table} in PACKING_CONSTANTS: update the table"
            );
        }
    }
}

/// The virtual interface test (`engine::scenario::interface_probe`) on a smooth wall with Table
/// 2 per unit area (the plan's interface values divided by `HOMOGENISED`) meets the closed form
/// of its bonds (module header): mode I opening stiffness = kn 53, mode II contact-point slip
/// stiffness = ks 30 N/mm^3, mode I energy to separation = the linear-brittle 8^2 / (2 x 53) =
/// 0.60 N/mm (within 6 %: the moment of a bond adds to its normal stress, so it breaks a little
/// below it; measured -3.2 %). Paper resolution, seed 1: the probe specimen (8 x 0.76 mm, about
/// 150 disks) is smaller than a coarse laminate; about 1 s.
#[test]
fn interface_probe_on_the_smooth_wall_meets_the_closed_form() {
    use fraglam::engine::scenario::glass_wall::{wall_interface, HOMOGENISED};
    use fraglam::engine::scenario::interface_probe::{run, Mode, ProbeOptions};
    use fraglam::engine::scenario::laminate::GlassFace;
    let h = HOMOGENISED;
    let plan = parse_spec(&json!({"test": "mtct", "seed": 1, "interface": {
        "kn_n_mm3": 53.0 / h.kn, "ks_n_mm3": 30.0 / h.ks,
        "tensile_strength_mpa": 8.0 / h.tensile_strength, "cohesion_mpa": 6.0 / h.cohesion}}))
    .expect("valid spec");
    let [kn, ks, ten, coh] = wall_interface(&plan);
    assert!((kn - 53.0).abs() + (ks - 30.0).abs() + (ten - 8.0).abs() + (coh - 6.0).abs() < 1e-9);
    let opts = ProbeOptions::default();
    let (r1, _) = run(&plan, GlassFace::Smooth, Mode::Normal, &opts).expect("probe runs");
    let (r2, _) = run(&plan, GlassFace::Smooth, Mode::Shear, &opts).expect("probe runs");
    assert!(
        (r1.stiffness_n_mm3 / kn - 1.0).abs() < 0.01,
        "mode I k {} vs kn {kn}",
        r1.stiffness_n_mm3
    );
    assert!(
        (r2.contact_stiffness_n_mm3 / ks - 1.0).abs() < 0.03,
        "mode II k {} vs ks {ks}",
        r2.contact_stiffness_n_mm3
    );
    let g = ten * ten / (2.0 * kn);
    assert!(
        (r1.energy_n_mm / g - 1.0).abs() < 0.06,
        "mode I G {} vs {g}",
        r1.energy_n_mm
    );
    assert!(
        r1.debonded_fraction > 0.9,
        "mode I separates ({})",
        r1.debonded_fraction
    );
}

/// The smooth wall's constants are the bumpy Table 2 interface homogenised by the probe
/// (`glass_wall::HOMOGENISED`): on seeds 1-3 at paper resolution the smooth wall's mode I and
/// mode II centre stiffnesses and mode II energy equal the bumpy row's within 5 % (the seed sd
/// of the bumpy figures is 1-4 %). Fails if the packing, the bumpy interface or the wall change
/// without a new homogenisation. About 5 s.
#[test]
fn smooth_wall_is_the_bumpy_interface_homogenised() {
    use fraglam::engine::scenario::interface_probe::{run, Mode, ProbeOptions, Response};
    use fraglam::engine::scenario::laminate::GlassFace;
    fn stiffness(r: &Response) -> f64 {
        r.stiffness_n_mm3
    }
    fn energy(r: &Response) -> f64 {
        r.energy_n_mm
    }
    let opts = ProbeOptions::default();
    let mean = |face: GlassFace, mode: Mode, q: fn(&Response) -> f64| {
        let v: Vec<f64> = (1..=3)
            .map(|seed| {
                let plan = parse_spec(&json!({"test": "mtct", "seed": seed})).expect("valid spec");
                q(&run(&plan, face, mode, &opts).expect("probe runs").0)
            })
            .collect();
        v.iter().sum::<f64>() / 3.0
    };
    type Quantity = fn(&Response) -> f64;
    let checks: [(&str, Mode, Quantity); 3] = [
        ("mode I stiffness", Mode::Normal, stiffness),
        ("mode II stiffness", Mode::Shear, stiffness),
        ("mode II energy", Mode::Shear, energy),
    ];
    for (what, mode, q) in checks {
        let (b, s) = (
            mean(GlassFace::Bumpy, mode, q),
            mean(GlassFace::Smooth, mode, q),
        );
        assert!(
            (s / b - 1.0).abs() < 0.05,
            "{what}: smooth {s} vs bumpy {b}"
        );
    }
}

/// The mixed-mode probe's travel direction is (cos psi, sin psi) from the face: psi 0 is mode
/// II's, 90 mode I's; the mixity summary of synthetic bonds gives their mean, sd, phase angle
/// atan(|shear| / normal) and energy shares.
#[test]
fn mixed_mode_direction_and_mixity_summary_are_closed_form() {
    use fraglam::engine::scenario::interface_probe::{AtBreak, Mixity, Mode};
    let close = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() + (a.1 - b.1).abs() < 1e-12;
    assert!(close(
        Mode::Mixed { angle_deg: 0.0 }.direction(),
        Mode::Shear.direction()
    ));
    assert!(close(
        Mode::Mixed { angle_deg: 90.0 }.direction(),
        Mode::Normal.direction()
    ));
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    assert!(close(Mode::Mixed { angle_deg: 30.0 }.direction(), (c, s)));
    let bond = |n: f64, sh: f64, e: [f64; 3]| AtBreak {
        x_mm: 0.0,
        sheet: 0,
        shear: true,
        area_mm2: 1.0,
        normal_mpa: n,
        bending_mpa: 0.0,
        shear_mpa: sh,
        face_normal_mpa: n,
        face_shear_mpa: -sh,
        energy_n_mm: e,
    };
    let (a, b) = (
        bond(1.0, 1.0, [1.0, 0.0, 1.0]),
        bond(3.0, 3.0f64.sqrt() * 3.0, [0.0, 1.0, 1.0]),
    );
    let m = Mixity::of(&[&a, &b]);
    assert_eq!(m.count, 2);
    assert!((m.normal_mpa[0] - 2.0).abs() < 1e-12 && (m.normal_mpa[1] - 2f64.sqrt()).abs() < 1e-12);
    // phases 45 and 60 deg
    assert!(
        (m.face_phase_deg[0] - 52.5).abs() < 1e-9,
        "{:?}",
        m.face_phase_deg
    );
    assert!((m.energy_share[0] - 0.25).abs() < 1e-12 && (m.energy_share[2] - 0.5).abs() < 1e-12);
    assert!(Mixity::of(&[]).normal_mpa[0].is_nan());
}

/// The debond account of a laminate run closes: the work of the grips less the change of strain
/// and kinetic energy, less the energy the interface bonds released and the contacts' friction
/// ("rest"), equals the local damping work reconstructed disk by disk from the velocity changes
/// (within 3 %), on both interfaces; and the account's set-up is the engine's (its mean force
/// over the second half equals `engine::run`'s within 2 %). Coarse TCT, 10 mm, seed 1; a few s.
#[test]
fn debond_account_closes_the_energy_balance() {
    use fraglam::engine::scenario::interface_probe::debond_account;
    for shape in ["bumpy", "smooth"] {
        let spec = json!({"test": "tct", "resolution": "coarse", "displacement_mm": 10,
            "snapshots": 0, "interface": {"shape": shape}});
        let plan = parse_spec(&spec).expect("valid spec");
        let a = debond_account(&plan, false).expect("account runs");
        let damping: f64 = a.damping_n_mm.iter().sum();
        assert!(
            a.broken_tension + a.broken_shear > 10,
            "{shape}: the front moves"
        );
        assert!(
            (a.rest_n_mm - damping).abs() < 0.03 * a.rest_n_mm.abs(),
            "{shape}: rest {} vs damping {damping} N mm",
            a.rest_n_mm
        );
        let r = fraglam::engine::run(&plan, &mut fraglam::engine::Silent).expect("run");
        let f = &r.curve.force_n;
        let steady = f[f.len() / 2..].iter().sum::<f64>() / (f.len() - f.len() / 2) as f64;
        assert!(
            (a.steady_force_n / steady - 1.0).abs() < 0.02,
            "{shape}: account {} vs run {steady} N",
            a.steady_force_n
        );
    }
}

/// Finding of docs/fidelity.md section 9: in the virtual interface test the smooth wall's bonds
/// break in tension (the first-layer disks roll), in modes I and II and in mixed mode at the
/// TCT's face mixity (5 deg), so the probe cannot see the wall's cohesion: doubling it (6 -> 12
/// MPa) moves the work of separation by < 1 %. This is why the cohesion, which governs the
/// smooth wall's TCT debond (80 % shear failures), cannot be homogenised from this probe. Paper
/// resolution, seed 1; about 2 s.
#[test]
fn interface_probe_does_not_see_the_wall_cohesion() {
    use fraglam::engine::scenario::interface_probe::{run, Mode, ProbeOptions};
    use fraglam::engine::scenario::laminate::GlassFace;
    let opts = ProbeOptions::default();
    for mode in [Mode::Shear, Mode::Mixed { angle_deg: 5.0 }] {
        let g = |c: f64| {
            let plan = parse_spec(&json!({"test": "mtct", "seed": 1,
                "interface": {"cohesion_mpa": c}}))
            .expect("valid spec");
            run(&plan, GlassFace::Smooth, mode, &opts)
                .expect("probe runs")
                .0
        };
        let (a, b) = (g(6.0), g(12.0));
        assert!(
            (b.dissipation_n_mm / a.dissipation_n_mm - 1.0).abs() < 0.01,
            "{mode:?}: {} -> {} N/mm",
            a.dissipation_n_mm,
            b.dissipation_n_mm
        );
        assert!(
            a.mixity_shear.count * 5 < a.mixity_tension.count,
            "{mode:?}: tension governs"
        );
    }
}

/// The steady-front fracture probe (single-face lap shear, `interface_probe::lap_shear_account`,
/// docs/fidelity.md section 10): the TCT specimen without its top sheet. Checks: every interface
/// bond that breaks is on the bottom face; the energy balance closes on the one face
/// (W - dSE - dKE - bonds - friction = the reconstructed local damping within 3 %); the front
/// moves; and the stretched strip stores energy (0 < G = (W - dSE) / A < W / A). Coarse, 10 mm,
/// seed 1, both interfaces; a few s.
#[test]
fn lap_shear_probe_debonds_one_face_and_closes_its_energy_balance() {
    use fraglam::engine::scenario::interface_probe::lap_shear_account;
    for shape in ["bumpy", "smooth"] {
        let spec = json!({"test": "tct", "resolution": "coarse", "displacement_mm": 10,
            "snapshots": 0, "interface": {"shape": shape}});
        let plan = parse_spec(&spec).expect("valid spec");
        let a = lap_shear_account(&plan, true).expect("lap shear runs");
        assert!(
            a.broken_tension + a.broken_shear > 10,
            "{shape}: the front moves"
        );
        assert!(
            a.at_break.iter().all(|b| b.sheet == 0),
            "{shape}: only the bottom face debonds"
        );
        let damping: f64 = a.damping_n_mm.iter().sum();
        assert!(
            (a.rest_n_mm - damping).abs() < 0.03 * a.rest_n_mm.abs(),
            "{shape}: rest {} vs damping {damping} N mm",
            a.rest_n_mm
        );
        let g = a.per_area_n_mm[5];
        let grip = a.external_work_n_mm / a.debonded_area_mm2;
        assert!(
            g > 0.0 && grip > g,
            "{shape}: grip work {grip} vs separation {g} N/mm"
        );
    }
}

/// Closed form of the lap shear's set-up (`interface_probe::lift_top_sheet`): on the smooth
/// wall the bond areas of a face are its tributary lengths x b, so the top sheet's removed
/// adhesion is exactly L b and the bottom face keeps exactly L b; the top fragments (and only
/// they) are lifted by `LIFT_MM`, the PVB does not move. Coarse TCT specimen; instant.
#[test]
fn lap_shear_removes_exactly_the_top_face() {
    use fraglam::engine::bond::{carries_load, REMOVED};
    use fraglam::engine::scenario::interface_probe::{lift_top_sheet, LIFT_MM};
    use fraglam::engine::world::{BondClass, Material};
    let spec = json!({"test": "tct", "resolution": "coarse", "snapshots": 0,
        "interface": {"shape": "smooth"}});
    let plan = parse_spec(&spec).expect("valid spec");
    let mut w = fraglam::engine::scenario::build(&plan, &|| false)
        .expect("builds")
        .world;
    let (y0, tops): (Vec<f64>, Vec<f64>) = (
        w.particles.y.to_vec(),
        w.bodies.iter().map(|b| b.y).collect(),
    );
    let n = lift_top_sheet(&mut w, LIFT_MM);
    let (mut removed, mut kept, mut n_removed) = (0.0, 0.0, 0);
    for b in 0..w.bonds.len() {
        if w.bonds.class[b] != BondClass::GlassPvb {
            continue;
        }
        if w.bonds.state[b] == REMOVED {
            removed += w.bonds.ext[b].area;
            n_removed += 1;
        } else if carries_load(w.bonds.state[b]) {
            kept += w.bonds.ext[b].area;
        }
    }
    let lb = plan.length_mm * plan.width_mm;
    assert_eq!(n, n_removed);
    assert!((removed / lb - 1.0).abs() < 1e-9, "removed {removed} mm^2");
    assert!((kept / lb - 1.0).abs() < 1e-9, "kept {kept} mm^2");
    for (b, y) in w.bodies.iter().zip(&tops) {
        let dy = if b.sheet == 1 { LIFT_MM } else { 0.0 };
        assert!((b.y - y - dy).abs() < 1e-9);
    }
    let p = &w.particles;
    for k in (0..p.len()).filter(|&k| p.material[k] == Material::Pvb) {
        assert_eq!(p.y[k], y0[k], "PVB disk {k} moved");
    }
}
