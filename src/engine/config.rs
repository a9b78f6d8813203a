//! The engine's configuration: a complete, validated description of one simulation, every value
//! filled in, in engine units (N, mm, s, MPa, tonne for masses derived from kg/m^3).
//!
//! This is pure data. The engine reads only this; it does not know how a [`Plan`] was made. The
//! input layer (`crate::input`) parses a user's JSON, applies the defaults and bounds of its field
//! table and builds a `Plan`; nothing here depends on that layer.
//!
//! The serde form of a `Plan` is the cache-key material ([`Plan::canonical_json`]): renaming or
//! reordering a field here changes every cache key, so do it only together with a bump of
//! `engine::ENGINE_VERSION`.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Which test to simulate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TestKind {
    /// PVB uniaxial tension, dogbone core 25 x 6 mm; true stress-strain.
    Ut,
    /// Through-crack tension, 125 x 40 mm, 5 / 1.34 / 5 mm, one aligned crack per sheet.
    Tct,
    /// Multi-fragment TCT: PVB 0.76 mm, fragment size from N50.
    Mtct,
}

impl TestKind {
    /// Every test, in the order the field table lists them.
    pub const ALL: [TestKind; 3] = [TestKind::Ut, TestKind::Tct, TestKind::Mtct];

    /// The serde name (`"ut"`, `"tct"`, `"mtct"`).
    pub fn as_str(self) -> &'static str {
        match self {
            TestKind::Ut => "ut",
            TestKind::Tct => "tct",
            TestKind::Mtct => "mtct",
        }
    }
}

/// Crack layout of the two glass sheets (MTCT).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Cracks {
    /// Cracks of both sheets at the same positions.
    Aligned,
    /// Bottom-sheet cracks at the centre of each top-sheet fragment (the paper's "non-aligned").
    Offset,
}

/// Glass-PVB adhesion model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Adhesion {
    /// Linear parallel bonds with the paper's Table 2 values; they can break (delamination).
    Calibrated,
    /// "Shared nodes": PVB particles touching the glass move with it; no separation.
    SharedNodes,
}

/// Particle resolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Resolution {
    /// PVB radii 0.15-0.195 mm (1.5 x paper), glass disks 0.375 mm: for tests and CI.
    Coarse,
    /// PVB radii 0.10-0.13 mm as in the paper; glass disks 0.25 mm (our choice).
    Paper,
}

impl Resolution {
    /// PVB particle radius range (min, max), mm, of this resolution.
    pub fn pvb_radii_mm(self) -> (f64, f64) {
        match self {
            Resolution::Paper => (0.10, 0.13),
            Resolution::Coarse => (0.15, 0.195),
        }
    }
}

/// How glass fragments are modelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GlassModel {
    /// Each fragment is one rigid body (fast; glass is ~1e4 times stiffer than PVB).
    Rigid,
    /// Each fragment is a hexagonal block of parallel-bonded disks (faithful, slow).
    Bonded,
}

/// Shape of the glass-PVB interface (`scenario::laminate`, module header; docs/fidelity.md, section 6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InterfaceShape {
    /// The interface row of glass disks carries the adhesion (Table 2 per bond of area 2 r b):
    /// the paper's discretisation, on which its TCT calibration (~300 N) was made.
    Bumpy,
    /// A flat face per fragment, first-layer PVB bonded on its tributary length (Table 2 per
    /// unit interface area): independent of the glass disk radius.
    Smooth,
}

/// Softening-slope convention of the PVB soft bond (docs/physics.md, Soft bond).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SoftMode {
    /// Softening slope kn / sb_soft (large sb_soft = ductile).
    A,
    /// Softening slope sb_soft * kn (large sb_soft = brittle).
    B,
}

/// Soft-bond (PVB-PVB) parameters (the paper's Table 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PvbParams {
    /// Effective modulus E* of the soft bond, MPa (sb_emod).
    pub emod_mpa: f64,
    /// Normal-to-shear stiffness ratio (sb_kratio).
    pub kratio: f64,
    /// Bond tensile strength, MPa.
    pub tensile_strength_mpa: f64,
    /// Bond cohesion, MPa.
    pub cohesion_mpa: f64,
    /// Bond friction angle, degrees (sb_fa).
    pub friction_angle_deg: f64,
    /// Softening factor (sb_soft), dimensionless.
    pub soft_factor: f64,
    /// Softening tensile strength factor (sb_cut), dimensionless.
    pub cut_factor: f64,
    /// Softening slope convention.
    pub soft_mode: SoftMode,
    /// Moment-contribution factor of the bond (sb_mcf), 0..1.
    pub moment_factor: f64,
    /// Contact friction coefficient after the bond is gone.
    pub friction: f64,
    /// Density, kg/m^3.
    pub density_kg_m3: f64,
    /// Target 2D porosity of the expansive packing.
    pub porosity: f64,
}

/// Glass-PVB adhesion parameters (linear parallel bond; the paper's Table 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InterfaceParams {
    /// Normal bond stiffness per area, N/mm^3 (pb_kn).
    pub kn_n_mm3: f64,
    /// Shear bond stiffness per area, N/mm^3 (pb_ks).
    pub ks_n_mm3: f64,
    /// Tensile (delamination) strength, MPa (pb_ten).
    pub tensile_strength_mpa: f64,
    /// Cohesion, MPa (pb_coh).
    pub cohesion_mpa: f64,
    /// Friction angle, degrees (pb_fa).
    pub friction_angle_deg: f64,
    /// Friction coefficient of the contact after debonding.
    pub friction: f64,
    /// Shape of the interface: glass-disk row or flat face.
    pub shape: InterfaceShape,
}

/// Glass parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GlassParams {
    /// Young's modulus, MPa.
    pub young_mpa: f64,
    /// Poisson's ratio (the plane-stress hexagonal lattice needs nu <= 1/3).
    pub poisson: f64,
    /// Density, kg/m^3.
    pub density_kg_m3: f64,
    /// Glass-glass bond tensile strength, MPa (bonded glass model).
    pub tensile_strength_mpa: f64,
    /// Glass disk radius, mm (the same value as [`Sizes::glass_r_mm`]; always `Some` in a plan).
    pub disk_radius_mm: Option<f64>,
}

/// A validated effect instance: its registry name plus every parameter value (defaults filled).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EffectPlan {
    pub name: String,
    pub params: BTreeMap<String, f64>,
}

impl EffectPlan {
    /// Value of a parameter (always present after validation; NaN if asked for an unknown one).
    pub fn get(&self, key: &str) -> f64 {
        self.params.get(key).copied().unwrap_or(f64::NAN)
    }
}

/// Resolved particle sizes, mm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sizes {
    pub pvb_r_min_mm: f64,
    pub pvb_r_max_mm: f64,
    pub glass_r_mm: f64,
}

/// A validated, complete job: every default filled, engine units.
///
/// The field order is the serialisation order and so part of the cache key.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub test: TestKind,
    /// Fragment count in 50 x 50 mm (MTCT).
    pub n50: f64,
    pub cracks: Cracks,
    /// Explicit crack positions of the top glass sheet (MTCT), mm from the specimen's left end,
    /// sorted; the bottom sheet follows `cracks` (`scenario::crack_layout`). None: equally
    /// spaced from `n50`. Left out of the serialised plan when None, so the cache keys of plans
    /// without it keep their form.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crack_positions_mm: Option<Vec<f64>>,
    pub adhesion: Adhesion,
    pub resolution: Resolution,
    pub glass_model: GlassModel,
    /// Enabled effects, in the order given (glass-glass contact is one of them).
    pub effects: Vec<EffectPlan>,
    pub seed: u64,
    /// Grip speed, mm/s.
    pub speed_mm_s: f64,
    /// Grip displacement at which the run stops, mm.
    pub displacement_mm: f64,
    /// Specimen length, mm.
    pub length_mm: f64,
    /// Specimen width, mm (out of plane for TCT/MTCT, in plane for UT).
    pub width_mm: f64,
    /// Interlayer thickness, mm (the film's out-of-plane thickness for UT).
    pub interlayer_mm: f64,
    /// Interlayer thickness (mm) at which the laminate's PVB packing and bond network are built
    /// and then mapped onto `interlayer_mm` (`packing/mapped.rs`: paired packings, so a study of
    /// the thickness keeps one specimen), if the spec sets one; None packs at `interlayer_mm`.
    /// Not serialised when None, so specs without it keep their canonical JSON (cache keys).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub packing_interlayer_mm: Option<f64>,
    /// Glass sheet thickness, mm.
    pub glass_mm: f64,
    /// Crack position along the specimen (TCT), mm.
    pub crack_x_mm: f64,
    /// Test temperature, degC.
    pub temperature_c: f64,
    /// Density scaling factor of the disks, >= 1.
    pub mass_scale: f64,
    /// Local damping coefficient alpha, 0..1.
    pub damping: f64,
    /// Safety factor on the stiffness-based time step.
    pub dt_safety: f64,
    /// Fixed time step, s, if one was asked for.
    pub dt_s: Option<f64>,
    /// Strain window of the initial-modulus fit, if the spec fixes one (None: the linear-range
    /// criterion of `engine::metrics`).
    pub modulus_window_strain: Option<f64>,
    /// Number of curve points returned.
    pub curve_points: usize,
    /// Number of specimen snapshots returned.
    pub snapshots: usize,
    pub sizes: Sizes,
    pub pvb: PvbParams,
    pub interface: InterfaceParams,
    pub glass: GlassParams,
}

impl Plan {
    /// Canonical JSON of the plan (keys in struct order, defaults filled): the cache-key
    /// material. Two specs that differ only in omitted-vs-default fields give the same string.
    pub fn canonical_json(&self) -> String {
        serde_json::to_string(self).expect("plan serialises")
    }

    /// Fragment length from N50, mm: `50 / sqrt(N50)` (our convention; docs/physics.md). With
    /// explicit crack positions N50 is derived from their mean spacing, so this is that spacing.
    pub fn fragment_length_mm(&self) -> f64 {
        50.0 / self.n50.sqrt()
    }

    /// Free length used for the nominal strain, mm.
    pub fn gauge_length_mm(&self) -> f64 {
        self.length_mm
    }

    /// Whether an effect of this registry name is enabled.
    pub fn has_effect(&self, name: &str) -> bool {
        self.effects.iter().any(|e| e.name == name)
    }

    /// The crack positions (mm from the left end) of the bottom and top glass sheets: TCT one
    /// aligned crack at `crack_x_mm`, MTCT `scenario::crack_layout`; none for UT.
    pub fn crack_positions_by_sheet(&self) -> [Vec<f64>; 2] {
        match self.test {
            TestKind::Ut => [vec![], vec![]],
            TestKind::Tct => [vec![self.crack_x_mm], vec![self.crack_x_mm]],
            TestKind::Mtct => crate::engine::scenario::crack_layout::of_plan(self),
        }
    }

    /// An upper estimate of the number of particles without building the specimen (the input's
    /// particle limit and the service's admission use it):
    /// - PVB: (1 - porosity) A / (pi r_min^2), A the area the packing fills: L w (UT), L t_i
    ///   (smooth wall), or with the bumpy interface the band between the interface rows' disk
    ///   centres less the glass half-disks in it, L (t_i + (2 - pi / 2) r_g), t_i the packing's
    ///   own thickness (`packing_interlayer_mm` for a paired packing); r_min instead of
    ///   the mean radius makes it an upper bound (coarse: the real PVB count is 0.75 of it);
    /// - glass disks: as the builder lays them out (`laminate::glass_disk_count`, exact);
    /// - smooth-wall anchors: one per first-layer PVB disk on each of the two faces, at most
    ///   L / (2 r_min) per face (disks side by side).
    pub fn estimated_particles(&self) -> f64 {
        use crate::engine::scenario::laminate::{default_face, glass_disk_count, GlassFace};
        let r = self.sizes.pvb_r_min_mm;
        let fill = (1.0 - self.pvb.porosity) / (std::f64::consts::PI * r * r);
        if self.test == TestKind::Ut {
            return fill * self.length_mm * self.width_mm;
        }
        let face = default_face(self);
        let band_mm = match face {
            GlassFace::Smooth => self.interlayer_mm,
            // a paired packing holds the disks of its reference thickness, whatever the map
            // does to their positions (radii x min(s, 1): none are lost or added)
            GlassFace::Bumpy => {
                self.packing_interlayer_mm.unwrap_or(self.interlayer_mm)
                    + (2.0 - std::f64::consts::FRAC_PI_2) * self.sizes.glass_r_mm
            }
        };
        let pvb = fill * self.length_mm * band_mm;
        let glass = glass_disk_count(self, &self.crack_positions_by_sheet(), face) as f64;
        let anchors = match face {
            GlassFace::Smooth => 2.0 * self.length_mm / (2.0 * r),
            GlassFace::Bumpy => 0.0,
        };
        pvb + glass + anchors
    }
}
