//! A turn of the array while ships are heard. The change detector (`change`) splits the
//! passes, each one fit of one orientation; a ship heard across the turn (a loud one is
//! heard for most of an hour) is one fit mixing both, and a split of such fits puts
//! the turn nowhere in particular, both estimates biased by the other side's bearings
//! (10 dB louder tonals in the turn scene of tests/integration/traffic.rs: the estimate
//! before the turn up to 1.9 deg off at 3.7 sigma). Where a change's two sides overlap in
//! time, the fits going on across the overlap are cut: at each of a few times in it (nine,
//! then six about the best), every fit holding bearings on both sides is fitted again as
//! two, its held bearings before and after, and of the cuts that show a turn (chi-square
//! beyond `CHANGE_CHI2`) the one that leaves each side agreeing best (the least chi-square
//! of the passes about the two orientations, per degree of freedom) is the turn's; the
//! largest difference instead chose a cut whose short piece sat 96 deg off. The cut time
//! is kept (searched again after a minute, the fits cut there between): a fit that ends
//! across it ends as two passes. Measured on the louder scene (seeds 21-26): both
//! estimates within 0.3 deg in all six, against up to 1.9 deg off (up to 3.7 sigma)
//! uncut; a search is about 3 s there (15 cuts of 4 fits), done only where a change's
//! sides overlap, at most once a minute.

use super::change::{change_at, Change, TimedSolution, CHANGE_CHI2, KEEP_CHI2};
use super::{solve_fit, TrafficEstimator};
use crate::base::events;

/// Times tried across the overlap of a change's sides, the first round.
const CUT_CANDIDATES: usize = 9;
/// The first round's candidates no closer than this, seconds (the second's a quarter of
/// the first's step apart).
const MIN_CUT_STEP_S: f64 = 10.0;
/// A fit is cut only where it holds bearings this long on either side, seconds: a pass
/// fit needs its bearings to sweep. With 30, pieces of 44 s after a cut put the array
/// 57 deg off the side after, and the estimate published from them held neither
/// orientation (`tests_cut`).
const MIN_PIECE_S: f64 = 90.0;
/// A change's sides must overlap this long for the fits across it to be searched,
/// seconds: as when pieces needed 30 s either side (the fits need [`MIN_PIECE_S`] either
/// side of a cut, not the overlap).
const MIN_OVERLAP_S: f64 = 60.0;
/// The turn's time is searched again after this much more acquisition time, seconds;
/// between, the fits are cut where the last search put it.
const RESCAN_S: f64 = 60.0;

/// The last search for a turn inside the fits: where the fits are cut (None: nowhere,
/// as it found none or its cut no longer shows the turn), acquisition-clock ns, and the
/// newest bearing when it was made, which paces the next.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Cut {
    pub at_ns: Option<i64>,
    pub searched_ns: i64,
}

/// A fit going on (its index in the estimator's fits), cut at a turn: the solutions of
/// its two pieces, before and after.
#[derive(Debug, Clone)]
pub(super) struct Pieces {
    pub fit: usize,
    pub solutions: Vec<TimedSolution>,
}

/// Whether bearings from `first_ns` to `last_ns` reach [`MIN_PIECE_S`] either side of
/// `at_ns`.
pub(super) fn straddles(first_ns: i64, last_ns: i64, at_ns: i64) -> bool {
    let piece = (MIN_PIECE_S * 1e9) as i64;
    first_ns.saturating_add(piece) <= at_ns && at_ns.saturating_add(piece) <= last_ns
}

/// The overlap in time of `change`'s sides among `timed`: from the first bearing of the
/// side after to the last of the side before, when that is long enough to cut in.
fn overlap(change: &Change, timed: &[TimedSolution]) -> Option<(i64, i64)> {
    let lo = timed
        .iter()
        .filter(|t| change.is_after(t))
        .map(|t| t.first_ns)
        .min()?;
    let hi = timed
        .iter()
        .filter(|t| !change.is_after(t))
        .map(|t| t.last_ns)
        .max()?;
    let least = (MIN_OVERLAP_S * 1e9) as i64;
    (hi.saturating_sub(lo) >= least).then_some((lo, hi))
}

/// `count` times from `lo` to `hi`, at least [`MIN_CUT_STEP_S`] apart.
fn grid(lo: i64, hi: i64, count: usize) -> Vec<i64> {
    let span = hi.saturating_sub(lo).max(0);
    let step = (span / (count.max(2) as i64 - 1)).max((MIN_CUT_STEP_S * 1e9) as i64);
    (0..)
        .map(|k| lo.saturating_add(k * step))
        .take_while(|&t| t <= hi)
        .collect()
}

impl TrafficEstimator {
    /// Ship `mmsi`'s fit over `lines` built again from its held bearings before `at_ns`,
    /// and again from those from `at_ns` on, each solved; None unless both are (the fit
    /// then stays whole: no bearing is left out).
    pub(super) fn pieces(
        &mut self,
        mmsi: u32,
        lines: &[u32],
        at_ns: i64,
    ) -> Option<Vec<TimedSolution>> {
        let pieces: Vec<TimedSolution> = [(i64::MIN, at_ns), (at_ns, i64::MAX)]
            .into_iter()
            .filter_map(|(from, to)| {
                let (mut fit, _) = self.ship_fit_between(mmsi, lines.to_vec(), from, to).ok()?;
                let solution = solve_fit(&self.fleet, &mut fit, false)?;
                Some(TimedSolution {
                    first_ns: fit.first_ns,
                    last_ns: fit.last_ns,
                    solution,
                })
            })
            .collect();
        (pieces.len() == 2).then_some(pieces)
    }

    /// Every fit going on that straddles `at_ns` and whose two pieces solve, cut there.
    fn cut_fits(&mut self, at_ns: i64) -> Vec<Pieces> {
        let straddling: Vec<(usize, u32, Vec<u32>)> = self
            .fits
            .iter()
            .enumerate()
            .filter(|(_, f)| straddles(f.first_ns, f.last_ns, at_ns))
            .map(|(k, f)| (k, f.mmsi, f.lines.clone()))
            .collect();
        straddling
            .into_iter()
            .filter_map(|(fit, mmsi, lines)| {
                let solutions = self.pieces(mmsi, &lines, at_ns)?;
                Some(Pieces { fit, solutions })
            })
            .collect()
    }

    /// The fits going on cut at `at_ns` and the turn there (`change_at` over the ended
    /// `passes`, the fits going on not cut, `going`, and the pieces), where it shows one
    /// (chi-square beyond `least_chi2`).
    fn cut_at(
        &mut self,
        at_ns: i64,
        least_chi2: f64,
        passes: &[TimedSolution],
        going: &[(usize, TimedSolution)],
    ) -> Option<(Change, Vec<Pieces>)> {
        let pieces = self.cut_fits(at_ns);
        if pieces.is_empty() {
            return None;
        }
        let trial: Vec<TimedSolution> = passes
            .iter()
            .copied()
            .chain(
                going
                    .iter()
                    .filter(|(k, _)| pieces.iter().all(|p| p.fit != *k))
                    .map(|g| g.1),
            )
            .chain(pieces.iter().flat_map(|p| p.solutions.iter().copied()))
            .collect();
        let change = change_at(&trial, at_ns)
            .filter(|c| c.chi2 > least_chi2 && c.misfit_per_dof.is_finite())?;
        Some((change, pieces))
    }

    /// `change`, found among `whole` (the ended `passes`, then the solutions of the fits
    /// going on, `going`: fit index, solution), placed again where its sides overlap in time: the
    /// cut that shows a turn and leaves each side agreeing best, with the pieces of the
    /// fits cut there. A search is made at most once every [`RESCAN_S`] of `newest_ns`
    /// (the newest bearing); between, the fits are cut where the last one put the turn,
    /// if it put it anywhere, while the cut shows it beyond `KEEP_CHI2` (the estimator's
    /// cut, which `end_fit` reads). `change` is the whole fits' turn, or where they show
    /// none the turn reported last.
    pub(super) fn turn_inside(
        &mut self,
        change: &Change,
        whole: &[TimedSolution],
        passes: &[TimedSolution],
        going: &[(usize, TimedSolution)],
        newest_ns: i64,
    ) -> Option<(Change, Vec<Pieces>)> {
        let recent = self
            .cut
            .filter(|c| newest_ns - c.searched_ns < (RESCAN_S * 1e9) as i64);
        let mut best: Option<(Change, Vec<Pieces>)> = None;
        let try_at =
            |this: &mut Self, at: i64, least: f64, best: &mut Option<(Change, Vec<Pieces>)>| {
                let Some((c, pieces)) = this.cut_at(at, least, passes, going) else {
                    return;
                };
                if best
                    .as_ref()
                    .is_none_or(|(b, _)| c.misfit_per_dof < b.misfit_per_dof)
                {
                    *best = Some((c, pieces));
                }
            };
        match recent {
            Some(c) => {
                // The cut found stays while it shows the turn beyond `KEEP_CHI2`, wherever
                // the whole fits' split now lies and whether their sides overlap: it
                // moves as they grow (a ship first heard after the turn starts the side
                // after later than the turn), and fits that straddle the turn mix more
                // as they grow. A cut kept only inside the overlap was dropped.
                if let Some(at) = c.at_ns {
                    try_at(self, at, KEEP_CHI2, &mut best);
                }
            }
            None => {
                let Some((lo, hi)) = overlap(change, whole) else {
                    self.cut = self.cut.map(|c| Cut { at_ns: None, ..c });
                    return None;
                };
                self.stats.turn_searches += 1;
                let first = grid(lo, hi, CUT_CANDIDATES);
                let step = first.get(1).map_or(0, |t| t - first[0]);
                for &at in &first {
                    try_at(self, at, CHANGE_CHI2, &mut best);
                }
                // Then about the best, a quarter of the first step apart.
                if let Some(centre) = best.as_ref().map(|(c, _)| c.split_middle_ns) {
                    for k in [-3, -2, -1, 1, 2, 3] {
                        let at = centre + k * step / 4;
                        if (lo..=hi).contains(&at) {
                            try_at(self, at, CHANGE_CHI2, &mut best);
                        }
                    }
                }
            }
        }
        // A fit across the split mixes both orientations: the cut stands wherever one
        // shows the turn (a mixed fit's sigma is wide, and no measure of the passes'
        // spread tells the mix from a turn's pieces).
        let found = best;
        if let (None, Some((c, pieces))) = (recent, found.as_ref()) {
            tracing::info!(
                event = events::TRAFFIC_TURN_INSIDE_FITS,
                at_ns = c.split_middle_ns,
                fits_cut = pieces.len(),
                orientation_before_deg = c.orientation_before_deg,
                orientation_after_deg = c.orientation_after_deg,
                chi2 = c.chi2,
                "a turn of the array found inside the ships' fits: cut there"
            );
        }
        self.cut = Some(Cut {
            at_ns: found.as_ref().map(|(c, _)| c.split_middle_ns),
            searched_ns: recent.map_or(newest_ns, |r| r.searched_ns),
        });
        found
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fit_straddles_a_time_with_a_minute_and_a_half_either_side() {
        let s = 1_000_000_000;
        assert!(straddles(0, 180 * s, 90 * s));
        assert!(!straddles(0, 180 * s, 91 * s));
        assert!(!straddles(0, 180 * s, 89 * s));
        assert!(!straddles(0, 180 * s, 200 * s));
    }

    #[test]
    fn the_grid_spans_the_overlap_at_least_ten_seconds_apart() {
        let s = 1_000_000_000;
        assert_eq!(
            grid(0, 80 * s, 9),
            (0..9).map(|k| k * 10 * s).collect::<Vec<_>>()
        );
        assert_eq!(grid(0, 35 * s, 9), [0, 10 * s, 20 * s, 30 * s]);
    }
}
