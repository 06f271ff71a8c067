//! What the page shows, kept from the daemon's messages: the latest estimate and status,
//! and bounded histories of bearings, fixes and estimates. Pure and synchronous: the
//! iceoryx2 thread feeds it, the HTTP handlers read it (both under one short lock).
//!
//! A page is sent what changed since its last update ([`Cursor`]): the new items of each
//! history, or the whole history again when it was thinned in between.

use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use crate::base::fix::LocalFix;
use crate::base::geo::EnuFrame;
use crate::clients::watch::EstimateLine;
use crate::config::Config;
use crate::report::{predict_xi, track_at, Model};

/// The ship at `t_ns` between two fixes at most [`MAX_FIX_GAP_NS`] apart (`track` in time
/// order); None elsewhere.
fn dense_track_at(track: &[LocalFix], t_ns: i64) -> Option<(f64, f64)> {
    let k = track.partition_point(|f| f.timestamp_ns < t_ns);
    let after = track.get(k)?;
    let before = if after.timestamp_ns == t_ns {
        after
    } else {
        track.get(k.checked_sub(1)?)?
    };
    let gap = i128::from(after.timestamp_ns) - i128::from(before.timestamp_ns);
    if gap > i128::from(MAX_FIX_GAP_NS) {
        return None;
    }
    track_at(&track[k.saturating_sub(1)..=k], t_ns)
}
use crate::wire::{
    SonorientBearing, SonorientEstimateDetail, SonorientFrequencyDetail, SonorientGpsFix,
    SonorientOrientation, SonorientStatus, SonorientTraffic, FREQUENCY_DISAGREES, FREQUENCY_KEPT,
    METHOD_PAPER, METHOD_SINE, METHOD_TRAFFIC,
};

/// Vertices of each predicted-bearing curve sent to a page.
pub const MAX_CURVE_POINTS: usize = 600;
/// A residual needs fixes on both sides of its time within this (a thinned old track,
/// or a gap in the GPS, would otherwise be interpolated across a turn).
const MAX_FIX_GAP_NS: i64 = 30_000_000_000;
/// Timestamps outside 2000..2200 are not a calibration run's: counted, not drawn (the
/// web takes `/gps` as the receiver sends it, before the daemon's fix gate).
const PLAUSIBLE_NS: std::ops::Range<i64> = 946_684_800_000_000_000..7_258_118_400_000_000_000;

/// Items in arrival order; past `cap` the history keeps every other item (the newest
/// always), so memory is bounded. Each thinning halves what is there, so the older part
/// ends up sparser than the newer (a day-long run keeps its last hours dense).
#[derive(Debug, Clone)]
pub struct History<T> {
    items: Vec<T>,
    cap: usize,
    /// +1 at every thinning: a reader holding an older one must take the whole history.
    generation: u64,
}

impl<T: Copy> History<T> {
    pub fn new(cap: usize) -> Self {
        History {
            items: Vec::with_capacity(cap.min(1 << 16)),
            cap: cap.max(2),
            generation: 0,
        }
    }

    pub fn push(&mut self, item: T) {
        if self.items.len() >= self.cap {
            let n = self.items.len();
            // Keep the items an even distance from the newest.
            let mut kept = 0;
            for i in 0..n {
                if (n - 1 - i).is_multiple_of(2) {
                    self.items[kept] = self.items[i];
                    kept += 1;
                }
            }
            self.items.truncate(kept);
            self.generation += 1;
        }
        self.items.push(item);
    }

    pub fn items(&self) -> &[T] {
        &self.items
    }

    /// What a reader at (`generation`, `sent` items) is missing: (whole history again?,
    /// the items to send); the reader's position moves to the end.
    /// `first`: the reader holds nothing (a new or reconnected page) and is told to reset.
    pub fn since(&self, at: &mut (u64, usize), first: bool) -> Delta<T> {
        let reset = first || at.0 != self.generation || at.1 > self.items.len();
        let from = if reset { 0 } else { at.1 };
        *at = (self.generation, self.items.len());
        Delta {
            reset,
            items: self.items[from..].to_vec(),
        }
    }
}

/// New items of one history, for a page.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Delta<T> {
    /// The page must drop what it holds of this history first.
    pub reset: bool,
    pub items: Vec<T>,
}

/// The estimate as `/api/estimate` and the page give it: `watch --json`'s fields and the
/// detail of the same sequence (null until it arrives).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EstimateView {
    #[serde(flatten)]
    pub line: EstimateLine,
    pub detail: Option<DetailView>,
}

/// `SonorientEstimateDetail` for people.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DetailView {
    pub method: &'static str,
    /// In the order of the estimate's `per_frequency`.
    pub per_frequency: Vec<FrequencyDetailView>,
    /// The course for the next leg and the half-width predicted after it (null when none
    /// is planned: NaN on the wire).
    pub next_leg: Option<crate::clients::watch::NextLegLine>,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrequencyDetailView {
    /// In the combined estimate.
    pub kept: bool,
    /// Why it is kept or left out, in words.
    pub state: &'static str,
    pub eta_in_range: bool,
    /// "right", "left" or "mixed".
    pub side: &'static str,
    pub inputs_used: u64,
    pub inputs_excluded: u64,
}

impl DetailView {
    fn of(d: &SonorientEstimateDetail) -> DetailView {
        let frequency = |f: &SonorientFrequencyDetail| FrequencyDetailView {
            kept: f.state == FREQUENCY_KEPT,
            state: match f.state {
                FREQUENCY_KEPT => "kept",
                FREQUENCY_DISAGREES => "left out: beyond chi-square(1) 99.9% of the others",
                _ => "unknown",
            },
            eta_in_range: f.eta_in_range == 1,
            side: match f.side {
                1 => "right",
                -1 => "left",
                _ => "mixed",
            },
            inputs_used: f.inputs_used,
            inputs_excluded: f.inputs_excluded,
        };
        DetailView {
            method: match d.method {
                METHOD_PAPER => "paper",
                METHOD_SINE => "sine",
                METHOD_TRAFFIC => "traffic",
                _ => "unknown",
            },
            per_frequency: d.frequencies().iter().map(frequency).collect(),
            next_leg: crate::clients::watch::NextLegLine::from_detail(d),
        }
    }
}

/// A bearing as plotted: UTC milliseconds (a JavaScript number holds them exactly enough;
/// nanoseconds since 1970 do not fit its 53 bits).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BearingDot {
    pub t_ms: f64,
    /// Index into the configured frequencies.
    pub f: u32,
    pub xi: f64,
    pub peak_db: f32,
    #[serde(skip)]
    pub timestamp_ns: i64,
}

/// A fix as plotted: East and North of sensor 0, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrackPoint {
    pub t_ms: f64,
    pub x_m: f64,
    pub y_m: f64,
    pub latitude_deg: f64,
    pub longitude_deg: f64,
    #[serde(skip)]
    pub timestamp_ns: i64,
}

/// One estimate of the run, for its history.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EstimatePoint {
    /// Data time of the estimate (its newest input), UTC ms.
    pub t_ms: f64,
    pub alpha_deg: f64,
    pub lo_deg: Option<f64>,
    pub hi_deg: Option<f64>,
    pub pairs: u64,
}

/// The status as a page and `/api/status` show it: the daemon's counters, and ages
/// measured here (the daemon's clock may be a replay's).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StatusView {
    pub state: &'static str,
    /// Seconds since the last status message arrived (about 1 while the daemon runs).
    pub status_age_s: f64,
    /// Seconds since the daemon's frame count last grew, and its fix count (null before
    /// either grew while this server watched).
    pub frame_age_s: Option<f64>,
    pub fix_age_s: Option<f64>,
    /// No frame for longer than `live.frame_deadline_s` (no fix for 10 s, no status for
    /// 3 s): the warning colours.
    pub frames_stopped: bool,
    pub fixes_stopped: bool,
    pub daemon_silent: bool,
    pub frame_rate_hz: f64,
    pub frames: u64,
    pub sequence_gaps: u64,
    pub stream_restarts: u64,
    pub latency_median_ms: f64,
    pub latency_p99_ms: f64,
    pub frames_rejected: Rejections,
    pub fixes: u64,
    pub fixes_rejected: Rejections,
    pub bearings: u64,
    pub pairs: u64,
    pub last_frame_utc: Option<String>,
    pub last_fix_utc: Option<String>,
}

/// Rejection counts by reason (the status's five of each), names beside counts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rejections {
    pub reasons: [&'static str; 5],
    pub counts: [u64; 5],
}

/// A fix of fewer than this many seconds since the last makes the fixes "flowing".
const FIX_DEADLINE_S: f64 = 10.0;
/// A status older than this: the daemon is silent (it sends one a second).
const STATUS_DEADLINE_S: f64 = 3.0;

/// The per-frequency curves of the current estimate: the bearing a ship at (x, y) gives is
/// eta (n . q) (`report::predict_xi`), measured `lag` later. Under the sine method that lag
/// is the clock offset alone, so the curves add what the fit models besides: the sound's
/// travel time r / c and the covariance memory's mean age, lambda / (1 - lambda) updates
/// (a plain lag would leave both as a hump of about 0.01 in the residuals at 1 km).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrequencyModel {
    pub frequency_hz: f64,
    /// "frequency" (its own estimate) or "combined" (it has none yet).
    pub from: &'static str,
    /// (UTC ms, xi) along the track, at each fix time + lag.
    pub predicted: Vec<[f64; 2]>,
    /// (UTC ms, measured - predicted xi) at each bearing the track covers.
    pub residuals: Vec<[f64; 2]>,
    pub residual_rms_xi: Option<f64>,
}

/// A reader's position in each history.
#[derive(Debug, Clone, Default)]
pub struct Cursor {
    bearings: Vec<(u64, usize)>,
    track: (u64, usize),
    estimates: (u64, usize),
    /// The view's version last sent, and the model revision (None before the first).
    version: Option<u64>,
    model: Option<u64>,
}

/// One update of a page.
#[derive(Debug, Clone, Serialize)]
pub struct Update {
    pub version: u64,
    pub meta: Arc<Meta>,
    pub estimate: Option<EstimateView>,
    pub status: Option<StatusView>,
    /// Per configured frequency.
    pub bearings: Vec<Delta<BearingDot>>,
    pub track: Delta<TrackPoint>,
    pub estimates: Delta<EstimatePoint>,
    /// Sent when the estimate or the data changed since the page's last update.
    pub models: Option<Arc<Vec<FrequencyModel>>>,
    pub counts: Counts,
}

/// What the page needs once: the run's fixed facts.
#[derive(Debug, Clone, Serialize)]
pub struct Meta {
    pub service_root: String,
    /// Seconds added to the estimate's lag in the prediction (see [`LiveView`]'s curves):
    /// the covariance memory's mean age under the sine method, 0 under the paper's.
    pub memory_delay_s: f64,
    /// Under the sine method the prediction adds the sound's travel time, r / c.
    pub travel_time: bool,
    pub sound_speed_mps: f64,
    pub method: &'static str,
    pub frequencies_hz: Vec<f64>,
    pub history_points: usize,
    /// The point bearings are measured from, metres along the axis from sensor 0.
    pub bearing_origin_m: f64,
    /// The subarray's aperture, metres (drawn as the array).
    pub aperture_m: f64,
    pub array_latitude_deg: f64,
    pub array_longitude_deg: f64,
}

/// Messages received by this server.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Counts {
    pub bearings: u64,
    /// Bearings not drawn: a frequency index or frequency this config does not have (is
    /// `sonorient web` given the daemon's config?), a non-finite xi, or a time outside
    /// 2000..2200.
    pub bearings_skipped: u64,
    pub fixes: u64,
    /// Fixes not drawn: quality 0, a position that is not finite, a time outside
    /// 2000..2200.
    pub fixes_skipped: u64,
    pub estimates: u64,
    pub statuses: u64,
}

/// The page's state; see the module documentation.
pub struct LiveView {
    meta: Arc<Meta>,
    frame: EnuFrame,
    frame_deadline_s: f64,
    estimate: Option<SonorientOrientation>,
    /// The last two details: the one of the estimate shown may be the older (a newer
    /// detail can arrive in the same batch as the older orientation).
    details: [Option<SonorientEstimateDetail>; 2],
    /// Traffic mode: the latest `/traffic` message.
    traffic: Option<SonorientTraffic>,
    status: Option<(SonorientStatus, Instant)>,
    first_status: Option<Instant>,
    frames_grew: Option<Instant>,
    fixes_grew: Option<Instant>,
    /// Per configured frequency: thinning one history of all would drop whole
    /// frequencies (they arrive interleaved).
    bearings: Vec<History<BearingDot>>,
    track: History<TrackPoint>,
    estimates: History<EstimatePoint>,
    counts: Counts,
    /// +1 per message taken.
    version: u64,
    /// +1 per estimate: the curves' revision (they are redrawn from each new estimate, with
    /// the track and bearings as they are then; between estimates a page gets the new
    /// dots alone).
    model_revision: u64,
    models: Option<(u64, Arc<Vec<FrequencyModel>>)>,
}

fn ms(t_ns: i64) -> f64 {
    t_ns as f64 / 1e6
}

impl LiveView {
    pub fn new(config: &Config) -> LiveView {
        let points = config.web.history_points;
        let a = &config.array;
        LiveView {
            meta: Arc::new(Meta {
                service_root: config.live.service_root.clone(),
                memory_delay_s: match config.orientation.method {
                    crate::config::Method::Sine => {
                        let l = config.bearing.remembering_factor;
                        l / (1.0 - l) * config.bearing.update_s
                    }
                    crate::config::Method::Paper => 0.0,
                },
                travel_time: config.orientation.method == crate::config::Method::Sine,
                sound_speed_mps: a.sound_speed_mps,
                method: match config.orientation.method {
                    crate::config::Method::Paper => "paper",
                    crate::config::Method::Sine => "sine",
                },
                frequencies_hz: config.bearing.frequencies_hz.to_vec(),
                history_points: points,
                bearing_origin_m: config.bearing_origin_m(),
                aperture_m: a.spacing_m * a.sensors.saturating_sub(1) as f64,
                array_latitude_deg: a.latitude_deg,
                array_longitude_deg: a.longitude_deg,
            }),
            frame: EnuFrame::new(a.latitude_deg, a.longitude_deg, 0.0),
            frame_deadline_s: config.live.frame_deadline_s,
            estimate: None,
            details: [None, None],
            traffic: None,
            status: None,
            first_status: None,
            frames_grew: None,
            fixes_grew: None,
            bearings: config
                .bearing
                .frequencies_hz
                .iter()
                .map(|_| History::new(points))
                .collect(),
            track: History::new(points),
            estimates: History::new(points),
            counts: Counts::default(),
            version: 0,
            model_revision: 0,
            models: None,
        }
    }

    pub fn version(&self) -> u64 {
        self.version
    }

    pub fn counts(&self) -> Counts {
        self.counts
    }

    pub fn on_bearing(&mut self, b: &SonorientBearing) {
        self.counts.bearings += 1;
        self.version += 1;
        let configured = self.meta.frequencies_hz.get(b.frequency_index as usize);
        let same = configured.is_some_and(|&f| (f - b.frequency_hz).abs() <= 1e-9 * f.abs());
        let Some(history) = self.bearings.get_mut(b.frequency_index as usize) else {
            self.counts.bearings_skipped += 1;
            return;
        };
        if !(same && b.xi.is_finite() && PLAUSIBLE_NS.contains(&b.timestamp_ns)) {
            self.counts.bearings_skipped += 1;
            return;
        }
        history.push(BearingDot {
            t_ms: ms(b.timestamp_ns),
            f: b.frequency_index,
            xi: b.xi,
            peak_db: b.peak_over_floor_db,
            timestamp_ns: b.timestamp_ns,
        });
    }

    /// A fix from the GPS input service, as the daemon receives it (its fix gate may still
    /// refuse it: the track drawn is the receiver's).
    pub fn on_fix(&mut self, f: &SonorientGpsFix) {
        self.counts.fixes += 1;
        self.version += 1;
        let finite = f.latitude_deg.is_finite() && f.longitude_deg.is_finite();
        if f.quality == 0 || !finite || !PLAUSIBLE_NS.contains(&f.timestamp_ns) {
            self.counts.fixes_skipped += 1;
            return;
        }
        let [x_m, y_m, _] = self.frame.to_enu(f.latitude_deg, f.longitude_deg, 0.0);
        if !(x_m.is_finite() && y_m.is_finite()) {
            self.counts.fixes_skipped += 1;
            return;
        }
        self.track.push(TrackPoint {
            t_ms: ms(f.timestamp_ns),
            x_m,
            y_m,
            latitude_deg: f.latitude_deg,
            longitude_deg: f.longitude_deg,
            timestamp_ns: f.timestamp_ns,
        });
    }

    pub fn on_orientation(&mut self, o: &SonorientOrientation) {
        self.counts.estimates += 1;
        self.version += 1;
        let ci = crate::clients::watch::interval(o.ci95_lo_deg, o.ci95_hi_deg);
        self.estimates.push(EstimatePoint {
            t_ms: ms(o.timestamp_ns),
            alpha_deg: o.orientation_deg,
            lo_deg: ci.map(|c| c[0]),
            hi_deg: ci.map(|c| c[1]),
            pairs: o.pairs,
        });
        self.estimate = Some(*o);
        self.model_revision += 1;
    }

    /// The ships behind a traffic estimate (the latest; shown with its orientation).
    pub fn on_traffic(&mut self, t: &SonorientTraffic) {
        self.version += 1;
        self.traffic = Some(*t);
    }

    pub fn on_detail(&mut self, d: &SonorientEstimateDetail) {
        self.version += 1;
        self.details = [self.details[1], Some(*d)];
    }

    pub fn on_status(&mut self, s: &SonorientStatus, now: Instant) {
        self.counts.statuses += 1;
        self.version += 1;
        match &self.status {
            Some((old, _)) => {
                if s.frames > old.frames {
                    self.frames_grew = Some(now);
                }
                if s.fixes > old.fixes {
                    self.fixes_grew = Some(now);
                }
            }
            None => {
                self.first_status = Some(now);
                // Frames flowed in the second before: they count as just arrived.
                if s.frame_rate_hz > 0.0 {
                    self.frames_grew = Some(now);
                }
            }
        }
        self.status = Some((*s, now));
    }

    /// The latest estimate as `watch --json` prints it, with its detail.
    pub fn estimate_line(&self) -> Option<EstimateView> {
        let status = self.status.as_ref().map(|(s, _)| s);
        let o = self.estimate.as_ref()?;
        let mut line = EstimateLine::from_wire(o, status, self.counts.bearings);
        line.traffic = self
            .traffic
            .as_ref()
            .filter(|t| t.sequence == o.sequence)
            .map(crate::clients::watch::TrafficLine::from_wire);
        let detail = self
            .details
            .iter()
            .flatten()
            .find(|d| d.sequence == o.sequence);
        line.next_leg = detail.and_then(crate::clients::watch::NextLegLine::from_detail);
        Some(EstimateView {
            line,
            detail: detail.map(DetailView::of),
        })
    }

    pub fn status_view(&self, now: Instant) -> Option<StatusView> {
        let (s, at) = self.status.as_ref()?;
        let age = |t: Option<Instant>| t.map(|t| now.saturating_duration_since(t).as_secs_f64());
        let status_age_s = now.saturating_duration_since(*at).as_secs_f64();
        let daemon_silent = status_age_s > STATUS_DEADLINE_S;
        let frame_age_s = age(self.frames_grew);
        let fix_age_s = age(self.fixes_grew);
        let utc = |ns: i64| (ns != 0).then(|| crate::base::time::format_rfc3339_ns(ns));
        Some(StatusView {
            state: if s.state == 1 { "stopping" } else { "running" },
            status_age_s,
            frame_age_s,
            fix_age_s,
            // No growth within the deadline since it last grew, or since this server
            // first heard the daemon.
            frames_stopped: daemon_silent
                || age(self.frames_grew.or(self.first_status)).unwrap_or(0.0)
                    > self.frame_deadline_s,
            fixes_stopped: daemon_silent
                || age(self.fixes_grew.or(self.first_status)).unwrap_or(0.0) > FIX_DEADLINE_S,
            daemon_silent,
            frame_rate_hz: s.frame_rate_hz,
            frames: s.frames,
            sequence_gaps: s.sequence_gaps,
            stream_restarts: s.stream_restarts,
            latency_median_ms: s.latency_median_us / 1e3,
            latency_p99_ms: s.latency_p99_us / 1e3,
            frames_rejected: Rejections {
                reasons: [
                    "channels",
                    "sample_rate",
                    "non_finite",
                    "empty",
                    "malformed",
                ],
                counts: [
                    s.frames_rejected_channels,
                    s.frames_rejected_sample_rate,
                    s.frames_rejected_non_finite,
                    s.frames_rejected_empty,
                    s.frames_rejected_malformed,
                ],
            },
            fixes: s.fixes,
            fixes_rejected: Rejections {
                reasons: ["quality", "range", "backwards", "speed", "malformed"],
                counts: [
                    s.fixes_rejected_quality,
                    s.fixes_rejected_range,
                    s.fixes_rejected_backwards,
                    s.fixes_rejected_speed,
                    s.fixes_rejected_malformed,
                ],
            },
            bearings: s.bearings,
            pairs: s.pairs,
            last_frame_utc: utc(s.last_frame_ns),
            last_fix_utc: utc(s.last_fix_ns),
        })
    }

    /// Bearings held stamped after `t_ns`, in time order (ties by frequency).
    pub fn bearings_since(&self, t_ns: i64) -> Vec<BearingDot> {
        // A plain filter: arrival order need not be time order across a stream restart.
        let mut out: Vec<BearingDot> = self
            .bearings
            .iter()
            .flat_map(|h| h.items().iter().filter(|b| b.timestamp_ns > t_ns).copied())
            .collect();
        out.sort_by_key(|b| (b.timestamp_ns, b.f));
        out
    }

    pub fn track(&self) -> &[TrackPoint] {
        self.track.items()
    }

    pub fn meta(&self) -> &Arc<Meta> {
        &self.meta
    }

    /// Whether a page at `cursor` has anything new.
    pub fn changed_for(&self, cursor: &Cursor) -> bool {
        cursor.version != Some(self.version)
    }

    /// The update of a page at `cursor` (the first one holds everything); moves it on.
    pub fn update(&mut self, cursor: &mut Cursor, now: Instant) -> Update {
        let models = if cursor.model != Some(self.model_revision) {
            cursor.model = Some(self.model_revision);
            Some(self.models())
        } else {
            None
        };
        let first = cursor.version.is_none();
        cursor.version = Some(self.version);
        Update {
            version: self.version,
            meta: Arc::clone(&self.meta),
            estimate: self.estimate_line(),
            status: self.status_view(now),
            bearings: {
                cursor.bearings.resize(self.bearings.len(), (0, 0));
                self.bearings
                    .iter()
                    .zip(&mut cursor.bearings)
                    .map(|(h, at)| h.since(at, first))
                    .collect()
            },
            track: self.track.since(&mut cursor.track, first),
            estimates: self.estimates.since(&mut cursor.estimates, first),
            models,
            counts: self.counts,
        }
    }

    /// The curves of the current estimate, computed once per revision for all pages.
    fn models(&mut self) -> Arc<Vec<FrequencyModel>> {
        if let Some((rev, m)) = &self.models {
            if *rev == self.model_revision {
                return Arc::clone(m);
            }
        }
        let m = Arc::new(self.compute_models());
        self.models = Some((self.model_revision, Arc::clone(&m)));
        m
    }

    fn compute_models(&self) -> Vec<FrequencyModel> {
        let Some(o) = &self.estimate else {
            return Vec::new();
        };
        let mut track: Vec<LocalFix> = self
            .track
            .items()
            .iter()
            .map(|p| LocalFix {
                timestamp_ns: p.timestamp_ns,
                x_m: p.x_m,
                y_m: p.y_m,
            })
            .collect();
        track.sort_by_key(|f| f.timestamp_ns);
        let origin = self.meta.bearing_origin_m;
        let per = o.frequencies();
        let stride = track.len().div_ceil(MAX_CURVE_POINTS).max(1);
        self.meta
            .frequencies_hz
            .iter()
            .enumerate()
            .map(|(i, &frequency_hz)| {
                // The estimate's frequencies are in config order, but one may be missing.
                let own = per.iter().find(|f| {
                    f.frequency_hz == frequency_hz && f.pairs > 0 && f.orientation_deg.is_finite()
                });
                let (alpha, lag_s, eta, from) = match own {
                    Some(f) => (f.orientation_deg, f.lag_s, f.eta, "frequency"),
                    None => (o.orientation_deg, o.lag_s, o.eta, "combined"),
                };
                let rad = alpha.to_radians();
                let model = Model {
                    orientation_deg: alpha,
                    u: rad.sin(),
                    v: rad.cos(),
                    lag_s,
                    eta,
                    from,
                };
                let delay_ns = ((lag_s + self.meta.memory_delay_s) * 1e9).round() as i64;
                let travel_ns = |x: f64, y: f64| {
                    if self.meta.travel_time {
                        let r = (x - origin * model.u).hypot(y - origin * model.v);
                        (r / self.meta.sound_speed_mps * 1e9).round() as i64
                    } else {
                        0
                    }
                };
                let predicted = track
                    .iter()
                    .step_by(stride)
                    .filter_map(|p| {
                        let xi = predict_xi(&model, origin, p.x_m, p.y_m)?;
                        let t = p.timestamp_ns.saturating_add(delay_ns);
                        Some([ms(t.saturating_add(travel_ns(p.x_m, p.y_m))), xi])
                    })
                    .collect();
                let residuals: Vec<[f64; 2]> = self.bearings[i]
                    .items()
                    .iter()
                    .filter_map(|b| {
                        // The ship where the sound left it: one step of the travel time
                        // from where it was at t - delay is within millimetres.
                        let t = b.timestamp_ns.saturating_sub(delay_ns);
                        let (x0, y0) = dense_track_at(&track, t)?;
                        let (x, y) = dense_track_at(&track, t.saturating_sub(travel_ns(x0, y0)))?;
                        Some([b.t_ms, b.xi - predict_xi(&model, origin, x, y)?])
                    })
                    .collect();
                let residual_rms_xi = (!residuals.is_empty()).then(|| {
                    (residuals.iter().map(|r| r[1] * r[1]).sum::<f64>() / residuals.len() as f64)
                        .sqrt()
                });
                FrequencyModel {
                    frequency_hz,
                    from: model.from,
                    predicted,
                    residuals,
                    residual_rms_xi,
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests;
