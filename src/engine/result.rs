//! The result of one simulation (README, Result JSON). Plain data, serde both ways,
//! so the service can store it and the analysis can read it back.

use serde::{Deserialize, Serialize};

/// Load-displacement curve, one entry per recorded point (force averaged over the interval).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Curve {
    /// Grip displacement, mm.
    pub displacement_mm: Vec<f64>,
    /// Force on the pulled grip (whole specimen width), N.
    pub force_n: Vec<f64>,
    /// Strain: UT true strain ln(L/L0); TCT/MTCT nominal displacement / L0.
    pub strain: Vec<f64>,
    /// Stress: UT true stress F/(w_cur t); TCT/MTCT equivalent stress F/(b t_interlayer), MPa.
    pub stress_mpa: Vec<f64>,
}

/// How the specimen failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum FailureMode {
    /// Glass-PVB bonds broke progressively; the interlayer still bridges.
    Delamination,
    /// The interlayer tore through: the force dropped to near zero (brittle).
    InterlayerTearing,
    /// Neither within the displacement limit.
    None,
}

/// Scalar summary of a curve (definitions in `analysis::metrics` and the README).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Metrics {
    /// Least-squares slope of stress against strain over [0, window], MPa (the window of the
    /// linear-range criterion unless the spec fixes it; see `initial_modulus_criterion`).
    pub initial_modulus_mpa: f64,
    /// Upper end of the strain window used for the initial modulus.
    pub initial_modulus_window_strain: f64,
    pub peak_stress_mpa: f64,
    pub peak_force_n: f64,
    /// Strain at the peak stress.
    pub peak_strain: f64,
    /// Mean stress over a flat stretch of the curve, if there is one, MPa.
    pub plateau_stress_mpa: Option<f64>,
    /// Plateau in force units (the TCT steady-state delamination force), N.
    pub plateau_force_n: Option<f64>,
    pub failure_mode: FailureMode,
    /// Strain at failure (force drop) if the specimen failed.
    pub failure_strain: Option<f64>,
    // ---- initial-modulus definition (issue 14; `engine::metrics` module header) ----
    /// How `initial_modulus_mpa` was found (`engine::metrics::CRITERION_*`): TCT/MTCT
    /// `before_first_broken_bond` (default), `no_broken_bond_whole_curve`,
    /// `early_broken_bond_window_0.01`; UT `ut_window_0.01`; `fixed_window` when the spec gives
    /// `modulus_window_strain`. Empty in results stored before the field existed.
    #[serde(default)]
    pub initial_modulus_criterion: String,
    /// Strain at the first bond broken during loading (TCT/MTCT), if one broke.
    #[serde(default)]
    pub initial_modulus_event_strain: Option<f64>,
    /// E0 for each fitting window of `engine::metrics::MODULUS_WINDOWS_STRAIN` the curve reaches.
    #[serde(default)]
    pub initial_modulus_by_window: Vec<WindowModulus>,
}

/// The initial modulus over one fitting window [0, window_strain].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct WindowModulus {
    /// Upper end of the strain window.
    pub window_strain: f64,
    /// Least-squares slope of stress on strain over the window, MPa.
    pub initial_modulus_mpa: f64,
}

/// Broken bonds by kind and cause, counted at the end of the run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct BrokenBonds {
    pub pvb_pvb_tension: u64,
    pub pvb_pvb_shear: u64,
    pub glass_pvb_tension: u64,
    pub glass_pvb_shear: u64,
    pub glass_glass: u64,
    /// Bonds removed before loading by a set-up effect (e.g. edge_debond).
    pub removed_by_effects: u64,
    /// Bonds of each kind at the start.
    pub pvb_pvb_initial: u64,
    pub glass_pvb_initial: u64,
    pub glass_glass_initial: u64,
}

/// Numerical health of the run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Diagnostics {
    pub steps: u64,
    pub dt_s: f64,
    /// Critical (stable) time step estimated from stiffness and mass, s.
    pub dt_critical_s: f64,
    pub mass_scale: f64,
    pub particles: usize,
    pub rigid_bodies: usize,
    /// Largest kinetic / strain energy ratio before failure. It sits at the first records, where
    /// the strain energy is still near zero (see `kinetic_to_strain_energy_max_strain`): read
    /// `kinetic_to_strain_energy_p95` for the quasi-static check.
    pub kinetic_to_strain_energy_max: f64,
    /// Mean of the same ratio before failure (pulled up by the first records like the maximum).
    pub kinetic_to_strain_energy_mean: f64,
    /// Mean |F_pulled - F_fixed| / max(F) over the run (grip force balance).
    pub grip_force_imbalance: f64,
    /// Wall-clock time of the stepping loop, s.
    pub wall_time_s: f64,
    /// Wall-clock time of building the specimen (packing), s.
    pub setup_time_s: f64,
    /// Mean coordination number of the PVB bond network at the start.
    pub pvb_coordination: f64,
    /// Achieved 2D porosity of the PVB packing.
    pub pvb_porosity: f64,
    /// Why the run stopped: `displacement_limit`, `failure`.
    pub stop_reason: String,
    // --- quasi-static statistics (issue 15); absent from results stored before them ---
    /// 95th percentile of the kinetic / strain energy ratio over the records before failure
    /// (quasi-static if well below 1).
    #[serde(default)]
    pub kinetic_to_strain_energy_p95: f64,
    /// Median of the same ratio.
    #[serde(default)]
    pub kinetic_to_strain_energy_median: f64,
    /// Strain at `kinetic_to_strain_energy_max` (null in results stored before this field).
    #[serde(default)]
    pub kinetic_to_strain_energy_max_strain: Option<f64>,
}

/// Positions and bond states at one displacement, downsampled for drawing (paper Fig. 5).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Snapshot {
    pub displacement_mm: f64,
    /// Particle centres, mm (f32 to keep the JSON small).
    pub x_mm: Vec<f32>,
    pub y_mm: Vec<f32>,
    pub r_mm: Vec<f32>,
    /// 0 = glass, 1 = PVB.
    pub material: Vec<u8>,
    /// Broken bonds as segments [x1, y1, x2, y2] (mm) with kind 0 = PVB-PVB, 1 = glass-PVB.
    pub broken: Vec<[f32; 4]>,
    pub broken_kind: Vec<u8>,
    /// Rigid glass fragments as rectangles [x_min, y_min, x_max, y_max] (mm), if any.
    pub fragments: Vec<[f32; 4]>,
}

/// Everything one simulation returns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct RunResult {
    pub engine_version: String,
    pub test: String,
    pub curve: Curve,
    pub metrics: Metrics,
    pub broken_bonds: BrokenBonds,
    /// Length of glass-PVB interface (both interfaces summed) whose bonds are all broken, mm.
    pub debonded_length_mm: f64,
    pub diagnostics: Diagnostics,
    pub snapshots: Vec<Snapshot>,
    /// Where `curve` ends (null in results stored before this field: their curve runs on past
    /// failure).
    #[serde(default)]
    pub curve_end: Option<CurveEnd>,
}

/// Where the reported curve ends (docs/physics.md, After failure). After an interlayer tear the
/// run goes on for 2 % of the travel to confirm the collapse; those records are the dynamic
/// recoil of the torn halves against the moving grip (the force rings through negative
/// values), not a load the specimen carries, so the curve stops at the failure record.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct CurveEnd {
    /// `failure` (the curve's last point is the first point of the final collapse, at
    /// `metrics.failure_strain`) or `displacement_limit` (the whole record).
    pub reason: String,
    /// Grip displacement of the last point, mm.
    pub displacement_mm: f64,
    /// Strain of the last point.
    pub strain: f64,
    /// Recorded points left out after failure (before the curve's block averaging).
    pub dropped_points: usize,
    /// Smallest force among the left-out points, N (negative: the recoil overshoot); null if none.
    pub dropped_min_force_n: Option<f64>,
}
