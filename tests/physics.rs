//! Closed-form checks of the engine through its geometry and integrator (the laws alone are unit-
//! tested next to their code): a single parallel bond's force, moment and shear response and its
//! failure, frictional sliding at mu Fn, a hexagonal glass block in uniaxial tension recovering
//! E and nu, and energy conservation without damping; the MTCT crack layouts (explicit positions
//! reproduce the equal specimen, unequal offset fragments change E0 as the overlap shear lag
//! says) and the particle estimate against built specimens.

use fraglam::engine::bond::{
    bond_section, with_inverse, BondCore, BondExt, BROKEN_TENSION, INTACT,
};
use fraglam::engine::effects::{Effect, Setup, Step};
use fraglam::engine::packing::hex;
use fraglam::engine::rng::Rng;
use fraglam::engine::scenario::materials::disk_mass;
use fraglam::engine::world::{BondClass, Kinematics, Law, Material, World, NO_SHEET};

const T: f64 = 40.0;

/// Two PVB-sized disks joined by a Table 2 parallel bond (kn 53, ks 30 N/mm^3, 8 / 6 MPa, 25 deg).
fn bonded_pair() -> World {
    let mut w = World::new(T);
    let r = 0.115;
    let (m, i) = disk_mass(r, 1070.0, 1.0, T);
    w.particles.push(
        0.0,
        0.0,
        r,
        m,
        i,
        Material::Pvb,
        Kinematics::Dynamic,
        NO_SHEET,
    );
    w.particles.push(
        2.0 * r,
        0.0,
        r,
        m,
        i,
        Material::Pvb,
        Kinematics::Dynamic,
        NO_SHEET,
    );
    let (rbar, area, inertia) = bond_section(r, r, 1.0, T);
    let core = BondCore {
        i: 0,
        j: 1,
        d0: 2.0 * r,
        kn_a: 53.0 * area,
        brk: 0.0,
    };
    let ext = with_inverse(BondExt {
        ks_a: 30.0 * area,
        kn_i: 53.0 * inertia,
        area,
        rbar_over_i: rbar / inertia,
        rbar,
        ten: 8.0,
        coh: 6.0,
        tan_phi: 25f64.to_radians().tan(),
        ..Default::default()
    });
    w.bonds.push(Law::Parallel, BondClass::GlassPvb, core, ext);
    w.contact_model.interface_kn_n_mm3 = 53.0;
    w.contact_model.interface_ks_n_mm3 = 30.0;
    w.contact_model.interface_friction = 0.5;
    w.contact_model.pvb_emod_mpa = 8.0;
    w.contact_model.pvb_kratio = 14.0;
    w.contact_model.pvb_friction = 0.5;
    w.finalize();
    w.prepare(1e-7);
    w
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-30)
}

#[test]
fn parallel_bond_force_moment_and_shear_through_the_geometry() {
    let (kn_a, ks_a, kn_i) = {
        let w = bonded_pair();
        (
            w.bonds.core[0].kn_a,
            w.bonds.ext[0].ks_a,
            w.bonds.ext[0].kn_i,
        )
    };
    // stretch: F_j = -kn A du (pulls j back), F_i opposite, no torque
    let mut w = bonded_pair();
    w.particles.x[1] += 0.01;
    w.compute_forces();
    assert!(
        close(w.particles.fx[1], -kn_a * 0.01, 1e-12),
        "{} vs {}",
        w.particles.fx[1],
        -kn_a * 0.01
    );
    assert!(close(w.particles.fx[0], kn_a * 0.01, 1e-12));
    assert!(w.particles.torque[0].abs() < 1e-12 && w.particles.torque[1].abs() < 1e-12);
    // bending: rotate j by theta -> M = kn I theta resists (torque -M on j, +M on i)
    let mut w = bonded_pair();
    w.particles.angle[1] = 0.01;
    w.compute_forces();
    assert!(close(w.particles.torque[1], -kn_i * 0.01, 1e-12));
    assert!(close(w.particles.torque[0], kn_i * 0.01, 1e-12));
    // shear: j moves up by v dt -> fs = -ks A v dt on j along +y; lever arms R give torques -R fs
    let mut w = bonded_pair();
    let (v, dt) = (1.0, 1e-7);
    w.particles.vy[1] = v;
    w.compute_forces();
    let fs = -ks_a * v * dt;
    assert!(close(w.particles.fy[1], fs, 1e-12));
    assert!(close(w.particles.fy[0], -fs, 1e-12));
    assert!(close(w.particles.torque[1], -0.115 * fs, 1e-12));
    assert!(close(w.particles.torque[0], -0.115 * fs, 1e-12));
}

#[test]
fn parallel_bond_breaks_in_tension_then_acts_as_a_contact() {
    let mut w = bonded_pair();
    // sigma = kn du reaches 8 MPa at du = 8/53 mm
    w.particles.x[1] += 0.99 * 8.0 / 53.0;
    w.compute_forces();
    assert_eq!(w.bonds.state[0], INTACT);
    w.particles.x[1] += 0.02 * 8.0 / 53.0;
    w.compute_forces();
    assert_eq!(w.bonds.state[0], BROKEN_TENSION);
    assert_eq!(w.particles.fx[1], 0.0, "a broken bond carries nothing");
    // pushed together again, the pair now repels through the linear contact (no tension)
    w.particles.x[1] = 2.0 * 0.115 - 0.001;
    w.rebuild_neighbours();
    w.compute_forces();
    // both disks are PVB: PVB-PVB contact stiffness E*/(R1+R2) * 2 R t
    let kn_c = 8.0 / (2.0 * 0.115) * 2.0 * 0.115 * T;
    assert!(
        close(w.particles.fx[1], kn_c * 0.001, 1e-9),
        "contact force {}",
        w.particles.fx[1]
    );
}

#[test]
fn frictional_sliding_is_capped_at_mu_fn() {
    // two PVB disks overlapping by g, no bond: Fn = kn g, shear grows by ks v dt until mu Fn
    let mut w = World::new(T);
    let r = 0.115;
    let (m, i) = disk_mass(r, 1070.0, 1.0, T);
    w.particles.push(
        0.0,
        0.0,
        r,
        m,
        i,
        Material::Pvb,
        Kinematics::Dynamic,
        NO_SHEET,
    );
    w.particles.push(
        2.0 * r - 0.002,
        0.0,
        r,
        m,
        i,
        Material::Pvb,
        Kinematics::Dynamic,
        NO_SHEET,
    );
    w.contact_model.pvb_emod_mpa = 8.0;
    w.contact_model.pvb_kratio = 14.0;
    w.contact_model.pvb_friction = 0.3;
    w.finalize();
    let dt = 1e-6;
    w.prepare(dt);
    let kn = 8.0 / (2.0 * r) * 2.0 * r * T;
    let fn_ = kn * 0.002;
    w.particles.vy[1] = 10.0; // slides upwards
    let mut last = 0.0;
    for _ in 0..2000 {
        w.compute_forces();
        last = w.particles.fy[1];
    }
    assert!(
        close(w.particles.fx[1], fn_, 1e-9),
        "normal force {}",
        w.particles.fx[1]
    );
    assert!(
        close(last, -0.3 * fn_, 1e-9),
        "sliding force {last} vs {}",
        -0.3 * fn_
    );
}

/// Adds fixed external forces every step (through the effect step hook's `add_force`).
struct Pull {
    left: Vec<usize>,
    right: Vec<usize>,
    f: f64,
}

impl Effect for Pull {
    fn setup(&mut self, _w: &mut Setup) {}
    fn step(&mut self, w: &mut Step) {
        for &k in &self.left {
            w.add_force(k, -self.f, 0.0);
        }
        for &k in &self.right {
            w.add_force(k, self.f, 0.0);
        }
    }
}

/// A hexagonal glass block of `cols` x `rows` disks of radius r with lattice bonds.
fn hex_block(cols: usize, rows: usize, r: f64, t: f64) -> (World, Vec<hex::Site>) {
    let (e, nu) = (70_000.0, 0.22);
    let (sites, r) = hex::block(0.0, 2.0 * r * cols as f64, r, 1.0, rows, r);
    let mut w = World::new(t);
    let (m, i) = disk_mass(r, 2500.0, 1.0, t);
    for s in &sites {
        w.particles.push(
            s.x,
            s.y,
            r,
            m,
            i,
            Material::Glass,
            Kinematics::Dynamic,
            NO_SHEET,
        );
    }
    let (kn_a, ks_a) = hex::lattice_stiffness(e, nu, t);
    let (rbar, area, inertia) = bond_section(r, r, 1.0, t);
    for (a, b) in hex::neighbour_pairs(&sites, r) {
        let core = BondCore {
            i: a as u32,
            j: b as u32,
            d0: 2.0 * r,
            kn_a,
            brk: 0.0,
        };
        let ext = with_inverse(BondExt {
            ks_a,
            kn_i: kn_a / area * inertia,
            area,
            rbar_over_i: rbar / inertia,
            rbar,
            ten: f64::INFINITY,
            coh: f64::INFINITY,
            ..Default::default()
        });
        w.bonds
            .push(Law::Parallel, BondClass::GlassGlass, core, ext);
    }
    w.finalize();
    (w, sites)
}

/// Least-squares fit u = a x + b y + c; returns (a, b).
fn gradient(x: &[f64], y: &[f64], u: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let (mx, my, mu) = (
        x.iter().sum::<f64>() / n,
        y.iter().sum::<f64>() / n,
        u.iter().sum::<f64>() / n,
    );
    let (mut sxx, mut syy, mut sxy, mut sxu, mut syu) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 0..x.len() {
        let (dx, dy, du) = (x[k] - mx, y[k] - my, u[k] - mu);
        sxx += dx * dx;
        syy += dy * dy;
        sxy += dx * dy;
        sxu += dx * du;
        syu += dy * du;
    }
    let det = sxx * syy - sxy * sxy;
    ((sxu * syy - syu * sxy) / det, (syu * sxx - sxu * sxy) / det)
}

#[test]
fn hexagonal_glass_block_recovers_e_and_nu() {
    let (r, t) = (0.5, 1.0);
    let (cols, rows) = (30, 20);
    let (mut w, sites) = hex_block(cols, rows, r, t);
    let sigma = 10.0; // MPa
    let pitch = 3f64.sqrt() * r;
    let f_row = sigma * pitch * t;
    // first and last disk of every row carry the row's share of the end load
    let mut left = Vec::new();
    let mut right = Vec::new();
    for row in 0..rows {
        let idx: Vec<usize> = (0..sites.len()).filter(|&k| sites[k].row == row).collect();
        left.push(*idx.first().unwrap());
        right.push(*idx.last().unwrap());
    }
    let mut pull: Vec<Box<dyn Effect>> = vec![Box::new(Pull {
        left,
        right,
        f: f_row,
    })];
    w.damping = 0.7;
    let dt = 0.8 * w.critical_dt();
    w.prepare(dt);
    let (x0, y0) = (w.particles.x.clone(), w.particles.y.clone());
    for _ in 0..12_000 {
        w.step(&mut pull);
    }
    let interior: Vec<usize> = (0..sites.len())
        .filter(|&k| x0[k] > 8.0 * r && x0[k] < 2.0 * r * cols as f64 - 8.0 * r)
        .collect();
    let xs: Vec<f64> = interior.iter().map(|&k| x0[k]).collect();
    let ys: Vec<f64> = interior.iter().map(|&k| y0[k]).collect();
    let ux: Vec<f64> = interior.iter().map(|&k| w.particles.x[k] - x0[k]).collect();
    let uy: Vec<f64> = interior.iter().map(|&k| w.particles.y[k] - y0[k]).collect();
    let (exx, _) = gradient(&xs, &ys, &ux);
    let (_, eyy) = gradient(&xs, &ys, &uy);
    let e = sigma / exx;
    let nu = -eyy / exx;
    assert!((e - 70_000.0).abs() < 0.02 * 70_000.0, "E = {e:.0} MPa");
    assert!((nu - 0.22).abs() < 0.02 * 0.22, "nu = {nu:.4}");
}

#[test]
fn energy_is_conserved_without_damping() {
    let (mut w, _) = hex_block(10, 6, 0.5, 1.0);
    let mut rng = Rng::new(11);
    for k in 0..w.particles.len() {
        w.particles.vx[k] = rng.range(-1.0, 1.0) * 50.0;
        w.particles.vy[k] = rng.range(-1.0, 1.0) * 50.0;
        w.particles.omega[k] = rng.range(-1.0, 1.0) * 100.0;
    }
    w.damping = 0.0;
    let dt = 0.2 * w.critical_dt();
    w.prepare(dt);
    let n = w.particles.len();
    // E_n = KE at full step n (mean of the half-step velocities around it) + strain energy at x_n
    // (normal and bending from x_n; shear once the step has brought the shear forces to x_n)
    let mut e0 = None;
    let mut worst: f64 = 0.0;
    for _ in 0..10_000 {
        let (se_n, _) = w.strain_energy_split();
        let (vx0, vy0, w0) = (
            w.particles.vx.clone(),
            w.particles.vy.clone(),
            w.particles.omega.clone(),
        );
        w.step(&mut []);
        let se = se_n + w.strain_energy_split().1;
        let mut ke = 0.0;
        for k in 0..n {
            let (vx, vy, om) = (
                0.5 * (vx0[k] + w.particles.vx[k]),
                0.5 * (vy0[k] + w.particles.vy[k]),
                0.5 * (w0[k] + w.particles.omega[k]),
            );
            ke += 0.5 * w.particles.mass[k] * (vx * vx + vy * vy)
                + 0.5 * w.particles.inertia[k] * om * om;
        }
        let e = ke + se;
        let e0 = *e0.get_or_insert(e);
        worst = worst.max((e - e0).abs() / e0);
    }
    assert!(worst < 0.005, "energy drift {:.3} %", 100.0 * worst);
}

/// Drift-corrected Verlet list (`contact/drift.rs`): stepping with the list rebuilt only when a
/// particle strays half a skin from the monotone drift gives bit-identical trajectories to
/// rebuilding it every step - so no contact is ever missed, also once bonds break and free
/// pairs - while, before the first breaks, it rebuilds far less often than the plain "moved half
/// a skin" test (which the pulled grip alone triggers every few dozen steps).
#[test]
fn drift_corrected_verlet_list_misses_no_contact() {
    use fraglam::engine::scenario;
    use fraglam::input::parse_spec;
    let plan = parse_spec(&serde_json::json!({
        "test": "mtct", "resolution": "coarse", "n50": 45, "cracks": "offset",
        "adhesion": "calibrated", "snapshots": 0
    }))
    .unwrap();
    let mut a = scenario::build(&plan, &|| false).unwrap().world;
    a.settle_setup();
    let dt = plan.dt_safety * a.critical_dt();
    a.prepare(dt);
    a.grips.speed = plan.speed_mm_s;
    a.affine_start(plan.speed_mm_s);
    let mut b = a.clone();
    let (r0, b0) = (a.rebuilds, a.broken_count);
    let mut intact = None;
    for s in 1..=8000u64 {
        a.step(&mut []);
        b.step(&mut []);
        b.rebuild_neighbours();
        if intact.is_none() && a.broken_count > b0 {
            intact = Some((s, a.rebuilds - r0));
        }
    }
    assert_eq!(
        a.particles.x, b.particles.x,
        "trajectories differ: a contact was missed"
    );
    assert_eq!(a.particles.y, b.particles.y);
    assert!(
        a.broken_count > b0 + 10,
        "bonds broke (freed pairs exercised)"
    );
    assert!(
        a.stray_updates() > 10,
        "partial list updates exercised: {}",
        a.stray_updates()
    );
    let (s, drift) = intact.unwrap();
    let plain = (plan.speed_mm_s * dt * s as f64 / (0.5 * a.skin)) as u64;
    assert!(
        s > 500 && drift * 4 < plain,
        "before the first break (step {s}): {drift} rebuilds vs about {plain} with the plain test"
    );
}

/// MTCT crack layouts: aligned sheets share every crack, offset cracks sit mid-fragment.
#[test]
fn crack_layouts() {
    let p = fraglam::input::parse_spec(&serde_json::json!({"test": "mtct", "n50": 10})).unwrap();
    let [b, t] = fraglam::engine::scenario::mtct::crack_positions(&p);
    assert_eq!(b, t);
    let l = 50.0 / 10f64.sqrt();
    assert!(t.contains(&62.5));
    assert!(t.windows(2).all(|w| (w[1] - w[0] - l).abs() < 1e-9));
    let p = fraglam::input::parse_spec(
        &serde_json::json!({"test": "mtct", "n50": 10, "cracks": "offset"}),
    )
    .unwrap();
    let [b, t] = fraglam::engine::scenario::mtct::crack_positions(&p);
    assert!(b.iter().any(|&x| (x - (62.5 + 0.5 * l)).abs() < 1e-9));
    assert!(t.iter().all(|x| !b.contains(x)));
}

/// `edge_debond` is smooth: the effective adhesion bond area left (kept share x stiffness over
/// the interface) of a coarse MTCT specimen falls monotonically with the debonded length over
/// 0-8 mm with no jump above 3 % of its total fall per hundredth of the window; removing whole
/// disks (the old rule) jumped by more than 5 % at disk centres.
#[test]
fn edge_debond_bond_area_is_smooth_in_the_debonded_length() {
    use fraglam::engine::effects::edge_debond::bond_keep;
    use fraglam::engine::world::BondClass;
    let plan = fraglam::input::parse_spec(
        &serde_json::json!({"test": "mtct", "n50": 10, "resolution": "coarse"}),
    )
    .unwrap();
    let mut w = fraglam::engine::scenario::build(&plan, &|| false)
        .unwrap()
        .world;
    let setup = Setup::new(&mut w, &plan, 0.0);
    let bonds = setup.bonds_of_class(BondClass::GlassPvb);
    let kn = |b: usize| setup.bonds().core[b].kn_a;
    let area = |d0: f64| -> f64 {
        bonds
            .iter()
            .map(|&b| bond_keep(&setup, b, d0) * kn(b))
            .sum()
    };
    let v: Vec<f64> = (0..=100).map(|k| area(k as f64 * 0.08)).collect();
    let total = v[0] - v[100];
    assert!(total > 0.5 * v[0], "{} of {}", total, v[0]);
    for k in 1..=100 {
        let drop = v[k - 1] - v[k];
        assert!(drop >= -1e-9 * v[0], "not monotone at {}", k as f64 * 0.08);
        assert!(
            drop <= 0.03 * total,
            "step of {:.1} % at {} mm",
            100.0 * drop / total,
            k as f64 * 0.08
        );
    }
    // the old rule (remove a bond once its disk centre is inside) is a staircase
    let old = |d0: f64| -> f64 {
        bonds
            .iter()
            .filter(|&&b| setup.bond_crack_distance_mm(b) >= d0)
            .map(|&b| kn(b))
            .sum()
    };
    let jumps = (1..=100)
        .map(|k| old((k - 1) as f64 * 0.08) - old(k as f64 * 0.08))
        .fold(0.0, f64::max);
    assert!(jumps > 0.05 * total, "{jumps}");
}

/// `laminate.rs` header, "One fragment per PVB disk": no PVB disk carries adhesion bonds to glass
/// disks of two fragments (before this rule, 9 disks bridged the 7 crack lines of this
/// specimen), and every PVB disk within the bond gap of glass keeps at least one adhesion
/// bond (the rule drops bridges, not the interface).
#[test]
fn calibrated_adhesion_never_bridges_a_crack_through_one_pvb_disk() {
    use fraglam::engine::scenario::laminate;
    use fraglam::engine::world::{BondClass, Material, NO_BODY};
    for cracks in ["aligned", "offset"] {
        let spec = serde_json::json!({"test": "mtct", "resolution": "coarse", "n50": 10, "cracks": cracks});
        let plan = fraglam::input::parse_spec(&spec).expect("valid spec");
        let s = fraglam::engine::scenario::build(&plan, &|| false).expect("built");
        let w = &s.world;
        let p = &w.particles;
        let mut bodies: Vec<Vec<u32>> = vec![Vec::new(); p.len()];
        for (k, c) in w.bonds.core.iter().enumerate() {
            if w.bonds.class[k] != BondClass::GlassPvb {
                continue;
            }
            let (i, j) = (c.i as usize, c.j as usize);
            let (g, pv) = if p.material[i] == Material::Glass {
                (i, j)
            } else {
                (j, i)
            };
            assert_ne!(p.body[g], NO_BODY, "rigid glass disks belong to a fragment");
            if !bodies[pv].contains(&p.body[g]) {
                bodies[pv].push(p.body[g]);
            }
        }
        let bridges = bodies.iter().filter(|b| b.len() > 1).count();
        assert_eq!(
            bridges, 0,
            "{cracks}: {bridges} PVB disks bonded to two fragments"
        );
        let first_pvb = (0..p.len())
            .find(|&k| p.material[k] == Material::Pvb)
            .unwrap();
        let near = laminate::nearest_glass(w, &laminate::close_pairs(w, first_pvb));
        for (k, &(_, g)) in near.iter().enumerate() {
            if g != usize::MAX {
                assert!(
                    !bodies[k].is_empty(),
                    "{cracks}: PVB disk {k} lost its adhesion"
                );
            }
        }
    }
}

/// A run's result without its wall-clock times (the only fields that differ between two runs of
/// one plan).
fn timeless(mut r: fraglam::engine::RunResult) -> fraglam::engine::RunResult {
    r.diagnostics.wall_time_s = 0.0;
    r.diagnostics.setup_time_s = 0.0;
    r
}

fn run_spec(spec: &serde_json::Value) -> fraglam::engine::RunResult {
    let plan = fraglam::input::parse_spec(spec).unwrap_or_else(|e| panic!("{spec}: {e}"));
    timeless(fraglam::engine::run(&plan, &mut fraglam::engine::Silent).expect("run"))
}

/// `crack_positions_mm` equal to the equally spaced layout of N50 45 (written to JSON text and
/// read back, as a user would send it) gives the equal specimen's result bit for bit (coarse,
/// aligned, to 1 mm); the fragments tile the specimen and number the cracks + 1.
#[test]
fn explicit_equally_spaced_cracks_give_the_equal_run_bit_for_bit() {
    use fraglam::engine::scenario::crack_layout;
    let base = serde_json::json!({"test": "mtct", "resolution": "coarse", "displacement_mm": 1.0,
                                  "snapshots": 1});
    let plan = fraglam::input::parse_spec(&base).unwrap();
    let [bottom, top] = crack_layout::of_plan(&plan);
    assert_eq!(bottom, top);
    let frags = crack_layout::fragment_lengths_mm(&top, plan.length_mm);
    assert_eq!(frags.len(), top.len() + 1);
    assert!((frags.iter().sum::<f64>() - plan.length_mm).abs() < 1e-12);
    let text = serde_json::to_string(&top).unwrap();
    let mut explicit = base.clone();
    explicit["crack_positions_mm"] = serde_json::from_str(&text).unwrap();
    let p2 = fraglam::input::parse_spec(&explicit).unwrap();
    assert_eq!(crack_layout::of_plan(&p2), [top.clone(), top]);
    assert!(
        (p2.n50 / 45.0 - 1.0).abs() < 1e-12,
        "derived N50 {}",
        p2.n50
    );
    assert_eq!(run_spec(&base), run_spec(&explicit));
}

/// Unequal fragments with the same count and N50 (same first and last crack, spacings
/// alternating 0.5 l and 1.5 l instead of l; coarse, N50 10, offset) change the initial modulus
/// the way the overlap shear lag says. With rigid glass the load passes from sheet to sheet by
/// shear of the interlayer over the overlaps of top and bottom fragments, half a top fragment
/// each (the bottom cracks sit at the midpoints), a spring of stiffness G b (l_k / 2) / t_i in
/// series with the next: the compliance goes as sum 1 / l_k, which for a given sum of l_k is
/// least for equal l_k (Jensen). Alternating 0.5 l, 1.5 l: mean(1 / l_k) = 4 / (3 l), so the
/// overlap part of the compliance is 4/3 of the equal one's, and the crack-line part (equal in
/// both) brings the E0 ratio between 0.75 and 1. Asserted: finite, and the ratio in
/// [0.70, 0.92] (the model's range widened by the E0 scatter between packings, a few per cent).
/// Measured: 315 and 249 MPa, ratio 0.79. With aligned cracks (no overlaps: each crack's
/// compliance does not depend on its neighbours' distance) the same change moved E0 by +4 %
/// (one seed; not told apart from the packing's scatter).
#[test]
fn unequal_offset_fragments_lower_e0_as_the_overlap_shear_lag_says() {
    let l = 50.0 / 10f64.sqrt();
    let equal: Vec<f64> = (-3..=3).map(|k| 62.5 + k as f64 * l).collect();
    let mut unequal = vec![equal[0]];
    for k in 0..6 {
        let spacing = if k % 2 == 0 { 0.5 * l } else { 1.5 * l };
        unequal.push(unequal[k] + spacing);
    }
    unequal[6] = equal[6];
    let spec = |x: &[f64]| {
        serde_json::json!({"test": "mtct", "resolution": "coarse", "cracks": "offset",
                           "displacement_mm": 1.5, "snapshots": 0, "crack_positions_mm": x})
    };
    let (pe, pu) = (
        fraglam::input::parse_spec(&spec(&equal)).unwrap(),
        fraglam::input::parse_spec(&spec(&unequal)).unwrap(),
    );
    assert!((pe.n50 / pu.n50 - 1.0).abs() < 1e-12, "same N50");
    let [be, te] = fraglam::engine::scenario::crack_layout::of_plan(&pe);
    let [bu, tu] = fraglam::engine::scenario::crack_layout::of_plan(&pu);
    assert_eq!(
        (be.len(), te.len()),
        (bu.len(), tu.len()),
        "same crack count"
    );
    let e_eq = run_spec(&spec(&equal)).metrics.initial_modulus_mpa;
    let e_un = run_spec(&spec(&unequal)).metrics.initial_modulus_mpa;
    assert!(e_eq.is_finite() && e_un.is_finite() && e_eq > 0.0);
    let ratio = e_un / e_eq;
    assert!(
        (0.70..=0.92).contains(&ratio),
        "E0 unequal {e_un:.1} / equal {e_eq:.1} MPa = {ratio:.3}"
    );
}

/// `Plan::estimated_particles` against built coarse specimens: the glass disks exactly, the whole
/// (PVB, glass, smooth-wall anchors) an upper bound within 1.5x (measured 1.10-1.30). The
/// former estimate (L t_i / pi r_min^2 plus one glass row per sheet) fell below the real
/// count: 0.90 of the smooth MTCT (no anchors counted), 0.95 of the bumpy one (no crack-face
/// columns).
#[test]
fn estimated_particles_bound_the_built_specimen() {
    let unequal = [15.0, 23.0, 46.7, 54.6, 78.3, 86.2, 109.9];
    let specs = [
        serde_json::json!({"test": "mtct"}),
        serde_json::json!({"test": "mtct", "cracks": "offset", "interface": {"shape": "smooth"}}),
        serde_json::json!({"test": "mtct", "adhesion": "shared_nodes", "interface": {"shape": "smooth"}}),
        serde_json::json!({"test": "mtct", "crack_positions_mm": unequal, "cracks": "offset"}),
        serde_json::json!({"test": "mtct", "glass_model": "bonded", "n50": 10}),
        serde_json::json!({"test": "mtct", "glass_model": "bonded", "interface": {"shape": "smooth"}}),
        serde_json::json!({"test": "tct", "interface": {"shape": "smooth"}}),
        serde_json::json!({"test": "tct"}),
        serde_json::json!({"test": "ut"}),
        // paired packings (the validation loop's interlayer trials): the disks of 0.76 mm mapped
        // onto 0.608 mm (s = 0.8, the window's lower end) and 0.80 mm
        serde_json::json!({"test": "mtct", "interlayer_mm": 0.608, "packing_interlayer_mm": 0.76}),
        serde_json::json!({"test": "mtct", "interlayer_mm": 0.80, "packing_interlayer_mm": 0.76}),
    ];
    for mut spec in specs {
        spec["resolution"] = serde_json::json!("coarse");
        let plan = fraglam::input::parse_spec(&spec).unwrap();
        let s = fraglam::engine::scenario::build(&plan, &|| false).unwrap();
        let p = &s.world.particles;
        let real = p.len() as f64;
        let first_pvb = (0..p.len())
            .find(|&k| p.material[k] == fraglam::engine::world::Material::Pvb)
            .unwrap_or(p.len());
        let face = fraglam::engine::scenario::laminate::default_face(&plan);
        if plan.test != fraglam::input::TestKind::Ut {
            let count = fraglam::engine::scenario::laminate::glass_disk_count(
                &plan,
                &plan.crack_positions_by_sheet(),
                face,
            );
            assert_eq!(count, first_pvb, "{spec}: glass disks");
        }
        let est = plan.estimated_particles();
        assert!(
            est >= real && est <= 1.5 * real,
            "{spec}: estimate {est:.0} for {real} particles"
        );
    }
    // a paired packing is the reference packing moved: the same disks, so the same estimate
    // (the estimate from the trial's own thickness was 0.89 of it at s = 0.8, inside the slack
    // of the bound above, which therefore does not see it)
    let built = |spec: serde_json::Value| {
        let plan = fraglam::input::parse_spec(&spec).unwrap();
        let s = fraglam::engine::scenario::build(&plan, &|| false).unwrap();
        (plan.estimated_particles(), s.world.particles.len())
    };
    let nominal = built(serde_json::json!({"test": "mtct", "resolution": "coarse"}));
    let mapped = built(serde_json::json!({"test": "mtct", "resolution": "coarse",
        "interlayer_mm": 0.608, "packing_interlayer_mm": 0.76}));
    assert_eq!(
        mapped.1, nominal.1,
        "a paired packing keeps the reference's disks"
    );
    assert!(
        (mapped.0 - nominal.0).abs() < 1e-9 * nominal.0,
        "estimates {mapped:?} vs nominal {nominal:?}"
    );
}
