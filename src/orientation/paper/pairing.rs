//! Pairing of fixes with the bearings of one frequency (paper section 4, r_t <-> xi_{t+k}).
//!
//! A fix at time t pairs, for each lag k of the grid, with the bearing stamped nearest
//! T = t + k U (U the update period) if that bearing lies within U/2 of T. A fix exactly
//! between two bearings has no nearest one and makes no pair (counted): giving ties to
//! either side would shift every such pair's time by U/2 the same way, and with GPS fixes
//! on whole seconds and bearings on a 2 s grid that is half the pairs, a bias of
//! U/2 times the bearing rate. Bearings arrive in time order, so the nearest bearing to T is certain
//! as soon as any bearing at or after T has arrived: a later one can only be farther. That
//! also covers a gap in the bearings (the first bearing after T may lie beyond T + U/2; the
//! pair is then made with an earlier bearing within U/2, or none). The cell is formed
//! exactly once, at that moment, whatever the interleaving of fixes and bearings.

use std::collections::VecDeque;

pub use crate::orientation::stats::FrequencyPairingStats;

/// A fix waiting for the bearings of its later lags.
#[derive(Debug, Clone, Copy)]
struct PendingFix {
    time_ns: i64,
    x_m: f64,
    y_m: f64,
    /// Lags (indices into the grid) below this are final.
    next_lag: usize,
}

/// A (fix, lag) cell that has become final and found a bearing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Matched {
    pub fix_time_ns: i64,
    pub bearing_time_ns: i64,
    pub lag_index: usize,
    pub x_m: f64,
    pub y_m: f64,
    pub xi: f64,
}

/// The pairing state of one frequency.
#[derive(Debug, Clone)]
pub struct FrequencyPairing {
    /// k U for each lag of the grid, ns.
    lag_offsets_ns: Vec<i64>,
    half_update_ns: i64,
    retention_ns: i64,
    /// Accepted bearings still retained, in time order: (timestamp, xi).
    bearings: VecDeque<(i64, f64)>,
    /// Timestamp of the newest bearing dropped from the buffer.
    retired_through_ns: Option<i64>,
    pending: VecDeque<PendingFix>,
    stats: FrequencyPairingStats,
}

/// What happened to a fix in one frequency.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FixOutcome {
    pub pairs: usize,
    pub cells_too_late: usize,
}

impl FrequencyPairing {
    /// `lag_offsets_ns` ascending (k U per lag), `retention_ns` how long bearings are kept
    /// behind the newest one.
    pub fn new(
        frequency_hz: f64,
        lag_offsets_ns: Vec<i64>,
        half_update_ns: i64,
        retention_ns: i64,
    ) -> Self {
        FrequencyPairing {
            lag_offsets_ns,
            half_update_ns,
            retention_ns,
            bearings: VecDeque::new(),
            retired_through_ns: None,
            pending: VecDeque::new(),
            stats: FrequencyPairingStats {
                frequency_hz,
                ..Default::default()
            },
        }
    }

    pub fn stats(&self) -> &FrequencyPairingStats {
        &self.stats
    }

    /// Adds a fix (the caller guarantees fixes in increasing time); every cell that is
    /// already final is matched at once and passed to `sink`.
    pub fn add_fix(
        &mut self,
        time_ns: i64,
        x_m: f64,
        y_m: f64,
        sink: &mut impl FnMut(Matched),
    ) -> FixOutcome {
        let mut fix = PendingFix {
            time_ns,
            x_m,
            y_m,
            next_lag: 0,
        };
        let mut outcome = FixOutcome::default();
        // Cells whose window reaches back to bearings already dropped cannot be decided.
        while let Some(&offset) = self.lag_offsets_ns.get(fix.next_lag) {
            let lower = time_ns
                .saturating_add(offset)
                .saturating_sub(self.half_update_ns);
            if self.retired_through_ns.is_some_and(|r| r >= lower) {
                fix.next_lag += 1;
                outcome.cells_too_late += 1;
                self.stats.cells_too_late += 1;
            } else {
                break;
            }
        }
        outcome.pairs = self.finalize(&mut fix, sink);
        if fix.next_lag < self.lag_offsets_ns.len() {
            self.pending.push_back(fix);
        }
        outcome
    }

    /// Adds a bearing; returns the pairs it completed (0 when it was skipped, counted).
    pub fn add_bearing(&mut self, time_ns: i64, xi: f64, sink: &mut impl FnMut(Matched)) -> usize {
        if !xi.is_finite() {
            self.stats.bearings_invalid += 1;
            return 0;
        }
        if let Some(&(newest, _)) = self.bearings.back() {
            if time_ns < newest {
                self.stats.bearings_out_of_order += 1;
                return 0;
            }
            if time_ns == newest {
                self.stats.bearings_duplicate += 1;
                return 0;
            }
        }
        self.stats.bearings += 1;
        self.bearings.push_back((time_ns, xi));

        // Finalize pending fixes front to back. A fix whose smallest lag is not yet final
        // ends the scan: every later fix is later still.
        let mut formed = 0;
        let first_offset = self.lag_offsets_ns.first().copied().unwrap_or(0);
        let mut i = 0;
        while i < self.pending.len() {
            let Some(mut fix) = self.pending.get(i).copied() else {
                break;
            };
            if fix.time_ns.saturating_add(first_offset) > time_ns {
                break;
            }
            formed += self.finalize(&mut fix, sink);
            if let Some(slot) = self.pending.get_mut(i) {
                *slot = fix;
            }
            i += 1;
        }
        // Fixes complete in time order except where later ones lag behind; drop the done
        // ones at the front (a done fix behind a pending one waits a little, harmlessly).
        while self
            .pending
            .front()
            .is_some_and(|f| f.next_lag >= self.lag_offsets_ns.len())
        {
            self.pending.pop_front();
        }

        // Retain bearings only as long as a fix could still need them.
        let keep_from = time_ns.saturating_sub(self.retention_ns);
        while let Some(&(t, _)) = self.bearings.front() {
            if t >= keep_from {
                break;
            }
            self.bearings.pop_front();
            self.retired_through_ns = Some(t);
            self.stats.bearings_retired += 1;
        }
        formed
    }

    /// Forms every cell of `fix` that is final now, in lag order; returns the pairs formed.
    fn finalize(&mut self, fix: &mut PendingFix, sink: &mut impl FnMut(Matched)) -> usize {
        let Some(&(newest, _)) = self.bearings.back() else {
            return 0;
        };
        let mut formed = 0;
        while let Some(&offset) = self.lag_offsets_ns.get(fix.next_lag) {
            let target = fix.time_ns.saturating_add(offset);
            if newest < target {
                break;
            }
            match self.nearest(target) {
                Nearest::Tied => self.stats.cells_tied += 1,
                Nearest::One(bearing_time_ns, xi) => {
                    sink(Matched {
                        fix_time_ns: fix.time_ns,
                        bearing_time_ns,
                        lag_index: fix.next_lag,
                        x_m: fix.x_m,
                        y_m: fix.y_m,
                        xi,
                    });
                    formed += 1;
                    self.stats.pairs += 1;
                }
                Nearest::None => self.stats.cells_without_bearing += 1,
            }
            fix.next_lag += 1;
        }
        formed
    }

    /// The retained bearing nearest `target` within half an update.
    fn nearest(&self, target: i64) -> Nearest {
        let after = self.bearings.partition_point(|&(t, _)| t < target);
        let before = after.checked_sub(1).and_then(|i| self.bearings.get(i));
        let at_or_after = self.bearings.get(after);
        // Distances in i128: timestamps are data and may be far apart (no i64 overflow).
        let distance = |t: i64| (i128::from(t) - i128::from(target)).abs();
        let best = match (before, at_or_after) {
            (Some(&b), Some(&a)) => match distance(b.0).cmp(&distance(a.0)) {
                std::cmp::Ordering::Less => b,
                std::cmp::Ordering::Greater => a,
                std::cmp::Ordering::Equal if distance(b.0) <= i128::from(self.half_update_ns) => {
                    return Nearest::Tied;
                }
                std::cmp::Ordering::Equal => return Nearest::None,
            },
            (Some(&b), None) => b,
            (None, Some(&a)) => a,
            (None, None) => return Nearest::None,
        };
        if distance(best.0) <= i128::from(self.half_update_ns) {
            Nearest::One(best.0, best.1)
        } else {
            Nearest::None
        }
    }
}

/// The outcome of looking up the bearing nearest a target time.
enum Nearest {
    One(i64, f64),
    Tied,
    None,
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: i64 = 1_000_000_000;

    /// U = 2 s, lags 0 and 1, retention long enough not to matter.
    fn pairing() -> FrequencyPairing {
        FrequencyPairing::new(444.0, vec![0, 2 * S], S, 100 * S)
    }

    fn collect(p: &mut FrequencyPairing, events: &[(bool, i64, f64)]) -> Vec<Matched> {
        let mut out = Vec::new();
        for &(is_fix, t, value) in events {
            let mut sink = |m: Matched| out.push(m);
            if is_fix {
                p.add_fix(t, value, 0.0, &mut sink);
            } else {
                p.add_bearing(t, value, &mut sink);
            }
        }
        out
    }

    #[test]
    fn nearest_within_half_an_update_and_none_beyond() {
        // Fix at 10 s: lag 0 targets 10 s, lag 1 targets 12 s (half update 1 s).
        // Bearings at 9.3 s (0.7 s early), 10.9 s (0.9 s late) and 13.2 s (1.2 s late).
        let mut p = pairing();
        let got = collect(
            &mut p,
            &[
                (true, 10 * S, 100.0),
                (false, 9_300_000_000, 0.1),
                (false, 10_900_000_000, 0.2),
                (false, 13_200_000_000, 0.3),
            ],
        );
        // Lag 0: 9.3 (0.7 away) beats 10.9 (0.9 away). Lag 1: 10.9 is 1.1 s away, 13.2 is
        // 1.2 s away: both beyond half an update, so no pair.
        assert_eq!(got.len(), 1);
        assert_eq!(
            (got[0].lag_index, got[0].bearing_time_ns, got[0].xi),
            (0, 9_300_000_000, 0.1)
        );
        assert_eq!(p.stats().cells_without_bearing, 1);
        assert_eq!(p.stats().pairs, 1);
    }

    #[test]
    fn a_cell_waits_until_its_nearest_bearing_is_certain() {
        let mut p = pairing();
        let mut got = collect(&mut p, &[(true, 10 * S, 1.0), (false, 9_800_000_000, 0.1)]);
        // 9.8 s is within 0.2 s of 10 s but a bearing at 9.9..10.2 s could still come.
        assert!(got.is_empty());
        got = collect(&mut p, &[(false, 10_100_000_000, 0.2)]);
        // 10.1 s is nearer (0.1 s) and is at/after the target: lag 0 final.
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].bearing_time_ns, 10_100_000_000);
        // Lag 1 (12 s): bearings at 11.5 and 12.5 s are equally near: no nearest, no pair.
        got = collect(
            &mut p,
            &[(false, 11_500_000_000, 0.3), (false, 12_500_000_000, 0.4)],
        );
        assert!(got.is_empty());
        assert_eq!(p.stats().cells_tied, 1);
        // Exactly U/2 from the nearest bearing (9 s for 10 s; 11 s is absent) still pairs.
        let mut q = pairing();
        let got = collect(
            &mut q,
            &[
                (false, 9 * S, 0.5),
                (true, 10 * S, 1.0),
                (false, 12 * S, 0.6),
            ],
        );
        assert_eq!(
            got.iter().map(|m| (m.lag_index, m.xi)).collect::<Vec<_>>(),
            vec![(0, 0.5), (1, 0.6)]
        );
    }

    #[test]
    fn bearings_before_fixes_pair_at_once_and_skips_are_counted() {
        let mut p = pairing();
        let got = collect(
            &mut p,
            &[
                (false, 10 * S, 0.1),
                (false, 12 * S, 0.2),
                (false, 12 * S, 0.25), // duplicate
                (false, 11 * S, 0.3),  // out of order
                (false, 14 * S, f64::NAN),
                (true, 10 * S, 5.0),
            ],
        );
        let lags: Vec<_> = got.iter().map(|m| (m.lag_index, m.xi)).collect();
        assert_eq!(lags, vec![(0, 0.1), (1, 0.2)]);
        let s = p.stats();
        assert_eq!(
            (
                s.bearings,
                s.bearings_duplicate,
                s.bearings_out_of_order,
                s.bearings_invalid
            ),
            (2, 1, 1, 1)
        );
    }

    #[test]
    fn a_fix_after_its_bearings_left_the_buffer_is_counted() {
        // Retention 5 s: after the bearing at 20 s, bearings before 15 s are dropped.
        let mut p = FrequencyPairing::new(444.0, vec![0, 2 * S], S, 5 * S);
        let mut events = Vec::new();
        for t in 0..=10 {
            events.push((false, 2 * t * S, 0.0));
        }
        events.push((true, 10 * S, 1.0)); // needs 9..11 s and 11..13 s: dropped
        events.push((true, 16 * S, 1.0)); // needs 16 s and 18 s: kept
        let got = collect(&mut p, &events);
        assert_eq!(p.stats().bearings_retired, 8); // 0, 2, ..., 14 s
        assert_eq!(p.stats().cells_too_late, 2);
        let times: Vec<_> = got.iter().map(|m| m.bearing_time_ns).collect();
        assert_eq!(times, vec![16 * S, 18 * S]);
    }
}
