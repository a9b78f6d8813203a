//! Default search windows of the diagnosis, one per fitted effect parameter, each with its source.
//!
//! The registry's `min`/`max` say what a spec may ask for (validation); the diagnosis searches a
//! narrower, physically plausible window by default, because the registry's extremes are both
//! implausible for a laboratory test and expensive: a temperature shift to -40 degC makes the PVB
//! orders of magnitude stiffer and the stable time step (sqrt(m / k)) tiny, so one candidate run
//! took 0.5-1.2 million steps. A user may widen a window up to the registry bounds
//! (`bounds` in the request); every candidate run also has a step budget (see `diagnose.rs`).
//!
//! Each window also names its parameter's *neutral* value, where the effect is off (no debond,
//! full adhesion, no Maxwell branch, the calibration at the test's own temperature, no
//! softening): the diagnosis's screening grid crowds its points towards it (a small true effect
//! is a small step from the neutral value), and a trial at the neutral value is the baseline
//! itself. `glass_contact` has none inside its window (off is a zero stiffness, below the log
//! window).

/// A default window for one effect parameter.
#[derive(Debug, Clone, Copy)]
pub struct Window {
    pub effect: &'static str,
    pub param: &'static str,
    pub min: f64,
    pub max: f64,
    pub source: &'static str,
    /// Where the effect is off.
    pub neutral: Neutral,
}

/// The value of a parameter at which its effect is off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Neutral {
    /// This value.
    Value(f64),
    /// The test temperature of the measurement (`temperature_c`): a calibration at the test's own
    /// temperature shifts nothing.
    TestTemperature,
    /// No value in the window turns the effect off.
    Outside,
}

impl Window {
    /// The neutral value for a plan's test conditions (the caller checks it lies in the window
    /// it searches).
    pub fn neutral_value(&self, plan: &crate::input::Plan) -> Option<f64> {
        match self.neutral {
            Neutral::Value(v) => Some(v),
            Neutral::TestTemperature => Some(plan.temperature_c),
            Neutral::Outside => None,
        }
    }
}

/// The default windows (parameters not listed use their registry bounds).
pub const WINDOWS: &[Window] = &[
    Window {
        effect: "edge_debond",
        param: "length_mm",
        min: 0.0,
        max: 8.0,
        source: "half the longest fragment of the paper's MTCT series (N50 = 10: 50 / sqrt(10) = 15.8 mm); a longer debond frees whole fragments",
        neutral: Neutral::Value(0.0),
    },
    Window {
        effect: "adhesion_loss",
        param: "factor",
        min: 0.1,
        max: 1.0,
        source: "adhesion of weathered PVB laminates falls to a fraction of the new value, not to nothing (Ensslen 2007); below 0.1 the interface carries nothing measurable",
        neutral: Neutral::Value(1.0),
    },
    Window {
        effect: "pvb_rate",
        param: "branch_ratio",
        min: 0.0,
        max: 10.0,
        source: "PVB modulus rises about a decade from the calibration rate (0.01 1/s) to the grip rate of the tests (~1.6 1/s) (Hooper, Blackman & Dear 2012)",
        neutral: Neutral::Value(0.0),
    },
    Window {
        effect: "temperature",
        param: "reference_c",
        min: 0.0,
        max: 40.0,
        source: "a calibration done in a laboratory: 0-40 degC around the standard 23 degC atmosphere (ISO 291); -40 degC makes a run ~1e6 steps",
        neutral: Neutral::TestTemperature,
    },
    Window {
        effect: "glass_contact",
        param: "stiffness_factor",
        min: 1e-4,
        max: 0.01,
        source: "rough crack faces touch over a small part of their area (our estimate); above 1 % of the lattice stiffness one run costs 10-30x the baseline",
        neutral: Neutral::Outside,
    },
    Window {
        effect: "crack_band_softening",
        param: "factor",
        min: 0.1,
        max: 1.0,
        source: "stress-whitened PVB over a crack keeps part of its stiffness (Del Linz et al. 2017); registry lower bound 0.05 left to the user",
        neutral: Neutral::Value(1.0),
    },
];

/// The default window of an effect parameter, if one is set.
pub fn window(effect: &str, param: &str) -> Option<&'static Window> {
    WINDOWS
        .iter()
        .find(|w| w.effect == effect && w.param == param)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::effects::registry;

    #[test]
    fn every_window_lies_inside_its_registry_bounds() {
        for w in WINDOWS {
            let q = registry()
                .iter()
                .find(|r| r.name == w.effect)
                .and_then(|r| r.params.iter().find(|q| q.name == w.param))
                .unwrap_or_else(|| panic!("{}.{} not in the registry", w.effect, w.param));
            assert!(q.fit && w.min >= q.min && w.max <= q.max && w.min < w.max);
        }
    }
}
