//! The sine estimator's estimate: each frequency's fit as a `FrequencyEstimate` with its
//! sine detail (the elevation model, h and the evidence included), and the combination.

use super::*;
use crate::orientation::Progress;

impl SineEstimator {
    fn frequency_estimate(&self, i: usize, in_combination: bool) -> Option<FrequencyEstimate> {
        let f = self.fit(i)?;
        let (u, v) = f.alpha_deg.to_radians().sin_cos();
        let [lo, hi] = frequency_interval(f);
        Some(FrequencyEstimate {
            frequency_hz: *self.frequencies_hz.get(i)?,
            orientation_deg: f.alpha_deg,
            u,
            v,
            lag_updates: (f.lag_s / self.update_s).round() as i64,
            lag_s: f.lag_s,
            eta: f.eta,
            delta_deg: f.rms_xi.min(1.0).asin().to_degrees(),
            pairs: f.used,
            side: f.side,
            ci95_deg: Some([f.alpha_deg + lo, f.alpha_deg + hi]),
            eta_in_range: f.eta_in_range,
            in_combination,
            detail: FrequencyDetail::Sine {
                residual_rms_xi: f.rms_xi,
                bearings_used: f.used,
                bearings_downweighted: f.downweighted,
                elevation_model: match f.elevation {
                    Elevation::Constant(_) => ElevationModel::Constant,
                    Elevation::Height(_) => ElevationModel::Height,
                },
                source_height_m: f.elevation.height_m(),
                sigma_source_height_m: f.elevation.height_m().map(|_| f.unc.sigma_height_m),
                elevation_evidence: f.evidence.is_finite().then_some(f.evidence),
            },
        })
    }

    /// Where the run stands: the lag's 95% half-width that of the frequencies combined
    /// (`included`, bits over `entry_index`; `combined_lag`), the lever arm's share their
    /// mean.
    fn progress(&self, half_width_deg: f64, included: u64) -> Progress {
        let (mut k, mut arm) = (0, 0.0);
        for (j, &i) in self.entry_index.iter().enumerate().take(64) {
            if included & (1 << j) == 0 {
                continue;
            }
            if let Some(f) = self.fit(i) {
                arm += Z95 * f.unc.sigma_arm_deg;
                k += 1;
            }
        }
        let lag = self
            .combined_lag(included)
            .map_or(f64::NAN, |(_, half)| half);
        let arm = if k > 0 { arm / k as f64 } else { 0.0 };
        Progress::new(half_width_deg, self.target_ci_deg, lag, arm).with_next_leg(self.next_leg)
    }

    /// The lag of the frequencies combined (`included`) and its 95% half-width: their lags
    /// weighted by 1 / h^2 (h each one's half-width, `lag_half_width`), and the same
    /// weighted mean of their half-widths. The one clock and track are every frequency's:
    /// their lag errors are taken as common (not averaged down), as the combination's
    /// alpha takes its common share. A plain mean let a frequency whose fit had failed
    /// (its lag 28 s off, its interval tens of seconds) carry a ship's lag 13 s away from its other, sound
    /// frequency's; the traffic estimator's joint then met two such ships at a tight,
    /// wrong orientation. None without a finite half-width.
    fn combined_lag(&self, included: u64) -> Option<(f64, f64)> {
        let (mut sw, mut lag, mut half) = (0.0, 0.0, 0.0);
        for (j, &i) in self.entry_index.iter().enumerate().take(64) {
            if included & (1 << j) == 0 {
                continue;
            }
            let Some(f) = self.fit(i) else { continue };
            let h = lag_half_width(f);
            if !(h.is_finite() && f.lag_s.is_finite()) {
                continue;
            }
            // A lag known to within a millisecond weighs as one so known: no division by 0.
            let w = 1.0 / h.max(1e-3).powi(2);
            sw += w;
            lag += w * f.lag_s;
            half += w * h;
        }
        (sw > 0.0).then(|| (lag / sw, half / sw))
    }

    /// The combination's interval over the lags of the frequencies' profiles, relative to
    /// its alpha, degrees: alpha's shifts over each lag interval, averaged with the weights
    /// 1 / sigma^2 over the frequencies combined (the lag and its trade with alpha are the
    /// same ship's and track's for all: their shifts are taken as common, not averaged
    /// down), and about them the combination's sigma scaled as the frequencies' with the
    /// lag held; `factor` and `arm` are the combination's (`interval_factor`). None when
    /// no frequency combined has a profile.
    fn profile_extent(&self, c: &Combined, factor: f64, arm: f64) -> Option<[f64; 2]> {
        let (mut sw, mut lo, mut hi, mut ratio) = (0.0, 0.0, 0.0, 0.0);
        for (j, &i) in self.entry_index.iter().enumerate().take(64) {
            if c.included & (1 << j) == 0 {
                continue;
            }
            let Some(f) = self.fit(i) else { continue };
            let Some(p) = f.profile else { continue };
            let sigma = f.unc.sigma_alpha_deg;
            if !(sigma > 0.0 && sigma.is_finite()) {
                continue;
            }
            let w = 1.0 / (sigma * sigma);
            sw += w;
            lo += w * p.alpha_shift_deg[0];
            hi += w * p.alpha_shift_deg[1];
            ratio += w * (f.unc.sigma_alpha_given_lag_deg / sigma).min(1.0);
        }
        if !(sw > 0.0) {
            return None;
        }
        let half = Z95 * widened(c.sigma_deg * ratio / sw, arm, factor);
        Some([lo / sw - half, hi / sw + half])
    }

    /// The combination's t / z and its lever arm's sigma: the frequencies' factors and
    /// arm sigmas averaged with the weights 1 / sigma^2 over those combined (the same
    /// ship and track: their bearings' effective counts are alike, not pooled).
    fn interval_factor(&self, c: &Combined) -> (f64, f64) {
        let (mut sw, mut factor, mut arm) = (0.0, 0.0, 0.0);
        for (j, &i) in self.entry_index.iter().enumerate().take(64) {
            if c.included & (1 << j) == 0 {
                continue;
            }
            let Some(f) = self.fit(i) else { continue };
            let sigma = f.unc.sigma_alpha_deg;
            if !(sigma > 0.0 && sigma.is_finite() && f.unc.interval_factor.is_finite()) {
                continue;
            }
            let w = 1.0 / (sigma * sigma);
            sw += w;
            factor += w * f.unc.interval_factor;
            arm += w * f.unc.sigma_arm_deg;
        }
        if sw > 0.0 {
            (factor / sw, arm / sw)
        } else {
            (1.0, 0.0)
        }
    }

    /// Refits if bearings came since the last refit, and puts the estimate into `out`
    /// (its per-frequency list reused: nothing allocated once it held every frequency).
    pub fn estimate_into(&mut self, out: &mut Option<Estimate>) {
        self.refit();
        self.last_estimate_into(out);
    }

    /// The estimate of the last refit into `out`.
    pub fn last_estimate_into(&self, out: &mut Option<Estimate>) {
        let Some(c) = self.combined else {
            *out = None;
            return;
        };
        let s = &self.sine_stats;
        let detail = EstimateDetail::Sine {
            residual_rms_xi: 0.0,
            bearings_used: 0,
            bearings_downweighted: 0,
            bearings_other_peak: s.bearings_other_peak,
            refits: s.refits,
            elevation_model: self.settings.elevation,
            source_height_m: None,
            elevation_evidence: None,
        };
        let mut e = out.take().unwrap_or_else(|| {
            Estimate::empty(Method::Sine, SINE_COMBINATION, self.fits.len(), detail)
        });
        e.per_frequency.clear();
        let (mut lag, mut eta, mut delta, mut rms, mut kept) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let (mut pairs, mut down) = (0, 0);
        // The elevation models of the frequencies combined: one, or "auto" when they
        // differ; the mean height of those on the height model.
        let (mut model, mut height, mut heights) = (None, 0.0, 0.0);
        for (k, &i) in self.entry_index.iter().enumerate() {
            let inside = c.included & (1 << k) != 0;
            if let Some(fe) = self.frequency_estimate(i, inside) {
                if let FrequencyDetail::Sine {
                    residual_rms_xi,
                    bearings_downweighted,
                    elevation_model,
                    source_height_m,
                    ..
                } = fe.detail
                {
                    down += bearings_downweighted;
                    if inside {
                        rms += residual_rms_xi;
                        model = match model {
                            None => Some(elevation_model),
                            Some(m) if m == elevation_model => Some(m),
                            Some(_) => Some(ElevationModel::Auto),
                        };
                        if let Some(h) = source_height_m {
                            height += h;
                            heights += 1.0;
                        }
                    }
                }
                if inside {
                    lag += fe.lag_s;
                    eta += fe.eta;
                    delta += fe.delta_deg;
                    kept += 1.0;
                }
                pairs += fe.pairs;
                e.per_frequency.push(fe);
            }
        }
        e.detail = EstimateDetail::Sine {
            residual_rms_xi: rms / kept,
            bearings_used: pairs,
            bearings_downweighted: down,
            bearings_other_peak: s.bearings_other_peak,
            refits: s.refits,
            elevation_model: model.unwrap_or(self.settings.elevation),
            source_height_m: (heights > 0.0).then(|| height / heights),
            elevation_evidence: self
                .elevation_evidence
                .is_finite()
                .then_some(self.elevation_evidence),
        };
        let (u, v) = c.alpha_deg.to_radians().sin_cos();
        let (factor, arm) = self.interval_factor(&c);
        let half = Z95 * widened(c.sigma_deg, arm, factor);
        e.orientation_deg = c.alpha_deg;
        e.u = u;
        e.v = v;
        e.lag_s = self
            .combined_lag(c.included)
            .map_or(lag / kept, |(lag, _)| lag);
        e.eta = eta / kept;
        e.delta_deg = delta / kept;
        e.pairs = pairs;
        e.combination = std::borrow::Cow::Borrowed(SINE_COMBINATION);
        e.method = Method::Sine;
        // Under auto with the constant model chosen, the hull of its interval and the
        // height model's (`height_combined`): the interval holds under either model.
        let (mut lo, mut hi) = (-half, half);
        if let Some([plo, phi]) = self.profile_extent(&c, factor, arm) {
            lo = lo.min(plo);
            hi = hi.max(phi);
        }
        if let Some(h) = self.height_combined {
            let d = crate::base::angle::wrap_deg(h.alpha_deg - c.alpha_deg);
            // The height model's fits are of the same bearings: the constant fits' factor
            // (theirs have one parameter more, a t a little larger early in a run).
            let half_h = Z95 * widened(h.sigma_deg, arm, factor);
            lo = lo.min(d - half_h);
            hi = hi.max(d + half_h);
        }
        e.ci95_deg = Some([c.alpha_deg + lo, c.alpha_deg + hi]);
        e.progress = Some(self.progress((hi - lo) / 2.0, c.included));
        *out = Some(e);
    }
}

/// One frequency's lag 95% half-width, seconds: its covariance's (times t / z), or its
/// profile's where that is wider.
fn lag_half_width(f: &FrequencyFit) -> f64 {
    let profile = f.profile.map_or(0.0, |p| p.lag_half_width_s(f.lag_s));
    (Z95 * f.unc.interval_factor * f.unc.sigma_lag_s).max(profile)
}

/// One frequency's 95% interval relative to its alpha, degrees: its covariance's, widened
/// over its lag profile (alpha's shifts over the lag's interval, each +- its interval
/// with the lag held).
fn frequency_interval(f: &FrequencyFit) -> [f64; 2] {
    let (arm, factor) = (f.unc.sigma_arm_deg, f.unc.interval_factor);
    let half = Z95 * widened(f.unc.sigma_alpha_deg, arm, factor);
    match f.profile {
        Some(p) => {
            let held = Z95 * widened(f.unc.sigma_alpha_given_lag_deg, arm, factor);
            [
                (-half).min(p.alpha_shift_deg[0] - held),
                half.max(p.alpha_shift_deg[1] + held),
            ]
        }
        None => [-half, half],
    }
}

/// `sigma` with its measured part (all but the lever arm's `arm`, which is configured, not
/// measured) times `factor` (t / z: `Uncertainty::interval_factor`).
fn widened(sigma: f64, arm: f64, factor: f64) -> f64 {
    let arm2 = (arm * arm).min(sigma * sigma);
    (factor * factor * (sigma * sigma - arm2) + arm2).sqrt()
}
