//! `sonorient evaluate`: the accuracy benchmark on randomised time-domain scenes; a table
//! per route family (and one of coverage and rms at each checkpoint), or `--json` (the
//! per-run records and the summaries).

use std::fmt::Write;

use super::progress::Progress;
use super::{print_json, print_stdout, CliError};
use crate::evaluate::{evaluate, EvaluateOptions, EvaluateReport, FamilySummary};
use crate::simulate::families::RouteFamily;

/// The families named by `--family` (all without), refusing an unknown name.
pub fn families(names: &[String]) -> Result<Vec<RouteFamily>, CliError> {
    if names.is_empty() {
        return Ok(RouteFamily::ALL.to_vec());
    }
    let mut out = Vec::new();
    for name in names.iter().flat_map(|n| n.split(',')) {
        let f = RouteFamily::from_name(name.trim()).ok_or_else(|| {
            let known: Vec<&str> = RouteFamily::ALL.iter().map(|f| f.name()).collect();
            CliError::Flags(format!(
                "--family {name}: not a route family (one of {})",
                known.join(", ")
            ))
        })?;
        if !out.contains(&f) {
            out.push(f);
        }
    }
    Ok(out)
}

pub fn run(options: &EvaluateOptions, json: bool) -> Result<(), CliError> {
    let progress = Progress::new("evaluate");
    let report = evaluate(options, &|done, total| progress.tick(done, total))
        .map_err(|e| CliError::Flags(e.to_string()))?;
    progress.finish();
    if json {
        return print_json(&report);
    }
    print_stdout(&table(&report))
}

fn opt(x: Option<f64>, scale: f64, digits: usize) -> String {
    x.map_or("-".into(), |v| format!("{:.*}", digits, v * scale))
}

/// The summary table and the checkpoint table.
pub fn table(report: &EvaluateReport) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "sonorient evaluate: {} runs per family, seed {}, {} threads, {:.0} s",
        report.runs_per_family, report.seed, report.threads, report.seconds
    );
    let _ = writeln!(
        out,
        "\n{:<9} {:>5} {:>5} {:>10} {:>9} {:>9} {:>9} {:>10} {:>7}",
        "family",
        "runs",
        "no-est",
        "mean deg",
        "rms deg",
        "max deg",
        "coverage",
        "half-width",
        "s/run"
    );
    for s in &report.summaries {
        let _ = writeln!(out, "{}", summary_row(s));
    }
    let _ = writeln!(
        out,
        "\ncoverage of the 95% interval / rms error (deg) at each checkpoint:"
    );
    let _ = write!(out, "{:<9}", "family");
    if let Some(first) = report.summaries.first() {
        for c in &first.checkpoints {
            let _ = write!(out, " {:>13}", format!("{:.0}%", 100.0 * c.fraction));
        }
    }
    let _ = writeln!(out);
    for s in &report.summaries {
        let _ = write!(out, "{:<9}", s.family.name());
        for c in &s.checkpoints {
            let cell = format!("{}/{}", opt(c.coverage, 100.0, 0), opt(c.rms_deg, 1.0, 3));
            let _ = write!(out, " {cell:>13}");
        }
        let _ = writeln!(out);
    }
    let _ = writeln!(
        out,
        "\nthe readout: share saying the lag is determined / coverage of those, at each \
         checkpoint; runs ending with the target met (within the target):"
    );
    for s in &report.summaries {
        let _ = write!(out, "{:<9}", s.family.name());
        for c in &s.checkpoints {
            let cell = format!(
                "{}/{}",
                opt(c.lag_determined, 100.0, 0),
                opt(c.coverage_lag_determined, 100.0, 0)
            );
            let _ = write!(out, " {cell:>13}");
        }
        let _ = writeln!(out, "   met {} ({})", s.target_met, s.target_met_within);
    }
    out
}

fn summary_row(s: &FamilySummary) -> String {
    format!(
        "{:<9} {:>5} {:>5} {:>10} {:>9} {:>9} {:>8}% {:>10} {:>7.2}",
        s.family.name(),
        s.runs,
        s.no_estimate,
        opt(s.error_mean_deg, 1.0, 3),
        opt(s.error_rms_deg, 1.0, 3),
        opt(s.error_max_abs_deg, 1.0, 3),
        opt(s.coverage, 100.0, 0),
        opt(s.median_half_width_deg, 1.0, 3),
        s.seconds_per_run
    )
}
