//! `replay --report DIR`: pictures of a calibration run a person looks at, and the data
//! behind them in `report.json` for other tools.
//!
//! - `track.svg` (paper fig. 3): the ship's track in the local East-North frame, the array
//!   at the origin along its estimated axis n, the estimate's 95% interval (when it has
//!   one) shaded about the axis.
//! - `bearings.svg` (fig. 4): measured xi against time per frequency, and the bearings the
//!   estimate predicts along the track.
//! - `surface.svg` (fig. 5): Delta(k, eta) of each frequency, the best cell marked.
//! - `residuals.svg`: measured minus predicted xi, rms per frequency.
//!
//! Everything here is pure (data in, SVG and JSON text out) except [`write_report`].
//!
//! The prediction: a bearing stamped t describes the ship at t - lag (INTERFACE.md
//! section 3); with q the unit vector from the point where the bearings are measured to
//! the ship at t - lag (track interpolated linearly), xi(t) = eta (n . q). The point is
//! the one the estimator assumes: sensor 0 (the origin), or the subarray centre
//! `bearing_origin_m` along n when `orientation.bearings_from_subarray_centre` is set.
//! Each frequency is predicted from its own estimate; one without an estimate, from the
//! combined one. With the sine method the estimator's own predictions are drawn instead
//! (`ReportData::fitted`): its lag is the clock offset alone, and the plain model would
//! show the travel time and the memory as residuals.

pub mod plots;
pub mod svg;

#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::base::fix::LocalFix;
use crate::bearing::Bearing;
use crate::orientation::paper::DeltaSurface;
use crate::orientation::{Estimate, Estimator, FrequencyEstimate};

/// File names inside the report directory.
pub const TRACK_SVG: &str = "track.svg";
pub const BEARINGS_SVG: &str = "bearings.svg";
pub const SURFACE_SVG: &str = "surface.svg";
pub const RESIDUALS_SVG: &str = "residuals.svg";
pub const REPORT_JSON: &str = "report.json";

/// Surfaces wider or taller than this are shown (and stored) as blocks holding their
/// smallest Delta, so that the valley stays visible and the files stay small.
pub const MAX_LAG_CELLS: usize = 120;
pub const MAX_ETA_CELLS: usize = 400;

/// Predicted-bearing curves are cut to about this many vertices.
pub const MAX_LINE_POINTS: usize = 1500;

#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{}: cannot create the report directory: {source}", path.display())]
    CreateDir {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: cannot write the report file: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// A bearing as the report needs it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BearingPoint {
    pub timestamp_ns: i64,
    pub frequency_hz: f64,
    pub xi: f64,
}

impl From<&Bearing> for BearingPoint {
    fn from(b: &Bearing) -> Self {
        BearingPoint {
            timestamp_ns: b.timestamp_ns,
            frequency_hz: b.frequency_hz,
            xi: b.xi,
        }
    }
}

/// The best cell of a grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BestCell {
    pub lag_index: usize,
    pub eta_index: usize,
    pub lag_s: f64,
    pub eta: f64,
    pub delta_deg: f64,
}

/// One frequency's Delta(k, eta) surface as a grid of degrees (2 asin(Delta / 2)).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SurfaceGrid {
    pub frequency_hz: f64,
    /// k of each row (the first lag of its block when decimated).
    pub lags_updates: Vec<i64>,
    /// Lag of each row, seconds (the centre of its block when decimated).
    pub lag_s: Vec<f64>,
    /// eta of each column, in the estimator's order (eta_max down; block centres when
    /// decimated).
    pub etas: Vec<f64>,
    /// Row-major by lag: `delta_deg[row][column]`, None where the cell has fewer than the
    /// pairs a fit needs.
    pub delta_deg: Vec<Vec<Option<f64>>>,
    /// The estimator's best cell, in this grid's indices.
    pub best: Option<BestCell>,
    /// Lags and etas merged per block (block minimum of Delta), and the block sizes.
    pub lag_block: usize,
    pub eta_block: usize,
}

impl SurfaceGrid {
    /// The grid of an estimator surface; blocks of cells are merged (minimum) beyond
    /// [`MAX_LAG_CELLS`] x [`MAX_ETA_CELLS`].
    pub fn from_surface(frequency_hz: f64, surface: &DeltaSurface, update_s: f64) -> Self {
        let lags = surface.lags();
        let etas = surface.etas();
        let lag_block = lags.len().div_ceil(MAX_LAG_CELLS).max(1);
        let eta_block = etas.len().div_ceil(MAX_ETA_CELLS).max(1);
        let lag_rows: Vec<std::ops::Range<usize>> = (0..lags.len())
            .step_by(lag_block)
            .map(|i| i..(i + lag_block).min(lags.len()))
            .collect();
        let eta_cols: Vec<std::ops::Range<usize>> = (0..etas.len())
            .step_by(eta_block)
            .map(|j| j..(j + eta_block).min(etas.len()))
            .collect();
        let centre = |r: &std::ops::Range<usize>, v: &dyn Fn(usize) -> f64| {
            (v(r.start) + v(r.end - 1)) / 2.0
        };
        let delta_deg = lag_rows
            .iter()
            .map(|rows| {
                eta_cols
                    .iter()
                    .map(|cols| {
                        let mut best: Option<f64> = None;
                        for i in rows.clone() {
                            for j in cols.clone() {
                                if surface.pairs(i, j) < 2 {
                                    continue;
                                }
                                if let Some(s) = surface.solution(i, j) {
                                    if s.delta_deg.is_finite()
                                        && best.is_none_or(|b| s.delta_deg < b)
                                    {
                                        best = Some(s.delta_deg);
                                    }
                                }
                            }
                        }
                        best
                    })
                    .collect()
            })
            .collect();
        let best = surface.best().and_then(|(i, j)| {
            let sol = surface.solution(i, j)?;
            Some(BestCell {
                lag_index: i / lag_block,
                eta_index: j / eta_block,
                lag_s: *lags.get(i)? as f64 * update_s,
                eta: *etas.get(j)?,
                delta_deg: sol.delta_deg,
            })
        });
        SurfaceGrid {
            frequency_hz,
            lags_updates: lag_rows.iter().map(|r| lags[r.start]).collect(),
            lag_s: lag_rows
                .iter()
                .map(|r| centre(r, &|i| lags[i] as f64 * update_s))
                .collect(),
            etas: eta_cols.iter().map(|c| centre(c, &|j| etas[j])).collect(),
            delta_deg,
            best,
            lag_block,
            eta_block,
        }
    }

    /// The paper's surfaces of every configured frequency over an estimator's inputs
    /// (under the sine method a paper estimator is built for them here, and only here;
    /// none if it cannot be).
    pub fn of_estimator(estimator: &dyn Estimator, update_s: f64) -> Vec<SurfaceGrid> {
        let Ok(paper) = estimator.paper_view() else {
            return Vec::new();
        };
        paper
            .frequencies_hz()
            .iter()
            .enumerate()
            .map(|(i, &f)| SurfaceGrid::from_surface(f, paper.surface(i), update_s))
            .collect()
    }
}

/// The sine fit's predictions of every configured frequency (empty lists for the paper
/// method).
pub fn fitted_of(estimator: &dyn Estimator) -> Vec<Vec<(i64, f64)>> {
    (0..estimator.frequencies_hz().len())
        .map(|i| {
            let mut out = Vec::new();
            estimator.predictions(i, &mut out);
            out
        })
        .collect()
}

/// Everything a report is drawn from.
#[derive(Debug, Clone)]
pub struct ReportData {
    /// What was replayed (a file or directory), for the titles.
    pub source: String,
    /// UTC ns of the recording's first sample: time zero of the plots.
    pub start_ns: i64,
    /// Seconds per update (the lag unit k).
    pub update_s: f64,
    /// Where along n the bearings are measured (see the module doc), metres.
    pub bearing_origin_m: f64,
    /// The configured frequencies, config order.
    pub frequencies_hz: Vec<f64>,
    /// Fixes in the local frame, time order.
    pub track: Vec<LocalFix>,
    /// Every bearing, in the order computed.
    pub bearings: Vec<BearingPoint>,
    pub estimate: Estimate,
    /// Config order; a frequency may be missing.
    pub surfaces: Vec<SurfaceGrid>,
    /// Config order: the bearings the sine fit predicts for its own inputs, (time, xi)
    /// (`SineEstimator::predictions`: emission time, memory, Doppler, lever arm, which
    /// the plain model below lacks); empty for the paper method, which uses the model.
    pub fitted: Vec<Vec<(i64, f64)>>,
}

/// Times and values of one plotted series.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Series {
    /// Seconds from the start.
    pub t_s: Vec<f64>,
    pub xi: Vec<f64>,
}

/// The estimate a frequency is predicted from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Model {
    pub orientation_deg: f64,
    pub u: f64,
    pub v: f64,
    pub lag_s: f64,
    pub eta: f64,
    /// "frequency" (its own estimate) or "combined".
    pub from: &'static str,
}

/// What is drawn for one frequency.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrequencySeries {
    pub frequency_hz: f64,
    /// Its own estimate, when it has one.
    pub estimate: Option<FrequencyEstimate>,
    pub model: Model,
    pub measured: Series,
    /// The predicted curve: at every fix time + lag within the bearings' time span.
    pub predicted: Series,
    /// Measured minus predicted xi at each bearing the track covers.
    pub residuals: Series,
    pub residual_rms_xi: Option<f64>,
    /// Bearings whose t - lag lies outside the track (no prediction).
    pub bearings_outside_track: u64,
}

/// The track as plotted.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct TrackSeries {
    pub t_s: Vec<f64>,
    pub x_m: Vec<f64>,
    pub y_m: Vec<f64>,
}

/// The derived series of a report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Analysis {
    pub start_utc: String,
    pub track: TrackSeries,
    pub frequencies: Vec<FrequencySeries>,
    /// Seconds from the start: the span of the bearings (or of the track without any).
    pub time_span_s: (f64, f64),
}

fn seconds(t_ns: i64, start_ns: i64) -> f64 {
    (t_ns as i128 - start_ns as i128) as f64 / 1e9
}

fn same_frequency(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

/// The ship's position at `t_ns`, interpolated linearly between fixes (`track` in time
/// order, finite); None outside the track.
pub fn track_at(track: &[LocalFix], t_ns: i64) -> Option<(f64, f64)> {
    let (first, last) = (track.first()?, track.last()?);
    if t_ns < first.timestamp_ns || t_ns > last.timestamp_ns {
        return None;
    }
    // The first fix at or after t.
    let k = track.partition_point(|f| f.timestamp_ns < t_ns);
    let b = track.get(k)?;
    if b.timestamp_ns == t_ns || k == 0 {
        return Some((b.x_m, b.y_m));
    }
    let a = track.get(k - 1)?;
    // i128: timestamps are data and may sit far apart.
    let span = (i128::from(b.timestamp_ns) - i128::from(a.timestamp_ns)) as f64;
    let f = (i128::from(t_ns) - i128::from(a.timestamp_ns)) as f64 / span;
    Some((a.x_m + f * (b.x_m - a.x_m), a.y_m + f * (b.y_m - a.y_m)))
}

/// eta (n . q), q the unit vector from `origin_m` along n to the ship at (x, y); None at
/// the measuring point itself.
pub fn predict_xi(model: &Model, origin_m: f64, x: f64, y: f64) -> Option<f64> {
    let (dx, dy) = (x - origin_m * model.u, y - origin_m * model.v);
    let r = dx.hypot(dy);
    if !(r > 0.0 && r.is_finite()) {
        return None;
    }
    Some(model.eta * (model.u * dx + model.v * dy) / r)
}

fn lag_ns(lag_s: f64) -> i64 {
    (lag_s * 1e9).round() as i64
}

/// Keeps about `max` evenly spaced items (always the last).
fn thin<T: Copy>(items: &[T], max: usize) -> Vec<T> {
    if items.len() <= max || max < 2 {
        return items.to_vec();
    }
    let stride = items.len().div_ceil(max - 1);
    let mut out: Vec<T> = items.iter().step_by(stride).copied().collect();
    if !(items.len() - 1).is_multiple_of(stride) {
        if let Some(&last) = items.last() {
            out.push(last);
        }
    }
    out
}

/// The series drawn and stored: track, measured, predicted and residual bearings.
pub fn analyse(data: &ReportData) -> Analysis {
    let mut track: Vec<LocalFix> = data
        .track
        .iter()
        .filter(|f| f.x_m.is_finite() && f.y_m.is_finite())
        .copied()
        .collect();
    track.sort_by_key(|f| f.timestamp_ns);
    let bearing_span = data.bearings.iter().filter(|b| b.xi.is_finite()).fold(
        None,
        |acc: Option<(i64, i64)>, b| {
            Some(acc.map_or((b.timestamp_ns, b.timestamp_ns), |(lo, hi)| {
                (lo.min(b.timestamp_ns), hi.max(b.timestamp_ns))
            }))
        },
    );
    let update_ns = lag_ns(data.update_s.max(0.0));
    let e = &data.estimate;
    let frequencies = data
        .frequencies_hz
        .iter()
        .enumerate()
        .map(|(fi, &f)| {
            let fitted = data.fitted.get(fi).filter(|v| !v.is_empty());
            let own = e
                .per_frequency
                .iter()
                .find(|p| same_frequency(p.frequency_hz, f))
                .cloned();
            let model = match &own {
                Some(p) => Model {
                    orientation_deg: p.orientation_deg,
                    u: p.u,
                    v: p.v,
                    lag_s: p.lag_s,
                    eta: p.eta,
                    from: "frequency",
                },
                None => Model {
                    orientation_deg: e.orientation_deg,
                    u: e.u,
                    v: e.v,
                    lag_s: e.lag_s,
                    eta: e.eta,
                    from: "combined",
                },
            };
            let lag = lag_ns(model.lag_s);
            let mut measured = Series::default();
            let mut residuals = Series::default();
            let mut outside = 0u64;
            let mut sum_sq = 0.0;
            for b in data
                .bearings
                .iter()
                .filter(|b| same_frequency(b.frequency_hz, f) && b.xi.is_finite())
            {
                let t_s = seconds(b.timestamp_ns, data.start_ns);
                measured.t_s.push(t_s);
                measured.xi.push(b.xi);
                let predicted = match fitted {
                    Some(v) => v
                        .binary_search_by_key(&b.timestamp_ns, |p| p.0)
                        .ok()
                        .map(|k| v[k].1)
                        .filter(|x| x.is_finite()),
                    None => track_at(&track, b.timestamp_ns.saturating_sub(lag))
                        .and_then(|(x, y)| predict_xi(&model, data.bearing_origin_m, x, y)),
                };
                match predicted {
                    Some(p) => {
                        let r = b.xi - p;
                        sum_sq += r * r;
                        residuals.t_s.push(t_s);
                        residuals.xi.push(r);
                    }
                    None => outside += 1,
                }
            }
            let residual_rms_xi =
                (!residuals.xi.is_empty()).then(|| (sum_sq / residuals.xi.len() as f64).sqrt());
            // The curve's knots: each fix, seen lag later, within the bearings' span.
            let (lo, hi) = bearing_span
                .map(|(lo, hi)| (lo.saturating_sub(update_ns), hi.saturating_add(update_ns)))
                .unwrap_or((i64::MIN, i64::MAX));
            let knots: Vec<(f64, f64)> = track
                .iter()
                .filter_map(|fix| {
                    let t = fix.timestamp_ns.saturating_add(lag);
                    if t < lo || t > hi {
                        return None;
                    }
                    let xi = predict_xi(&model, data.bearing_origin_m, fix.x_m, fix.y_m)?;
                    Some((seconds(t, data.start_ns), xi))
                })
                .collect();
            let knots = match fitted {
                Some(v) => v
                    .iter()
                    .filter(|p| p.1.is_finite())
                    .map(|p| (seconds(p.0, data.start_ns), p.1))
                    .collect(),
                None => knots,
            };
            let knots = thin(&knots, MAX_LINE_POINTS);
            let predicted = Series {
                t_s: knots.iter().map(|k| k.0).collect(),
                xi: knots.iter().map(|k| k.1).collect(),
            };
            FrequencySeries {
                frequency_hz: f,
                estimate: own,
                model,
                measured,
                predicted,
                residuals,
                residual_rms_xi,
                bearings_outside_track: outside,
            }
        })
        .collect();
    let time_span_s = match (bearing_span, track.first(), track.last()) {
        (Some((lo, hi)), ..) => (seconds(lo, data.start_ns), seconds(hi, data.start_ns)),
        (None, Some(a), Some(b)) => (
            seconds(a.timestamp_ns, data.start_ns),
            seconds(b.timestamp_ns, data.start_ns),
        ),
        _ => (0.0, 0.0),
    };
    Analysis {
        start_utc: crate::base::time::format_rfc3339_ns(data.start_ns),
        track: TrackSeries {
            t_s: track
                .iter()
                .map(|f| seconds(f.timestamp_ns, data.start_ns))
                .collect(),
            x_m: track.iter().map(|f| f.x_m).collect(),
            y_m: track.iter().map(|f| f.y_m).collect(),
        },
        frequencies,
        time_span_s,
    }
}

/// The names of the report's files.
#[derive(Debug, Clone, Serialize)]
pub struct ReportFiles {
    pub track: &'static str,
    pub bearings: &'static str,
    pub surface: &'static str,
    pub residuals: &'static str,
}

const FILES: ReportFiles = ReportFiles {
    track: TRACK_SVG,
    bearings: BEARINGS_SVG,
    surface: SURFACE_SVG,
    residuals: RESIDUALS_SVG,
};

/// report.json.
#[derive(Debug, Serialize)]
struct ReportJson<'a> {
    format: &'static str,
    version: u32,
    source: &'a str,
    start_utc: &'a str,
    start_ns: i64,
    update_s: f64,
    bearing_origin_m: f64,
    /// The estimate exactly as `replay --json` reports it.
    estimate: &'a Estimate,
    files: ReportFiles,
    track: &'a TrackSeries,
    frequencies: &'a [FrequencySeries],
    surfaces: &'a [SurfaceGrid],
}

/// The text of report.json.
pub fn report_json(data: &ReportData, analysis: &Analysis) -> String {
    let doc = ReportJson {
        format: "sonorient-report",
        version: 1,
        source: &data.source,
        start_utc: &analysis.start_utc,
        start_ns: data.start_ns,
        update_s: data.update_s,
        bearing_origin_m: data.bearing_origin_m,
        estimate: &data.estimate,
        files: FILES,
        track: &analysis.track,
        frequencies: &analysis.frequencies,
        surfaces: &data.surfaces,
    };
    // Nothing here can fail to serialise (no maps with non-string keys); non-finite
    // floats become null.
    serde_json::to_string_pretty(&doc).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}

/// The four SVGs and report.json, as (file name, text).
pub fn render(data: &ReportData) -> Vec<(&'static str, String)> {
    let analysis = analyse(data);
    vec![
        (TRACK_SVG, plots::track_svg(data, &analysis)),
        (BEARINGS_SVG, plots::bearings_svg(data, &analysis)),
        (SURFACE_SVG, plots::surface_svg(data)),
        (RESIDUALS_SVG, plots::residuals_svg(data, &analysis)),
        (REPORT_JSON, report_json(data, &analysis)),
    ]
}

/// Writes the report into `dir` (created if missing); returns the paths written.
pub fn write_report(dir: &Path, data: &ReportData) -> Result<Vec<PathBuf>, ReportError> {
    std::fs::create_dir_all(dir).map_err(|source| ReportError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::new();
    for (name, text) in render(data) {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|source| ReportError::Write {
            path: path.clone(),
            source,
        })?;
        written.push(path);
    }
    Ok(written)
}
