//! `sonorient demo`: the default calibration run simulated and estimated, live through
//! the daemon over iceoryx2 or offline through files, and the estimate beside the truth.

use std::fmt::Write;
use std::path::PathBuf;

use super::progress::Progress;
use super::summary::estimate_lines;
use super::CliError;
use crate::config::{Config, Method};
use crate::demo::{DemoReplay, DemoReport};
use crate::demo_live::LiveDemoReport;
use crate::orientation::Estimate;
use crate::simulate::{Scenario, Truth};

#[derive(Debug, Clone)]
pub struct DemoOptions {
    /// Keep the simulated run (or the live run's journal) here instead of a temporary
    /// directory.
    pub keep: Option<PathBuf>,
    /// Files and a replay instead of the live pipeline.
    pub offline: bool,
    /// Live pipeline speed, times real time.
    pub speed: f64,
    /// Serve the live page during the live demo (on `web.listen`, or any free port).
    pub web: bool,
    /// After the live demo, keep the page up until Ctrl-C.
    pub hold: bool,
}

pub fn run(config: &Config, scenario: &Scenario, options: &DemoOptions) -> Result<(), CliError> {
    let temp;
    let dir = match &options.keep {
        Some(dir) => dir.clone(),
        None => {
            temp = tempfile::tempdir().map_err(CliError::TempDir)?;
            temp.path().to_path_buf()
        }
    };
    let frequencies_hz = &config.bearing.frequencies_hz;
    if options.offline {
        crate::note!("simulating the calibration run into {}", dir.display());
        let progress = Progress::new("demo");
        let report = crate::demo::run(config, scenario, &dir, &mut |stage, d, t| {
            progress.stage(stage);
            progress.tick(d, t)
        })?;
        progress.finish();
        super::print_stdout(&offline_summary(&report, frequencies_hz))
    } else {
        crate::note!(
            "playing the calibration run live at {}x into the daemon (journal in {})",
            options.speed,
            dir.display()
        );
        let progress = Progress::new("demo");
        let web = options
            .web
            .then(|| config.web.listen.parse().ok())
            .flatten();
        let report = crate::demo_live::run(
            config,
            scenario,
            &dir,
            options.speed,
            web,
            &mut |address| {
                progress.suspend(|| {
                    crate::note!(
                        "live page: http://{address}/ (open it in a browser while the run plays)"
                    )
                })
            },
            &mut |d, t| progress.tick(d, t),
        )?;
        progress.finish();
        super::print_stdout(&live_summary(&report, frequencies_hz))?;
        if let (true, Some(server)) = (options.hold, report.web) {
            crate::note!(
                "the live page stays up on http://{}/ until Ctrl-C",
                server.address
            );
            super::wait_for_interrupt()?;
            server.stop()?;
        }
        Ok(())
    }
}

/// The replayed estimate beside the truth, for a person.
pub fn offline_summary(report: &DemoReport, frequencies_hz: &[f64]) -> String {
    match &report.replay {
        DemoReplay::Tonals(r) => {
            super::replay::wav_summary(r, frequencies_hz)
                + &beside_truth(&r.estimate, &report.truth)
        }
        DemoReplay::Traffic(r) => {
            let mut s = super::traffic::summary(r);
            if let Some(e) = &r.estimate {
                s += &traffic_beside_truth(e, &report.truth);
            }
            s
        }
    }
}

/// The daemon's estimate beside the truth, for a person.
pub fn live_summary(report: &LiveDemoReport, frequencies_hz: &[f64]) -> String {
    let (t, d) = (&report.truth, &report.daemon);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "live       {} frames and {} fixes over iceoryx2{} at {}x real time ({:.0} s of data)",
        report.play.frames,
        report.play.fixes,
        match report.play.ais_messages {
            0 => String::new(),
            n => format!(", {n} AIS messages over UDP"),
        },
        report.speed,
        t.duration_s
    );
    let Some(e) = &report.estimate else {
        // Ships of opportunity: lines found, tied to AIS ships, no tonal configured.
        let _ = writeln!(
            s,
            "daemon     {} line bearings, {} of them fitted to ships, {} sequence gaps",
            d.bearings, d.pairs, d.sequence_gaps
        );
        s += &super::traffic::estimate_lines(report.traffic.as_ref());
        if let Some(e) = &report.traffic {
            s += &traffic_beside_truth(e, t);
        }
        return s;
    };
    let _ = writeln!(
        s,
        "daemon     {} bearings, {}, {} sequence gaps, {} stream restarts",
        d.bearings,
        super::summary::inputs_text(e.method, d.pairs),
        d.sequence_gaps,
        d.stream_restarts
    );
    if d.latency_bearings > 0 {
        let _ = writeln!(
            s,
            "           frame arrival to bearing published: median {:.2} ms, p99 {:.2} ms (last {} bearings)",
            d.latency_median_us / 1e3,
            d.latency_p99_us / 1e3,
            d.latency_bearings
        );
    }
    s + &estimate_lines(e, None, frequencies_hz) + &beside_truth(e, t)
}

/// The traffic estimate beside the truth.
fn traffic_beside_truth(e: &crate::traffic::TrafficEstimate, t: &Truth) -> String {
    let mut s = String::new();
    let err = crate::base::angle::diff_deg(e.orientation_deg, t.orientation_deg);
    let inside = crate::base::angle::interval_holds(e.ci95_deg, t.orientation_deg);
    let _ = writeln!(s);
    let _ = writeln!(s, "                 estimate      truth");
    let _ = writeln!(
        s,
        "orientation   {:+9.2} deg  {:+9.2} deg   (error {:+.3} deg)",
        e.orientation_deg, t.orientation_deg, err
    );
    let _ = writeln!(
        s,
        "95% interval  {:+9.2} to {:+.2} deg    (truth {})",
        e.ci95_deg[0],
        e.ci95_deg[1],
        if inside { "inside" } else { "outside" }
    );
    let _ = writeln!(
        s,
        "lag           {:9.2} s    clock offset {:.2} s",
        e.lag_s, t.clock_offset_s
    );
    s
}

/// The table of estimate and truth that every demo ends with.
pub fn beside_truth(e: &Estimate, t: &Truth) -> String {
    let mut s = String::new();
    let err = crate::base::angle::diff_deg(e.orientation_deg, t.orientation_deg);
    let _ = writeln!(s);
    let _ = writeln!(s, "                 estimate      truth");
    let _ = writeln!(
        s,
        "orientation   {:+9.2} deg  {:+9.2} deg   (error {:+.3} deg)",
        e.orientation_deg, t.orientation_deg, err
    );
    if let Some([lo, hi]) = e.ci95_deg {
        let inside = crate::base::angle::interval_holds([lo, hi], t.orientation_deg);
        let _ = writeln!(
            s,
            "95% interval  {lo:+9.2} to {hi:+.2} deg    (truth {})",
            if inside { "inside" } else { "outside" }
        );
    }
    let _ = writeln!(
        s,
        "eta           {:9.3}      {:9.3}       (elevation {:.1} deg)",
        e.eta, t.eta, t.elevation_deg
    );
    // The sine fit models the travel time and the memory: its lag is the clock offset.
    let truth = match e.method {
        Method::Sine => format!("clock offset {:.2} s", t.clock_offset_s),
        Method::Paper => format!(
            "clock offset {:.2} s + travel {:.2} s + covariance memory",
            t.clock_offset_s, t.travel_time_mean_s
        ),
    };
    let _ = writeln!(s, "lag           {:9.2} s    {truth}", e.lag_s);
    s
}
