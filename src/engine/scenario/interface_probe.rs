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

use super::laminate::{self, GlassFace};
use crate::engine::bond;
use crate::engine::config::Plan;
use crate::engine::packing::cache::PackingCache;
use crate::engine::world::{BondClass, Kinematics, Material, World};
use crate::engine::EngineError;
use serde::Serialize;

/// Direction of the probe's loading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Pulled normal to the interface (opening).
    Normal,
    /// Sheared along it at a fixed gap (slip).
    Shear,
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
    let dir = match mode {
        Mode::Normal => (0.0, 1.0),
        Mode::Shear => (1.0, 0.0),
    };
    // rolling moves a bond's contact point along the face in mode II: + r theta on the bottom
    // face (contact below the centre), - r theta on the top
    let roll = if mode == Mode::Shear { 1.0 } else { 0.0 };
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
