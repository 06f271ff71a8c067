//! The readout of a traffic-mode estimate (`bearing.frequencies_hz = "auto"`): the
//! orientation's `/traffic` companion, the ships behind it, the passes and any turn of
//! the array, for the screen, a pipe and `--json`.

use serde::Serialize;

use crate::base::time::format_rfc3339_ns;
use crate::wire::{SonorientOrientation, SonorientTraffic, SonorientTrafficShip};

/// A traffic estimate: no per-frequency entries (the tonals are the ships').
pub fn is_traffic(o: &SonorientOrientation) -> bool {
    o.frequencies == 0
}

/// A turn of the array, as `--json` carries it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChangeLine {
    pub before_deg: f64,
    pub before_sigma_deg: f64,
    pub after_deg: f64,
    pub after_sigma_deg: f64,
}

/// The `/traffic` message in `--json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrafficLine {
    pub ships_used: u32,
    pub passes: u32,
    pub ships_heard: u32,
    pub lag_ci95_s: f64,
    pub lines: u64,
    pub lines_associated: u64,
    pub lines_without_ship: u64,
    pub lines_ambiguous: u64,
    pub ais_positions: u64,
    pub ais_refused: u64,
    pub change: Option<ChangeLine>,
    pub ships: Vec<SonorientTrafficShip>,
}

impl TrafficLine {
    pub fn from_wire(t: &SonorientTraffic) -> TrafficLine {
        TrafficLine {
            ships_used: t.ships_used,
            passes: t.passes,
            ships_heard: t.ships_heard,
            lag_ci95_s: t.lag_ci95_s,
            lines: t.lines,
            lines_associated: t.lines_associated,
            lines_without_ship: t.lines_without_ship,
            lines_ambiguous: t.lines_ambiguous,
            ais_positions: t.ais_positions,
            ais_refused: t.ais_refused,
            change: (t.change != 0).then_some(ChangeLine {
                before_deg: t.before_deg,
                before_sigma_deg: t.before_sigma_deg,
                after_deg: t.after_deg,
                after_sigma_deg: t.after_sigma_deg,
            }),
            ships: t.ships().to_vec(),
        }
    }
}

/// A pipe's line: the orientation, its interval and lag, the ships and passes.
pub fn traffic_summary(o: &SonorientOrientation, t: Option<&SonorientTraffic>) -> String {
    let mut s = format!(
        "{} orientation {:+.2} deg [{:+.2}, {:+.2}]  lag {:.1} s  traffic",
        format_rfc3339_ns(o.timestamp_ns),
        o.orientation_deg,
        o.ci95_lo_deg,
        o.ci95_hi_deg,
        o.lag_s
    );
    if let Some(t) = t {
        s += &format!(
            ": {} ships and passes used, {} fits going on, {} passes ended",
            t.ships_used, t.ships, t.passes
        );
        if t.change != 0 {
            s += &format!(
                "  TURNED from {:+.2} to {:+.2} deg",
                t.before_deg, t.after_deg
            );
        }
    }
    s
}

/// The screen's lines under the orientation line.
pub fn traffic_screen(o: &SonorientOrientation, t: Option<&SonorientTraffic>) -> Vec<String> {
    let mut lines = vec![format!(
        "             ships of opportunity: lag {:.1} s{}  {} bearings fitted",
        o.lag_s,
        t.map_or(String::new(), |t| format!(" +- {:.1}", t.lag_ci95_s)),
        o.pairs
    )];
    let Some(t) = t else {
        lines.push("             (waiting for the ships of this estimate)".into());
        return lines;
    };
    lines.push(format!(
        "             {} in the joint estimate, {} passes ended, {} ships heard; lines: {} \
         found, {} tied, {} without an AIS ship, {} ambiguous; AIS {} positions ({} refused)",
        t.ships_used,
        t.passes,
        t.ships_heard,
        t.lines,
        t.lines_associated,
        t.lines_without_ship,
        t.lines_ambiguous,
        t.ais_positions,
        t.ais_refused
    ));
    if t.change != 0 {
        lines.push(format!(
            "TURNED       the array turned: {:+.2} +- {:.2} deg before, {:+.2} +- {:.2} after \
             (the estimate is the array's since)",
            t.before_deg, t.before_sigma_deg, t.after_deg, t.after_sigma_deg
        ));
    }
    for ship in t.ships() {
        lines.push(format!(
            "  ship {:>9}  {} lines  alpha {:+8.2} deg [{:+.2}, {:+.2}]  lag {:>5.1} s  at the \
             common lag {:+.2}  {} bearings{}",
            ship.mmsi,
            ship.lines,
            ship.orientation_deg,
            ship.ci95_lo_deg,
            ship.ci95_hi_deg,
            ship.lag_s,
            ship.orientation_at_common_lag_deg,
            ship.bearings,
            if ship.in_combination == 1 {
                ""
            } else {
                "  LEFT OUT (at odds with the others)"
            }
        ));
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    fn message() -> SonorientTraffic {
        let mut ship = [SonorientTrafficShip::default(); crate::wire::MAX_TRAFFIC_SHIPS];
        ship[0] = SonorientTrafficShip {
            mmsi: 261000101,
            lines: 2,
            in_combination: 1,
            orientation_deg: -35.21,
            ci95_lo_deg: -35.6,
            ci95_hi_deg: -34.8,
            lag_s: 2.3,
            orientation_at_common_lag_deg: -35.25,
            bearings: 250,
            ..Default::default()
        };
        ship[1] = SonorientTrafficShip {
            mmsi: 261000303,
            in_combination: 0,
            ..ship[0]
        };
        SonorientTraffic {
            layout_version: 1,
            ships: 2,
            sequence: 7,
            ships_used: 3,
            passes: 1,
            change: 1,
            ships_heard: 4,
            change_after_ns: 5,
            change_before_ns: 6,
            before_deg: -38.2,
            before_sigma_deg: 0.3,
            after_deg: -35.2,
            after_sigma_deg: 0.2,
            lag_ci95_s: 0.8,
            lines: 9,
            lines_associated: 7,
            lines_without_ship: 1,
            lines_ambiguous: 1,
            ais_positions: 188,
            ais_refused: 2,
            ship,
        }
    }

    /// The screen says the turn, each ship and which is left out; --json carries them.
    #[test]
    fn the_ships_and_the_turn_are_said_and_carried() {
        let t = message();
        let e = crate::traffic::TrafficEstimate {
            orientation_deg: -35.2,
            ci95_deg: [-35.5, -34.9],
            lag_s: 2.1,
            lag_ci95_s: 0.8,
            ships_used: 3,
            ships: Vec::new(),
            passes: 1,
            change: None,
        };
        let o = crate::live::convert::traffic_orientation(&e, 0.1, 0, 7);
        assert!(is_traffic(&o));
        let screen = traffic_screen(&o, Some(&t)).join("\n");
        assert!(
            screen.contains("-38.20 +- 0.30 deg before, -35.20 +- 0.20 after"),
            "{screen}"
        );
        assert!(screen.contains("ship 261000101"), "{screen}");
        assert_eq!(screen.matches("LEFT OUT").count(), 1, "{screen}");
        assert!(traffic_summary(&o, Some(&t)).contains("TURNED from -38.20 to -35.20"));
        let v = serde_json::to_value(TrafficLine::from_wire(&t)).unwrap();
        assert_eq!(v["ships"].as_array().unwrap().len(), 2);
        assert_eq!(v["ships"][1]["mmsi"], 261000303);
        assert_eq!(v["change"]["before_deg"], -38.2);
        assert_eq!(v["lines_without_ship"], 1);
    }
}
