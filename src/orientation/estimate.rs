//! What every method reports: the neutral estimate (orientation, u, v, eta, lag, the 95%
//! interval, per frequency), each method's own detail under its own key, and the counts.
//! Below both methods: they import it, it imports neither.

use serde::{Deserialize, Serialize};

use crate::base::angle::wrap_deg;
use crate::config::{ElevationModel, Method, Side};

/// The estimate of one frequency.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrequencyEstimate {
    pub frequency_hz: f64,
    /// alpha, degrees clockwise from North in (-180, 180].
    pub orientation_deg: f64,
    pub u: f64,
    pub v: f64,
    /// The lag in updates (the paper's k; the sine fit's lag rounded to an update).
    pub lag_updates: i64,
    pub lag_s: f64,
    pub eta: f64,
    /// The fit's residual as an angle, degrees (the wire's `delta_deg`): paper
    /// 2 asin(Delta / 2) of the best cell; sine asin of the weighted RMS xi residual.
    pub delta_deg: f64,
    /// Inputs in this frequency's estimate (the wire's `pairs`): paper the pairs of the
    /// best cell; sine the bearings used.
    pub pairs: u64,
    /// Right or Left as configured; for auto, Right or Left when every pair of the best
    /// lag was labelled so, Auto when they are mixed. Sine: Right or Left when every
    /// bearing used lies on that side of the fitted n, Auto when they are mixed.
    pub side: Side,
    /// 95% interval of orientation_deg, degrees (lo may be below -180 or hi above 180
    /// near the wrap). Sine method only: the paper's cell has no interval.
    pub ci95_deg: Option<[f64; 2]>,
    /// eta within [orientation.eta_min, eta_max] (always so for the paper's grid).
    pub eta_in_range: bool,
    /// In the combined estimate (sine: false when this frequency disagreed with the
    /// others beyond their uncertainties; the paper keeps every frequency).
    pub in_combination: bool,
    /// The method's own numbers.
    pub detail: FrequencyDetail,
}

impl FrequencyEstimate {
    /// Inputs of this frequency left out of its estimate (paper: pairs of the best lag
    /// with |xi / eta| > 1) or given less than half their weight (sine: the robust loss).
    pub fn excluded(&self) -> u64 {
        match self.detail {
            FrequencyDetail::Paper { excluded, .. } => excluded,
            FrequencyDetail::Sine {
                bearings_downweighted,
                ..
            } => bearings_downweighted,
        }
    }
}

/// One frequency's numbers that only one method has.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrequencyDetail {
    Paper {
        /// Delta of the best cell (eq. 7, a chord of the unit circle).
        delta: f64,
        /// Pairs in the best cell.
        pairs: u64,
        /// Pairs of that lag excluded from the best cell (|xi / eta| > 1).
        excluded: u64,
    },
    Sine {
        /// Weighted RMS of the xi residuals.
        residual_rms_xi: f64,
        bearings_used: u64,
        /// Bearings the robust loss gave less than half their weight.
        bearings_downweighted: u64,
        /// The elevation model of the fit: "constant" (eta, psi = acos eta, at sensor 0)
        /// or "height" (`orientation.elevation`).
        #[serde(default = "constant_model")]
        elevation_model: ElevationModel,
        /// The height model's source height above the array's plane, metres.
        #[serde(default)]
        source_height_m: Option<f64>,
        /// Its 1 sigma, metres (0 when given).
        #[serde(default)]
        sigma_source_height_m: Option<f64>,
        /// `orientation.elevation = "auto"`: this frequency's likelihood-ratio statistic of
        /// the height model over the constant one (the choice is on their mean, see the
        /// estimate's).
        #[serde(default)]
        elevation_evidence: Option<f64>,
    },
}

fn constant_model() -> ElevationModel {
    ElevationModel::Constant
}

/// The combined estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// Degrees clockwise from North in (-180, 180].
    pub orientation_deg: f64,
    pub u: f64,
    pub v: f64,
    /// Paper: plain means over the frequencies; sine: over those in the combination, the
    /// lag weighted by 1 / h^2 (h its 95% half-width, `sine::estimate_out::combined_lag`),
    /// the others plain means.
    pub lag_s: f64,
    pub eta: f64,
    /// Mean of the per-frequency `delta_deg` (same frequencies as `lag_s`).
    pub delta_deg: f64,
    /// Sum of the per-frequency `pairs` (paper pairs, sine bearings).
    pub pairs: u64,
    /// How the frequencies were combined (a constant: borrowed, never allocated).
    pub combination: std::borrow::Cow<'static, str>,
    pub per_frequency: Vec<FrequencyEstimate>,
    /// The estimator that made it.
    pub method: Method,
    /// 95% interval of orientation_deg, degrees. Sine: from the fit's covariance (see
    /// `sine::uncertainty`); paper: Student's t on the spread of the per-frequency
    /// orientations (None with one frequency).
    pub ci95_deg: Option<[f64; 2]>,
    /// The method's own numbers.
    pub detail: EstimateDetail,
    /// Where the run stands against `orientation.target_ci_deg` (sine method; None for
    /// the paper's, which has no lag interval).
    #[serde(default)]
    pub progress: Option<super::Progress>,
}

/// The combined estimate's numbers that only one method has.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EstimateDetail {
    Paper {
        /// Mean best-cell Delta over the frequencies.
        delta: f64,
        /// Pairs in the best cells.
        pairs: u64,
        /// Pairs formed in all (kept in the record or not).
        pairs_formed: u64,
    },
    Sine {
        /// Mean weighted RMS xi residual over the frequencies combined.
        residual_rms_xi: f64,
        bearings_used: u64,
        bearings_downweighted: u64,
        /// Bearings where a weaker MUSIC peak was taken (another ship louder).
        bearings_other_peak: u64,
        refits: u64,
        /// The elevation model of the frequencies combined; "auto" when they chose
        /// differently.
        #[serde(default = "constant_model")]
        elevation_model: ElevationModel,
        /// The mean source height of the frequencies combined on the height model, metres.
        #[serde(default)]
        source_height_m: Option<f64>,
        /// `orientation.elevation = "auto"`: the mean over the frequencies of the height
        /// model's likelihood-ratio statistic, on which the model was chosen (the height
        /// model above chi-square(1) 99.9% = 10.83 with h fitted, above 0 with h given).
        #[serde(default)]
        elevation_evidence: Option<f64>,
    },
}

impl Estimate {
    /// A blank estimate with room for `frequencies`, for the `*_into` refreshers to fill.
    pub fn empty(
        method: Method,
        combination: &'static str,
        frequencies: usize,
        detail: EstimateDetail,
    ) -> Estimate {
        Estimate {
            orientation_deg: 0.0,
            u: 0.0,
            v: 1.0,
            lag_s: 0.0,
            eta: 0.0,
            delta_deg: 0.0,
            pairs: 0,
            combination: std::borrow::Cow::Borrowed(combination),
            per_frequency: Vec::with_capacity(frequencies),
            method,
            ci95_deg: None,
            detail,
            progress: None,
        }
    }
}

/// The index of `frequency_hz` among the configured frequencies (relative 1e-9).
pub fn frequency_index(frequencies_hz: &[f64], frequency_hz: f64) -> Option<usize> {
    frequencies_hz
        .iter()
        .position(|&c| (c - frequency_hz).abs() <= 1e-9 * c)
}

/// alpha = atan2(u, v) in degrees, clockwise from North, reported in (-180, 180].
pub fn orientation_deg(u: f64, v: f64) -> f64 {
    wrap_deg(u.atan2(v).to_degrees())
}

/// atan2(sum sin, sum cos) of angles in degrees, in (-180, 180]; 0 for no angles.
pub fn circular_mean_deg(angles_deg: impl IntoIterator<Item = f64>) -> f64 {
    let (s, c) = angles_deg.into_iter().fold((0.0, 0.0), |(s, c), a: f64| {
        let (sa, ca) = a.to_radians().sin_cos();
        (s + sa, c + ca)
    });
    orientation_deg(s, c)
}
