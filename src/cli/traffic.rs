//! `sonorient replay --ais`: the orientation from ships of opportunity, and its printing.

use std::fmt::Write as _;

use super::progress::Progress;
use super::CliError;
use crate::config::Config;
use crate::replay::traffic::{replay_traffic, TrafficInput, TrafficReport};
use crate::traffic::{Association, TrafficEstimate};

/// Replays `input` and prints the summary, or with `json` the whole report.
pub fn run(config: &Config, input: &TrafficInput, json: bool) -> Result<(), CliError> {
    let progress = Progress::new("replay");
    let report = replay_traffic(config, input, &mut |d, t| progress.tick(d, t))?;
    progress.finish();
    if json {
        super::print_json(&report)
    } else {
        super::print_stdout(&summary(&report))
    }
}

/// The summary for a person: the orientation, the ships and the lines.
pub fn summary(r: &TrafficReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "recording  {:.1} s from {}, {} frames; AIS: {} positions, {} statics of {} lines \
         ({} skipped: bad checksum {}, untimed {}, garbage {})",
        r.duration_s,
        r.start_utc,
        r.frames,
        r.ais.positions,
        r.ais.statics,
        r.ais.lines,
        r.ais.bad_checksum
            + r.ais.untimed
            + r.ais.garbage
            + r.ais.overlong
            + r.ais.unsupported
            + r.ais.unavailable_position,
        r.ais.bad_checksum,
        r.ais.untimed,
        r.ais.garbage
    );
    for ship in &r.ships {
        let _ = writeln!(
            s,
            "ship       {} {:<20} {:?}, {} reports, every {} s, {} gaps; noise at [{:+.0}, {:+.0}] m ({:?})",
            ship.mmsi,
            ship.name.as_deref().unwrap_or("-"),
            ship.class,
            ship.reports,
            ship.median_interval_s.map_or("-".into(), |v| v.to_string()),
            ship.gaps,
            ship.source_offset_m[0],
            ship.source_offset_m[1],
            ship.source_offset_from
        );
    }
    for line in &r.lines {
        let to = match line.association {
            Association::Ship(mmsi) => format!("ship {mmsi}"),
            Association::NoShip => "no AIS ship (left out)".into(),
            Association::Ambiguous => "two ships alike (waiting)".into(),
            Association::Pending => "not yet judged".into(),
        };
        let _ = writeln!(
            s,
            "line       {} at {:.2} Hz: {to}",
            line.line, line.frequency_hz
        );
    }
    s += &estimate_lines(r.estimate.as_ref());
    s
}

/// The traffic estimate's lines: the orientation, and a turn where the passes show one.
pub fn estimate_lines(estimate: Option<&TrafficEstimate>) -> String {
    let mut s = String::new();
    match estimate {
        Some(e) => {
            let _ = writeln!(
                s,
                "alpha      {:+.3} deg, 95% [{:+.3}, {:+.3}], clock offset {:+.2} s +- {:.2}, \
                 from {} ships ({} passes ended)",
                e.orientation_deg,
                e.ci95_deg[0],
                e.ci95_deg[1],
                e.lag_s,
                e.lag_ci95_s,
                e.ships_used,
                e.passes
            );
            if let Some(c) = &e.change {
                let _ = writeln!(
                    s,
                    "turned     the array turned between passes: {:+.3} +- {:.3} deg before, \
                     {:+.3} +- {:.3} after (chi-square {:.0})",
                    c.orientation_before_deg,
                    c.sigma_before_deg,
                    c.orientation_after_deg,
                    c.sigma_after_deg,
                    c.chi2
                );
            }
        }
        None => {
            let _ = writeln!(s, "alpha      none: no line was tied to a ship with a fit");
        }
    }
    s
}
