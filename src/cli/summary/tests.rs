//! The summaries of hand-made estimates: each method's words, the interval, and every
//! configured frequency accounted for.

use super::*;
use crate::config::Side;
use crate::orientation::{EstimateDetail, FrequencyDetail, PairingStats, StatsDetail};

/// A paper frequency estimate (Delta in degrees, pairs, pairs left out of the cell).
fn frequency(hz: f64, alpha: f64, delta_deg: f64, pairs: u64, excluded: u64) -> FrequencyEstimate {
    let (u, v) = alpha.to_radians().sin_cos();
    FrequencyEstimate {
        frequency_hz: hz,
        orientation_deg: alpha,
        u,
        v,
        lag_updates: 2,
        lag_s: 4.0,
        eta: 0.975,
        delta_deg,
        pairs,
        side: Side::Right,
        ci95_deg: None,
        eta_in_range: true,
        in_combination: true,
        detail: FrequencyDetail::Paper {
            delta: delta_deg.to_radians(),
            pairs,
            excluded,
        },
    }
}

/// A sine frequency estimate: the fit's residual rms in xi, bearings used, downweighted.
fn sine_frequency(
    hz: f64,
    alpha: f64,
    rms: f64,
    used: u64,
    downweighted: u64,
) -> FrequencyEstimate {
    FrequencyEstimate {
        detail: FrequencyDetail::Sine {
            residual_rms_xi: rms,
            bearings_used: used,
            bearings_downweighted: downweighted,
            elevation_model: crate::config::ElevationModel::Constant,
            source_height_m: None,
            sigma_source_height_m: None,
            elevation_evidence: None,
        },
        ..frequency(hz, alpha, rms.asin().to_degrees(), used, 0)
    }
}

fn estimate(method: Method, per_frequency: Vec<FrequencyEstimate>) -> Estimate {
    let alpha: f64 = -35.21;
    let (u, v) = alpha.to_radians().sin_cos();
    Estimate {
        orientation_deg: alpha,
        u,
        v,
        lag_s: 4.0,
        eta: 0.975,
        delta_deg: 0.112,
        pairs: per_frequency.iter().map(|f| f.pairs).sum(),
        combination: "the combination".into(),
        per_frequency,
        method,
        ci95_deg: Some([-35.25, -35.17]),
        detail: match method {
            Method::Paper => EstimateDetail::Paper {
                delta: 0.112f64.to_radians(),
                pairs: 199,
                pairs_formed: 199,
            },
            Method::Sine => EstimateDetail::Sine {
                residual_rms_xi: 0.002,
                bearings_used: 370,
                bearings_downweighted: 4,
                bearings_other_peak: 0,
                refits: 1,
                elevation_model: crate::config::ElevationModel::Constant,
                source_height_m: None,
                elevation_evidence: None,
            },
        },
        progress: match method {
            Method::Paper => None,
            Method::Sine => Some(crate::orientation::Progress::new(0.04, 0.1, 3.5, 0.01)),
        },
    }
}

#[test]
fn the_sine_summary_gives_the_interval_rms_and_each_frequency_verdict() {
    let mut kept = sine_frequency(444.0, -35.20, 0.002, 190, 1);
    kept.ci95_deg = Some([-35.26, -35.14]);
    let mut left_out = sine_frequency(666.0, -37.0, 0.004, 180, 3);
    left_out.ci95_deg = Some([-37.1, -36.9]);
    left_out.in_combination = false;
    left_out.eta_in_range = false;
    let e = estimate(Method::Sine, vec![kept, left_out]);
    let text = estimate_lines(&e, None, &[444.0, 666.0, 702.0]);
    assert!(text.contains("method      sine: the combination"), "{text}");
    // Narrow, but the lag open: the readout says so and what to do.
    assert!(
        text.contains("+-0.040 deg against the target +-0.100 deg (not met)")
            && text.contains("lag +-3.50 s (not yet determined)")
            && text.contains("turn onto another course"),
        "{text}"
    );
    assert!(
        text.contains("orientation -35.21 deg, 95% interval -35.25 to -35.17 deg"),
        "{text}"
    );
    // The combined fit's own rms and counts.
    assert!(text.contains("residual rms 0.00200 in xi"), "{text}");
    assert!(text.contains("370 bearings used, 4 downweighted"), "{text}");
    assert!(text.contains("(95% -35.26 to -35.14)"), "{text}");
    let line = |hz: &str| {
        text.lines()
            .find(|l| l.trim_start().starts_with(hz))
            .unwrap_or_else(|| panic!("no {hz} in {text}"))
    };
    assert!(line("444.0 Hz").ends_with("kept"), "{text}");
    assert!(line("444.0 Hz").contains("rms 0.00200  190 used, 1 downweighted"));
    assert!(
        line("666.0 Hz").contains("left out: beyond chi-square(1)"),
        "{text}"
    );
    assert!(line("666.0 Hz").contains("eta outside"), "{text}");
    assert!(line("702.0 Hz").contains("no fit"), "{text}");
    // None of the paper's words.
    for paper in ["Delta", "k = ", "cells", "pairs"] {
        assert!(!text.contains(paper), "{paper} in {text}");
    }
    let brief = estimate_brief(&e);
    assert!(
        brief.contains("95% interval -35.25 to -35.17 deg") && brief.contains("370 bearings used")
    );
}

#[test]
fn the_paper_summary_gives_k_delta_pairs_and_cells() {
    let f = frequency(444.0, -35.18, 0.115, 199, 0);
    let mut e = estimate(Method::Paper, vec![f]);
    e.ci95_deg = None;
    let mut counts = PairingStats::default();
    let mut stats = crate::orientation::FrequencyPairingStats {
        frequency_hz: 444.0,
        cells_tied: 40,
        cells_without_bearing: 6,
        ..Default::default()
    };
    counts.per_frequency.push(stats);
    stats.frequency_hz = 666.0;
    counts.per_frequency.push(stats);
    let counts = crate::orientation::EstimatorStats::new(StatsDetail::Paper(counts));
    let text = estimate_lines(&e, Some(&counts), &[444.0, 666.0]);
    assert!(
        text.contains("method      paper: the combination"),
        "{text}"
    );
    assert!(
        text.contains("-35.21 deg, no 95% interval (one frequency)"),
        "{text}"
    );
    assert!(text.contains("mean Delta 0.112 deg, 199 pairs"), "{text}");
    assert!(
        text.contains("80 cells tied between two bearings, 12 without a bearing"),
        "{text}"
    );
    assert!(
        text.contains("lag   4.0 s (k = 2)  eta 0.975  Delta 0.115 deg  199 pairs"),
        "{text}"
    );
    assert!(text.contains("666.0 Hz  no estimate"), "{text}");
    // With two or more frequencies the paper has an interval too.
    e.ci95_deg = Some([-35.3, -35.1]);
    let text = estimate_lines(&e, None, &[444.0]);
    assert!(text.contains("95% interval -35.30 to -35.10 deg"), "{text}");
    assert!(!text.contains("cells tied"), "{text}");
}

/// Issue 11 deliverable 4: eta out of range and a wide interval are warning lines, with
/// the wire's bits agreeing; a sound estimate has neither.
#[test]
fn estimates_outside_their_range_are_warning_lines() {
    use crate::orientation::warnings::{bits, bits_of, warnings};
    let sound = estimate(
        Method::Sine,
        vec![sine_frequency(444.0, -35.2, 0.002, 190, 1)],
    );
    assert!(warnings(&sound).is_empty());
    assert_eq!(bits_of(&sound), 0);
    assert!(!estimate_lines(&sound, None, &[444.0]).contains("warning"));

    let mut spiked = sine_frequency(444.0, 75.2, 0.002, 190, 1);
    spiked.eta = 0.425;
    spiked.eta_in_range = false;
    let mut e = estimate(Method::Sine, vec![spiked]);
    e.ci95_deg = Some([-19.2, 1.6]);
    let text = estimate_lines(&e, None, &[444.0]);
    assert!(
        text.contains("warning     eta_out_of_range: eta outside [orientation.eta_min, eta_max] (444 Hz eta 0.425)"),
        "{text}"
    );
    assert!(
        text.contains("warning     wide_interval: the 95% interval is 20.8 deg wide"),
        "{text}"
    );
    assert_eq!(bits_of(&e), 3);
    assert_eq!(bits(&warnings(&e)), 3);
}
