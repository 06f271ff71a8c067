//! One frequency's fit in stages. The lag (the clock offset, of either sign) is found with
//! no prior: a coarse grid over the whole `orientation.lag_window_s`, each lag scored on
//! the bearings the track covers at that lag; then the refinement (`frequency_fit::
//! fit_pass`) within a coarse step of the best, on the one fixed set the track covers at
//! every lag of that narrower range (so that a 60 s window does not drop 30 s of bearings
//! at each end of the run, as one set common to the whole window would). Then the
//! elevation: the constant model, the height model, or both and the choice (`choose`).

use super::combine::CHI2_1_999;
use super::frequency_fit::{
    fit_pass, objective, quantile_abs, residuals, sights, unit, variances, wls, FrequencyFit,
    Model, Settings, MIN_BEARINGS,
};
use super::lag::{grid_best, Elevation};
use super::memory::MemoryModel;
use super::smoothed_track::{Track, EXTEND_S};
use super::workspace::{Stored, Workspace};
use crate::config::{ElevationModel, SourceHeight};

/// Seconds of travel time allowed for beyond the largest lag when deciding which bearings
/// the track covers at every lag of the refinement (6 km at 1500 m/s: farther ships are
/// not heard).
pub const TRAVEL_MARGIN_S: f64 = 4.0;
/// The coarse stage's trims of the largest standardised residuals at each lag (as the
/// refinement's robust start), keeping this fraction.
const COARSE_TRIMS: usize = 3;
const COARSE_KEEP: f64 = 0.8;
/// A coarse lag is scored only when the track covers at least this fraction of the most
/// bearings any lag of the grid has (a handful at the window's edge can fit by chance).
pub(super) const COARSE_MIN_SHARE: f64 = 0.5;
/// The refinement's range, coarse steps either side of the coarse lag: the coarse score
/// (trimmed, on each lag's own bearings) and the refinement's chi-square (robustly
/// weighted, one fixed set) have their minima up to about a step apart (measured: coarse
/// 0 s, refined 2.19 s on a straight pass with a 2 s step), so one step either side
/// could leave the minimum outside.
const REFINE_STEPS: f64 = 2.0;
/// The coarse search over the whole window is repeated once the newest bearing is this
/// fraction of the run (oldest to newest bearing at the last search) past the last search,
/// and on every first fit: about log(n) searches over a run of n bearings rather than n
/// (on the refits between, the refinement starts from the last lag). Early in a run, when
/// an undetermined lag may move far, that is every update or two.
const COARSE_GROWTH: f64 = 0.1;
/// The most lags of the coarse grid (config validation holds it).
pub(super) const MAX_COARSE_LAGS: usize = 1001;

/// The solution the stored shifts were computed at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShiftBasis {
    pub lag_s: f64,
    pub m: [f64; 2],
}

impl ShiftBasis {
    /// Whether shifts computed at `self` still hold at (lag, m): the shift (~5e-4 in xi)
    /// moves by ~1e-6 for 0.1 s of lag or 0.01 deg of alpha.
    fn holds_at(&self, lag_s: f64, m: [f64; 2]) -> bool {
        (self.lag_s - lag_s).abs() < 0.1 && (self.m[0] - m[0]).hypot(self.m[1] - m[1]) < 2e-4
    }
}

/// The trimmed weighted residual per degree of freedom at `lag` over the bearings the
/// track covers there, and their count. `ws.rob` is left with the trim's weights.
#[allow(clippy::too_many_arguments)]
pub(super) fn coarse_score(
    ws: &mut Workspace,
    track: &Track,
    s: &Settings,
    lag: f64,
    n: [f64; 2],
    elevation: Elevation,
    eta: f64,
) -> (f64, usize) {
    let g = &s.geometry;
    ws.rob.iter_mut().for_each(|r| *r = 1.0);
    // Sights and variances of this lag, the rob weights all 1.
    sights(ws, track, g, lag, n, elevation);
    variances(ws, g, s.gps_sigma_m, eta, n);
    for _ in 0..COARSE_TRIMS {
        let Some(w) = wls(ws) else {
            return (f64::INFINITY, 0);
        };
        residuals(ws, w.m);
        let cut = quantile_abs(ws, COARSE_KEEP);
        residuals(ws, w.m);
        for i in 0..ws.xi.len() {
            ws.rob[i] = if ws.tmp[i].abs() <= cut { 1.0 } else { 0.0 };
        }
    }
    let covered = ws.qx.iter().filter(|q| q.is_finite()).count();
    let kept: f64 = (0..ws.xi.len())
        .filter(|&i| ws.qx[i].is_finite())
        .map(|i| ws.rob[i])
        .sum();
    match wls(ws) {
        Some(w) if kept > 2.0 && covered >= MIN_BEARINGS => (w.chi2 / (kept - 2.0), covered),
        _ => (f64::INFINITY, covered),
    }
}

/// The coarse stage: the grid lag of the least trimmed residual per degree of freedom over
/// the whole window, among the lags at which the track covers at least `COARSE_MIN_SHARE`
/// of the most bearings (`ws` holds every bearing). n and the elevation from `prev`.
fn coarse_lag(
    ws: &mut Workspace,
    track: &Track,
    s: &Settings,
    prev: Option<&FrequencyFit>,
) -> Option<f64> {
    let n = prev.map_or([0.0, 0.0], |p| unit(p.m));
    let elevation = prev.map_or(Elevation::Constant(1.0), |p| p.elevation);
    let eta = prev.map_or(1.0, |p| p.eta);
    let (lo, hi, step) = (s.lag_lo_s, s.lag_hi_s, s.lag_step_s);
    let mut score = [(f64::INFINITY, 0usize); MAX_COARSE_LAGS];
    let mut k = 0;
    grid_best(
        |lag| {
            if let Some(slot) = score.get_mut(k) {
                *slot = coarse_score(ws, track, s, lag, n, elevation, eta);
            }
            k += 1;
            0.0
        },
        lo,
        hi,
        step,
    );
    let k = k.min(MAX_COARSE_LAGS);
    let most = score[..k].iter().map(|v| v.1).max()?;
    let need = (COARSE_MIN_SHARE * most as f64).ceil() as usize;
    let mut best: Option<(f64, f64)> = None;
    for (j, &(v, count)) in score[..k].iter().enumerate() {
        if count >= need.max(MIN_BEARINGS) && v.is_finite() && best.is_none_or(|b| v < b.0) {
            best = Some((v, (lo + j as f64 * step).min(hi)));
        }
    }
    best.map(|b| b.1)
}

/// Fits one frequency's bearings (time order) against `track`: the coarse lag, then the
/// refinement near it. With `orientation.elevation = "auto"` the constant model's fit is
/// returned and the height model's goes into `alternative`, both with the evidence
/// (`evidence`); the estimator chooses over all frequencies (`height_chosen`). On entry
/// `alternative` holds the last refit's fit of the model not chosen. `prev` (the last fit) starts n and the elevation, and gives the
/// memory's shifts of the peaks when its lag is near the coarse one; otherwise the fit
/// runs twice, the second time with the shifts of the first. None when fewer than
/// `MIN_BEARINGS` bearings are covered by the track or they do not determine m.
#[allow(clippy::too_many_arguments)]
pub fn fit_frequency(
    bearings: &mut [Stored],
    epoch_ns: i64,
    track: &Track,
    s: &Settings,
    ws: &mut Workspace,
    model: &mut MemoryModel,
    basis: &mut Option<ShiftBasis>,
    prev: Option<&FrequencyFit>,
    alternative: &mut Option<FrequencyFit>,
) -> Option<FrequencyFit> {
    let prev_alternative = alternative.take();
    let prev_alternative = prev_alternative.as_ref();
    let (first, last) = track.span()?;
    let span = [bearings.first()?.t_ns, bearings.last()?.t_ns];
    let recent = prev.filter(|p| {
        let [a, b] = p.coarse_span_ns;
        span[1] >= b && (span[1] - b) as f64 <= COARSE_GROWTH * (b - a) as f64
    });
    let (mut lag0, coarse_span_ns) = match recent {
        Some(p) => (p.lag_s, p.coarse_span_ns),
        None => {
            ws.load(bearings, epoch_ns);
            (coarse_lag(ws, track, s, prev)?, span)
        }
    };
    // Within the window searched: a previous fit's lag may lie outside a window narrowed
    // since (`SineEstimator::set_lag_window`).
    lag0 = lag0.clamp(s.lag_lo_s, s.lag_hi_s);
    let fits = Fits {
        epoch_ns,
        track,
        s,
        prev,
        prev_alternative,
        coarse_span_ns,
        first,
        last,
    };
    // The refinement's minimum on its range's edge (not the lag window's) lies beyond it:
    // the range moves there and the fit runs again. The coarse score's minimum can be
    // farther from the refined one than `REFINE_STEPS` allows: it is scored at eta = 1 and
    // without the memory's shifts (measured 5.5 s apart on a clean three-leg run with the
    // lever arm 10 m off, where the fit stopped on the edge 0.64 deg off).
    let reach = REFINE_STEPS * s.lag_step_s;
    let mut fit = None;
    for _ in 0..=MAX_RECENTRES {
        let window = [
            (lag0 - reach).max(s.lag_lo_s),
            (lag0 + reach).min(s.lag_hi_s),
        ];
        let last_alternative = alternative.take();
        let Some(f) = fits.refine(bearings, ws, model, basis, alternative, lag0, window) else {
            // A moved range that does not fit (too few bearings there) keeps the last
            // range's fit; None when the first range does not fit.
            *alternative = last_alternative;
            return fit;
        };
        fit = Some(f);
        let on_edge = |lag: f64| {
            (window[0] > s.lag_lo_s && lag - window[0] < EDGE_S)
                || (window[1] < s.lag_hi_s && window[1] - lag < EDGE_S)
        };
        // The fit returned, or the other elevation model's (the estimator may choose it).
        let moved_to = [Some(f.lag_s), alternative.as_ref().map(|a| a.lag_s)]
            .into_iter()
            .flatten()
            .find(|&lag| on_edge(lag));
        let Some(to) = moved_to else { break };
        tracing::debug!(
            event = crate::base::events::LAG_RANGE_MOVED,
            lag_s = to,
            from_s = lag0,
            "the refined lag is on its range's edge: the range moves"
        );
        lag0 = to;
    }
    fit
}

/// How many times the refinement's range may move after its minimum (`fit_frequency`).
const MAX_RECENTRES: usize = 4;
/// A refined lag this near its range's edge is on it, seconds (the golden section stops
/// within `lag::LAG_TOLERANCE_S` of it).
const EDGE_S: f64 = 0.02;

/// What one frequency's refinement holds fixed while its range moves.
struct Fits<'a> {
    epoch_ns: i64,
    track: &'a Track,
    s: &'a Settings,
    prev: Option<&'a FrequencyFit>,
    prev_alternative: Option<&'a FrequencyFit>,
    coarse_span_ns: [i64; 2],
    first: f64,
    last: f64,
}

impl Fits<'_> {
    /// The refinement over the lags of `window` from `lag0`.
    #[allow(clippy::too_many_arguments)]
    fn refine(
        &self,
        bearings: &mut [Stored],
        ws: &mut Workspace,
        model: &mut MemoryModel,
        basis: &mut Option<ShiftBasis>,
        alternative: &mut Option<FrequencyFit>,
        lag0: f64,
        window: [f64; 2],
    ) -> Option<FrequencyFit> {
        let Fits {
            epoch_ns,
            track,
            s,
            prev,
            prev_alternative,
            coarse_span_ns,
            first,
            last,
        } = *self;
        // A fit of the model not returned is this window's alone.
        *alternative = None;
        let to_s = |t_ns: i64| (t_ns - epoch_ns) as f64 * 1e-9;
        let reach = REFINE_STEPS * s.lag_step_s;
        // The bearings the track covers at every lag of the window: one fixed set, so that
        // the residuals of its lags compare.
        let start = first - EXTEND_S;
        let lo = bearings.partition_point(|b| to_s(b.t_ns) - window[1] - TRAVEL_MARGIN_S < start);
        let hi = bearings.partition_point(|b| to_s(b.t_ns) - window[0] <= last);
        if hi < lo + MIN_BEARINGS {
            return None;
        }
        let prev = prev.filter(|p| (p.lag_s - lag0).abs() <= reach);
        // Shifts of another basis are stale for every bearing, held or not (a later range
        // may hold those outside this one).
        if basis.is_none() || prev.is_none() {
            bearings.iter_mut().for_each(|b| b.shift = f64::NAN);
            *basis = None;
        }
        let held = &mut bearings[lo..hi];
        ws.load(held, epoch_ns);
        let models = models(s);
        let start = match prev {
            Some(p) => *p,
            None => fit_pass(ws, track, s, None, lag0, window, models.0, false)?,
        };
        // Shifts already computed near this solution are kept (their bearings' memories have
        // not changed); the new bearings' are computed. Otherwise all of them, here.
        let (from, rebased) = match basis {
            Some(b) if b.holds_at(start.lag_s, start.m) => (
                held.iter()
                    .position(|b| !b.shift.is_finite())
                    .unwrap_or(held.len()),
                false,
            ),
            _ => {
                *basis = Some(ShiftBasis {
                    lag_s: start.lag_s,
                    m: start.m,
                });
                (0, true)
            }
        };
        let n = unit(start.m);
        super::frequency_fit::memory_shifts(
            ws,
            track,
            &s.geometry,
            model,
            s.update_s,
            start.lag_s,
            n,
            start.elevation,
            start.m,
            from,
        );
        for (b, &shift) in held.iter_mut().zip(&ws.shift) {
            b.shift = shift;
        }
        if rebased {
            let (before, rest) = bearings.split_at_mut(lo);
            for b in before.iter_mut().chain(rest[hi - lo..].iter_mut()) {
                b.shift = f64::NAN;
            }
        }
        // Each model starts from its own last fit when it is near (the height's h then is
        // refined near the last rather than searched over its whole range).
        let own = |is_height: bool| {
            [
                prev,
                prev_alternative.filter(|p| (p.lag_s - lag0).abs() <= reach),
            ]
            .into_iter()
            .flatten()
            .find(|p| p.elevation.height_m().is_some() == is_height)
            .copied()
            .unwrap_or(start)
        };
        let stamp = |f: Option<FrequencyFit>| {
            f.map(|mut f| {
                f.coarse_span_ns = coarse_span_ns;
                f
            })
        };
        match models {
            (only, None) => {
                let p = own(only != Model::Constant);
                stamp(fit_pass(
                    ws,
                    track,
                    s,
                    Some(&p),
                    start.lag_s,
                    window,
                    only,
                    true,
                ))
            }
            (constant, Some(height)) => {
                let (pc, ph) = (own(false), own(true));
                let c = stamp(fit_pass(
                    ws,
                    track,
                    s,
                    Some(&pc),
                    start.lag_s,
                    window,
                    constant,
                    true,
                ));
                let h = stamp(fit_pass(
                    ws,
                    track,
                    s,
                    Some(&ph),
                    start.lag_s,
                    window,
                    height,
                    true,
                ));
                match (c, h) {
                    (Some(mut c), Some(mut h)) => {
                        let e = evidence(ws, track, s, &c, &h);
                        c.evidence = e;
                        h.evidence = e;
                        *alternative = Some(h);
                        Some(c)
                    }
                    (c, h) => c.or(h),
                }
            }
        }
    }
}

/// The elevation fits the config asks for: one, or (auto) the constant and the height.
fn models(s: &Settings) -> (Model, Option<Model>) {
    let height = match s.source_height {
        SourceHeight::Fit => Model::FitHeight,
        SourceHeight::Metres(h) => Model::GivenHeight(h),
    };
    match s.elevation {
        ElevationModel::Constant => (Model::Constant, None),
        ElevationModel::Height => (height, None),
        ElevationModel::Auto => (Model::Constant, Some(height)),
    }
}

/// `orientation.elevation = "auto"`: the evidence of one frequency's height fit `h` over
/// its constant fit `c`. The height model with |m| free and h = 0 is the constant model up
/// to where the elevation is taken (sensor 0 or the subarray centre, a part in range /
/// 11 m), so the two are nested and the statistic is a likelihood ratio: both chi-squares
/// with the same robust weights (the height fit's, left in `ws`) at each fit's own lag, n
/// and elevation, their difference divided by the height fit's variance factor (reduced
/// chi-square times the residuals' long-run correlation factor, `uncertainty`), which
/// makes it about chi-square(1) under the constant model for serially correlated
/// bearings.
fn evidence(
    ws: &mut Workspace,
    track: &Track,
    s: &Settings,
    c: &FrequencyFit,
    h: &FrequencyFit,
) -> f64 {
    let g = &s.geometry;
    let chi2 = |ws: &mut Workspace, f: &FrequencyFit| {
        objective(
            ws,
            track,
            g,
            f.lag_s,
            unit(f.m),
            s.gps_sigma_m,
            f.elevation,
            f.eta,
        )
    };
    let drop = chi2(ws, c) - chi2(ws, h);
    let scale = h.unc.inflation;
    if scale > 0.0 {
        drop / scale
    } else {
        f64::NAN
    }
}

/// The choice of `orientation.elevation = "auto"`, one for all frequencies (the source's
/// height does not depend on the frequency): the height model when the mean over the
/// frequencies of `evidence` exceeds chi-square(1) 99.9% (10.83) with h fitted, or 0 with
/// h given (no parameter more: the smaller chi-square). The mean of k chi-square(1)
/// statistics has that tail or a lighter one however they are correlated (the
/// frequencies share the GPS track). Measured on time-domain runs: 0.5 to 11 per
/// frequency (means 0.9 to 5.6) on the constant-elevation scene at six clock offsets,
/// 220 to 257 on a seafloor array 55 m below the source. A single frequency above 10.83
/// (one in those 18) does not switch the model.
pub fn height_chosen(mean_evidence: f64, source_height: SourceHeight) -> bool {
    let threshold = match source_height {
        SourceHeight::Fit => CHI2_1_999,
        SourceHeight::Metres(_) => 0.0,
    };
    mean_evidence > threshold
}
