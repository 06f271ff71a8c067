//! The sine method's estimate: per frequency a weighted least-squares fit of xi = m . q
//! along the track (alpha, eta, a continuous lag, the interval from the fit's covariance),
//! combined by inverse variance with frequencies that disagree left out.
//!
//! Until the estimate carries the sine fit's own detail, the paper-shaped fields hold it
//! (issue 10): a frequency's `delta_deg` is asin(rms of the xi residuals), `pairs` the
//! bearings used and `excluded` those the robust loss downweighted.

use std::fmt::Write;

use super::{by_frequency, interval, orientation_line};
use crate::orientation::{Estimate, FrequencyEstimate, PairingStats};

/// The weighted rms of the xi residuals of one frequency's fit.
fn residual_rms(f: &FrequencyEstimate) -> f64 {
    f.delta_deg.to_radians().sin()
}

pub(super) fn lines(e: &Estimate, counts: Option<&PairingStats>, frequencies_hz: &[f64]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "method      sine: {}", e.combination);
    orientation_line(&mut s, e, "no 95% interval");
    // The fit models the travel time and the covariance memory: its lag is the clock's.
    let _ = writeln!(
        s,
        "            eta {:.3}, lag {:.2} s (the clock offset: travel time and covariance memory are modelled)",
        e.eta, e.lag_s
    );
    let kept: Vec<&FrequencyEstimate> = e
        .per_frequency
        .iter()
        .filter(|f| f.in_combination)
        .collect();
    let rms = kept.iter().map(|f| residual_rms(f)).sum::<f64>() / kept.len().max(1) as f64;
    let used: u64 = e.per_frequency.iter().map(|f| f.pairs).sum();
    let downweighted: u64 = e.per_frequency.iter().map(|f| f.excluded).sum();
    let _ = writeln!(
        s,
        "            residual rms {rms:.5} in xi (mean of the kept frequencies), {used} \
         bearings used, {downweighted} downweighted by the robust loss"
    );
    if let Some(p) = counts {
        let (t, b) = (&p.sine.track, &p.sine);
        let _ = writeln!(
            s,
            "fit         {} fixes in the track ({} jumps and {} out of order left out), {} \
             bearings on a weaker MUSIC peak, {} dropped as the oldest",
            t.accepted,
            t.rejected_jump,
            t.rejected_order,
            b.bearings_other_peak,
            b.bearings_dropped_oldest
        );
    }
    let _ = writeln!(s, "per frequency:");
    for (hz, f) in by_frequency(e, frequencies_hz) {
        let Some(f) = f else {
            let _ = writeln!(
                s,
                "  {hz:>7.1} Hz  no fit (too few bearings along the track)"
            );
            continue;
        };
        let ci = match f.ci95_deg {
            Some([lo, hi]) => format!("95% {lo:+.2} to {hi:+.2}"),
            None => "no interval".to_string(),
        };
        let mut verdict = if f.in_combination {
            "kept".to_string()
        } else {
            "left out: beyond chi-square(1) 99.9% of the others".to_string()
        };
        if !f.eta_in_range {
            verdict.push_str("; eta outside orientation.eta_min .. eta_max");
        }
        let _ = writeln!(
            s,
            "  {:>7.1} Hz  alpha {:+8.2} deg ({ci})  eta {:.3}  lag {:>5.2} s  rms {:.5}  {} used, {} downweighted  {verdict}",
            f.frequency_hz,
            f.orientation_deg,
            f.eta,
            f.lag_s,
            residual_rms(f),
            f.pairs,
            f.excluded
        );
    }
    s
}

pub(super) fn brief(e: &Estimate) -> String {
    let ci = interval(e.ci95_deg)
        .map(|c| format!(" ({c})"))
        .unwrap_or_default();
    let used: u64 = e.per_frequency.iter().map(|f| f.pairs).sum();
    format!(
        "{:+.3} deg{ci}, lag {:.2} s, eta {:.3}, {used} bearings used",
        e.orientation_deg, e.lag_s, e.eta
    )
}
