//! The paper's estimate (Henclik, sections 4 and 5): the best cell (k, eta) of each
//! frequency's Delta surface, its pairs, and the circular mean over frequencies.

use std::fmt::Write;

use super::{by_frequency, interval, orientation_line};
use crate::orientation::{Estimate, EstimatorStats};

pub(super) fn lines(
    e: &Estimate,
    counts: Option<&EstimatorStats>,
    frequencies_hz: &[f64],
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "method      paper: {}", e.combination);
    orientation_line(&mut s, e, "no 95% interval (one frequency)");
    let _ = writeln!(
        s,
        "            mean lag {:.2} s, mean eta {:.3}, mean Delta {:.3} deg, {} pairs in the best cells",
        e.lag_s, e.eta, e.delta_deg, e.pairs
    );
    if let Some(p) = counts.and_then(EstimatorStats::pairing) {
        let tied: u64 = p.per_frequency.iter().map(|f| f.cells_tied).sum();
        let without: u64 = p
            .per_frequency
            .iter()
            .map(|f| f.cells_without_bearing)
            .sum();
        let _ = writeln!(
            s,
            "pairing     {tied} cells tied between two bearings, {without} without a bearing"
        );
    }
    let _ = writeln!(s, "per frequency:");
    for (hz, f) in by_frequency(e, frequencies_hz) {
        let Some(f) = f else {
            let _ = writeln!(
                s,
                "  {hz:>7.1} Hz  no estimate (fewer than two pairs in any cell)"
            );
            continue;
        };
        let excluded = if f.excluded() > 0 {
            format!(" ({} left out of the cell: |xi / eta| > 1)", f.excluded())
        } else {
            String::new()
        };
        let _ = writeln!(
            s,
            "  {:>7.1} Hz  alpha {:+8.2} deg  lag {:>5.1} s (k = {})  eta {:.3}  Delta {:.3} deg  {} pairs{excluded}",
            f.frequency_hz, f.orientation_deg, f.lag_s, f.lag_updates, f.eta, f.delta_deg, f.pairs
        );
    }
    s
}

pub(super) fn brief(e: &Estimate) -> String {
    let ci = interval(e.ci95_deg)
        .map(|c| format!(" ({c})"))
        .unwrap_or_default();
    format!(
        "{:+.3} deg{ci}, lag {:.1} s, eta {:.3}, Delta {:.3} deg, {} pairs",
        e.orientation_deg, e.lag_s, e.eta, e.delta_deg, e.pairs
    )
}
