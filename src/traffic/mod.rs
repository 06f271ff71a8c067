//! Calibration from ships of opportunity (issue 15): lines found in the spectrum (their
//! bearings and frequency histories), ships from AIS (`ships::Fleet`), and the estimate
//! that ties them together.
//! - Each line is associated with at most one ship by its Doppler (`association`: the
//!   pattern of its frequency against the ship's range rate, which needs no orientation)
//!   and by its bearings against those each ship should have: under the estimate of the
//!   passes ended (`predicted`) or, before there is one, under the orientations the other
//!   lines' bearing tracks agree on (`bearing_track`). A line that follows no AIS ship is
//!   counted, never fitted.
//! - Each ship's lines are fitted as the sine method fits frequencies, on that ship's
//!   track with that ship's lever arm: one sine fit per ship (`ShipFit`).
//! - The ships share the array's orientation and its clock offset: `joint` combines their
//!   (orientation, lag) estimates, so that two straight passes on different courses fix
//!   what neither fixes alone (on one straight leg the lag and the orientation trade).
//!
//! Pure and synchronous, as the estimators are: the replay and the daemon feed it.

mod association;
mod bearing_track;
mod change;
mod cut;
pub mod driver;
mod joint;
mod predicted;
mod resume;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_coverage;
#[cfg(test)]
mod tests_cut;
#[cfg(test)]
mod tests_predicted;

use std::collections::VecDeque;

use serde::Serialize;

pub use association::{Association, AssociationRule};
pub use change::{detect_change, Change, TimedSolution, CHANGE_CHI2};
pub use driver::{
    AisCounts, DiscardTraffic, TrafficDriver, TrafficSink, TrafficSummary, ESTIMATE_EVERY_S,
};
pub use joint::{combine_relinearised, combine_ships, JointEstimate, ShipSolution};
pub use predicted::BearingBasis;

use bearing_track::OrientationScan;

use crate::base::fix::Fix;
use crate::bearing::Bearing;
use crate::config::Config;
use crate::orientation::sine::terms::ModelTerms;
use crate::orientation::sine::Z95;
use crate::orientation::{Estimate, OrientationError, SineEstimator};
use crate::ships::{Fleet, OffsetOrigin, Refusal, ShipClass};

/// Bearings of a line held for its ship's fit (rebuilt when a line joins): 2 hours of 2 s
/// updates, as `orientation.bearings_kept`.
pub const LINE_BEARINGS_KEPT: usize = 3600;
/// Lines followed at once; a bearing of one more line is counted and left.
pub const MAX_LINES_FOLLOWED: usize = 64;
/// The lever arm's 1 sigma [forward, starboard] where the AIS dimensions placed it: the
/// propeller is within a few metres of the stern on the centre line.
pub const DIMENSIONS_ARM_SIGMA_M: [f64; 2] = [8.0, 3.0];
/// A ship's fit ends (frozen into its pass) when none of its lines gave a bearing for
/// this long, seconds: it has gone out of hearing. A line not tied to a ship ends so too.
pub const PASS_END_S: f64 = 300.0;
/// A ship no longer reporting for this long, seconds, and with no fit, leaves the fleet.
pub const SHIP_STALE_S: f64 = 1800.0;
/// Passes kept (each a solution of some 60 bytes): days of traffic; beyond it the oldest
/// are dropped and counted, so the estimate is over a window of the most recent passes.
pub const MAX_PASSES: usize = 4096;
/// Seconds between the housekeeping of ended passes, lines and ships.
const RETIRE_EVERY_S: f64 = 30.0;

/// The sine model's terms for bearings of the line chain: all but the Doppler scaling.
pub const LINE_CHAIN_TERMS: ModelTerms = ModelTerms {
    doppler: false,
    ..ModelTerms::ALL
};
/// The slowest speed the lever arm's lag is reckoned at, m/s (a ship nearly stopped
/// turns the arm's error into no particular lag).
const MIN_ARM_SPEED_MPS: f64 = 1.0;
/// The lag offset of the second fit that measures how a ship's orientation trades with
/// the lag, seconds.
pub const TRADE_STEP_S: f64 = 1.0;

/// What the estimator did with its inputs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct TrafficStats {
    /// Lines that delivered a bearing.
    pub lines: u64,
    /// Lines tied to a ship (a line tied again after a detachment counts again).
    pub lines_associated: u64,
    /// Ties undone: a later try found the line follows another ship, or none.
    pub lines_detached: u64,
    /// Lines whose Doppler followed none of the ships heard (a ship without AIS), at
    /// their last try.
    pub lines_without_ship: u64,
    /// Lines whose Doppler fitted two ships equally well, at their last try.
    pub lines_ambiguous: u64,
    /// Bearings of lines beyond [`MAX_LINES_FOLLOWED`].
    pub lines_refused: u64,
    /// Bearings dropped from a line's hold (the oldest, beyond [`LINE_BEARINGS_KEPT`]).
    pub bearings_dropped: u64,
    /// Bearings given to a ship's fit as they came.
    pub bearings_fitted: u64,
    /// Held bearings given again to a ship's fit rebuilt (a line joined or left it).
    pub bearings_refed: u64,
    /// Ships' fits that ended with no solution (too few bearings): their lines dropped.
    pub passes_unsolved: u64,
    /// Position reports refused by the fleet (glitch, far, full).
    pub reports_refused: u64,
    /// Ships' fits ended and frozen into passes.
    pub passes: u64,
    /// Passes dropped beyond [`MAX_PASSES`] (the oldest).
    pub passes_dropped: u64,
    /// Lines ended without a ship.
    pub lines_ended: u64,
    /// Ships dropped from the fleet after [`SHIP_STALE_S`] without a report.
    pub ships_retired: u64,
    /// Scans of the lines' bearing tracks over orientations (`bearing_track`), made
    /// while no pass had ended.
    pub orientation_scans: u64,
    /// Searches for the time of a turn inside the fits going on (`cut`: a change whose
    /// two sides overlap in time).
    pub turn_searches: u64,
    /// Fits that ended as two passes, cut at a turn found inside them.
    pub passes_cut: u64,
}

/// One line as the estimator follows it.
#[derive(Debug, Clone)]
struct LineState {
    id: u32,
    /// The frequency its bearings are filed under in its ship's fit: the first bearing's.
    nominal_hz: f64,
    /// Its bearings, oldest first.
    held: VecDeque<Bearing>,
    association: Association,
    /// The acquisition-clock ns of its last association try.
    last_try_ns: Option<i64>,
    /// The ships its Doppler left open at that try (its own only, once tied): those the
    /// bearing-track scan scores it against (`bearing_track`).
    open_ships: Vec<u32>,
    /// Its newest bearing, acquisition-clock ns.
    last_ns: i64,
}

/// One ship's sine fit: its lines as the fit's frequencies, on its track with its lever
/// arm. Rebuilt (and fed again from the held bearings) when a line joins.
#[derive(Debug, Clone)]
struct ShipFit {
    mmsi: u32,
    /// Its lines, in the order of the fit's frequencies.
    lines: Vec<u32>,
    estimator: SineEstimator,
    /// The newest of the ship's fixes given to `estimator`.
    last_fix_ns: Option<i64>,
    estimate: Option<Estimate>,
    /// Its first and newest bearing, acquisition-clock ns.
    first_ns: i64,
    last_ns: i64,
    /// The lever arm's forward 1 sigma, metres.
    arm_forward_sigma_m: f64,
    /// `orientation.lag_window_s`.
    lag_window_s: [f64; 2],
    /// Its last solve (`refit_pair`; None inside: no solution), kept until the fit is
    /// given a bearing or a fix: an estimate after every update refits only the ships
    /// whose fits changed. None: not solved since.
    solved: Option<Option<Refits>>,
}

/// What a ship's two refits give (`refit_pair`): all of its solution but the lever arm's
/// share of the lag's sigma, which rests on the fleet's track (`solve_fit`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Refits {
    orientation_deg: f64,
    sigma_deg: f64,
    lag_s: f64,
    /// The fit's own 95% half-width of the lag, seconds.
    lag_ci95_s: f64,
    slope_deg_per_s: f64,
}

/// A ship's fit that ended: its solution, kept for the estimate and the change detector.
#[derive(Debug, Clone, PartialEq)]
pub struct Pass {
    pub mmsi: u32,
    pub lines: Vec<u32>,
    pub timed: TimedSolution,
}

/// One ship's part of the estimate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShipEstimate {
    pub mmsi: u32,
    pub lines: Vec<u32>,
    /// The ship's own fit (its lines as frequencies, its own lag).
    pub estimate: Estimate,
    /// Its orientation at the common lag, degrees.
    pub orientation_at_common_lag_deg: f64,
    /// In the joint estimate (false: at odds with the other ships beyond chi-square(2)
    /// 99.9%).
    pub in_combination: bool,
}

/// The array's orientation from the traffic.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrafficEstimate {
    pub orientation_deg: f64,
    pub ci95_deg: [f64; 2],
    /// The clock offset all ships share (acquisition clock minus GPS), seconds, and its
    /// 95% half-width.
    pub lag_s: f64,
    pub lag_ci95_s: f64,
    /// Ships' fits in the joint estimate: the ended passes and the fits going on (those
    /// after a detected change only).
    pub ships_used: usize,
    /// The fits going on.
    pub ships: Vec<ShipEstimate>,
    /// Ended passes held.
    pub passes: usize,
    /// A turn of the array between passes, if the passes show one (the estimate is then
    /// the array's since).
    pub change: Option<Change>,
}

/// See the module documentation.
pub struct TrafficEstimator {
    /// The config each ship's fit is built from (its frequencies and lever arm set).
    config: Config,
    fleet: Fleet,
    rule: AssociationRule,
    lines: Vec<LineState>,
    fits: Vec<ShipFit>,
    passes: VecDeque<Pass>,
    last_retire_ns: Option<i64>,
    /// The association's orientation estimate and the count of passes it was made from
    /// (`predicted`).
    basis: (Option<u64>, Option<BearingBasis>),
    /// The lines' bearing tracks scored over orientations and lags, before there is an
    /// estimate (`bearing_track`), made again every `association::RETRY_S`.
    scan: Option<OrientationScan>,
    stats: TrafficStats,
    /// Where the last estimate found a turn inside the fits going on (`cut`).
    cut: Option<cut::Cut>,
    /// The turn the last estimate reported, kept while the fits still show it
    /// (`change::change_kept`).
    last_change: Option<Change>,
    /// Ships' solves kept between estimates (`ShipFit::solved`); off only to test that
    /// the kept ones are those a new solve gives.
    keep_solves: bool,
}

impl TrafficEstimator {
    /// The estimator of a validated config (its sine settings for every ship).
    pub fn from_config(config: &Config) -> Result<TrafficEstimator, OrientationError> {
        // Built once here so that a config the sine fit refuses fails now, not at the
        // first association.
        let mut probe = config.clone();
        probe.bearing.frequencies_hz = vec![100.0].into();
        SineEstimator::from_config(&probe)?;
        Ok(TrafficEstimator {
            config: config.clone(),
            fleet: Fleet::from_config(config),
            rule: AssociationRule::from_config(config),
            lines: Vec::new(),
            fits: Vec::new(),
            passes: VecDeque::new(),
            last_retire_ns: None,
            basis: (None, None),
            scan: None,
            stats: TrafficStats::default(),
            cut: None,
            last_change: None,
            keep_solves: true,
        })
    }

    pub fn fleet(&self) -> &Fleet {
        &self.fleet
    }

    pub fn stats(&self) -> &TrafficStats {
        &self.stats
    }

    /// Off: every estimate solves every ship's fit again, changed or not (as before the
    /// solves were kept); for the test that keeping them changes no number.
    #[cfg(test)]
    pub(crate) fn set_keep_solves(&mut self, on: bool) {
        self.keep_solves = on;
    }

    /// Each followed line's id, filed frequency and association.
    pub fn associations(&self) -> impl Iterator<Item = (u32, f64, Association)> + '_ {
        self.lines
            .iter()
            .map(|l| (l.id, l.nominal_hz, l.association))
    }

    /// A position report (or a GPS fix of a ship with its own receiver: `ShipClass::Gps`)
    /// of ship `fix.source_id`, with its reported velocity if any. Returns whether it was
    /// taken.
    pub fn add_report(
        &mut self,
        class: ShipClass,
        fix: &Fix,
        velocity_mps: Option<[f64; 2]>,
    ) -> bool {
        self.fleet_add_report(class, fix, velocity_mps).is_ok()
    }

    /// As [`Self::add_report`], with the fleet's reason for a refusal.
    pub fn fleet_add_report(
        &mut self,
        class: ShipClass,
        fix: &Fix,
        velocity_mps: Option<[f64; 2]>,
    ) -> Result<(), Refusal> {
        let verdict = self.fleet.add_report(class, fix, velocity_mps).map(|_| ());
        self.stats.reports_refused += u64::from(verdict.is_err());
        verdict
    }

    /// A static report of ship `mmsi`.
    pub fn add_static(&mut self, mmsi: u32, name: Option<&str>, dimensions_m: Option<[f64; 4]>) {
        self.fleet.add_static(mmsi, name, dimensions_m);
    }

    /// The acquisition clock (the fleet's glitch gate uses it).
    pub fn observe_frame_time(&mut self, timestamp_ns: i64) {
        self.fleet.observe_frame_time(timestamp_ns);
        // Hours without a line still retire silent ships.
        self.retire(timestamp_ns);
    }

    /// A bearing of line `line`, whose frequency history so far ((acquisition-clock ns,
    /// Hz), oldest first) is `history`; tries the line's association when it is due.
    pub fn add_line_bearing(&mut self, line: u32, bearing: &Bearing, history: &[(i64, f64)]) {
        self.retire(bearing.timestamp_ns);
        match self.lines.iter().position(|l| l.id == line) {
            Some(_) => {}
            None if self.lines.len() >= MAX_LINES_FOLLOWED => {
                self.stats.lines_refused += 1;
                return;
            }
            None => {
                self.stats.lines += 1;
                self.lines.push(LineState {
                    id: line,
                    nominal_hz: bearing.frequency_hz,
                    held: VecDeque::new(),
                    association: Association::Pending,
                    last_try_ns: None,
                    open_ships: Vec::new(),
                    last_ns: bearing.timestamp_ns,
                });
            }
        }
        let Some(i) = self.lines.iter().position(|l| l.id == line) else {
            return;
        };
        let state = &mut self.lines[i];
        state.last_ns = state.last_ns.max(bearing.timestamp_ns);
        let mut filed = *bearing;
        filed.frequency_hz = state.nominal_hz;
        if state.held.len() == LINE_BEARINGS_KEPT {
            state.held.pop_front();
            self.stats.bearings_dropped += 1;
        }
        state.held.push_back(filed);
        if let Association::Ship(mmsi) = state.association {
            self.feed(mmsi, &filed);
        }
        let state = &mut self.lines[i];
        let tied = matches!(state.association, Association::Ship(_));
        if self
            .rule
            .due(state.last_try_ns, bearing.timestamp_ns, history, tied)
        {
            state.last_try_ns = Some(bearing.timestamp_ns);
            let judgement = self.rule.judge(&self.fleet, history);
            let bases = match self.bearing_basis() {
                Some(basis) => vec![basis],
                // Before there is an estimate, an untied line the Doppler leaves open is
                // judged by the orientations the other lines' bearing tracks agree on.
                None if !tied && judgement.needs_bearings() => {
                    self.scan_bases(line, bearing.timestamp_ns)
                }
                None => Vec::new(),
            };
            let held = &self.lines[i].held;
            let bearings = (!bases.is_empty()).then_some((bases.as_slice(), held));
            let verdict = judgement.decide(&self.rule, &self.fleet, bearings);
            self.settle(i, verdict);
            self.lines[i].open_ships = match self.lines[i].association {
                Association::Ship(mmsi) => vec![mmsi],
                _ => judgement.ships().collect(),
            };
        }
    }

    /// The outcome of line `i`'s association try.
    fn settle(&mut self, i: usize, verdict: Association) {
        let previous = self.lines[i].association;
        // A tied line stays tied until a try says otherwise (another ship, or none).
        if previous == verdict
            || (matches!(previous, Association::Ship(_))
                && matches!(verdict, Association::Pending | Association::Ambiguous))
        {
            return;
        }
        if let Association::Ship(old) = previous {
            self.detach(self.lines[i].id, old);
            self.stats.lines_detached += 1;
        }
        self.lines[i].association = verdict;
        for (a, up) in [(previous, false), (verdict, true)] {
            let counter = match a {
                Association::NoShip => &mut self.stats.lines_without_ship,
                Association::Ambiguous => &mut self.stats.lines_ambiguous,
                _ => continue,
            };
            *counter = if up {
                *counter + 1
            } else {
                counter.saturating_sub(1)
            };
        }
        let Association::Ship(mmsi) = verdict else {
            return;
        };
        self.stats.lines_associated += 1;
        let line = self.lines[i].id;
        let mut lines = match self.fits.iter().position(|f| f.mmsi == mmsi) {
            Some(k) => self.fits.swap_remove(k).lines,
            None => Vec::new(),
        };
        lines.push(line);
        if let Ok(fit) = self.ship_fit(mmsi, lines) {
            self.fits.push(fit);
        }
    }

    /// Takes `line` out of ship `mmsi`'s fit (rebuilt over its other lines, or gone).
    fn detach(&mut self, line: u32, mmsi: u32) {
        let Some(k) = self.fits.iter().position(|f| f.mmsi == mmsi) else {
            return;
        };
        let mut lines = self.fits.swap_remove(k).lines;
        lines.retain(|&l| l != line);
        if !lines.is_empty() {
            if let Ok(fit) = self.ship_fit(mmsi, lines) {
                self.fits.push(fit);
            }
        }
    }

    /// A new fit of ship `mmsi` over `lines`, fed its whole track and every held bearing of
    /// those lines in time order.
    fn ship_fit(&mut self, mmsi: u32, lines: Vec<u32>) -> Result<ShipFit, OrientationError> {
        let (fit, fed) = self.ship_fit_between(mmsi, lines, i64::MIN, i64::MAX)?;
        self.stats.bearings_refed += fed as u64;
        Ok(fit)
    }

    /// A new fit of ship `mmsi` over `lines`, fed its whole track and the held bearings
    /// of those lines from `from_ns` to before `to_ns`, and how many bearings that was.
    fn ship_fit_between(
        &mut self,
        mmsi: u32,
        lines: Vec<u32>,
        from_ns: i64,
        to_ns: i64,
    ) -> Result<(ShipFit, usize), OrientationError> {
        let mut config = self.config.clone();
        config.bearing.frequencies_hz = lines
            .iter()
            .filter_map(|id| self.lines.iter().find(|l| l.id == *id))
            .map(|l| l.nominal_hz)
            .collect::<Vec<f64>>()
            .into();
        // A ship with its own GPS keeps `orientation.source_offset_m` and its sigma.
        if let Some(ship) = self.fleet.ship(mmsi).filter(|s| s.class != ShipClass::Gps) {
            let (arm, origin) = ship.source_offset_m(self.fleet.config());
            config.orientation.source_offset_m = arm;
            config.orientation.source_offset_sigma_m = match origin {
                OffsetOrigin::Configured => [0.0, 0.0],
                OffsetOrigin::Dimensions => DIMENSIONS_ARM_SIGMA_M,
                OffsetOrigin::Global | OffsetOrigin::Unknown => {
                    self.config.orientation.source_offset_sigma_m
                }
            };
            if ship.class != ShipClass::Gps {
                let ais = crate::ships::AIS_POSITION_SIGMA_M / 2.0;
                config.orientation.gps_sigma_m = config.orientation.gps_sigma_m.max(ais);
            }
        }
        let mut fit = ShipFit {
            mmsi,
            lines,
            // The line chain steers MUSIC at each line's own tracked frequency, Doppler
            // and all, so its xi carries no Doppler scaling for the fit to model (the
            // configured-tonal chain steers at the nominal frequency, and the fit's
            // Doppler term undoes that: here it put a tanker 0.7 deg and 0.8 s off).
            estimator: SineEstimator::with_terms(&config, LINE_CHAIN_TERMS)?,
            last_fix_ns: None,
            estimate: None,
            first_ns: i64::MAX,
            last_ns: i64::MIN,
            arm_forward_sigma_m: config.orientation.source_offset_sigma_m[0],
            lag_window_s: config.orientation.lag_window_s,
            solved: None,
        };
        let mut held: Vec<Bearing> = self
            .lines
            .iter()
            .filter(|l| fit.lines.contains(&l.id))
            .flat_map(|l| l.held.iter().copied())
            .filter(|b| (from_ns..to_ns).contains(&b.timestamp_ns))
            .collect();
        held.sort_by_key(|b| b.timestamp_ns);
        for b in &held {
            feed_fit(&self.fleet, &mut fit, b);
        }
        Ok((fit, held.len()))
    }

    /// Gives `bearing` to ship `mmsi`'s fit.
    fn feed(&mut self, mmsi: u32, bearing: &Bearing) {
        if let Some(fit) = self.fits.iter_mut().find(|f| f.mmsi == mmsi) {
            feed_fit(&self.fleet, fit, bearing);
            self.stats.bearings_fitted += 1;
        }
    }

    /// Ends what has gone quiet (every [`RETIRE_EVERY_S`] of the acquisition clock):
    /// ships' fits without a bearing for [`PASS_END_S`] become passes (their solution
    /// kept, the fit and its lines dropped), lines without a ship end, and ships silent
    /// for [`SHIP_STALE_S`] without a fit leave the fleet. Memory stays bounded however
    /// long the traffic goes on.
    fn retire(&mut self, now_ns: i64) {
        let every = (RETIRE_EVERY_S * 1e9) as i64;
        if self.last_retire_ns.is_some_and(|t| now_ns - t < every) {
            return;
        }
        self.last_retire_ns = Some(now_ns);
        let end = now_ns - (PASS_END_S * 1e9) as i64;
        let mut k = 0;
        while k < self.fits.len() {
            if self.fits[k].last_ns >= end {
                k += 1;
                continue;
            }
            let fit = self.fits.swap_remove(k);
            self.end_fit(fit);
        }
        let before = self.lines.len();
        self.lines
            .retain(|l| l.last_ns >= end || matches!(l.association, Association::Ship(_)));
        self.stats.lines_ended += (before - self.lines.len()) as u64;
        let fitted: Vec<u32> = self.fits.iter().map(|f| f.mmsi).collect();
        let stale = now_ns - (SHIP_STALE_S * 1e9) as i64;
        self.stats.ships_retired += self.fleet.retire(stale, &fitted) as u64;
    }

    /// Freezes `fit` into its pass (if it has a solution) and drops its lines; a fit
    /// across a turn found inside the fits (`cut`) into two passes, cut there.
    fn end_fit(&mut self, mut fit: ShipFit) {
        let at = self.cut.and_then(|c| c.at_ns);
        let pieces = at
            .filter(|&at| cut::straddles(fit.first_ns, fit.last_ns, at))
            .and_then(|at| self.pieces(fit.mmsi, &fit.lines, at));
        self.stats.passes_cut += u64::from(pieces.is_some());
        let timed = pieces.unwrap_or_else(|| {
            let solution = solve_fit(&self.fleet, &mut fit, self.keep_solves);
            self.stats.passes_unsolved += u64::from(solution.is_none());
            let whole = solution.map(|solution| TimedSolution {
                first_ns: fit.first_ns,
                last_ns: fit.last_ns,
                solution,
            });
            whole.into_iter().collect()
        });
        for timed in timed {
            self.push_pass(Pass {
                mmsi: fit.mmsi,
                lines: fit.lines.clone(),
                timed,
            });
        }
        self.lines.retain(|l| !fit.lines.contains(&l.id));
    }

    fn push_pass(&mut self, pass: Pass) {
        if self.passes.len() == MAX_PASSES {
            self.passes.pop_front();
            self.stats.passes_dropped += 1;
        }
        self.passes.push_back(pass);
        self.stats.passes += 1;
    }

    /// The passes ended so far, oldest first.
    pub fn passes(&self) -> impl Iterator<Item = &Pass> {
        self.passes.iter()
    }

    /// Refits every ship going on (`solve_fit`: those whose fits were given a bearing or a
    /// fix since their last solve; the others' solves are kept) and combines them with the
    /// ended passes at the one clock offset they share; where the passes show a turn of
    /// the array, over those after it. None before a ship has an estimate.
    pub fn estimate(&mut self) -> Option<TrafficEstimate> {
        let ended: Vec<TimedSolution> = self.passes.iter().map(|p| p.timed).collect();
        // The fits going on that have a solution: (fit index, solution).
        let mut going: Vec<(usize, TimedSolution)> = Vec::new();
        for (k, fit) in self.fits.iter_mut().enumerate() {
            if let Some(solution) = solve_fit(&self.fleet, fit, self.keep_solves) {
                let timed = TimedSolution {
                    first_ns: fit.first_ns,
                    last_ns: fit.last_ns,
                    solution,
                };
                going.push((k, timed));
            }
        }
        let whole: Vec<TimedSolution> = ended
            .iter()
            .copied()
            .chain(going.iter().map(|g| g.1))
            .collect();
        let mut change = detect_change(&whole);
        // A turn while ships were heard: the fits across it cut there (`cut`). Where the
        // whole fits show none, the turn reported last is looked for there (its cut kept
        // while it shows the turn), and else kept at its split while that shows it
        // (`change::change_kept`): fits going on across it mix both sides more as they
        // grow.
        let mut cut: Vec<cut::Pieces> = Vec::new();
        let newest_ns = self.fits.iter().map(|f| f.last_ns).max().unwrap_or(0);
        let found = match change.or(self.last_change) {
            Some(c) => self.turn_inside(&c, &whole, &ended, &going, newest_ns),
            // No turn: no cut (the time of the last search kept, which paces them).
            None => {
                self.cut = self.cut.map(|c| cut::Cut { at_ns: None, ..c });
                None
            }
        };
        match found {
            Some((inside, pieces)) => {
                change = Some(inside);
                cut = pieces;
            }
            None if change.is_none() => {
                change = self
                    .last_change
                    .and_then(|c| change::change_kept(&whole, &c));
            }
            None => {}
        }
        self.last_change = change;
        going.retain(|(k, _)| cut.iter().all(|p| p.fit != *k));
        // The ended passes and the pieces of fits cut (neither measured again), then the
        // fits going on whole.
        let timed: Vec<TimedSolution> = ended
            .iter()
            .copied()
            .chain(cut.iter().flat_map(|p| p.solutions.iter().copied()))
            .chain(going.iter().map(|g| g.1))
            .collect();
        let fixed = timed.len() - going.len();
        let owners: Vec<usize> = going.iter().map(|g| g.0).collect();
        // Since a change, only what came after: the array as it lies now, at the clock
        // offset the side before knows too.
        let current: Vec<(usize, &TimedSolution)> = timed
            .iter()
            .enumerate()
            .filter(|(_, t)| change.is_none_or(|c| c.is_after(t)))
            .collect();
        let mut solutions: Vec<ShipSolution> = current.iter().map(|(_, t)| t.solution).collect();
        let passes = self.passes.len();
        // The fit of each solution combined (None: an ended pass or a piece, not measured
        // again).
        let fit_of: Vec<Option<usize>> = current
            .iter()
            .map(|(i, _)| i.checked_sub(fixed).map(|j| owners[j]))
            .collect();
        let fits = &self.fits;
        let prior = change.and_then(|c| change::lag_before(&c, &timed));
        let joint = combine_relinearised(&mut solutions, prior, |i, lag| {
            // On a copy: the fit's own state (where its next refit starts) stays as its
            // solve left it, so that a kept solve and a new one give the same estimates.
            let mut probe = fits[fit_of[i]?].estimator.clone();
            held_fit(&mut probe, lag)
        })?;
        let in_joint = |index: usize| {
            current
                .iter()
                .position(|(i, _)| *i == index)
                .and_then(|j| joint.included.get(j).copied())
                .unwrap_or(false)
        };
        let mut ships: Vec<ShipEstimate> = owners
            .iter()
            .enumerate()
            .filter_map(|(j, &k)| {
                let fit = &self.fits[k];
                Some(ShipEstimate {
                    mmsi: fit.mmsi,
                    lines: fit.lines.clone(),
                    estimate: fit.estimate.clone()?,
                    // Its Gaussian's mean at the joint's lag: its valley where the
                    // joint's lag stands for (`ShipSolution::fit_lag_at`), measured again
                    // there when far.
                    orientation_at_common_lag_deg: current
                        .iter()
                        .position(|(i, _)| *i == fixed + j)
                        .map_or(timed[fixed + j].solution, |c| solutions[c])
                        .orientation_at(joint.lag_s),
                    in_combination: in_joint(fixed + j),
                })
            })
            .collect();
        // A fit cut at the turn: its whole fit, and its piece since the turn (or before,
        // with none since) in the combination.
        let mut index = ended.len();
        for p in &cut {
            let fit = &self.fits[p.fit];
            let since = p
                .solutions
                .iter()
                .rposition(|t| change.is_none_or(|c| c.is_after(t)));
            let piece = since.unwrap_or(p.solutions.len().saturating_sub(1));
            if let (Some(estimate), Some(t)) = (fit.estimate.clone(), p.solutions.get(piece)) {
                ships.push(ShipEstimate {
                    mmsi: fit.mmsi,
                    lines: fit.lines.clone(),
                    estimate,
                    orientation_at_common_lag_deg: t.solution.orientation_at(joint.lag_s),
                    in_combination: since.is_some() && in_joint(index + piece),
                });
            }
            index += p.solutions.len();
        }
        Some(TrafficEstimate {
            orientation_deg: joint.orientation_deg,
            ci95_deg: [
                joint.orientation_deg - Z95 * joint.sigma_deg,
                joint.orientation_deg + Z95 * joint.sigma_deg,
            ],
            lag_s: joint.lag_s,
            lag_ci95_s: Z95 * joint.sigma_lag_s,
            ships_used: joint.included.iter().filter(|&&k| k).count(),
            ships,
            passes,
            change,
        })
    }
}

/// A ship's fit as a solution: fitted free, then with its lag held [`TRADE_STEP_S`] away,
/// which measures how its orientation trades with the lag (`refit_pair`, whose result
/// the fit keeps until it is given a bearing or a fix, with `keep`).
///
/// On a straight pass a forward error of the lever arm is a lag (the ship is where it was
/// that many metres' sailing earlier): the lag a ship's fit finds is the clock offset
/// only to within the arm's forward sigma over the ship's speed, which the lag's own
/// interval (the fit's, with the arm held) leaves out. It is added here, so that the one
/// clock offset comes from where the ships' valleys cross, not from lags that carry their
/// lever arms.
fn solve_fit(fleet: &Fleet, fit: &mut ShipFit, keep: bool) -> Option<ShipSolution> {
    let refits = match fit.solved.filter(|_| keep) {
        Some(kept) => kept,
        None => {
            let r = refit_pair(fit);
            fit.solved = Some(r);
            r
        }
    }?;
    let middle_ns = fit.first_ns / 2 + fit.last_ns / 2 - (refits.lag_s * 1e9) as i64;
    let speed = fleet
        .ship(fit.mmsi)
        .and_then(|s| s.track.state_at(middle_ns))
        .map_or(0.0, |s| s.velocity_mps[0].hypot(s.velocity_mps[1]));
    let arm_lag_s = fit.arm_forward_sigma_m / speed.max(MIN_ARM_SPEED_MPS);
    let own_lag_s = refits.lag_ci95_s / Z95;
    let sigma_lag_s = own_lag_s.hypot(arm_lag_s);
    // The arm moves the valley along the lag: the slope of the Gaussian is the valley's
    // times the fit's share of the lag's variance (`joint`'s documentation).
    let lag_share = if sigma_lag_s > 0.0 {
        (own_lag_s / sigma_lag_s).powi(2)
    } else {
        1.0
    };
    Some(ShipSolution {
        orientation_deg: refits.orientation_deg,
        sigma_deg: refits.sigma_deg,
        lag_s: refits.lag_s,
        sigma_lag_s,
        slope_deg_per_s: lag_share * refits.slope_deg_per_s,
        lag_share,
    })
}

/// The free fit (into `fit.estimate`) and the one with the lag held [`TRADE_STEP_S`] away.
fn refit_pair(fit: &mut ShipFit) -> Option<Refits> {
    fit.estimator.set_lag_window(None);
    fit.estimator.estimate_into(&mut fit.estimate);
    let e = fit.estimate.as_ref()?;
    let ([lo, hi], p) = (e.ci95_deg?, e.progress?);
    let (alpha, lag) = (e.orientation_deg, e.lag_s);
    // One second later, or earlier where that leaves the lag window.
    let step = if lag + TRADE_STEP_S + 0.01 > fit.lag_window_s[1] {
        -TRADE_STEP_S
    } else {
        TRADE_STEP_S
    };
    // Over the lag the held fit reached (a failed one: no trade measured, 0).
    let slope = held_fit(&mut fit.estimator, lag + step).map_or(0.0, |(held_alpha, held_lag)| {
        let dl = held_lag - lag;
        if dl.abs() > 0.1 {
            crate::base::angle::wrap_deg(held_alpha - alpha) / dl
        } else {
            0.0
        }
    });
    Some(Refits {
        orientation_deg: alpha,
        sigma_deg: 0.5 * (hi - lo) / Z95,
        lag_s: lag,
        lag_ci95_s: p.lag_ci95_s,
        slope_deg_per_s: slope,
    })
}

/// `estimator`'s orientation with its lag held at `lag_s`, and the lag that fit reached
/// (the lag window's edge where `lag_s` lies beyond it); its window open again after.
fn held_fit(estimator: &mut SineEstimator, lag_s: f64) -> Option<(f64, f64)> {
    let mut held = None;
    estimator.set_lag_window(Some([lag_s - 0.01, lag_s + 0.01]));
    estimator.estimate_into(&mut held);
    estimator.set_lag_window(None);
    held.map(|h| (h.orientation_deg, h.lag_s))
}

/// Brings `fit` up to its ship's newest fix, then gives it `bearing`.
fn feed_fit(fleet: &Fleet, fit: &mut ShipFit, bearing: &Bearing) {
    fit.solved = None;
    fit.first_ns = fit.first_ns.min(bearing.timestamp_ns);
    fit.last_ns = fit.last_ns.max(bearing.timestamp_ns);
    if let Some(ship) = fleet.ship(fit.mmsi) {
        let last = fit.last_fix_ns;
        let new = ship
            .track
            .fixes()
            .rev()
            .take_while(|f| last.is_none_or(|t| f.timestamp_ns > t))
            .count();
        for f in ship.track.fixes().skip(ship.track.len() - new) {
            fit.estimator.add_fix(*f);
            fit.last_fix_ns = Some(f.timestamp_ns);
        }
    }
    fit.estimator.add_bearing(bearing);
}
