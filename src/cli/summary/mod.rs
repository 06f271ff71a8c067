//! The estimate in the words of the method that made it, for every summary (replay of
//! either form, demo, live demo, bench). What each method's estimate means is read in one
//! place per method: `paper.rs` (k, Delta, pairs, cells), `sine.rs` (residual rms,
//! bearings used and downweighted, frequencies kept or left out).

mod paper;
mod sine;

use std::fmt::Write;

use crate::config::Method;
use crate::orientation::{Estimate, EstimatorStats, FrequencyEstimate};

/// The estimate's lines: the method and its combination, alpha with its 95% interval,
/// eta and the lag, the method's own measures, its counts (when the run has them) and one
/// line per configured frequency.
pub fn estimate_lines(
    e: &Estimate,
    counts: Option<&EstimatorStats>,
    frequencies_hz: &[f64],
) -> String {
    let mut s = match e.method {
        Method::Paper => paper::lines(e, counts, frequencies_hz),
        Method::Sine => sine::lines(e, counts, frequencies_hz),
    };
    s.push_str(&progress_lines(e));
    s.push_str(&warning_lines(e));
    s
}

/// "run         ..." lines: the half-width against the target, the lag, what would help
/// most (`orientation::progress`); empty for an estimate without a progress (paper).
pub fn progress_lines(e: &Estimate) -> String {
    let Some(p) = e.progress else {
        return String::new();
    };
    let mut s = String::new();
    let _ = writeln!(
        s,
        "run         +-{:.3} deg against the target +-{:.3} deg ({}); lag +-{:.2} s ({}); \
         the lever arm's share +-{:.3} deg",
        p.half_width_deg,
        p.target_ci_deg,
        if p.target_met { "met" } else { "not met" },
        p.lag_ci95_s,
        if p.lag_determined {
            "determined"
        } else {
            "not yet determined"
        },
        p.arm_ci95_deg
    );
    let _ = writeln!(s, "            {}", p.advice());
    s
}

/// "warning     code: sentence", one line per warning of the estimate; empty when sound.
pub fn warning_lines(e: &Estimate) -> String {
    let mut s = String::new();
    for w in crate::orientation::warnings::warnings(e) {
        let _ = writeln!(s, "warning     {}: {}", w.code, w.message);
    }
    s
}

/// How many inputs an estimate of `method` holds, in that method's words: the paper's
/// pairs, the sine fit's bearings.
pub fn inputs_text(method: Method, inputs: u64) -> String {
    match method {
        Method::Paper => format!("{inputs} pairs over all lags"),
        Method::Sine => format!("{inputs} bearings in the fit"),
    }
}

/// One line of the estimate (`bench` on a recording).
pub fn estimate_brief(e: &Estimate) -> String {
    match e.method {
        Method::Paper => paper::brief(e),
        Method::Sine => sine::brief(e),
    }
}

/// "95% interval -35.23 to -35.19 deg", or None.
fn interval(ci95_deg: Option<[f64; 2]>) -> Option<String> {
    ci95_deg.map(|[lo, hi]| format!("95% interval {lo:+.2} to {hi:+.2} deg"))
}

/// The orientation line both methods share: alpha, its interval (or why there is none),
/// and the unit vector n.
fn orientation_line(s: &mut String, e: &Estimate, no_interval: &str) {
    let ci = interval(e.ci95_deg).unwrap_or_else(|| no_interval.to_string());
    let _ = writeln!(
        s,
        "orientation {:+.2} deg, {ci} (u = {:+.4}, v = {:+.4})",
        e.orientation_deg, e.u, e.v
    );
}

/// Each configured frequency in config order with its estimate, None where the method
/// made none (a frequency not in the configured list is listed at the end).
fn by_frequency<'a>(
    e: &'a Estimate,
    frequencies_hz: &'a [f64],
) -> impl Iterator<Item = (f64, Option<&'a FrequencyEstimate>)> + 'a {
    let find = |hz: f64| e.per_frequency.iter().find(|f| f.frequency_hz == hz);
    let configured = frequencies_hz.iter().map(move |&hz| (hz, find(hz)));
    let others = e
        .per_frequency
        .iter()
        .filter(|f| !frequencies_hz.contains(&f.frequency_hz))
        .map(|f| (f.frequency_hz, Some(f)));
    configured.chain(others)
}

#[cfg(test)]
mod tests;
