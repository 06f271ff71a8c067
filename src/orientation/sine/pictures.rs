//! What the pictures draw of one frequency's fit: its predictions and its lag curve.
//! Allocating: for reports, not the refit.

use super::frequency_fit::{memory_shifts, objective, sights, unit, FrequencyFit, Settings};
use super::memory::MemoryModel;
use super::smoothed_track::Track;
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

/// The weighted residual of the best m against the lag over the searched range, at
/// `fit`'s n and eta, the bearings with their stored memory shifts and unit robust
/// weights: the curve the lag is chosen on, as (lag s, chi2). For pictures: allocates.
pub fn lag_curve(
    bearings: &[Stored],
    epoch_ns: i64,
    track: &Track,
    s: &Settings,
    fit: &FrequencyFit,
) -> Vec<(f64, f64)> {
    let mut ws = Workspace::with_capacity(bearings.len());
    ws.load(bearings, epoch_ns);
    for i in 0..ws.xi.len() {
        ws.xi[i] = ws.raw[i] - ws.shift[i];
    }
    let n = unit(fit.m);
    let step = s.lag_step_s / CURVE_POINTS_PER_STEP as f64;
    let points = ((s.lag_hi_s - s.lag_lo_s) / step).round().max(0.0) as usize + 1;
    (0..points)
        .map(|k| {
            let lag = s.lag_lo_s + k as f64 * step;
            let chi2 = objective(
                &mut ws,
                track,
                &s.geometry,
                lag,
                n,
                s.gps_sigma_m,
                fit.elevation,
                fit.eta,
            );
            (lag, chi2)
        })
        .collect()
}
