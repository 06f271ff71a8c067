//! Which ship a line belongs to, by its Doppler: every ship whose track covers the line's
//! history is tried over the lag window (the clock offset shifts the Doppler curve in
//! time); the line is that ship's when exactly one ship follows it, or one follows it
//! clearly better than the next. A line none follows is a ship without AIS (or no ship).

use serde::Serialize;

use crate::config::Config;
use crate::ships::{best_doppler_fit, Fleet};

/// A line's frequency history must span this long before a try, seconds: a ship at 5 m/s
/// 500 m away changes its range rate by 2 m/s in 100 s, 0.7 Hz at 500 Hz.
pub const MIN_HISTORY_S: f64 = 90.0;
/// Seconds between tries of a line not yet tied to a ship.
pub const RETRY_S: f64 = 30.0;
/// A tied line's check comes this many retries apart.
pub const TIED_RETRY_FACTOR: f64 = 4.0;
/// 1 sigma of a line's frequency about a ship's Doppler curve, Hz, as measured: the
/// spectrum's estimate (0.02 Hz) and what the AIS track's position noise and SOG/COG
/// rounding make of the range rate (`ships::tests`: 0.021 to 0.030 Hz rms in all).
pub const DOPPLER_SIGMA_HZ: f64 = 0.03;
/// The best ship must fit this many times better (rms) than the next to be taken when
/// two ships both follow a line.
pub const CLEARLY_BETTER: f64 = 2.0;

/// Where a line stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Association {
    /// Not tried yet (too short a history).
    Pending,
    /// Tied to this MMSI.
    Ship(u32),
    /// Two ships follow it about equally: retried later.
    Ambiguous,
    /// No ship heard follows it (a ship without AIS): retried later, as ships come.
    NoShip,
}

/// The association's settings, from the config.
#[derive(Debug, Clone, Copy)]
pub struct AssociationRule {
    sound_speed_mps: f64,
    lag_window_s: (f64, f64, f64),
    /// Where MUSIC measures: the subarray centre, East-North metres (n unknown: sensor 0,
    /// the difference is within the subarray's length).
    array_m: [f64; 2],
}

impl AssociationRule {
    pub fn from_config(config: &Config) -> Self {
        let o = &config.orientation;
        AssociationRule {
            sound_speed_mps: config.array.sound_speed_mps,
            lag_window_s: (o.lag_window_s[0], o.lag_window_s[1], o.lag_coarse_step_s),
            array_m: [0.0, 0.0],
        }
    }

    /// Whether a line last tried at `last_try_ns` is due at `now_ns` with `history`; a
    /// line tied to a ship is checked again [`TIED_RETRY_FACTOR`] times less often.
    pub fn due(
        &self,
        last_try_ns: Option<i64>,
        now_ns: i64,
        history: &[(i64, f64)],
        tied: bool,
    ) -> bool {
        let (Some(first), Some(last)) = (history.first(), history.last()) else {
            return false;
        };
        if ((last.0 - first.0) as f64) * 1e-9 < MIN_HISTORY_S {
            return false;
        }
        let every = if tied {
            RETRY_S * TIED_RETRY_FACTOR
        } else {
            RETRY_S
        };
        last_try_ns.is_none_or(|t| ((now_ns - t) as f64) * 1e-9 >= every)
    }

    /// The line of frequency history `history` against every ship of `fleet`.
    pub fn associate(&self, fleet: &Fleet, history: &[(i64, f64)]) -> Association {
        let c = self.sound_speed_mps;
        let mut following: Vec<(u32, f64)> = Vec::new();
        let mut undecided = false;
        let (Some(first), Some(last)) = (history.first(), history.last()) else {
            return Association::Pending;
        };
        let reach_ns = ((self.lag_window_s.1.abs().max(self.lag_window_s.0.abs())) * 1e9) as i64;
        for ship in fleet.ships() {
            // A ship whose track cannot cover half the history at any lag is not tried.
            let Some((t0, t1)) = ship.track.span_ns() else {
                continue;
            };
            let covered = (t1 + reach_ns).min(last.0) - (t0 - reach_ns).max(first.0);
            if ship.track.len() < 3 || 2 * covered < last.0 - first.0 {
                continue;
            }
            let (arm, _) = ship.source_offset_m(fleet.config());
            let Some(fit) = best_doppler_fit(
                &ship.track,
                arm,
                self.array_m,
                c,
                self.lag_window_s,
                history,
            ) else {
                continue;
            };
            // The ship's track must hold most of the history.
            if 2 * fit.points < history.len() {
                continue;
            }
            match fit.agrees(DOPPLER_SIGMA_HZ, c) {
                Some(true) => following.push((ship.mmsi, fit.robust_rms_hz)),
                Some(false) => {}
                None => undecided = true,
            }
        }
        following.sort_by(|a, b| a.1.total_cmp(&b.1));
        // A ship whose Doppler has not yet varied enough may still be the line's: the
        // answer waits for it (over a short stretch two nearly straight Doppler ramps
        // can match by chance, so a ship is not taken for being the only one to match
        // while another cannot be judged).
        if undecided {
            return Association::Pending;
        }
        match following.as_slice() {
            [] => Association::NoShip,
            [(mmsi, _)] => Association::Ship(*mmsi),
            [(mmsi, best), (_, next), ..] if *next >= CLEARLY_BETTER * best => {
                Association::Ship(*mmsi)
            }
            _ => Association::Ambiguous,
        }
    }
}
