//! A glass / PVB / glass laminate cross-section with given crack positions in each sheet: the
//! common builder of the TCT and MTCT scenarios.
//!
//! Geometry (2D plane of length x and thickness y; disks are `width_mm` thick out of plane, so
//! forces are whole-specimen newtons): bottom sheet y in [-h_g, 0], interlayer [0, t_i], top sheet
//! [t_i, t_i + h_g]. Each sheet is cut at its cracks into fragments; a fragment is a hexagonal
//! block of glass disks tiling its length exactly (the radius is adjusted per fragment so that
//! neighbouring fragments touch at the crack line). The first fragment of each sheet is clamped
//! (fixed grip), the last is pulled at the grip speed; fragments in between are free.
//!
//! Glass model `rigid`: each fragment is one rigid body with the mass and inertia of the full
//! glass rectangle; it keeps as members only its interface row (which carries the adhesion) and
//! its crack-face columns (for the optional glass-glass contact). Glass model `bonded`: every disk
//! is kept, lattice neighbours inside a fragment are parallel-bonded.
//!
//! Interface (`GlassFace`, chosen by `interface.shape`; see `default_face`). `Smooth` (engine
//! physics.4, rigid or bonded glass): each
//! fragment has a flat face (y = 0 bottom sheet, y = t_i top); the PVB is packed between the two
//! flat faces (porosity against the band L x t_i) and every first-layer PVB disk is bonded to the
//! face of the fragment under its centre on its tributary length x b, through an anchor member
//! of that fragment (`glass_wall.rs`, with the formulas): calibrated adhesion has the Table 2
//! stiffness and strength per unit interface area, independent of both disk radii; shared nodes
//! pin the same disks to the face by an unbreakable hinge, and they stay PVB disks (their soft
//! bonds keep deforming). Only the crack-face columns of glass disks are kept (for the optional
//! glass-glass contact). `Bumpy` (the default): the
//! interface row of glass disks carries the adhesion, as described next.
//!
//! Bumpy: PVB is packed by radius growth between the two interface rows (the glass disks act as fixed
//! obstacles, so PVB nestles against the real, bumpy glass surface), then every pair closer than
//! the bond gap is bonded: PVB-PVB by soft bonds, PVB-glass by Table 2 parallel bonds
//! (`calibrated`) or, for `shared_nodes`, by making the PVB disk part of the glass fragment
//! (rigid) or linking it with an unbreakable glass-stiff bond (bonded).
//!
//! One fragment per PVB disk: a PVB disk within the bond gap of glass disks of two fragments
//! (it sits over a crack line) is bonded only to the fragment whose glass disk is closest (the
//! smallest surface gap); with `calibrated` it keeps its adhesion bonds to every disk of that
//! fragment it touches, with `shared_nodes` it becomes a node of that closest disk. Why: a single
//! PVB disk bonded to both crack faces is a bridge of two adhesion bonds in series (about
//! k_n A / 2 each, glass-stiff compared with the PVB) in parallel with the interlayer's
//! shear-lag path across the crack (E0 b t_i / l, about 115 N/mm at N50 = 10). A handful of such
//! disks per crack line (their number set by how the glass disk radius and the packing fall)
//! carried several hundred N/mm per crack, multiplied the aligned MTCT initial modulus and made
//! it depend on the glass disk radius (docs/fidelity.md, section 3). A real interlayer cannot
//! glue the two faces of a glass crack together through one grain; with this rule the load
//! across a crack goes through the PVB packing only.
//!
//! Paired packings (`packing_interlayer_mm`, bumpy interface): the PVB is packed and the bond
//! network found at the reference thickness t_ref (the top glass row at t_ref + r_g), then the
//! PVB is mapped onto the plan's interlayer t and every reference bond is made stress-free at the
//! mapped geometry with the Voigt stiffness factor of `packing/mapped.rs` (PVB-PVB bonds; the
//! glass-PVB bonds keep their reference section, so the interface keeps its Table 2 stiffness
//! and strength per unit length: x is not mapped). A PVB disk keeps the mass of its reference
//! disk times s = t / t_ref (the mass of the band is proportional to its thickness). Without
//! the field, or with t_ref = t, the specimen is the fresh packing of t, bit for bit.

use super::glass_wall::{self, Face, NO_FACE_BODY};
use super::materials::{self, BOND_GAP};
use super::Specimen;
use crate::engine::config::{Adhesion, GlassModel, InterfaceShape, Plan};
use crate::engine::contact::neighbor::Grid;
use crate::engine::packing::cache::PackingCache;
use crate::engine::packing::mapped::ThicknessMap;
use crate::engine::packing::{expansive, hex};
use crate::engine::world::{Body, BondClass, Kinematics, Law, Material, World, NO_BODY, NO_SHEET};
use crate::engine::EngineError;

/// Glass laid out by `glass_sheets`: lattice bonds of the bonded model (i, j, radius, rest
/// distance), the interface-row disks (x, y, r) the PVB packs against and, per glass particle
/// (index order), the fragment it belongs to (numbered over both sheets).
#[derive(Default)]
struct Glass {
    lattice_pairs: Vec<(u32, u32, f64, f64)>,
    obstacles: Vec<(f64, f64, f64)>,
    fragment_of: Vec<u32>,
    /// The face of every fragment (both sheets, fragment order) and its interface-row disks.
    faces: Vec<Face>,
    face_rows: Vec<Vec<u32>>,
}

/// Shape of the glass-PVB interface (module header).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GlassFace {
    /// Flat face per rigid fragment, first-layer PVB bonded on its tributary length
    /// (`glass_wall.rs`); the default with rigid glass.
    Smooth,
    /// The interface row of glass disks carries the adhesion (engine physics.3 and earlier);
    /// always the case with bonded glass, which has no rigid body to anchor a face in.
    Bumpy,
}

/// The interface a plan asks for (`interface.shape`, default `bumpy`). Why bumpy stays the
/// default: with Table 2 per unit interface area the smooth wall gives a TCT steady force of
/// 207 N at mass_scale 160 and 228 +- 27 N at 40, where it is quasi-static (the paper's 300 N is
/// met by the bumpy row, 325 +- 28 N), so the paper's adhesion calibration belongs to its
/// bumpy discretisation (docs/fidelity.md, section 6). The smooth wall is never combined with
/// the `glass_contact` effect (input validation): wall anchors near a crack reach over the
/// crack line into the neighbouring fragment's crack-face disks (measured: -259 kN at rest).
pub fn default_face(plan: &Plan) -> GlassFace {
    match plan.interface.shape {
        InterfaceShape::Smooth if !plan.has_effect("glass_contact") => GlassFace::Smooth,
        _ => GlassFace::Bumpy,
    }
}

/// Build the laminate with cracks at `cracks[sheet]` (x positions, mm; sheet 0 bottom, 1 top),
/// the PVB packing taken from (or stored in) `packings`. `cancelled` is polled during the PVB
/// packing (the long part of the set-up).
pub fn build(
    plan: &Plan,
    cracks: [Vec<f64>; 2],
    packings: &PackingCache,
    cancelled: &dyn Fn() -> bool,
) -> Result<Specimen, EngineError> {
    build_with(plan, cracks, default_face(plan), packings, cancelled)
}

/// `build` with a chosen interface shape (`Smooth` needs rigid glass; with bonded glass the
/// interface is always `Bumpy`).
pub fn build_with(
    plan: &Plan,
    cracks: [Vec<f64>; 2],
    face: GlassFace,
    packings: &PackingCache,
    cancelled: &dyn Fn() -> bool,
) -> Result<Specimen, EngineError> {
    let smooth = face == GlassFace::Smooth;
    let t = plan.width_mm;
    let mut w = World::new(t);
    w.length = plan.length_mm;
    w.soft_law = Some(materials::soft_law(plan));
    w.contact_model = materials::contact_model(plan);
    w.glass_lattice_stiffness = hex::lattice_stiffness(plan.glass.young_mpa, plan.glass.poisson, t);
    w.damping = plan.damping;
    let glass = glass_sheets(plan, &mut w, &cracks, smooth);
    let n_glass = w.particles.len();
    // paired packing (module header); validation admits it with the bumpy interface only
    let map = match plan.packing_interlayer_mm {
        Some(t_ref) if !smooth => ThicknessMap::new(t_ref, plan.interlayer_mm),
        _ => None,
    };
    let (porosity, reference) = pack_pvb(
        plan,
        &mut w,
        &glass.obstacles,
        smooth,
        map,
        packings,
        cancelled,
    )?;
    if cancelled() {
        return Err(EngineError::Cancelled);
    }
    let coord = if smooth {
        lattice_bonds(plan, &mut w, &glass);
        let coord = soft_bonds(plan, &mut w, n_glass);
        let n_pvb = pvb_count(&w, n_glass);
        let anchors = glass_wall::bond_first_layer(plan, &mut w, &glass.faces, n_glass, n_pvb);
        if plan.glass_model == GlassModel::Bonded {
            tie_anchors(plan, &mut w, &glass, &anchors);
        }
        coord
    } else {
        bond_everything(plan, &mut w, &glass, n_glass, reference.as_ref())
    };
    let n_pvb_end = n_glass + pvb_count(&w, n_glass);
    let n_pvb = n_pvb_end - n_glass;
    w.finalize();
    Ok(Specimen {
        world: w,
        measure: super::Measure::Laminate {
            l0: plan.length_mm,
            b: t,
            t_i: plan.interlayer_mm,
        },
        pvb_porosity: porosity,
        pvb_coordination: coord as f64 / n_pvb.max(1) as f64,
    })
}

/// Both glass sheets, cut into fragments at their cracks (recorded in `w.cracks`).
fn glass_sheets(plan: &Plan, w: &mut World, cracks: &[Vec<f64>; 2], smooth: bool) -> Glass {
    let mut glass = Glass::default();
    let mut id = 0u32;
    for sheet in 0..2u8 {
        let mut cuts = cracks[sheet as usize].clone();
        cuts.sort_by(f64::total_cmp);
        for &c in &cuts {
            w.cracks.push((sheet, c));
        }
        let mut edges = vec![0.0];
        edges.extend(cuts.iter().copied());
        edges.push(plan.length_mm);
        let nfrag = edges.len() - 1;
        for f in 0..nfrag {
            let kind = if f == 0 {
                Kinematics::Fixed
            } else if f == nfrag - 1 {
                Kinematics::Pulled
            } else {
                Kinematics::Dynamic
            };
            let span = Fragment {
                id,
                sheet,
                xa: edges[f],
                xb: edges[f + 1],
                kind,
                crack_left: f > 0,
                crack_right: f < nfrag - 1,
            };
            fragment(plan, w, &span, smooth, &mut glass);
            id += 1;
        }
    }
    glass
}

/// One glass fragment: the span [xa, xb] of a sheet between cracks or ends.
struct Fragment {
    /// Fragment number over both sheets (bottom sheet first, left to right).
    id: u32,
    sheet: u8,
    xa: f64,
    xb: f64,
    kind: Kinematics,
    crack_left: bool,
    crack_right: bool,
}

/// Lay out one fragment as a hexagonal block; rigid: one body with only its interface row (not
/// with a smooth face, whose anchors come with the bonds) and crack-face columns as members;
/// bonded: every disk, lattice-bonded.
fn fragment(plan: &Plan, w: &mut World, f: &Fragment, smooth: bool, glass: &mut Glass) {
    let t = plan.width_mm;
    let (ti, hg) = (plan.interlayer_mm, plan.glass_mm);
    let rg_nom = plan.sizes.glass_r_mm;
    let rigid = plan.glass_model == GlassModel::Rigid;
    let (xa, xb, sheet) = (f.xa, f.xb, f.sheet);
    // radius adjusted so an integer number of disks tiles the fragment exactly
    let ncol = (((xb - xa) / (2.0 * rg_nom)).round() as usize).max(1);
    let rg = (xb - xa) / (2.0 * ncol as f64);
    let rows = hex::rows_for(hg, rg);
    // interface row first: bottom sheet grows downwards from y = -r, top upwards from t_i + r
    let (y0, dir) = if sheet == 0 {
        (-rg, -1.0)
    } else {
        (ti + rg, 1.0)
    };
    let (sites, _) = hex::block(xa, xb, y0, dir, rows, rg_nom);
    let (m_disk, i_disk) = materials::disk_mass(rg, plan.glass.density_kg_m3, plan.mass_scale, t);
    let body = if rigid {
        // physical mass: a rigid fragment never limits the time step, so it is not scaled
        let m = plan.glass.density_kg_m3 * materials::KG_M3 * (xb - xa) * hg * t;
        let yc = if sheet == 0 { -0.5 * hg } else { ti + 0.5 * hg };
        w.bodies.push(Body {
            x: 0.5 * (xa + xb),
            y: yc,
            mass: m,
            inertia: m * ((xb - xa).powi(2) + hg * hg) / 12.0,
            kind: f.kind,
            sheet,
            half: [0.5 * (xb - xa), 0.5 * hg],
            ..Default::default()
        });
        Some(w.bodies.len() - 1)
    } else {
        None
    };
    glass.faces.push(Face {
        body: body.unwrap_or(NO_FACE_BODY),
        kind: f.kind,
        sheet,
        xa,
        xb,
        y: if sheet == 0 { 0.0 } else { ti },
    });
    glass.face_rows.push(Vec::new());
    let mut index = vec![u32::MAX; sites.len()];
    for (s, site) in sites.iter().enumerate() {
        if !keeps_site(f, site.x, site.row, rg, rigid, smooth) {
            continue;
        }
        let k = w.particles.push(
            site.x,
            site.y,
            rg,
            m_disk,
            i_disk,
            Material::Glass,
            if rigid { Kinematics::Dynamic } else { f.kind },
            sheet,
        );
        index[s] = k;
        glass.fragment_of.push(f.id);
        if site.row == 0 {
            glass.obstacles.push((site.x, site.y, rg));
            glass.face_rows.last_mut().expect("pushed above").push(k);
        }
        if let Some(b) = body {
            w.attach(k, b);
        }
    }
    if !rigid {
        for (a, b) in hex::neighbour_pairs(&sites, rg) {
            glass.lattice_pairs.push((index[a], index[b], rg, 2.0 * rg));
        }
    }
}

/// Whether a fragment keeps its lattice site (abscissa `x`, hexagonal row `row`, tiled disk
/// radius `rg`) as a glass disk: bonded glass keeps every site; a rigid fragment keeps its
/// interface row (not with a smooth face, whose anchors come with the bonds) and the crack-face
/// columns, the sites within 2.5 r of a crack (for the optional glass-glass contact).
fn keeps_site(f: &Fragment, x: f64, row: usize, rg: f64, rigid: bool, smooth: bool) -> bool {
    let near_crack =
        (f.crack_left && x - f.xa < 2.5 * rg) || (f.crack_right && f.xb - x < 2.5 * rg);
    !rigid || (row == 0 && !smooth) || near_crack
}

/// The number of glass disks `build_with` lays out for cracks `cracks[sheet]` (sorted, mm) and
/// the interface `face`, without laying them out (wall anchors not included; admission and the
/// particle limit count them without building the specimen). Per fragment of length l:
/// n = round(l / 2 r) columns of radius r = l / 2 n, `hex::rows_for` rows, even rows n sites,
/// odd rows max(n - 1, 1) (`hex::block`). Bonded glass keeps them all; a rigid fragment keeps
/// its interface row (bumpy) and, per row, the first site next to a left crack and the last
/// next to a right crack (`keeps_site`: the site at r, or 2r in an odd row, from the crack lies
/// within 2.5 r, the next one at 3r or 4r does not). Exact: a unit test compares it with built
/// specimens.
pub fn glass_disk_count(plan: &Plan, cracks: &[Vec<f64>; 2], face: GlassFace) -> usize {
    let rigid = plan.glass_model == GlassModel::Rigid;
    let smooth = face == GlassFace::Smooth;
    let mut total = 0usize;
    for sheet in cracks {
        let mut cuts = sheet.clone();
        cuts.sort_by(f64::total_cmp);
        let mut edges = vec![0.0];
        edges.extend(cuts.iter().copied());
        edges.push(plan.length_mm);
        let nfrag = edges.len() - 1;
        for f in 0..nfrag {
            let len = edges[f + 1] - edges[f];
            let ncol = ((len / (2.0 * plan.sizes.glass_r_mm)).round() as usize).max(1);
            let rg = len / (2.0 * ncol as f64);
            let rows = hex::rows_for(plan.glass_mm, rg);
            let odd_cols = ncol.saturating_sub(1).max(1);
            total += if !rigid {
                rows.div_ceil(2) * ncol + (rows / 2) * odd_cols
            } else {
                let ends = |cols: usize| match (f > 0, f < nfrag - 1) {
                    (true, true) => cols.min(2),
                    (false, false) => 0,
                    _ => 1,
                };
                // row 0: all of it (bumpy) or its crack-face sites; the other rows: those
                let row0 = if smooth { ends(ncol) } else { ncol };
                let others: usize = (1..rows)
                    .map(|row| ends(if row % 2 == 1 { odd_cols } else { ncol }))
                    .sum();
                row0 + others
            };
        }
    }
    total
}

/// The reference geometry of a mapped laminate (module header): every particle's position and
/// radius at t_ref (glass first, then PVB, in world order), and the map.
struct Reference {
    x: Vec<f64>,
    y: Vec<f64>,
    r: Vec<f64>,
    map: ThicknessMap,
}

/// Pack the PVB between the two flat faces (smooth) or between the interface rows (bumpy: the
/// glass disks are fixed obstacles) and add the disks; returns the achieved porosity and, with a
/// thickness `map`, the reference geometry. The packing depends only on the domain, its
/// obstacles, the radii, the porosity and the seed, all in the key of `packings`
/// (`packing/cache.rs`); with a map it is the packing of t_ref (the top row moved up to it), so
/// every mapped thickness shares it.
fn pack_pvb(
    plan: &Plan,
    w: &mut World,
    obstacles: &[(f64, f64, f64)],
    smooth: bool,
    map: Option<ThicknessMap>,
    packings: &PackingCache,
    cancelled: &dyn Fn() -> bool,
) -> Result<(f64, Option<Reference>), EngineError> {
    let (len, t) = (plan.length_mm, plan.width_mm);
    let ti = map.map_or(plan.interlayer_mm, |m| m.t_ref);
    // the top sheet's glass is laid out at the plan's t: at t_ref it sits (t_ref - t) higher
    let lift = map.map_or(0.0, |m| m.t_ref - m.t);
    let lifted: Vec<(f64, f64, f64)> = obstacles
        .iter()
        .map(|&(x, y, r)| (x, if y > 0.0 { y + lift } else { y }, r))
        .collect();
    // smooth: the space is the band [0, t_i] itself (the packing's walls bound disk extents)
    let obstacles = if smooth { &[][..] } else { &lifted[..] };
    let rmax_g = obstacles.iter().map(|o| o.2).fold(0.0, f64::max);
    // the PVB fills the space between the bumpy glass surfaces: the band between the interface
    // rows' centres minus the glass inside it (so the porosity is the true void fraction)
    let (y0, y1) = (-rmax_g, ti + rmax_g);
    let glass_in_band: f64 = obstacles
        .iter()
        .map(|&(_, yc, r)| expansive::disk_area_in_band(yc, r, y0, y1))
        .sum();
    let dom = expansive::Domain {
        x0: 0.0,
        x1: len,
        y0,
        y1,
        area: len * (y1 - y0) - glass_in_band,
        obstacles,
    };
    let pk = packings
        .pack(
            &dom,
            plan.sizes.pvb_r_min_mm,
            plan.sizes.pvb_r_max_mm,
            plan.pvb.porosity,
            plan.seed,
            cancelled,
        )
        .ok_or(EngineError::Cancelled)?;
    let Some(map) = map else {
        for k in 0..pk.x.len() {
            let (m, i) = materials::disk_mass(pk.r[k], plan.pvb.density_kg_m3, plan.mass_scale, t);
            w.particles.push(
                pk.x[k],
                pk.y[k],
                pk.r[k],
                m,
                i,
                Material::Pvb,
                Kinematics::Dynamic,
                NO_SHEET,
            );
        }
        return Ok((pk.porosity, None));
    };
    // the reference geometry: glass as laid out, the top sheet lifted to t_ref; the PVB packed
    let n_glass = w.particles.len();
    let mut reference = Reference {
        x: w.particles.x.to_vec(),
        y: w.particles.y[..n_glass]
            .iter()
            .zip(&w.particles.sheet[..n_glass])
            .map(|(&y, &sh)| if sh == 1 { y + lift } else { y })
            .collect(),
        r: w.particles.radius.to_vec(),
        map,
    };
    let (s, sr) = (map.stretch(), map.radius_factor());
    let mut solid = 0.0;
    for k in 0..pk.x.len() {
        let (m0, _) = materials::disk_mass(pk.r[k], plan.pvb.density_kg_m3, plan.mass_scale, t);
        let (r, m) = (pk.r[k] * sr, m0 * s);
        solid += std::f64::consts::PI * r * r;
        w.particles.push(
            pk.x[k],
            map.y(pk.y[k]),
            r,
            m,
            0.5 * m * r * r,
            Material::Pvb,
            Kinematics::Dynamic,
            NO_SHEET,
        );
        reference.x.push(pk.x[k]);
        reference.y.push(pk.y[k]);
        reference.r.push(pk.r[k]);
    }
    // the void fraction of the mapped band (the glass in it is not mapped)
    let band = len * (y1 - y0 - lift) - glass_in_band;
    Ok((1.0 - solid / band.max(f64::MIN_POSITIVE), Some(reference)))
}

/// All bonds: the glass lattice (bonded model), then every close pair with PVB: PVB-PVB soft
/// bonds and glass-PVB adhesion by the plan's `adhesion`, each PVB disk to one fragment only
/// (module header). Returns the PVB-PVB bond ends (twice the soft-bond count), for the
/// coordination number.
///
/// With a `reference` geometry (paired packing, module header) the bonded pairs and the closest
/// glass disks are those of the reference; each bond is at rest at the mapped distance, a PVB-PVB
/// bond on its mapped radii with the section times the map's stiffness factor, a glass-PVB bond
/// on its reference section.
fn bond_everything(
    plan: &Plan,
    w: &mut World,
    glass: &Glass,
    n_glass: usize,
    reference: Option<&Reference>,
) -> usize {
    let t = plan.width_mm;
    let rigid = plan.glass_model == GlassModel::Rigid;
    debug_assert_eq!(glass.fragment_of.len(), n_glass);
    lattice_bonds(plan, w, glass);
    let pairs = match reference {
        Some(g) => close_pairs_of(&g.x, &g.y, &g.r, n_glass),
        None => close_pairs(w, n_glass),
    };
    let nearest_glass = nearest_glass(w, &pairs);
    if plan.adhesion == Adhesion::SharedNodes && rigid {
        share_nodes(w, &nearest_glass);
    }
    let mut coord = 0usize;
    for &(i, j, _) in &pairs {
        let p = &w.particles;
        let (ri, rj) = (p.radius[i], p.radius[j]);
        let d = ((p.x[j] - p.x[i]).powi(2) + (p.y[j] - p.y[i]).powi(2)).sqrt();
        if p.body[i] != NO_BODY && p.body[i] == p.body[j] {
            continue;
        }
        match (p.material[i], p.material[j]) {
            (Material::Pvb, Material::Pvb) => {
                let phi = reference.map_or(1.0, |g| {
                    let l = (g.x[j] - g.x[i], g.y[j] - g.y[i]);
                    g.map.bond_factor(g.y[i], l)
                });
                let (c, e) = materials::soft_bond(plan, i as u32, j as u32, ri, rj, d, t * phi);
                w.bonds.push(Law::Soft, BondClass::PvbPvb, c, e);
                coord += 2;
            }
            (Material::Glass, Material::Pvb) | (Material::Pvb, Material::Glass) => {
                let (g, pv) = if p.material[i] == Material::Glass {
                    (i, j)
                } else {
                    (j, i)
                };
                // the reference section: the interface is not mapped along x
                let (ri, rj) = reference.map_or((ri, rj), |g| (g.r[i], g.r[j]));
                let (c, e) = match plan.adhesion {
                    Adhesion::Calibrated => {
                        // only to the fragment of the closest glass disk: no crack bridges
                        let closest = nearest_glass[pv].1;
                        if glass.fragment_of[g] != glass.fragment_of[closest] {
                            continue;
                        }
                        materials::adhesion_bond(plan, i as u32, j as u32, ri, rj, d, t)
                    }
                    Adhesion::SharedNodes => {
                        // rigid: already a node of its fragment; bonded: one unbreakable link
                        if rigid || nearest_glass[pv].1 != g {
                            continue;
                        }
                        materials::glass_bond(plan, i as u32, j as u32, ri, rj, d, t, true)
                    }
                };
                w.bonds.push(Law::Parallel, BondClass::GlassPvb, c, e);
            }
            _ => {}
        }
    }
    coord
}

/// The glass lattice bonds of the bonded glass model (none with rigid glass).
fn lattice_bonds(plan: &Plan, w: &mut World, glass: &Glass) {
    for &(a, b, r, d) in &glass.lattice_pairs {
        let (c, e) = materials::glass_bond(plan, a, b, r, r, d, plan.width_mm, false);
        w.bonds.push(Law::Parallel, BondClass::GlassGlass, c, e);
    }
}

/// Smooth wall with bonded glass (no rigid body to carry the anchors): each anchor gets the
/// scaled mass of a glass disk of its radius and is tied to the two interface-row disks of its
/// fragment nearest in x by unbreakable glass-glass bonds (lattice stiffness), so the face
/// point moves with the glass under it.
fn tie_anchors(plan: &Plan, w: &mut World, glass: &Glass, anchors: &[(usize, u32)]) {
    let t = plan.width_mm;
    for &(f, a) in anchors {
        let a_us = a as usize;
        let ra = w.particles.radius[a_us];
        let (m, i) = materials::disk_mass(ra, plan.glass.density_kg_m3, plan.mass_scale, t);
        let p = &mut w.particles;
        (p.mass[a_us], p.inertia[a_us]) = (m, i);
        (p.inv_mass[a_us], p.inv_inertia[a_us]) = (1.0 / m, 1.0 / i);
        let mut row: Vec<u32> = glass.face_rows[f].clone();
        let xa = p.x[a_us];
        row.sort_by(|&g, &h| {
            let (dg, dh) = ((p.x[g as usize] - xa).abs(), (p.x[h as usize] - xa).abs());
            dg.total_cmp(&dh).then(g.cmp(&h))
        });
        for &g in row.iter().take(2) {
            let (gu, rg) = (g as usize, p.radius[g as usize]);
            let d = ((p.x[gu] - xa).powi(2) + (p.y[gu] - p.y[a_us]).powi(2)).sqrt();
            let (c, e) = materials::glass_bond(plan, g, a, rg, ra, d, t, true);
            w.bonds.push(Law::Parallel, BondClass::GlassGlass, c, e);
        }
    }
}

/// Number of PVB disks from index `first` on (they are contiguous, before any wall anchor).
fn pvb_count(w: &World, first: usize) -> usize {
    w.particles.material[first..]
        .iter()
        .take_while(|&&m| m == Material::Pvb)
        .count()
}

/// Smooth interface: PVB-PVB soft bonds of every close pair (no glass disk is bonded: the crack-
/// face columns only touch the face from below). Returns the bond ends, for the coordination.
fn soft_bonds(plan: &Plan, w: &mut World, n_glass: usize) -> usize {
    let t = plan.width_mm;
    let mut coord = 0usize;
    for (i, j, _) in close_pairs(w, n_glass) {
        let p = &w.particles;
        if p.material[i] != Material::Pvb || p.material[j] != Material::Pvb {
            continue;
        }
        let (ri, rj) = (p.radius[i], p.radius[j]);
        let d = ((p.x[j] - p.x[i]).powi(2) + (p.y[j] - p.y[i]).powi(2)).sqrt();
        let (c, e) = materials::soft_bond(plan, i as u32, j as u32, ri, rj, d, t);
        w.bonds.push(Law::Soft, BondClass::PvbPvb, c, e);
        coord += 2;
    }
    coord
}

/// Per particle, (surface gap, index) of the closest glass disk within the bond gap, or
/// (f64::MAX, usize::MAX) if none: the one fragment a PVB disk may bond to (module header).
/// `pairs` lists glass before PVB (glass particles come first).
pub fn nearest_glass(w: &World, pairs: &[(usize, usize, f64)]) -> Vec<(f64, usize)> {
    let mut nearest: Vec<(f64, usize)> = vec![(f64::MAX, usize::MAX); w.particles.len()];
    for &(i, j, gap) in pairs {
        if w.particles.material[i] == Material::Glass
            && w.particles.material[j] == Material::Pvb
            && gap < nearest[j].0
        {
            nearest[j] = (gap, i);
        }
    }
    nearest
}

/// Shared nodes, rigid glass: each PVB disk touching glass joins the body of its closest glass
/// disk only (one fragment), so a PVB disk lying over a crack cannot glue the two fragments
/// together.
fn share_nodes(w: &mut World, nearest_glass: &[(f64, usize)]) {
    for (k, &(_, g)) in nearest_glass.iter().enumerate() {
        if g != usize::MAX && w.particles.body[g] != NO_BODY {
            w.attach(k as u32, w.particles.body[g] as usize);
        }
    }
}

/// Pairs (i < j, at least one PVB, indices >= `first_pvb` are PVB) closer than the bond gap.
pub fn close_pairs(w: &World, first_pvb: usize) -> Vec<(usize, usize, f64)> {
    let p = &w.particles;
    close_pairs_of(&p.x, &p.y, &p.radius, first_pvb)
}

/// `close_pairs` of disks at (`x`, `y`) with radii `r`.
fn close_pairs_of(x: &[f64], y: &[f64], r: &[f64], first_pvb: usize) -> Vec<(usize, usize, f64)> {
    let rmax = r.iter().cloned().fold(0.0, f64::max);
    let mut g = Grid::default();
    g.build(x, y, 2.0 * rmax * (1.0 + BOND_GAP));
    let mut out = Vec::new();
    g.for_each_pair(|i, j| {
        if i < first_pvb && j < first_pvb {
            return;
        }
        let (ri, rj) = (r[i], r[j]);
        let d = ((x[j] - x[i]).powi(2) + (y[j] - y[i]).powi(2)).sqrt();
        let gap = d - ri - rj;
        if gap < BOND_GAP * ri.min(rj) {
            out.push((i, j, gap));
        }
    });
    out.sort_by_key(|&(i, j, _)| (i, j));
    out
}
