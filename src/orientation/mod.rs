//! The paper's orientation estimator (Henclik, sections 1 and 4): fixes are paired with the
//! bearings stamped t + k U (`pairing`), each pair updates one lag row of the Delta(k, eta)
//! surface of its frequency (`surface`) through the closed-form sums of eqs. (8)-(13)
//! (`closed_form`), and the best cell of each frequency gives its orientation; the
//! frequencies are combined by a circular mean (`estimator`). The default method is the
//! sine-space fit (`sine`), which takes every bearing and fix. Angles and signs follow
//! INTERFACE.md section 1, the lag section 3.

pub mod closed_form;
pub mod estimator;
mod fit;
pub mod pairing;
pub mod sine;
pub mod surface;

#[cfg(test)]
mod origin_tests;
#[cfg(test)]
mod tests;

pub use closed_form::{chord_to_deg, orientation_deg, CellSolution, CellSums};
pub use estimator::{
    circular_mean_deg, Estimate, FrequencyEstimate, NewPair, OrientationEstimator, Pair, PairError,
    PairingStats, COMBINATION,
};
pub use pairing::FrequencyPairingStats;
pub use surface::DeltaSurface;

/// A configuration the estimator cannot run with; names the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OrientationError {
    #[error("orientation estimator: key `{key}`: {message}")]
    Invalid { key: &'static str, message: String },
}
