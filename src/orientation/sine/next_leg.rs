//! The next leg (issue 17 item 3): from the track so far and the fit, the course for the
//! next [`LEG_S`] s that shrinks the orientation's interval most, by expected information.
//!
//! Each candidate leg starts at the ship's (the source's) last position at its present
//! speed. Its bearings, one per update, are predicted with the fit's model at its solution
//! (m, lag, the elevation model's eta or height); each adds its Fisher information J J^T /
//! var, J the bearing's derivative in (m_x, m_y, lag, height), to that of the bearings so
//! far (the same sum over their own sights). Alpha's variance is read off the inverse of
//! the sum, so the lag and the height are profiled out (the Schur complement of their
//! block). A bearing's variance is the CRB's (a new bearing's that of the latest ones,
//! scaled with the range squared: 1/r spreading at high SNR) plus the GPS share at its
//! range. The fit's variance factor (reduced chi-square, the memory's serial correlation)
//! scales the information of old and new bearings alike, so each frequency's own interval
//! is scaled by the ratio after / now of the model's variance (the GPS correlation along
//! the track and the frequency combination stay as the fit has them); the lever arm's
//! share does not shrink with bearings and is kept. Candidates: every [`COURSE_STEP_DEG`],
//! the present course and its reciprocal. Runs every [`EVERY_S`] of track, allocating
//! nothing (its buffers are the estimator's, made at start). The turn itself is not
//! modelled: the leg starts on its course at once.

use super::combine::{combine, Entry};
use super::frequency_fit::Stored;
use super::uncertainty::{invert, Z95};
use super::weights::gps_variance;
use super::SineEstimator;
use crate::orientation::progress::NextLeg;

/// The leg's duration, seconds: long enough for a leg to change the geometry (about 1.3
/// km at 7 m/s), short against a calibration run's 400 to 1,000 s.
pub const LEG_S: f64 = 180.0;
/// Spacing of the candidate courses, degrees.
pub const COURSE_STEP_DEG: f64 = 15.0;
/// How often the plan is refreshed, seconds of track: the fit changes little in between,
/// and the plan costs about a refit's sum over the bearings (`benches/orientation.rs`).
pub const EVERY_S: f64 = 30.0;
/// The latest bearings whose CRB variance (per range squared) sets a new bearing's.
const RECENT: usize = 16;
/// Parameters: m_x, m_y, lag, height.
const P: usize = 4;

/// One frequency's information so far and what a new bearing needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Information {
    fisher: [[f64; P]; P],
    model: Model,
    /// A new bearing's CRB variance over its slant range squared, 1 / m^2.
    crb_per_m2: f64,
    /// The track's noise factor at its end (`SourcePoint::interp`).
    interp: f64,
    /// alpha's variance of `fisher` (the model's, not the fit's scale), rad^2.
    var_now: f64,
    /// The fit's own variance of alpha without the lever arm's, deg^2, and the arm's.
    own_var_deg2: f64,
    arm_var_deg2: f64,
    alpha_deg: f64,
    common_share: f64,
}

/// The fit's model at its solution.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Model {
    centre: [f64; 2],
    m: [f64; 2],
    height: Option<f64>,
    /// The GPS variance of a remembered bearing per metre^2 of across-range error,
    /// sigma^2 times the memory's factor.
    gps_sigma_m: f64,
    gps_memory_factor: f64,
}

/// One predicted bearing: its Jacobian row, slant range, xi and elevation factor.
struct Row {
    j: [f64; P],
    slant: f64,
    xi: f64,
    eta: f64,
}

impl Model {
    /// The bearing of a source at (x, y) moving at (vx, vy): q = d / s for d the
    /// horizontal offset from the subarray centre and s its slant length (|d| for the
    /// constant model, where |m| = eta; sqrt(|d|^2 + h^2) for the height model), so
    /// d(m . q)/dp = (m - (m . d) d / s^2) / s, the lag reads the track earlier
    /// (dp / dlag = -v) and dq/dh = -d h / s^3.
    fn row(&self, x: f64, y: f64, vx: f64, vy: f64) -> Option<Row> {
        let (dx, dy) = (x - self.centre[0], y - self.centre[1]);
        let h = self.height.unwrap_or(0.0);
        let s = (dx * dx + dy * dy + h * h).sqrt();
        if !(s > 0.0 && vx.is_finite() && vy.is_finite()) {
            return None;
        }
        let [mx, my] = self.m;
        let md = mx * dx + my * dy;
        let grad = [(mx - md * dx / (s * s)) / s, (my - md * dy / (s * s)) / s];
        let dh = if self.height.is_some() {
            -md * h / (s * s * s)
        } else {
            0.0
        };
        let e = (mx * mx + my * my).sqrt();
        Some(Row {
            j: [dx / s, dy / s, -(grad[0] * vx + grad[1] * vy), dh],
            slant: s,
            xi: md / s,
            eta: e * (dx * dx + dy * dy).sqrt() / s,
        })
    }

    fn gps_var(&self, r: &Row, interp: f64) -> f64 {
        self.gps_memory_factor * gps_variance(self.gps_sigma_m, r.slant, r.eta, r.xi, interp)
    }

    /// alpha's variance of the information `f`, rad^2: the (m_x, m_y) block of its
    /// inverse (the lag and the height profiled out) along d alpha / d m.
    fn alpha_var(&self, f: &[[f64; P]; P]) -> Option<f64> {
        let mut r = *f;
        if self.height.is_none() {
            for c in 0..P {
                r[3][c] = 0.0;
                r[c][3] = 0.0;
            }
            r[3][3] = 1.0;
        }
        let cov = invert(&r)?;
        let [mx, my] = self.m;
        let e2 = mx * mx + my * my;
        let g = [my / e2, -mx / e2];
        let v = g[0] * g[0] * cov[0][0] + 2.0 * g[0] * g[1] * cov[0][1] + g[1] * g[1] * cov[1][1];
        (v.is_finite() && v > 0.0).then_some(v)
    }
}

fn add(f: &mut [[f64; P]; P], j: &[f64; P], w: f64) {
    for r in 0..P {
        for c in 0..P {
            f[r][c] += w * j[r] * j[c];
        }
    }
}

/// The course of a velocity, degrees clockwise from North in [0, 360).
fn course_deg(vx: f64, vy: f64) -> f64 {
    vx.atan2(vy).to_degrees().rem_euclid(360.0)
}

impl SineEstimator {
    /// Refreshes the plan when [`EVERY_S`] of track passed since the last (after a refit:
    /// the track is contiguous and the fits current).
    pub(super) fn plan_next_leg_throttled(&mut self) {
        let Some((_, end)) = self.track.span() else {
            return;
        };
        if self.next_leg_at_s.is_some_and(|at| end - at < EVERY_S) {
            return;
        }
        self.next_leg_at_s = Some(end);
        self.plan_next_leg();
    }

    /// The information so far of every frequency combined, then the best candidate leg
    /// into `self.next_leg` (None without a fit or a track with a velocity).
    pub fn plan_next_leg(&mut self) {
        self.next_leg = None;
        self.track.contiguous();
        let Some(combined) = self.combined else {
            return;
        };
        self.leg_information.iter_mut().for_each(|s| *s = None);
        for (j, &i) in self.entry_index.iter().enumerate().take(64) {
            let info = if combined.included & (1 << j) != 0 {
                self.information(i)
            } else {
                None
            };
            if let Some(slot) = self.leg_information.get_mut(i) {
                *slot = info;
            }
        }
        let Some((_, end)) = self.track.span() else {
            return;
        };
        let Some(p) = self.track.source_at(end, &mut 0) else {
            return;
        };
        let present = course_deg(p.vx, p.vy);
        if !present.is_finite() {
            return;
        }
        let steps = (360.0 / COURSE_STEP_DEG).round() as usize;
        let candidates = [present, (present + 180.0) % 360.0]
            .into_iter()
            .chain((0..steps).map(|k| k as f64 * COURSE_STEP_DEG));
        let mut best: Option<NextLeg> = None;
        for course in candidates {
            let Some(half) = self.predicted_half_width_deg(course) else {
                continue;
            };
            // Strictly smaller: on a tie the present course (first) stays.
            if best.is_none_or(|b| half < b.half_width_deg) {
                best = Some(NextLeg {
                    course_deg: course,
                    duration_s: LEG_S,
                    half_width_deg: half,
                    present_course_deg: present,
                });
            }
        }
        self.next_leg = best;
    }

    /// The course planned at the last [`Self::plan_next_leg`].
    pub fn next_leg(&self) -> Option<NextLeg> {
        self.next_leg
    }

    /// The 95% half-width of the combined orientation predicted after a [`LEG_S`] leg on
    /// `course_deg` from the ship's last position at its present speed, degrees, with the
    /// information of the last [`Self::plan_next_leg`]. None without it.
    pub fn predicted_half_width_deg(&mut self, course_deg: f64) -> Option<f64> {
        let (_, end) = self.track.span()?;
        let p = self.track.source_at(end, &mut 0)?;
        let speed = p.vx.hypot(p.vy);
        let (sx, sy) = course_deg.to_radians().sin_cos();
        let (vx, vy) = (speed * sx, speed * sy);
        let n = (LEG_S / self.update_s).round() as usize;
        self.leg_entries.clear();
        for info in self.leg_information.iter().flatten() {
            let mut f = info.fisher;
            for k in 1..=n {
                let tau = k as f64 * self.update_s;
                let Some(r) = info.model.row(p.x + vx * tau, p.y + vy * tau, vx, vy) else {
                    continue;
                };
                let var = info.crb_per_m2 * r.slant * r.slant + info.model.gps_var(&r, info.interp);
                if var > 0.0 {
                    add(&mut f, &r.j, 1.0 / var);
                }
            }
            let ratio = (info.model.alpha_var(&f)? / info.var_now).min(1.0);
            let var = info.own_var_deg2 * ratio + info.arm_var_deg2;
            self.leg_entries.push(Entry {
                alpha_deg: info.alpha_deg,
                sigma_deg: var.sqrt(),
                common_share: info.common_share,
            });
        }
        combine(&self.leg_entries).map(|c| Z95 * c.sigma_deg)
    }

    /// Frequency `i`'s information so far: its bearings' sights at the fit's solution.
    fn information(&self, i: usize) -> Option<Information> {
        let fit = self.fit(i)?;
        let list = self.bearings.get(i)?;
        let epoch = self.epoch_ns?;
        let g = &self.settings.geometry;
        let n = [
            fit.alpha_deg.to_radians().sin(),
            fit.alpha_deg.to_radians().cos(),
        ];
        let model = Model {
            centre: [g.centre_m * n[0], g.centre_m * n[1]],
            m: fit.m,
            height: fit.elevation.height_m(),
            gps_sigma_m: self.settings.gps_sigma_m,
            gps_memory_factor: g.gps_memory_factor,
        };
        let c = g.sound_speed_mps;
        let mut fisher = [[0.0; P]; P];
        let (mut cursor, mut interp) = (0, 1.0);
        // The latest bearings' CRB variance per slant range squared (a running sum over
        // the last RECENT).
        let (mut recent, mut recent_n) = (0.0, 0usize);
        let from = list.len().saturating_sub(RECENT);
        for (k, b) in list.iter().enumerate() {
            let Some((r, point_interp)) =
                self.sight_row(&model, b, epoch, fit.lag_s, c, &mut cursor)
            else {
                continue;
            };
            let var = b.var + model.gps_var(&r, point_interp);
            if var > 0.0 && var.is_finite() {
                add(&mut fisher, &r.j, 1.0 / var);
            }
            if k >= from && b.var > 0.0 {
                recent += b.var / (r.slant * r.slant);
                recent_n += 1;
                interp = point_interp;
            }
        }
        if recent_n == 0 {
            return None;
        }
        let var_now = model.alpha_var(&fisher)?;
        let arm_var_deg2 = fit.unc.sigma_arm_deg.powi(2);
        Some(Information {
            fisher,
            model,
            crb_per_m2: recent / recent_n as f64,
            interp,
            var_now,
            own_var_deg2: (fit.unc.sigma_alpha_deg.powi(2) - arm_var_deg2).max(0.0),
            arm_var_deg2,
            alpha_deg: fit.alpha_deg,
            common_share: fit.unc.common_share,
        })
    }

    /// The predicted row of a stored bearing: the track read at its emission time (the
    /// lag and the travel time over its slant range, one iteration).
    fn sight_row(
        &self,
        model: &Model,
        b: &Stored,
        epoch: i64,
        lag: f64,
        c: f64,
        cursor: &mut usize,
    ) -> Option<(Row, f64)> {
        let t = (b.t_ns - epoch) as f64 * 1e-9 - lag;
        let p = self.track.locate(t, cursor, false, [0.0, 0.0])?;
        let first = model.row(p.x, p.y, 0.0, 0.0)?;
        let p = self.track.source_at(t - first.slant / c, cursor)?;
        Some((model.row(p.x, p.y, p.vx, p.vy)?, p.interp))
    }
}
