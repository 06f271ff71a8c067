//! `OrientationEstimator`: pairing, per-frequency surfaces, side handling and the
//! combination over frequencies (paper sections 1, 4 and 5).

use serde::{Deserialize, Serialize};

use super::closed_form::orientation_deg;
use super::fit::FrequencyRecord;
use super::pairing::{FrequencyPairing, FrequencyPairingStats};
use super::sine::SineEstimator;
use super::surface::DeltaSurface;
use super::OrientationError;
use crate::base::fix::LocalFix;
use crate::bearing::Bearing;
use crate::config::{BearingConfig, Config, Method, OrientationConfig, Side};

/// How the per-frequency orientations are combined.
pub const COMBINATION: &str = "circular mean of per-frequency orientations (paper section 5)";

/// Bearings are kept this long behind the newest one, beyond the lag span, so that a fix
/// arriving somewhat after its bearings (live) still finds them.
const RETENTION_SLACK_NS: i64 = 30_000_000_000;

/// One formed pair: the calibration record.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pair {
    pub fix_time_ns: i64,
    pub bearing_time_ns: i64,
    /// k, update periods.
    pub lag_updates: i64,
    pub x_m: f64,
    pub y_m: f64,
    pub xi: f64,
    /// eps used in the reported surface: +1 right of n, -1 left.
    pub side: i8,
}

/// The best cell of one frequency.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrequencyEstimate {
    pub frequency_hz: f64,
    /// alpha, degrees clockwise from North in (-180, 180].
    pub orientation_deg: f64,
    pub u: f64,
    pub v: f64,
    pub lag_updates: i64,
    pub lag_s: f64,
    pub eta: f64,
    /// 2 asin(Delta / 2) of the best cell, degrees.
    pub delta_deg: f64,
    /// Pairs included in the best cell.
    pub pairs: u64,
    /// Pairs of that lag excluded from the best cell (|xi / eta| > 1).
    pub excluded: u64,
    /// Right or Left as configured; for auto, Right or Left when every pair of the best
    /// lag was labelled so, Auto when they are mixed. Sine: Right or Left when every
    /// bearing used lies on that side of the fitted n, Auto when they are mixed.
    pub side: Side,
    /// 95% interval of orientation_deg, degrees (lo may be below -180 or hi above 180
    /// near the wrap). Sine method only: the paper's cell has no interval.
    pub ci95_deg: Option<[f64; 2]>,
    /// eta within [orientation.eta_min, eta_max] (always so for the paper's grid).
    pub eta_in_range: bool,
    /// In the combined estimate (sine: false when this frequency disagreed with the
    /// others beyond their uncertainties; the paper keeps every frequency).
    pub in_combination: bool,
}

/// The combined estimate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// Circular mean of the per-frequency orientations, degrees in (-180, 180].
    pub orientation_deg: f64,
    pub u: f64,
    pub v: f64,
    /// Plain means over the frequencies with an estimate.
    pub lag_s: f64,
    pub eta: f64,
    pub delta_deg: f64,
    /// Sum of the per-frequency best-cell pairs.
    pub pairs: u64,
    /// How the frequencies were combined (a constant: borrowed, never allocated).
    pub combination: std::borrow::Cow<'static, str>,
    pub per_frequency: Vec<FrequencyEstimate>,
    /// The estimator that made it.
    pub method: Method,
    /// 95% interval of orientation_deg, degrees. Sine: from the fit's covariance (see
    /// `sine::uncertainty`); paper: Student's t on the spread of the per-frequency
    /// orientations (None with one frequency).
    pub ci95_deg: Option<[f64; 2]>,
}

impl Estimate {
    /// A blank estimate with room for `frequencies`, for the `*_into` refreshers to fill.
    pub fn empty(method: Method, combination: &'static str, frequencies: usize) -> Estimate {
        Estimate {
            orientation_deg: 0.0,
            u: 0.0,
            v: 1.0,
            lag_s: 0.0,
            eta: 0.0,
            delta_deg: 0.0,
            pairs: 0,
            combination: std::borrow::Cow::Borrowed(combination),
            per_frequency: Vec::with_capacity(frequencies),
            method,
            ci95_deg: None,
        }
    }
}

/// Counts of everything received, skipped or lost.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PairingStats {
    /// Fixes accepted.
    pub fixes: u64,
    /// Fixes skipped: older than the previous fix.
    pub fixes_out_of_order: u64,
    /// Fixes skipped: same timestamp as the previous fix.
    pub fixes_duplicate: u64,
    /// Fixes skipped: non-finite position.
    pub fixes_invalid: u64,
    /// Fixes that came after some of the bearings they needed had left the buffer (the
    /// lost cells are counted per frequency in `cells_too_late`).
    pub fixes_too_late: u64,
    /// Bearings of a frequency that is not configured.
    pub bearings_unknown_frequency: u64,
    /// The sine method's counts (tracks, dropped bearings); zero with the paper's.
    pub sine: super::sine::SineStats,
    /// In config order.
    pub per_frequency: Vec<FrequencyPairingStats>,
}

/// A ready pair [`OrientationEstimator::add_pair`] cannot take.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PairError {
    #[error("frequency index {index} is not below the {frequencies} configured frequencies")]
    Frequency { index: usize, frequencies: usize },
    #[error("lag {lag_updates} updates is not in the configured lag grid")]
    Lag { lag_updates: i64 },
    #[error("the pair's position or bearing is not finite")]
    NonFinite,
}

/// A pair just formed, for a caller that records them (the daemon's journal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewPair {
    pub frequency_index: usize,
    pub lag_index: usize,
    pub pair: Pair,
}

/// The estimator over all configured frequencies (config order).
#[derive(Debug, Clone)]
pub struct OrientationEstimator {
    lags: Vec<i64>,
    etas: Vec<f64>,
    update_s: f64,
    frequencies_hz: Vec<f64>,
    pairing: Vec<FrequencyPairing>,
    records: Vec<FrequencyRecord>,
    last_fix_ns: Option<i64>,
    stats: PairingStats,
    /// Pairs formed since the last [`Self::drain_new_pairs`], when collected.
    new_pairs: Vec<NewPair>,
    collect_new_pairs: bool,
    /// The sine-space fit, when `orientation.method = "sine"`: it takes every bearing and
    /// fix too and makes the estimate; the pairing above still runs for the journal (a
    /// restarted daemon rebuilds both from the pairs) and its counters.
    sine: Option<Box<SineEstimator>>,
}

fn invalid(key: &'static str, message: String) -> OrientationError {
    OrientationError::Invalid { key, message }
}

impl OrientationEstimator {
    /// An estimator for bearings measured at the origin of the fixes (the paper's point
    /// array).
    pub fn new(
        orientation: &OrientationConfig,
        bearing: &BearingConfig,
    ) -> Result<Self, OrientationError> {
        Self::with_bearing_origin(orientation, bearing, 0.0)
    }

    /// The estimator of a config: `orientation.method` chooses the sine-space fit or the
    /// paper's; bearings referred from the subarray centre to sensor 0 when
    /// `orientation.bearings_from_subarray_centre` is set.
    pub fn from_config(config: &Config) -> Result<Self, OrientationError> {
        let mut e = Self::with_bearing_origin(
            &config.orientation,
            &config.bearing,
            config.bearing_origin_m(),
        )?;
        if config.orientation.method == Method::Sine {
            e.sine = Some(Box::new(SineEstimator::from_config(config)?));
        }
        Ok(e)
    }

    /// The method making the estimate.
    pub fn method(&self) -> Method {
        if self.sine.is_some() {
            Method::Sine
        } else {
            Method::Paper
        }
    }

    /// The sine-space fit, with `method = "sine"`.
    pub fn sine(&self) -> Option<&SineEstimator> {
        self.sine.as_deref()
    }

    /// An estimator for bearings measured `bearing_origin_m` along n from the origin of
    /// the fixes.
    pub fn with_bearing_origin(
        orientation: &OrientationConfig,
        bearing: &BearingConfig,
        bearing_origin_m: f64,
    ) -> Result<Self, OrientationError> {
        let o = orientation;
        if !(bearing_origin_m.is_finite() && bearing_origin_m >= 0.0) {
            return Err(invalid(
                "array.spacing_m",
                format!("bearing origin {bearing_origin_m} m is not a finite distance"),
            ));
        }
        // Checked before lags_updates()/etas() are called: they assume a valid grid.
        if o.lag_step_updates <= 0 || o.lag_max_updates < o.lag_min_updates {
            return Err(invalid(
                "orientation.lag_step_updates",
                format!(
                    "lags {}..={} by {} is not a grid",
                    o.lag_min_updates, o.lag_max_updates, o.lag_step_updates
                ),
            ));
        }
        // unsigned_abs: i64::MIN.abs() would overflow; the subtraction below is then safe.
        if o.lag_min_updates.unsigned_abs() > 1_000_000
            || o.lag_max_updates.unsigned_abs() > 1_000_000
            || (o.lag_max_updates - o.lag_min_updates) / o.lag_step_updates > 1000
        {
            return Err(invalid(
                "orientation.lag_max_updates",
                "more than 1000 lags in the grid, or lags beyond 1e6 updates".into(),
            ));
        }
        let eta_ok = o.eta_step.is_finite()
            && o.eta_step > 0.0
            && o.eta_min.is_finite()
            && o.eta_min > 0.0
            && o.eta_max.is_finite()
            && o.eta_max >= o.eta_min
            && (o.eta_max - o.eta_min) / o.eta_step <= 100_000.0;
        if !eta_ok {
            return Err(invalid(
                "orientation.eta_step",
                format!(
                    "etas {} down to {} by {} is not a grid of positive values (<= 100000)",
                    o.eta_max, o.eta_min, o.eta_step
                ),
            ));
        }
        if !(bearing.update_s.is_finite() && bearing.update_s > 0.0 && bearing.update_s <= 1e6) {
            return Err(invalid(
                "bearing.update_s",
                format!("{} is not a positive duration (<= 1e6 s)", bearing.update_s),
            ));
        }
        if bearing.frequencies_hz.is_empty() {
            return Err(invalid(
                "bearing.frequencies_hz",
                "lists no frequency".into(),
            ));
        }
        for (i, &f) in bearing.frequencies_hz.iter().enumerate() {
            if !(f.is_finite() && f > 0.0) || bearing.frequencies_hz[..i].contains(&f) {
                return Err(invalid(
                    "bearing.frequencies_hz",
                    format!("entry {i} ({f}) is not a distinct positive frequency"),
                ));
            }
        }
        let lags = o.lags_updates();
        let etas = o.etas();
        // update_ns <= 1e15 fits, but k U need not (1e6 updates of 1e6 s is 1e21 ns).
        let update_ns = (bearing.update_s * 1e9).round() as i64;
        let too_long = || {
            invalid(
                "orientation.lag_max_updates",
                format!(
                    "lags {}..={} of {} s do not fit in i64 nanoseconds",
                    o.lag_min_updates, o.lag_max_updates, bearing.update_s
                ),
            )
        };
        let lag_offsets_ns = lags
            .iter()
            .map(|&k| k.checked_mul(update_ns))
            .collect::<Option<Vec<i64>>>()
            .ok_or_else(too_long)?;
        // Bearings are kept only as long as a fix could still need them.
        let retention_ns = (o.lag_max_updates - o.lag_min_updates + 2)
            .checked_mul(update_ns)
            .and_then(|span| span.checked_add(RETENTION_SLACK_NS))
            .ok_or_else(too_long)?;
        let frequencies_hz = bearing.frequencies_hz.clone();
        let pairing: Vec<_> = frequencies_hz
            .iter()
            .map(|&f| FrequencyPairing::new(f, lag_offsets_ns.clone(), update_ns / 2, retention_ns))
            .collect();
        let records = frequencies_hz
            .iter()
            .map(|_| FrequencyRecord::new(&lags, &etas, o.side, bearing_origin_m, o.pairs_kept))
            .collect();
        let stats = PairingStats {
            per_frequency: pairing.iter().map(|p| *p.stats()).collect(),
            ..Default::default()
        };
        Ok(OrientationEstimator {
            lags,
            etas,
            update_s: bearing.update_s,
            frequencies_hz,
            pairing,
            records,
            last_fix_ns: None,
            stats,
            new_pairs: Vec::new(),
            collect_new_pairs: false,
            sine: None,
        })
    }

    /// From now on keep every pair formed until [`Self::drain_new_pairs`] takes it.
    pub fn collect_new_pairs(&mut self) {
        self.collect_new_pairs = true;
        // One call forms at most one pair per lag for each fix it completes; this covers
        // the usual case without growing.
        self.new_pairs
            .reserve(4 * self.lags.len() * self.frequencies_hz.len());
    }

    /// The pairs formed since the last call, in formation order (none unless
    /// [`Self::collect_new_pairs`] was called).
    pub fn drain_new_pairs(&mut self) -> std::vec::Drain<'_, NewPair> {
        self.new_pairs.drain(..)
    }

    /// Adds a fix (fixes in time order; an older or repeated one is skipped and counted).
    /// Returns the number of pairs it completed over all frequencies.
    pub fn add_fix(&mut self, fix: LocalFix) -> usize {
        if !(fix.x_m.is_finite() && fix.y_m.is_finite()) {
            self.stats.fixes_invalid += 1;
            return 0;
        }
        match self.last_fix_ns {
            Some(last) if fix.timestamp_ns < last => {
                self.stats.fixes_out_of_order += 1;
                return 0;
            }
            Some(last) if fix.timestamp_ns == last => {
                self.stats.fixes_duplicate += 1;
                return 0;
            }
            _ => {}
        }
        self.last_fix_ns = Some(fix.timestamp_ns);
        self.stats.fixes += 1;
        if let Some(sine) = self.sine.as_mut() {
            sine.add_fix(&fix);
            self.stats.sine = *sine.stats();
        }
        let mut formed = 0;
        let mut too_late = false;
        for i in 0..self.pairing.len() {
            let (Some(pairing), Some(record)) = (self.pairing.get_mut(i), self.records.get_mut(i))
            else {
                continue;
            };
            let (collect, new_pairs) = (self.collect_new_pairs, &mut self.new_pairs);
            let outcome = pairing.add_fix(fix.timestamp_ns, fix.x_m, fix.y_m, &mut |m| {
                keep(record, m, i, collect, new_pairs)
            });
            formed += outcome.pairs;
            too_late |= outcome.cells_too_late > 0;
            self.refresh_stats(i);
        }
        if too_late {
            self.stats.fixes_too_late += 1;
        }
        formed
    }

    /// Adds a bearing (each frequency's bearings in time order). Returns the number of
    /// pairs it completed; a bearing of an unconfigured frequency is counted and ignored.
    pub fn add_bearing(&mut self, bearing: &Bearing) -> usize {
        let f = bearing.frequency_hz;
        let Some(i) = self
            .frequencies_hz
            .iter()
            .position(|&c| (c - f).abs() <= 1e-9 * c)
        else {
            self.stats.bearings_unknown_frequency += 1;
            return 0;
        };
        let (Some(pairing), Some(record)) = (self.pairing.get_mut(i), self.records.get_mut(i))
        else {
            return 0;
        };
        let (collect, new_pairs) = (self.collect_new_pairs, &mut self.new_pairs);
        let formed = pairing.add_bearing(bearing.timestamp_ns, bearing.xi, &mut |m| {
            keep(record, m, i, collect, new_pairs)
        });
        if let Some(sine) = self.sine.as_mut() {
            sine.add_bearing(i, bearing);
            self.stats.sine = *sine.stats();
        }
        self.refresh_stats(i);
        formed
    }

    fn refresh_stats(&mut self, i: usize) {
        if let (Some(slot), Some(p), Some(r)) = (
            self.stats.per_frequency.get_mut(i),
            self.pairing.get(i),
            self.records.get(i),
        ) {
            *slot = *p.stats();
            slot.side_rebuilds = r.side_rebuilds();
        }
    }

    /// Adds a pair formed earlier, by this configuration (a journal being reloaded): it
    /// enters frequency `frequency_index`'s record and surfaces as when it was formed. The
    /// pairing state (bearing buffer, waiting fixes) and its counts are untouched, and the
    /// side is decided again (the configured one, or the auto labelling), so pairs re-added
    /// in their formation order rebuild the same surfaces and the same estimate.
    pub fn add_pair(&mut self, frequency_index: usize, pair: &Pair) -> Result<(), PairError> {
        let frequencies = self.records.len();
        let record = self
            .records
            .get_mut(frequency_index)
            .ok_or(PairError::Frequency {
                index: frequency_index,
                frequencies,
            })?;
        let lag_index = self
            .lags
            .iter()
            .position(|&k| k == pair.lag_updates)
            .ok_or(PairError::Lag {
                lag_updates: pair.lag_updates,
            })?;
        if !(pair.x_m.is_finite() && pair.y_m.is_finite() && pair.xi.is_finite()) {
            return Err(PairError::NonFinite);
        }
        if let Some(sine) = self.sine.as_mut() {
            // The pair holds its fix and its bearing (without the bearing's quality): the
            // sine fit takes each once, the track in time order.
            sine.add_fix(&LocalFix {
                timestamp_ns: pair.fix_time_ns,
                x_m: pair.x_m,
                y_m: pair.y_m,
            });
            sine.restore_bearing(frequency_index, pair.bearing_time_ns, pair.xi);
        }
        record.add(super::pairing::Matched {
            fix_time_ns: pair.fix_time_ns,
            bearing_time_ns: pair.bearing_time_ns,
            lag_index,
            x_m: pair.x_m,
            y_m: pair.y_m,
            xi: pair.xi,
        });
        if let Some(slot) = self.stats.per_frequency.get_mut(frequency_index) {
            slot.side_rebuilds = record.side_rebuilds();
        }
        Ok(())
    }

    /// Pairs over all frequencies: formed here or added with [`Self::add_pair`] (kept in
    /// memory or not).
    pub fn pair_count(&self) -> u64 {
        self.records.iter().map(|r| r.pairs_formed()).sum()
    }

    /// The index of `lag_updates` in the lag grid.
    pub fn lag_index(&self, lag_updates: i64) -> Option<usize> {
        self.lags.iter().position(|&k| k == lag_updates)
    }

    /// The configured frequencies, Hz, in config order (the index of the accessors).
    pub fn frequencies_hz(&self) -> &[f64] {
        &self.frequencies_hz
    }

    /// The best cell of frequency `i` (config order), once a cell holds >= 2 pairs.
    pub fn frequency_estimate(&self, i: usize) -> Option<FrequencyEstimate> {
        let record = self.records.get(i)?;
        let surface = record.surface();
        let (li, ei) = surface.best()?;
        let sol = surface.solution(li, ei)?;
        let lag_updates = *self.lags.get(li)?;
        Some(FrequencyEstimate {
            frequency_hz: *self.frequencies_hz.get(i)?,
            orientation_deg: sol.orientation_deg,
            u: sol.u,
            v: sol.v,
            lag_updates,
            lag_s: lag_updates as f64 * self.update_s,
            eta: *self.etas.get(ei)?,
            delta_deg: sol.delta_deg,
            pairs: sol.pairs,
            excluded: surface.excluded(li, ei),
            side: record.reported_side(li),
            ci95_deg: None,
            eta_in_range: true,
            in_combination: true,
        })
    }

    /// All frequencies with an estimate, combined (paper section 5; the sine method
    /// refits first if bearings came since its last fit).
    pub fn estimate(&mut self) -> Option<Estimate> {
        let mut out = None;
        self.estimate_into(&mut out);
        out
    }

    /// [`Self::estimate`] into `out`, reusing its per-frequency list: once `out` has held
    /// an estimate of every frequency, refreshing it allocates nothing (the daemon does
    /// this after every refinement).
    pub fn estimate_into(&mut self, out: &mut Option<Estimate>) {
        if let Some(sine) = self.sine.as_mut() {
            sine.refit();
            self.stats.sine = *sine.stats();
            return sine.estimate_into(out);
        }
        self.paper_estimate_into(out);
    }

    /// The paper's estimate (whatever the method), into `out`.
    pub fn paper_estimate_into(&self, out: &mut Option<Estimate>) {
        let mut e = out
            .take()
            .unwrap_or_else(|| Estimate::empty(Method::Paper, COMBINATION, self.records.len()));
        e.per_frequency.clear();
        e.per_frequency
            .extend((0..self.records.len()).filter_map(|i| self.frequency_estimate(i)));
        if e.per_frequency.is_empty() {
            // No frequency has an estimate yet.
            *out = None;
            return;
        }
        let per_frequency = &e.per_frequency;
        let n = per_frequency.len() as f64;
        let orientation_deg = circular_mean_deg(per_frequency.iter().map(|f| f.orientation_deg));
        let (u, v) = orientation_deg.to_radians().sin_cos();
        let mean = |f: fn(&FrequencyEstimate) -> f64| per_frequency.iter().map(f).sum::<f64>() / n;
        e.lag_s = mean(|f| f.lag_s);
        e.eta = mean(|f| f.eta);
        e.delta_deg = mean(|f| f.delta_deg);
        e.pairs = per_frequency.iter().map(|f| f.pairs).sum();
        e.orientation_deg = orientation_deg;
        e.u = u;
        e.v = v;
        e.combination = std::borrow::Cow::Borrowed(COMBINATION);
        e.method = Method::Paper;
        e.ci95_deg = spread_interval(
            orientation_deg,
            per_frequency.iter().map(|f| f.orientation_deg),
        );
        *out = Some(e);
    }

    /// The reported Delta(k, eta) surface of frequency `i` (A for side = auto).
    ///
    /// # Panics
    /// If `i` is not below the number of configured frequencies (a caller error).
    pub fn surface(&self, i: usize) -> &DeltaSurface {
        self.records[i].surface()
    }

    /// The calibration record of frequency `i`: the first `orientation.pairs_kept` pairs
    /// formed, in formation order.
    ///
    /// # Panics
    /// If `i` is not below the number of configured frequencies (a caller error).
    pub fn pairs(&self, i: usize) -> &[Pair] {
        self.records[i].pairs()
    }

    pub fn stats(&self) -> &PairingStats {
        &self.stats
    }
}

/// Adds a matched cell to its record and, when collecting, to the new pairs.
fn keep(
    record: &mut FrequencyRecord,
    m: super::pairing::Matched,
    frequency_index: usize,
    collect: bool,
    new_pairs: &mut Vec<NewPair>,
) {
    let lag_index = m.lag_index;
    if let Some(pair) = record.add(m) {
        if collect {
            new_pairs.push(NewPair {
                frequency_index,
                lag_index,
                pair,
            });
        }
    }
}

/// Student's t at 97.5% for 1..=10 degrees of freedom.
const T975: [f64; 10] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228,
];

/// The paper's interval: mean +- t s / sqrt(n) over the per-frequency orientations (their
/// differences from `mean` wrapped); None for fewer than two.
fn spread_interval(mean: f64, angles_deg: impl Iterator<Item = f64> + Clone) -> Option<[f64; 2]> {
    let n = angles_deg.clone().count();
    if n < 2 {
        return None;
    }
    let ss: f64 = angles_deg
        .map(|a| crate::base::angle::wrap_deg(a - mean).powi(2))
        .sum();
    let sd = (ss / (n - 1) as f64).sqrt();
    let t = T975
        .get(n - 2)
        .copied()
        .unwrap_or(1.96 + 2.5 / (n - 1) as f64);
    let half = t * sd / (n as f64).sqrt();
    Some([mean - half, mean + half])
}

/// atan2(sum sin, sum cos) of angles in degrees, in (-180, 180]; 0 for no angles.
pub fn circular_mean_deg(angles_deg: impl IntoIterator<Item = f64>) -> f64 {
    let (s, c) = angles_deg.into_iter().fold((0.0, 0.0), |(s, c), a: f64| {
        let (sa, ca) = a.to_radians().sin_cos();
        (s + sa, c + ca)
    });
    orientation_deg(s, c)
}

#[cfg(test)]
mod add_pair_tests {
    use super::*;

    const S: i64 = 1_000_000_000;
    const T0: i64 = 1_700_000_000 * S;

    /// A noiseless run: alpha 40 deg, the ship on a straight line right of n, fixes on the
    /// bearings' times (lag 0), bearings every update (2 s); `after` runs after each update.
    fn feed(
        config: &Config,
        e: &mut OrientationEstimator,
        mut after: impl FnMut(&mut OrientationEstimator),
    ) {
        let (u, v) = 40f64.to_radians().sin_cos();
        for i in 0..60i64 {
            let t = T0 + i * 2 * S;
            // Along n from -900 m to +870 m, 700 m to the right (v x - u y > 0).
            let along = -900.0 + 30.0 * i as f64;
            let (x, y) = (along * u + 700.0 * v, along * v - 700.0 * u);
            let xi = (x * u + y * v) / x.hypot(y);
            for &f in &config.bearing.frequencies_hz {
                e.add_bearing(&Bearing {
                    timestamp_ns: t,
                    frequency_hz: f,
                    xi,
                    peak_over_floor_db: 30.0,
                    eigen_ratio_db: 30.0,
                    snapshots: 16,
                    signal_power: 1.0,
                    other_peaks: Default::default(),
                });
            }
            e.add_fix(LocalFix {
                timestamp_ns: t,
                x_m: x,
                y_m: y,
            });
            after(e);
        }
    }

    fn fed(config: &Config) -> OrientationEstimator {
        let mut e = OrientationEstimator::from_config(config).unwrap();
        feed(config, &mut e, |_| {});
        e
    }

    #[test]
    fn reloaded_pairs_rebuild_the_same_estimate() {
        for side in [Side::Auto, Side::Right] {
            let mut config = Config::default();
            config.orientation.method = Method::Paper;
            config.orientation.side = side;
            config.orientation.bearings_from_subarray_centre = false;
            let mut a = fed(&config);
            let before = a.estimate().unwrap();
            assert!((before.orientation_deg - 40.0).abs() < 1e-6, "{side:?}");
            let mut b = OrientationEstimator::from_config(&config).unwrap();
            for i in 0..config.bearing.frequencies_hz.len() {
                for p in a.pairs(i) {
                    b.add_pair(i, p).unwrap();
                }
            }
            // 60 fixes x 3 frequencies, lags 0..6: fix i pairs with lags up to 59 - i.
            let expected: u64 = 3 * (0..60u64).map(|i| (60 - i).min(7)).sum::<u64>();
            assert_eq!(a.pair_count(), expected);
            assert_eq!(b.pair_count(), expected);
            assert_eq!(b.estimate().unwrap(), before, "{side:?}");
            for i in 0..3 {
                assert_eq!(b.pairs(i), a.pairs(i));
            }
            // Pairing counts stay those of pairing done here (none in b).
            assert_eq!(b.stats().per_frequency[0].pairs, 0);
        }
    }

    #[test]
    fn pairs_beyond_those_kept_still_refine_and_are_collected() {
        for side in [Side::Auto, Side::Right] {
            let mut config = Config::default();
            config.orientation.method = Method::Paper;
            config.orientation.side = side;
            config.orientation.bearings_from_subarray_centre = false;
            let mut all = fed(&config);
            config.orientation.pairs_kept = 50;
            let mut bounded = OrientationEstimator::from_config(&config).unwrap();
            bounded.collect_new_pairs();
            let capacity = bounded.pairs(0).as_ptr();
            // The same run, draining the new pairs after every update as the daemon does.
            let mut drained = vec![Vec::new(); 3];
            feed(&config, &mut bounded, |e| {
                for new in e.drain_new_pairs() {
                    drained[new.frequency_index].push(new.pair);
                }
            });
            assert_eq!(bounded.pair_count(), all.pair_count(), "{side:?}");
            assert_eq!(bounded.estimate(), all.estimate(), "{side:?}");
            for (i, d) in drained.iter().enumerate() {
                assert_eq!(bounded.pairs(i).len(), 50);
                assert_eq!(&d[..50], bounded.pairs(i));
                assert_eq!(d.len() as u64, all.pair_count() / 3);
            }
            // Kept pairs live in the buffer reserved at construction.
            assert_eq!(bounded.pairs(0).as_ptr(), capacity);
        }
    }

    #[test]
    fn a_pair_outside_the_config_is_refused() {
        let config = Config::default();
        let mut e = OrientationEstimator::from_config(&config).unwrap();
        let p = Pair {
            fix_time_ns: T0,
            bearing_time_ns: T0,
            lag_updates: 0,
            x_m: 100.0,
            y_m: 200.0,
            xi: 0.3,
            side: 1,
        };
        assert_eq!(
            e.add_pair(3, &p),
            Err(PairError::Frequency {
                index: 3,
                frequencies: 3
            })
        );
        let late = Pair {
            lag_updates: 7,
            ..p
        };
        assert_eq!(e.add_pair(0, &late), Err(PairError::Lag { lag_updates: 7 }));
        let nan = Pair { xi: f64::NAN, ..p };
        assert_eq!(e.add_pair(0, &nan), Err(PairError::NonFinite));
        assert_eq!(e.pair_count(), 0);
        e.add_pair(1, &p).unwrap();
        assert_eq!(e.pair_count(), 1);
        assert_eq!(e.pairs(1), &[p]);
        assert_eq!(e.lag_index(6), Some(6));
        assert_eq!(e.lag_index(-1), None);
    }
}
