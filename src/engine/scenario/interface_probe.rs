//! Virtual interface test: the effective traction-separation law of a glass-PVB interface per
//! unit area, measured on a small bonded specimen (Potyondy & Cundall 2004 practice: calibrate
//! the micro-parameters of a model to a macro response measured by a virtual test, not to the
//! validation target).
//!
//! Specimen: the laminate builder's cross-section (`laminate::build_with`) without cracks, of
//! length `length_mm` (default 8 mm): one rigid glass fragment per sheet, the plan's PVB packing
//! between them, the interface `face` (`Bumpy`: the paper-resolution interface row of glass
//! disks with Table 2 bonds; `Smooth`: the flat wall of `glass_wall.rs`). The bottom fragment is
//! held; the top fragment is moved at a constant velocity `speed_mm_s`, normal to the interface
//! (mode I, +y) or along it (mode II, +x), with no rotation and, in mode II, a fixed gap.
//!
//! Measured per recorded step, for each interface s (bottom, top):
//!
//!   T_s = F_s / A,  A = L b             (F_s: force of the PVB on fragment s, load direction)
//!   delta_s = sum_k w_k (u_k - U_s) / sum_k w_k   (k: the PVB disks with an adhesion bond to s,
//!             w_k their bond area, u_k their displacement, U_s the fragment's)
//!
//! so delta_s is the opening (mode I) or slip (mode II) between the glass and the first-layer
//! PVB disk centres that the interface bonds tie to it, and the PVB block's own deformation is
//! not in it. From the curves:
//! - stiffness per unit area k = least-squares slope of T_s on delta_s over T < 0.3 T_peak,
//!   mean of both interfaces (N/mm^3);
//! - peak traction T_peak = max_t (T_bot + T_top) / 2 (MPa);
//! - energy to separation G = sum_s integral T_s d delta_s (N/mm) up to the end of travel: the
//!   interface that fails takes the opening, the other one unloads and gives back its elastic
//!   energy, so the sum is the work of separation of one interface;
//! - the residual traction at the end of travel, as a fraction of the peak (friction and
//!   interlocking after debonding; G includes their work up to the end of travel).
//!
//! Closed form (smooth wall): each first-layer disk is one linear parallel bond of area w_k to
//! the rigid face, so sum_k F_k = k sum_k w_k delta_k and k is the plan's kn (mode I) or ks
//! (mode II) exactly; a linear-brittle bond releases sigma^2 / (2 k) per unit area. Peak
//! traction and energy are lowered by non-uniform traction along the face (a bonded layer
//! pulled between rigid plates carries more normal traction at mid-length than at its free
//! ends), the same for either interface, so the homogenisation compares the two interfaces in
//! the same probe (`homogenised`).
//!
//! Mixed mode (`Mode::Mixed`): the top fragment moves along (cos psi, sin psi), slip and opening
//! in the fixed ratio tan psi. Every mode also reports the work of separation per debonded area,
//!
//!   G_sep = (W - (SE_end - SE_0) - KE_end) / A_debonded,   W = integral F_driver . dU,
//!
//! everything the separation dissipated (the bonds' released energy, the local damping of the
//! snap after each break, friction), and the loading of each interface bond at the step before
//! it broke (`Ledger`, `Mixity`: bond frame T/A, |M| R / I, |fs|/A; face frame normal and shear
//! traction and the phase atan(shear / normal)).
//!
//! `debond_account` keeps the same accounts in a laminate run (the TCT's steady debond, second
//! half of the travel): grip work, bond energy by failure mode, contact friction -fs dus, and the
//! local-damping work reconstructed per disk from its velocity change (the integrator's damped
//! force is F (1 -+ alpha) by the sign of F (v - v_ref), so F and the damping force alpha |F|
//! follow); the balance W - dSE - dKE - bonds - friction = damping closes within 3 %
//! (docs/fidelity.md, section 9).
//!
//! `lap_shear_account` is the steady-front fracture probe (single-face lap shear): the same
//! accounts on the TCT specimen without its top sheet, so that the PVB strip debonds from one
//! face in two fronts; its work of separation G = (W - dSE) / A per debonded area is the
//! quantity a smooth wall can be homogenised on (far-field balance of a linear strip:
//! G = F^2 / (2 E t_i b^2); docs/fidelity.md, section 10).

use super::laminate::{self, GlassFace};
use crate::engine::bond;
use crate::engine::config::Plan;
use crate::engine::packing::cache::PackingCache;
use crate::engine::world::{BondClass, Kinematics, Material, World};
use crate::engine::EngineError;
use serde::Serialize;

/// Direction of the probe's loading.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Pulled normal to the interface (opening).
    Normal,
    /// Sheared along it at a fixed gap (slip).
    Shear,
    /// Moved along (cos psi, sin psi): slip and opening at once, in a fixed ratio tan psi
    /// (psi from the face, deg: 0 is `Shear`, 90 `Normal`). The mixed-mode virtual test that
    /// loads the interface at a stated mode mixity (module header).
    Mixed { angle_deg: f64 },
}

impl Mode {
    /// Unit direction (x along the face, y normal to it) of the top fragment's travel.
    pub fn direction(&self) -> (f64, f64) {
        match *self {
            Mode::Normal => (0.0, 1.0),
            Mode::Shear => (1.0, 0.0),
            Mode::Mixed { angle_deg } => {
                let a = angle_deg.to_radians();
                (a.cos(), a.sin())
            }
        }
    }
}

/// Probe geometry and loading.
#[derive(Debug, Clone, Copy)]
pub struct ProbeOptions {
    /// Specimen length, mm.
    pub length_mm: f64,
    /// Speed of the top fragment, mm/s.
    pub speed_mm_s: f64,
    /// Travel of the top fragment, mm.
    pub travel_mm: f64,
    /// Recorded points over the travel.
    pub points: usize,
}

impl Default for ProbeOptions {
    fn default() -> Self {
        ProbeOptions {
            length_mm: 8.0,
            speed_mm_s: 20.0,
            travel_mm: 1.5,
            points: 600,
        }
    }
}

/// The measured effective interface law of one run.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Response {
    /// Stiffness per unit area on the opening / slip of the first-layer disk centres, N/mm^3.
    pub stiffness_n_mm3: f64,
    /// Stiffness per unit area on the slip of the bonds' contact points (the disk centres'
    /// slip plus their rolling, r theta; mode II), N/mm^3. Equal to `stiffness_n_mm3` in mode I.
    pub contact_stiffness_n_mm3: f64,
    /// Peak traction, MPa.
    pub peak_mpa: f64,
    /// Energy released by the interface bonds that broke (their elastic energy at the step
    /// before they broke) per unit nominal area debonded, N/mm.
    pub energy_n_mm: f64,
    /// Work of the tractions on the mean openings, sum_s integral T_s d delta_s, to the end of
    /// travel, N/mm: with a partly debonded face it also counts the bridging of the bonds left.
    pub work_n_mm: f64,
    /// Linear-brittle energy of the measured stiffness and peak, T_peak^2 / (2 k), N/mm.
    pub brittle_energy_n_mm: f64,
    /// Interface opening (sum of both) at the peak, mm.
    pub opening_at_peak_mm: f64,
    /// Traction at the end of travel over the peak.
    pub residual_ratio: f64,
    /// Interface bonds broken at the end of travel over those of one interface (1: one face
    /// debonded), by bond area.
    pub debonded_fraction: f64,
    /// Bonded area of one interface over its nominal area L b (bond areas sum).
    pub bond_area_ratio: f64,
    /// Largest kinetic energy over the work done so far, after 10 % of the travel.
    pub kinetic_ratio_max: f64,
    /// Work of separation per unit debonded nominal area, N/mm: the work of the driven
    /// fragment on its whole travel vector, less the strain and kinetic energy left at the end
    /// of travel, i.e. everything dissipated (the bonds' released energy, the local damping of
    /// the snaps that follow each break, friction) over the area debonded. The quantity a
    /// laminate test's debond front consumes (docs/fidelity.md, section 9).
    pub dissipation_n_mm: f64,
    /// Loading of the interface bonds at the step before they broke (bonds broken in tension,
    /// in shear), face frame and bond frame (`Mixity`).
    pub mixity_tension: Mixity,
    pub mixity_shear: Mixity,
}

/// Recorded curve of one run.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Curve {
    pub travel_mm: Vec<f64>,
    pub traction_bottom_mpa: Vec<f64>,
    pub traction_top_mpa: Vec<f64>,
    /// Opening / slip of the first-layer disk centres, mm.
    pub opening_bottom_mm: Vec<f64>,
    pub opening_top_mm: Vec<f64>,
    /// Slip of the bonds' contact points (mode II; the centres' opening in mode I), mm.
    pub contact_bottom_mm: Vec<f64>,
    pub contact_top_mm: Vec<f64>,
}

/// The glass-PVB bonds of the specimen: (bond index, sheet of its glass end).
fn interface_bonds(w: &World) -> Vec<(usize, u8)> {
    let p = &w.particles;
    (0..w.bonds.len())
        .filter(|&b| w.bonds.class[b] == BondClass::GlassPvb)
        .map(|b| {
            let c = &w.bonds.core[b];
            let (i, j) = (c.i as usize, c.j as usize);
            let glass = if p.material[i] == Material::Pvb { j } else { i };
            (b, p.sheet[glass])
        })
        .collect()
}

/// Elastic energy of bond `b` now (N mm): 1/2 kn A un^2 + 1/2 kn I theta^2 + 1/2 fs^2 / (ks A),
/// as `World::strain_energy`.
fn bond_energy(w: &World, b: usize) -> f64 {
    let (c, x, p) = (&w.bonds.core[b], &w.bonds.ext[b], &w.particles);
    let (i, j) = (c.i as usize, c.j as usize);
    let un = (p.x[j] - p.x[i]).hypot(p.y[j] - p.y[i]) - c.d0;
    let th = p.angle[j] - p.angle[i];
    let shear = if x.ks_a > 0.0 {
        0.5 * x.fs * x.fs / x.ks_a
    } else {
        0.0
    };
    0.5 * c.kn_a * un * un + 0.5 * x.kn_i * th * th + shear
}

/// The PVB disks bonded to one fragment by glass-PVB bonds, with their bond areas (mm^2).
fn bonded_disks(w: &World, sheet: u8) -> Vec<(usize, f64)> {
    let p = &w.particles;
    let mut area = vec![0.0; p.len()];
    for (b, c) in w.bonds.core.iter().enumerate() {
        if w.bonds.class[b] != BondClass::GlassPvb {
            continue;
        }
        let (i, j) = (c.i as usize, c.j as usize);
        let (pvb, glass) = if p.material[i] == Material::Pvb {
            (i, j)
        } else {
            (j, i)
        };
        if p.sheet[glass] == sheet {
            area[pvb] += w.bonds.ext[b].area;
        }
    }
    area.iter()
        .enumerate()
        .filter(|(_, &a)| a > 0.0)
        .map(|(k, &a)| (k, a))
        .collect()
}

/// Move the held top fragment `b` by (dx, dy) at velocity (vx, vy), members with it.
fn drive(w: &mut World, b: usize, d: (f64, f64), v: (f64, f64)) {
    let body = &mut w.bodies[b];
    body.x += d.0;
    body.y += d.1;
    body.vx = v.0;
    body.vy = v.1;
    let p = &mut w.particles;
    for (m, &k) in body.members.iter().enumerate() {
        let k = k as usize;
        let [lx, ly] = body.local[m];
        p.x[k] = body.x + lx;
        p.y[k] = body.y + ly;
        p.vx[k] = v.0;
        p.vy[k] = v.1;
    }
}

/// Build the probe specimen of `plan` (length `opts.length_mm`, no cracks) with interface `face`.
pub fn build(plan: &Plan, face: GlassFace, opts: &ProbeOptions) -> Result<World, EngineError> {
    let mut p = plan.clone();
    p.length_mm = opts.length_mm;
    p.effects.clear();
    let sp = laminate::build_with(
        &p,
        [Vec::new(), Vec::new()],
        face,
        &PackingCache::disabled(),
        &|| false,
    )?;
    Ok(sp.world)
}

/// Run the probe in `mode` on the plan's packing (its seed) with interface `face`.
pub fn run(
    plan: &Plan,
    face: GlassFace,
    mode: Mode,
    opts: &ProbeOptions,
) -> Result<(Response, Curve), EngineError> {
    let mut w = build(plan, face, opts)?;
    // fragment 0 is the bottom sheet, fragment 1 the top (`laminate::glass_sheets`); both held
    let (bot, top) = (0usize, 1usize);
    debug_assert!(w.bodies[bot].kind == Kinematics::Fixed && w.bodies[top].sheet == 1);
    let dt = plan.dt_safety * w.critical_dt();
    if !dt.is_finite() || dt <= 0.0 {
        return Err(EngineError::Invalid("probe: no free particle".into()));
    }
    w.prepare(dt);
    let disks = [bonded_disks(&w, 0), bonded_disks(&w, 1)];
    let ibonds = interface_bonds(&w);
    let area = opts.length_mm * plan.width_mm;
    let mut bond_area = [0.0; 2];
    for &(b, s) in &ibonds {
        bond_area[s as usize] += w.bonds.ext[b].area;
    }
    let mut e_bond: Vec<f64> = ibonds.iter().map(|&(b, _)| bond_energy(&w, b)).collect();
    let (mut released, mut broken_area) = (0.0, [0.0; 2]);
    let p0 = (w.particles.x.clone(), w.particles.y.clone());
    let dir = mode.direction();
    // rolling moves a bond's contact point along the face by + r theta on the bottom face
    // (contact below the centre), - r theta on the top: its share along the travel is dir.0
    let roll = if mode == Mode::Normal { 0.0 } else { 1.0 };
    let mut ledger = Ledger::new(&w);
    let (se0, mut w_ext, mut f_top_last) = (w.strain_energy(), 0.0, (0.0, 0.0));
    let v = opts.speed_mm_s;
    let steps = (opts.travel_mm / v / dt).ceil() as u64;
    let every = (steps / opts.points.max(1) as u64).max(1);
    let mut curve = Curve::default();
    let mut travel = 0.0;
    let mut since_rebuild = 0.0;
    let (mut work_n_mm, mut work, mut ke_ratio): (f64, f64, f64) = (0.0, 0.0, 0.0);
    let mut last = (0.0, 0.0, 0.0, 0.0);
    let mut no_effects = Vec::new();
    for s in 1..=steps {
        let d = v * dt;
        drive(&mut w, top, (dir.0 * d, dir.1 * d), (dir.0 * v, dir.1 * v));
        travel += d;
        since_rebuild += d;
        if since_rebuild > 0.25 * w.skin {
            // the held fragment is moved here, not by the integrator, so its strays are not
            // seen by the Verlet check
            w.rebuild_neighbours();
            since_rebuild = 0.0;
        }
        w.step(&mut no_effects);
        ledger.update(&w);
        // the driver's force on the top fragment balances the PVB's: -F_top, on (dx, dy)
        let f_top = (-w.bodies[top].fx, -w.bodies[top].fy);
        w_ext += 0.5 * ((f_top.0 + f_top_last.0) * dir.0 + (f_top.1 + f_top_last.1) * dir.1) * d;
        f_top_last = f_top;
        for (n, &(b, sheet)) in ibonds.iter().enumerate() {
            if e_bond[n] < 0.0 {
                continue;
            }
            if bond::carries_load(w.bonds.state[b]) {
                e_bond[n] = bond_energy(&w, b);
            } else {
                released += e_bond[n];
                broken_area[sheet as usize] += w.bonds.ext[b].area;
                e_bond[n] = -1.0;
            }
        }
        let b = &w.bodies;
        // force of the PVB on each fragment along the load: the top is pulled back (-), the
        // bottom pulled along (+)
        let t_bot = (b[bot].fx * dir.0 + b[bot].fy * dir.1) / area;
        let t_top = -(b[top].fx * dir.0 + b[top].fy * dir.1) / area;
        let pp = &w.particles;
        let mean_u = |list: &[(usize, f64)], side: f64| {
            let (mut su, mut sc, mut sw) = (0.0, 0.0, 0.0);
            for &(k, a) in list {
                let u = (pp.x[k] - p0.0[k]) * dir.0 + (pp.y[k] - p0.1[k]) * dir.1;
                su += a * u;
                sc += a * (u + side * roll * pp.radius[k] * pp.angle[k]);
                sw += a;
            }
            (su / sw.max(1e-300), sc / sw.max(1e-300))
        };
        let (o_bot, c_bot) = mean_u(&disks[0], 1.0);
        let (u_top, cu_top) = mean_u(&disks[1], -1.0);
        let (o_top, c_top) = (travel - u_top, travel - cu_top);
        // every step (a debond runs in a few steps): trapezoids of T_s d delta_s
        let (lt_b, lt_t, lo_b, lo_t) = last;
        work_n_mm += 0.5 * (t_bot + lt_b) * (o_bot - lo_b) + 0.5 * (t_top + lt_t) * (o_top - lo_t);
        work += 0.5 * (t_top + lt_t) * area * d;
        last = (t_bot, t_top, o_bot, o_top);
        if travel > 0.1 * opts.travel_mm && work > 0.0 {
            ke_ratio = ke_ratio.max(w.kinetic_energy() / work);
        }
        if s % every != 0 && s != steps {
            continue;
        }
        curve.travel_mm.push(travel);
        curve.traction_bottom_mpa.push(t_bot);
        curve.traction_top_mpa.push(t_top);
        curve.opening_bottom_mm.push(o_bot);
        curve.opening_top_mm.push(o_top);
        curve.contact_bottom_mm.push(c_bot);
        curve.contact_top_mm.push(c_top);
    }
    // nominal area debonded: the broken share of each face's bond area times L b
    let debonded: f64 = (0..2)
        .map(|s| broken_area[s] / bond_area[s].max(1e-300))
        .sum();
    let mut resp = summarise(&curve, bond_area[0] / area);
    resp.energy_n_mm = released / (debonded * area).max(1e-300);
    resp.work_n_mm = work_n_mm;
    resp.debonded_fraction = debonded;
    resp.kinetic_ratio_max = ke_ratio;
    resp.dissipation_n_mm =
        (w_ext - (w.strain_energy() - se0) - w.kinetic_energy()) / (debonded * area).max(1e-300);
    let (ten, she): (Vec<&AtBreak>, Vec<&AtBreak>) = ledger.broken.iter().partition(|b| !b.shear);
    resp.mixity_tension = Mixity::of(&ten);
    resp.mixity_shear = Mixity::of(&she);
    Ok((resp, curve))
}

/// Stiffness, peak and residual of a recorded curve (module header); the energies, debonded
/// fraction and kinetic ratio are filled by `run`.
pub fn summarise(c: &Curve, bond_area_ratio: f64) -> Response {
    let n = c.travel_mm.len();
    let mean: Vec<f64> = (0..n)
        .map(|i| 0.5 * (c.traction_bottom_mpa[i] + c.traction_top_mpa[i]))
        .collect();
    let (ipk, peak) = mean
        .iter()
        .enumerate()
        .fold((0, f64::MIN), |a, (i, &t)| if t > a.1 { (i, t) } else { a });
    // initial slope: the points before the peak with T < 0.3 T_peak
    let slope = |t: &[f64], o: &[f64]| {
        let pts: Vec<(f64, f64)> = (0..=ipk.min(o.len().saturating_sub(1)))
            .filter(|&i| t[i] < 0.3 * peak)
            .map(|i| (o[i], t[i]))
            .collect();
        fit_slope(&pts)
    };
    let k_of = |ob: &[f64], ot: &[f64]| {
        0.5 * (slope(&c.traction_bottom_mpa, ob) + slope(&c.traction_top_mpa, ot))
    };
    let k = k_of(&c.opening_bottom_mm, &c.opening_top_mm);
    let kc = k_of(&c.contact_bottom_mm, &c.contact_top_mm);
    let residual = mean.last().copied().unwrap_or(0.0) / peak.max(1e-300);
    Response {
        stiffness_n_mm3: k,
        contact_stiffness_n_mm3: kc,
        peak_mpa: peak,
        energy_n_mm: f64::NAN,
        work_n_mm: f64::NAN,
        brittle_energy_n_mm: peak * peak / (2.0 * k),
        opening_at_peak_mm: c.opening_bottom_mm.get(ipk).copied().unwrap_or(0.0)
            + c.opening_top_mm.get(ipk).copied().unwrap_or(0.0),
        residual_ratio: residual,
        debonded_fraction: f64::NAN,
        bond_area_ratio,
        kinetic_ratio_max: f64::NAN,
        dissipation_n_mm: f64::NAN,
        mixity_tension: Mixity::of(&[]),
        mixity_shear: Mixity::of(&[]),
    }
}

/// Least-squares slope (with intercept) of y on x; NaN with fewer than 3 points.
pub fn fit_slope(pts: &[(f64, f64)]) -> f64 {
    let n = pts.len() as f64;
    if pts.len() < 3 {
        return f64::NAN;
    }
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mx, my) = (sx / n, sy / n);
    let (sxy, sxx) = pts.iter().fold((0.0, 0.0), |a, p| {
        (a.0 + (p.0 - mx) * (p.1 - my), a.1 + (p.0 - mx) * (p.0 - mx))
    });
    sxy / sxx
}

// ---------------------------------------------------------------------------------------------
// Interface accounts of a laminate test (issue 14, docs/fidelity.md section 9): what the
// interface bonds carry at the step before they break, the energy they release by failure mode,
// and the frictional work of the unbonded contacts, measured in the TCT itself.
// ---------------------------------------------------------------------------------------------

/// What one interface bond carried at the step before it broke (stresses in MPa, energies in
/// N mm). Bond frame: `normal_mpa` = T / A (tension > 0), `bending_mpa` = |M| R / I,
/// `shear_mpa` = |fs| / A. Face frame (the glass face's normal is y): the bond's force on its
/// PVB disk per bond area, `face_normal_mpa` pulling the disk towards the glass (> 0) and
/// `face_shear_mpa` along x (signed: > 0 pulls the disk in +x).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct AtBreak {
    pub x_mm: f64,
    pub sheet: u8,
    /// Broke in shear (Mohr-Coulomb, the cohesion) rather than in tension.
    pub shear: bool,
    pub area_mm2: f64,
    pub normal_mpa: f64,
    pub bending_mpa: f64,
    pub shear_mpa: f64,
    pub face_normal_mpa: f64,
    pub face_shear_mpa: f64,
    /// Elastic energy (normal, bending, shear), N mm.
    pub energy_n_mm: [f64; 3],
}

/// Loading of an intact parallel bond `b` now (`AtBreak` without the failure mode).
fn bond_load(w: &World, b: usize, sheet: u8) -> AtBreak {
    let (c, x, p) = (&w.bonds.core[b], &w.bonds.ext[b], &w.particles);
    let (i, j) = (c.i as usize, c.j as usize);
    let (dx, dy) = (p.x[j] - p.x[i], p.y[j] - p.y[i]);
    let d = dx.hypot(dy).max(1e-12);
    let (nx, ny) = (dx / d, dy / d);
    let t = c.kn_a * (d - c.d0);
    let th = p.angle[j] - p.angle[i];
    let m = x.kn_i * th;
    // force on j (`RunAcc::apply`): tension pulls j towards i, fs along (-ny, nx)
    let (fxj, fyj) = (-t * nx - x.fs * ny, -t * ny + x.fs * nx);
    let (fx, fy) = if p.material[j] == Material::Pvb {
        (fxj, fyj)
    } else {
        (-fxj, -fyj)
    };
    // the PVB lies above the bottom sheet's face (+y), below the top's
    let side = if sheet == 0 { 1.0 } else { -1.0 };
    let pvb = if p.material[j] == Material::Pvb { j } else { i };
    AtBreak {
        x_mm: p.x[pvb],
        sheet,
        shear: false,
        area_mm2: x.area,
        normal_mpa: t * x.inv_area,
        bending_mpa: m.abs() * x.rbar_over_i,
        shear_mpa: x.fs.abs() * x.inv_area,
        face_normal_mpa: -side * fy * x.inv_area,
        face_shear_mpa: fx * x.inv_area,
        energy_n_mm: [
            0.5 * c.kn_a * (d - c.d0).powi(2),
            0.5 * x.kn_i * th * th,
            if x.ks_a > 0.0 {
                0.5 * x.fs * x.fs / x.ks_a
            } else {
                0.0
            },
        ],
    }
}

/// The interface bonds of a world followed step by step: each intact bond's loading is kept
/// from the last step, so when a bond is found broken its loading at the step before is known.
pub struct Ledger {
    bonds: Vec<(usize, u8)>,
    last: Vec<Option<AtBreak>>,
    /// Every interface bond broken so far, in the order found.
    pub broken: Vec<AtBreak>,
}

impl Ledger {
    pub fn new(w: &World) -> Ledger {
        let bonds = interface_bonds(w);
        let last = bonds
            .iter()
            .map(|&(b, s)| bond::carries_load(w.bonds.state[b]).then(|| bond_load(w, b, s)))
            .collect();
        Ledger {
            bonds,
            last,
            broken: Vec::new(),
        }
    }

    /// Call after each step: records the bonds that broke in it; returns how many.
    pub fn update(&mut self, w: &World) -> usize {
        let mut n = 0;
        for (k, &(b, s)) in self.bonds.iter().enumerate() {
            let Some(prev) = self.last[k] else { continue };
            let st = w.bonds.state[b];
            if bond::carries_load(st) {
                self.last[k] = Some(bond_load(w, b, s));
            } else {
                self.broken.push(AtBreak {
                    shear: st == bond::BROKEN_SHEAR,
                    ..prev
                });
                self.last[k] = None;
                n += 1;
            }
        }
        n
    }

    /// Total bond area of the interface bonds, mm^2.
    pub fn bond_area_mm2(&self, w: &World) -> f64 {
        self.bonds.iter().map(|&(b, _)| w.bonds.ext[b].area).sum()
    }
}

/// Work dissipated this step by the shear forces of the unbonded contacts in overlap,
/// -fs dus with dus the tangential relative displacement of the step (the half-step
/// velocities that moved the particles), N mm: (glass-PVB pairs, PVB-PVB pairs). Sliding
/// contacts dissipate; elastic ones store (and give back) at most fs^2 / (2 ks).
pub fn contact_shear_work(w: &World) -> (f64, f64) {
    let p = &w.particles;
    let (mut gp, mut pp) = (0.0, 0.0);
    for c in &w.contacts {
        if c.fs == 0.0 {
            continue;
        }
        let (i, j) = (c.i as usize, c.j as usize);
        let (dx, dy) = (p.x[j] - p.x[i], p.y[j] - p.y[i]);
        let d = dx.hypot(dy).max(1e-12);
        if d >= p.radius[i] + p.radius[j] {
            continue;
        }
        let (nx, ny) = (dx / d, dy / d);
        let li = d * c.arm_i;
        let lj = d - li;
        let dvx = (p.vx[j] + p.omega[j] * lj * ny) - (p.vx[i] - p.omega[i] * li * ny);
        let dvy = (p.vy[j] - p.omega[j] * lj * nx) - (p.vy[i] + p.omega[i] * li * nx);
        let dus = (-dvx * ny + dvy * nx) * w.dt;
        let work = -c.fs * dus;
        match (p.material[i], p.material[j]) {
            (Material::Pvb, Material::Pvb) => pp += work,
            (Material::Pvb, _) | (_, Material::Pvb) => gp += work,
            _ => {}
        }
    }
    (gp, pp)
}

/// Mean and sample sd of a list (NaN mean for an empty one).
fn spread(v: &[f64]) -> [f64; 2] {
    let n = v.len() as f64;
    if v.is_empty() {
        return [f64::NAN, f64::NAN];
    }
    let m = v.iter().sum::<f64>() / n;
    let s = if v.len() > 1 {
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    [m, s]
}

/// Mean ± sd of the loading of a set of broken bonds (MPa), by quantity.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Mixity {
    pub count: usize,
    pub normal_mpa: [f64; 2],
    pub bending_mpa: [f64; 2],
    pub shear_mpa: [f64; 2],
    pub face_normal_mpa: [f64; 2],
    /// |face shear|.
    pub face_shear_mpa: [f64; 2],
    /// Phase angle atan(|face shear| / face normal), deg (90: pure shear; > 90: the disk is
    /// pressed on the glass), per bond.
    pub face_phase_deg: [f64; 2],
    /// Share of the elastic energy in (normal, bending, shear), summed over the bonds.
    pub energy_share: [f64; 3],
}

impl Mixity {
    pub fn of(bs: &[&AtBreak]) -> Mixity {
        let col =
            |f: &dyn Fn(&AtBreak) -> f64| spread(&bs.iter().map(|b| f(b)).collect::<Vec<_>>());
        let mut e = [0.0; 3];
        for b in bs {
            for (k, v) in b.energy_n_mm.iter().enumerate() {
                e[k] += v;
            }
        }
        let et = (e[0] + e[1] + e[2]).max(1e-300);
        Mixity {
            count: bs.len(),
            normal_mpa: col(&|b| b.normal_mpa),
            bending_mpa: col(&|b| b.bending_mpa),
            shear_mpa: col(&|b| b.shear_mpa),
            face_normal_mpa: col(&|b| b.face_normal_mpa),
            face_shear_mpa: col(&|b| b.face_shear_mpa.abs()),
            face_phase_deg: col(&|b| b.face_shear_mpa.abs().atan2(b.face_normal_mpa).to_degrees()),
            energy_share: [e[0] / et, e[1] / et, e[2] / et],
        }
    }
}

/// Energy account of a laminate run over its steady window (the second half of the grip
/// travel), per unit debonded nominal area (N/mm): external work W = integral F du, change of
/// strain and kinetic energy, elastic energy released by the interface bonds that broke (by
/// mode), frictional work of glass-PVB and PVB-PVB contacts, and the rest
/// W - dSE - dKE - released - friction (local damping, PVB bonds softening and breaking).
#[derive(Debug, Clone, Serialize)]
pub struct DebondAccount {
    /// Mean grip force over the window, N (every step).
    pub steady_force_n: f64,
    /// Mean grip force over the first and the second half of the window, N (steadiness).
    pub force_halves_n: [f64; 2],
    /// Work of separation (W - dSE) / A over the first and the second half of the window, N/mm:
    /// equal for a steady front.
    pub separation_halves_n_mm: [f64; 2],
    /// Grip travel of the window, mm.
    pub window_mm: [f64; 2],
    /// Debonded nominal area in the window, mm^2: the debonded-length account
    /// (`observe::accounting::debonded_length`) times b.
    pub debonded_area_mm2: f64,
    /// Bond area of the interface bonds broken in the window, mm^2.
    pub broken_bond_area_mm2: f64,
    pub broken_tension: usize,
    pub broken_shear: usize,
    /// Energies of the window, N mm.
    pub external_work_n_mm: f64,
    pub strain_energy_change_n_mm: f64,
    pub kinetic_energy_change_n_mm: f64,
    pub released_tension_n_mm: f64,
    pub released_shear_n_mm: f64,
    pub friction_glass_pvb_n_mm: f64,
    pub friction_pvb_pvb_n_mm: f64,
    pub rest_n_mm: f64,
    /// The same per debonded nominal area, N/mm: (released tension, released shear, friction
    /// glass-PVB, friction PVB-PVB, rest, external work - dSE).
    pub per_area_n_mm: [f64; 6],
    /// Work of the local damping in the window, N mm, by where it acts: on first-layer PVB
    /// disks (an interface bond at the start) still bonded, first-layer disks debonded, the
    /// other PVB disks (reconstructed from each free disk's velocity change: the damped force
    /// m dv / dt is F (1 -+ alpha), so the damping force is known; `world/integrate.rs`).
    pub damping_n_mm: [f64; 3],
    /// Damping work of the window by distance of the disk from the crack line, 2 mm bins, N mm.
    pub damping_by_distance_n_mm: Vec<f64>,
    /// Debonded length at the start and end of the window, mm (the account's).
    pub debonded_length_mm: [f64; 2],
    /// PVB-PVB bonds broken in the window.
    pub pvb_bonds_broken: u64,
    /// Loading at the step before break of the interface bonds broken in the window, by mode.
    pub mixity_tension: Mixity,
    pub mixity_shear: Mixity,
    /// Every interface bond broken in the window (`--curves`), else empty.
    pub at_break: Vec<AtBreak>,
}

/// Run a laminate plan (TCT or MTCT) step by step as `engine::run` does (same set-up: effects,
/// settled, stable time step, steady start) and keep the interface accounts of `DebondAccount`
/// over the second half of the travel.
pub fn debond_account(plan: &Plan, keep_bonds: bool) -> Result<DebondAccount, EngineError> {
    let sp = super::build(plan, &|| false)?;
    account_of(plan, sp.world, keep_bonds)
}

/// Height (mm) by which `lap_shear_account` lifts the top sheet off the specimen: far beyond
/// any contact range (disk radii are below 1 mm), small enough not to stretch the contact grid.
pub const LIFT_MM: f64 = 20.0;

/// Single-face lap shear (docs/fidelity.md, section 10): the TCT specimen of `plan` (length,
/// crack at `crack_x_mm`, interlayer t_i, glass, packing and interface as the plan says) with
/// the top glass sheet taken away: its glass-PVB bonds are removed before loading and its two
/// fragments are lifted `LIFT_MM` clear of the PVB, so the PVB strip is bonded to the bottom
/// sheet only and its top surface is free. The right bottom fragment is pulled as in the TCT;
/// the strip debonds from the one face in two fronts that run away from the crack. A steady
/// front releases, per unit debonded area (far-field energy balance of a linear strip of
/// section b t_i and modulus E, rigid glass):
///
///   G = F^2 / (2 E t_i b^2)        (TCT, two faces: G = F^2 / (4 E t_i b^2))
///
/// and the account measures it without the formula, as (W - dSE) / A over the second half of
/// the travel (`DebondAccount::per_area_n_mm[5]`). A different geometry from the TCT (one face
/// instead of two, a free strip surface, the load line on the face: the strip's tension is
/// brought to the face by a peel couple at each front), so a constant homogenised on it is a
/// calibration, not a fit to the TCT.
pub fn lap_shear_account(plan: &Plan, keep_bonds: bool) -> Result<DebondAccount, EngineError> {
    let sp = super::build(plan, &|| false)?;
    let mut w = sp.world;
    lift_top_sheet(&mut w, LIFT_MM);
    account_of(plan, w, keep_bonds)
}

/// Remove the top sheet's glass-PVB bonds (state `REMOVED`) and lift its fragments (rigid
/// bodies, members with them) by `dy` mm; rigid glass only (every top-sheet glass particle is a
/// member of a body). Returns the number of bonds removed.
pub fn lift_top_sheet(w: &mut World, dy: f64) -> usize {
    let mut n = 0;
    for (b, s) in interface_bonds(w) {
        if s == 1 && bond::carries_load(w.bonds.state[b]) {
            w.remove_bond(b);
            n += 1;
        }
    }
    for body in w.bodies.iter_mut().filter(|b| b.sheet == 1) {
        body.y += dy;
        for &k in &body.members {
            w.particles.y[k as usize] += dy;
        }
    }
    w.rebuild_neighbours();
    n
}

/// The accounts of `debond_account` on a built world `w` of `plan`.
fn account_of(plan: &Plan, mut w: World, keep_bonds: bool) -> Result<DebondAccount, EngineError> {
    use crate::engine::effects::{self, Setup};
    use crate::engine::observe::accounting::{adhesion_particles, debonded_length};
    let mut fx = effects::build_effects(&plan.effects);
    let mut ctx = Setup::new(&mut w, plan, plan.speed_mm_s / plan.gauge_length_mm());
    for e in fx.iter_mut() {
        e.setup(&mut ctx);
    }
    w.settle_setup();
    let dt_crit = w.critical_dt();
    if !dt_crit.is_finite() || dt_crit <= 0.0 {
        return Err(EngineError::Invalid(
            "debond account: no free particle".into(),
        ));
    }
    let dt = plan.dt_s.unwrap_or(plan.dt_safety * dt_crit);
    w.prepare(dt);
    w.grips.speed = plan.speed_mm_s;
    w.affine_start(plan.speed_mm_s);
    // the damping reference field is the start velocity (`loading.rs`)
    let vref = w.particles.vx.clone();
    // a glass-PVB bond still in place: those removed before loading (the lap shear's top
    // sheet) bond nothing
    let live_interface = |w: &World, b: usize| {
        w.bonds.class[b] == BondClass::GlassPvb && w.bonds.state[b] != bond::REMOVED
    };
    let first_layer: Vec<bool> = {
        let p = &w.particles;
        let mut f = vec![false; p.len()];
        for (b, c) in w.bonds.core.iter().enumerate() {
            if live_interface(&w, b) {
                f[c.i as usize] |= p.material[c.i as usize] == Material::Pvb;
                f[c.j as usize] |= p.material[c.j as usize] == Material::Pvb;
            }
        }
        f
    };
    let glass: Vec<usize> = adhesion_particles(&w)
        .into_iter()
        .filter(|&k| {
            w.bonds_of(k)
                .iter()
                .any(|&(_, b)| live_interface(&w, b as usize))
        })
        .collect();
    let mut ledger = Ledger::new(&w);
    let pvb_broken = |w: &World| {
        (0..w.bonds.len())
            .filter(|&b| {
                w.bonds.class[b] == BondClass::PvbPvb
                    && matches!(w.bonds.state[b], bond::BROKEN_TENSION | bond::BROKEN_SHEAR)
            })
            .count() as u64
    };
    let half = 0.5 * plan.displacement_mm;
    let (mut in_window, mut first_broken) = (false, 0usize);
    let (mut se0, mut ke0, mut deb0, mut pvb0) = (0.0, 0.0, 0.0, 0);
    let (mut work, mut f_sum, mut n_f) = (0.0, 0.0, 0u64);
    let (mut fr_gp, mut fr_pp) = (0.0, 0.0);
    // the window's midpoint (3/4 of the travel): work, SE, debonded length, force sums there
    let mut mid: Option<(f64, f64, f64, f64, u64)> = None;
    let mut f_last = w.grips.pulled_force;
    let steps_max = (plan.displacement_mm / plan.speed_mm_s / dt).ceil() as u64 + 1;
    let mut s = 0u64;
    let (mut damp, mut damp_bins) = ([0.0; 3], vec![0.0; 40]);
    let mut v_old: [Vec<f64>; 3] = Default::default();
    let alpha = w.damping;
    while w.grips.displacement < plan.displacement_mm && s < steps_max {
        let u0 = w.grips.displacement;
        if in_window {
            // the velocities before the step (buffers reused: no allocation per step)
            let p = &w.particles;
            for (old, now) in v_old.iter_mut().zip([&p.vx[..], &p.vy[..], &p.omega[..]]) {
                old.clear();
                old.extend_from_slice(now);
            }
        }
        w.step(&mut fx);
        if in_window {
            let p = &w.particles;
            let bonded = |k: usize| {
                w.bonds_of(k).iter().any(|&(_, b)| {
                    w.bonds.class[b as usize] == BondClass::GlassPvb
                        && bond::carries_load(w.bonds.state[b as usize])
                })
            };
            for k in 0..p.len() {
                if p.kind[k] != Kinematics::Dynamic || p.material[k] != Material::Pvb {
                    continue;
                }
                let mut e = 0.0;
                for (dof, (v1, rf, m)) in [
                    (p.vx[k], vref[k], p.mass[k]),
                    (p.vy[k], 0.0, p.mass[k]),
                    (p.omega[k], 0.0, p.inertia[k]),
                ]
                .into_iter()
                .enumerate()
                {
                    let v0 = v_old[dof][k];
                    let fd = m * (v1 - v0) / dt;
                    let sg = fd * (v0 - rf);
                    // F = fd / (1 - alpha sign), damping force fd - F
                    let f = if sg > 0.0 {
                        fd / (1.0 - alpha)
                    } else if sg < 0.0 {
                        fd / (1.0 + alpha)
                    } else {
                        fd
                    };
                    e -= (fd - f) * v1 * dt;
                }
                let cat = if !first_layer[k] {
                    2
                } else if bonded(k) {
                    0
                } else {
                    1
                };
                damp[cat] += e;
                let bin = ((p.x[k] - plan.crack_x_mm).abs() / 2.0) as usize;
                damp_bins[bin.min(39)] += e;
            }
        }
        s += 1;
        ledger.update(&w);
        let f = w.grips.pulled_force;
        if !f.is_finite() {
            return Err(EngineError::Diverged {
                step: w.steps,
                what: "grip force is not finite".into(),
            });
        }
        if !in_window && w.grips.displacement >= half {
            in_window = true;
            first_broken = ledger.broken.len();
            se0 = w.strain_energy();
            ke0 = w.kinetic_energy();
            deb0 = debonded_length(&w, &glass);
            pvb0 = pvb_broken(&w);
        } else if in_window {
            work += 0.5 * (f + f_last) * (w.grips.displacement - u0);
            f_sum += f;
            n_f += 1;
            let (a, b) = contact_shear_work(&w);
            fr_gp += a;
            fr_pp += b;
            if mid.is_none() && w.grips.displacement >= 1.5 * half {
                mid = Some((
                    work,
                    w.strain_energy(),
                    debonded_length(&w, &glass),
                    f_sum,
                    n_f,
                ));
            }
        }
        f_last = f;
    }
    let bt = plan.width_mm;
    let debonded = (debonded_length(&w, &glass) - deb0) * bt;
    let win: Vec<&AtBreak> = ledger.broken[first_broken..].iter().collect();
    let (ten, she): (Vec<&AtBreak>, Vec<&AtBreak>) = win.iter().partition(|b| !b.shear);
    let energy = |v: &[&AtBreak]| {
        v.iter()
            .map(|b| b.energy_n_mm.iter().sum::<f64>())
            .sum::<f64>()
    };
    let (rel_t, rel_s) = (energy(&ten), energy(&she));
    let dse = w.strain_energy() - se0;
    let dke = w.kinetic_energy() - ke0;
    let rest = work - dse - dke - rel_t - rel_s - fr_gp - fr_pp;
    let a = debonded.max(1e-300);
    // (W - dSE) / A and the mean force in each half of the window: a steady front gives the same
    let deb_end = debonded_length(&w, &glass);
    let (halves, force_halves) = match mid {
        Some((wm, sem, dm, fm, nm)) => (
            [
                (wm - (sem - se0)) / ((dm - deb0) * bt).max(1e-300),
                (work - wm - (w.strain_energy() - sem)) / ((deb_end - dm) * bt).max(1e-300),
            ],
            [
                fm / nm.max(1) as f64,
                (f_sum - fm) / (n_f - nm).max(1) as f64,
            ],
        ),
        None => ([f64::NAN; 2], [f64::NAN; 2]),
    };
    Ok(DebondAccount {
        separation_halves_n_mm: halves,
        force_halves_n: force_halves,
        steady_force_n: f_sum / n_f.max(1) as f64,
        window_mm: [half, w.grips.displacement],
        debonded_area_mm2: debonded,
        broken_bond_area_mm2: win.iter().map(|b| b.area_mm2).sum(),
        broken_tension: ten.len(),
        broken_shear: she.len(),
        external_work_n_mm: work,
        strain_energy_change_n_mm: dse,
        kinetic_energy_change_n_mm: dke,
        released_tension_n_mm: rel_t,
        released_shear_n_mm: rel_s,
        friction_glass_pvb_n_mm: fr_gp,
        friction_pvb_pvb_n_mm: fr_pp,
        rest_n_mm: rest,
        per_area_n_mm: [
            rel_t / a,
            rel_s / a,
            fr_gp / a,
            fr_pp / a,
            rest / a,
            (work - dse) / a,
        ],
        damping_n_mm: damp,
        damping_by_distance_n_mm: damp_bins,
        debonded_length_mm: [deb0, debonded_length(&w, &glass)],
        pvb_bonds_broken: pvb_broken(&w) - pvb0,
        mixity_tension: Mixity::of(&ten),
        mixity_shear: Mixity::of(&she),
        at_break: if keep_bonds {
            win.iter().map(|b| **b).collect()
        } else {
            Vec::new()
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_a_line_is_its_slope() {
        let pts: Vec<(f64, f64)> = (0..10).map(|i| (i as f64, 3.0 * i as f64 + 1.0)).collect();
        assert!((fit_slope(&pts) - 3.0).abs() < 1e-12);
        assert!(fit_slope(&pts[..2]).is_nan());
    }

    #[test]
    fn a_linear_brittle_curve_gives_its_stiffness_peak_and_residual() {
        // T = k delta up to sigma, then 0 (the top interface opened the same way)
        let (k, sigma) = (50.0, 8.0);
        let mut c = Curve::default();
        for i in 1..=200 {
            let d = i as f64 * 0.001;
            let t = if d <= sigma / k { k * d } else { 0.0 };
            c.travel_mm.push(2.0 * d);
            c.traction_bottom_mpa.push(t);
            c.traction_top_mpa.push(t);
            c.opening_bottom_mm.push(d);
            c.opening_top_mm.push(d);
            c.contact_bottom_mm.push(d);
            c.contact_top_mm.push(d);
        }
        let r = summarise(&c, 1.0);
        assert!(
            (r.stiffness_n_mm3 - k).abs() < 1e-9,
            "{}",
            r.stiffness_n_mm3
        );
        assert!((r.contact_stiffness_n_mm3 - k).abs() < 1e-9);
        assert!((r.peak_mpa - sigma).abs() < 1e-9);
        assert!((r.brittle_energy_n_mm - 0.64).abs() < 1e-9);
        assert!((r.opening_at_peak_mm - 2.0 * sigma / k).abs() < 1e-9);
        assert!(r.residual_ratio.abs() < 1e-12);
    }
}
