//! The sine method's estimate: per frequency a weighted least-squares fit of xi = m . q
//! along the track (alpha, eta, a continuous lag, the interval from the fit's covariance),
//! combined by inverse variance with frequencies that disagree left out.
//! Read from the estimate's sine detail (`EstimateDetail::Sine`, `FrequencyDetail::Sine`).

use std::fmt::Write;

use super::{by_frequency, interval, orientation_line};
use crate::config::ElevationModel;
use crate::orientation::{
    Estimate, EstimateDetail, EstimatorStats, FrequencyDetail, FrequencyEstimate,
};

/// One frequency's fit: (weighted rms of the xi residuals, bearings used, downweighted).
fn fit_of(f: &FrequencyEstimate) -> (f64, u64, u64) {
    match f.detail {
        FrequencyDetail::Sine {
            residual_rms_xi,
            bearings_used,
            bearings_downweighted,
            ..
        } => (residual_rms_xi, bearings_used, bearings_downweighted),
        // Not a sine estimate: nothing of the fit to show.
        FrequencyDetail::Paper { .. } => (f64::NAN, 0, 0),
    }
}

pub(super) fn lines(
    e: &Estimate,
    counts: Option<&EstimatorStats>,
    frequencies_hz: &[f64],
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "method      sine: {}", e.combination);
    orientation_line(&mut s, e, "no 95% interval");
    // The fit models the travel time and the covariance memory: its lag is the clock's.
    let _ = writeln!(
        s,
        "            eta {:.3}, lag {:.2} s (the clock offset: travel time and covariance memory are modelled)",
        e.eta, e.lag_s
    );
    if let EstimateDetail::Sine {
        elevation_model,
        source_height_m,
        elevation_evidence,
        ..
    } = e.detail
    {
        let _ = writeln!(
            s,
            "            elevation {}",
            elevation_line(e.eta, elevation_model, source_height_m, elevation_evidence)
        );
    }
    if let EstimateDetail::Sine {
        residual_rms_xi,
        bearings_used,
        bearings_downweighted,
        ..
    } = e.detail
    {
        let _ = writeln!(
            s,
            "            residual rms {residual_rms_xi:.5} in xi, {bearings_used} bearings \
             used, {bearings_downweighted} downweighted by the robust loss"
        );
    }
    if let Some(b) = counts.and_then(EstimatorStats::sine) {
        let t = &b.track;
        let _ = writeln!(
            s,
            "fit         {} fixes in the track ({} jumps and {} out of order left out), {} \
             bearings on a weaker MUSIC peak, {} left out (no peak of the calibration ship: \
             {} chosen by the combined estimate, the rest by the frequencies' agreement), {} \
             dropped as the oldest",
            t.accepted,
            t.rejected_jump,
            t.rejected_order,
            b.bearings_other_peak,
            b.bearings_no_peak,
            b.peaks_by_prediction,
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
        let (rms, used, downweighted) = fit_of(f);
        let height = match f.detail {
            FrequencyDetail::Sine {
                source_height_m: Some(h),
                sigma_source_height_m,
                ..
            } => format!(
                "  h {h:.1} m (+-{:.1})",
                sigma_source_height_m.unwrap_or(0.0)
            ),
            _ => String::new(),
        };
        let _ = writeln!(
            s,
            "  {:>7.1} Hz  alpha {:+8.2} deg ({ci})  eta {:.3}{height}  lag {:>5.2} s  rms {rms:.5}  {used} used, {downweighted} downweighted  {verdict}",
            f.frequency_hz, f.orientation_deg, f.eta, f.lag_s,
        );
    }
    s
}

/// The elevation model of the estimate, its parameter and (auto) the evidence.
fn elevation_line(
    eta: f64,
    model: ElevationModel,
    height_m: Option<f64>,
    evidence: Option<f64>,
) -> String {
    let mut s = match (model, height_m) {
        (ElevationModel::Height, Some(h)) => {
            format!("height: the source {h:.1} m above the array's plane")
        }
        (ElevationModel::Auto, _) => "mixed: the frequencies took different models".into(),
        _ => format!(
            "constant: psi {:.1} deg at sensor 0 (eta {eta:.3})",
            eta.min(1.0).acos().to_degrees()
        ),
    };
    if let Some(v) = evidence {
        let _ = write!(
            s,
            "; auto: evidence {v:.1} (the height model above chi-square(1) 99.9% = 10.83)"
        );
    }
    s
}

pub(super) fn brief(e: &Estimate) -> String {
    let ci = interval(e.ci95_deg)
        .map(|c| format!(" ({c})"))
        .unwrap_or_default();
    let used: u64 = e.per_frequency.iter().map(|f| fit_of(f).1).sum();
    format!(
        "{:+.3} deg{ci}, lag {:.2} s, eta {:.3}, {used} bearings used",
        e.orientation_deg, e.lag_s, e.eta
    )
}
