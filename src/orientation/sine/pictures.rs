//! What the pictures draw of one frequency's fit: its predictions and its lag curve.
//! Allocating: for reports, not the refit.

use super::frequency_fit::{memory_shifts, sights, unit, FrequencyFit, Settings};
use super::memory::MemoryModel;
use super::smoothed_track::Track;
use super::staged_fit::coarse_score;
use super::workspace::{Stored, Workspace};

/// The bearings `fit` predicts for `bearings` (its own inputs), in `out` as (time,
/// xi): m . q remembered, plus the memory's shift of the peak, at the fit's lag, n and
/// eta; NaN where the track does not reach. For pictures: allocates.
#[allow(clippy::too_many_arguments)]
pub fn predictions(
    bearings: &[Stored],
    epoch_ns: i64,
    track: &Track,
    s: &Settings,
    model: &mut MemoryModel,
    fit: &FrequencyFit,
    out: &mut Vec<(i64, f64)>,
) {
    let mut ws = Workspace::with_capacity(bearings.len());
    ws.load(bearings, epoch_ns);
    let n = unit(fit.m);
    let g = &s.geometry;
    memory_shifts(
        &mut ws,
        track,
        g,
        model,
        s.update_s,
        fit.lag_s,
        n,
        fit.elevation,
        fit.m,
        0,
    );
    sights(&mut ws, track, g, fit.lag_s, n, fit.elevation);
    out.clear();
    for (i, b) in bearings.iter().enumerate() {
        out.push((
            b.t_ns,
            fit.m[0] * ws.qx[i] + fit.m[1] * ws.qy[i] + ws.shift[i],
        ));
    }
}

/// Points of the lag curve per step of the lag grid.
const CURVE_POINTS_PER_STEP: usize = 4;

/// The coarse stage's score against the lag over the whole window (`staged_fit::
/// coarse_score`: the trimmed weighted residual per degree of freedom over the bearings
/// the track covers at each lag, so that lags compare), at `fit`'s n and elevation, the
/// bearings with their stored memory shifts: the curve the lag is found on, as (lag s,
/// score), a quarter of the coarse step apart. For pictures: allocates.
pub fn lag_curve(
    bearings: &[Stored],
    epoch_ns: i64,
    track: &Track,
    s: &Settings,
    fit: &FrequencyFit,
) -> Vec<(f64, f64)> {
    let mut ws = Workspace::with_capacity(bearings.len());
    ws.load(bearings, epoch_ns);
    let n = unit(fit.m);
    let step = s.lag_step_s / CURVE_POINTS_PER_STEP as f64;
    let points = ((s.lag_hi_s - s.lag_lo_s) / step).round().max(0.0) as usize + 1;
    (0..points)
        .map(|k| {
            let lag = (s.lag_lo_s + k as f64 * step).min(s.lag_hi_s);
            let (score, _) = coarse_score(&mut ws, track, s, lag, n, fit.elevation, fit.eta);
            (lag, score)
        })
        .collect()
}
