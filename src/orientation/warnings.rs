//! Estimates outside their physical range, said in words (issue 11 deliverable 4): the
//! summaries, the JSON (`warnings: [{code, message}]`), `watch` and the wire's
//! `warnings` bits read them here. A flag in a per-frequency field is not enough: a
//! reader of the summary must see that the number is not to be trusted.

use serde::Serialize;

use super::Estimate;

/// A 95% interval wider than this (degrees) says the fit had too little geometry to
/// decide the orientation: the default scenario's is 0.04 deg wide, a ship that holds
/// station gives 20.8 deg (issue 11 item 10).
pub const WIDE_INTERVAL_DEG: f64 = 10.0;

/// One warning: a stable code (for scripts and the wire's bit) and a sentence.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Warning {
    pub code: &'static str,
    pub message: String,
}

/// The warnings' codes, each with its bit in the wire's `SonorientOrientation.warnings`.
pub const CODES: [(&str, u32); 2] = [(ETA_OUT_OF_RANGE, 1), (WIDE_INTERVAL, 2)];
/// A frequency in the estimate has eta outside [orientation.eta_min, eta_max].
pub const ETA_OUT_OF_RANGE: &str = "eta_out_of_range";
/// The 95% interval is wider than [`WIDE_INTERVAL_DEG`]: no geometry to fit.
pub const WIDE_INTERVAL: &str = "wide_interval";

fn eta_bad(f: &super::FrequencyEstimate) -> bool {
    !f.eta_in_range || !f.eta.is_finite()
}

fn interval_wide(e: &Estimate) -> Option<f64> {
    let [lo, hi] = e.ci95_deg?;
    let width = hi - lo;
    (!(width <= WIDE_INTERVAL_DEG)).then_some(width)
}

/// The wire's `warnings` bits of `e` (as `bits(&warnings(e))`, without allocating: the
/// daemon publishes every estimate).
pub fn bits_of(e: &Estimate) -> u32 {
    let mut bits = 0;
    if e.per_frequency.iter().any(eta_bad) {
        bits |= 1;
    }
    if interval_wide(e).is_some() {
        bits |= 2;
    }
    bits
}

/// What is wrong with `e`, in the order of `CODES`; empty for a sound estimate.
pub fn warnings(e: &Estimate) -> Vec<Warning> {
    let mut out = Vec::new();
    let bad_eta: Vec<String> = e
        .per_frequency
        .iter()
        .filter(|f| eta_bad(f))
        .map(|f| format!("{} Hz eta {:.3}", f.frequency_hz, f.eta))
        .collect();
    if !bad_eta.is_empty() {
        out.push(Warning {
            code: ETA_OUT_OF_RANGE,
            message: format!(
                "eta outside [orientation.eta_min, eta_max] ({}): the bearings do not fit \
                 the array's geometry (a spike, a wrong sample format or spacing); the \
                 orientation is not to be trusted",
                bad_eta.join(", ")
            ),
        });
    }
    if let Some(width) = interval_wide(e) {
        out.push(Warning {
            code: WIDE_INTERVAL,
            message: format!(
                "the 95% interval is {width:.1} deg wide (more than {WIDE_INTERVAL_DEG}): \
                 the track gives the fit too little geometry (a ship that holds station \
                 or bearings from a narrow span of directions)"
            ),
        });
    }
    out
}

/// The wire's bit field of `warnings`: bit per code as in [`CODES`].
pub fn bits(warnings: &[Warning]) -> u32 {
    warnings
        .iter()
        .filter_map(|w| CODES.iter().find(|(c, _)| *c == w.code).map(|(_, b)| *b))
        .fold(0, |a, b| a | b)
}

/// The codes of the bits set in `bits` (a reader of the wire: `watch`).
pub fn codes(bits: u32) -> impl Iterator<Item = &'static str> {
    CODES
        .iter()
        .filter(move |(_, b)| bits & b != 0)
        .map(|(c, _)| *c)
}
