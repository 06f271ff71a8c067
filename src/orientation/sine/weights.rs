//! The variance of one bearing, from the Cramer-Rao bound of a single source on a uniform
//! line (Stoica & Nehorai 1989/1990), and the GPS error's share at the bearing's range.

/// The bearing-chain facts the bound needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CrbModel {
    /// M_s: the size MUSIC works on (sensors - smoothing_subarrays + 1).
    pub smoothed_size: f64,
    /// 2 pi d / c, rad per Hz (times f gives kappa of the steering phase per sensor).
    pub kappa_per_hz: f64,
    /// (1 + lambda) / (1 - lambda) for the remembering factor lambda.
    pub memory_gain: f64,
}

/// Largest variance given to a bearing: xi lives in [-1, 1], so a bearing with no
/// information at all is worth no less than this.
pub const MAX_VARIANCE: f64 = 1.0;

/// Variance of a bearing whose quality is not known (reloaded from a journal): a typical
/// high-SNR bearing of the paper's array. Only the relative weights matter for the point
/// estimate; the residuals set the scale of the interval.
pub const UNKNOWN_VARIANCE: f64 = 1e-6;

impl CrbModel {
    /// Var(xi) of a bearing at `frequency_hz` with the eigen ratio `eigen_ratio_db` over
    /// `snapshots` snapshots.
    ///
    /// The stochastic CRB of one source with power P in white noise sigma^2 on M sensors
    /// over N snapshots (derived in src/dsp/music_tests.rs) is
    ///   var = 6 (1 + M SNR) / (N M^2 SNR^2 (M^2 - 1) kappa^2),  SNR = P / sigma^2,
    /// that is the high-SNR form 6 / (N SNR M (M^2 - 1) kappa^2) times (1 + 1 / (M SNR)),
    /// which matters at the low SNRs where weights matter most. M is the smoothed size
    /// M_s (MUSIC searches the smoothed covariance; its largest eigenvalue is
    /// sigma^2 + M_s P, so the measured ratio lambda_max / noise mean = 1 + M_s SNR gives
    /// SNR). N is the effective snapshot count of the remembered covariance: its weights
    /// (1 - lambda) lambda^k have sum of squares (1 - lambda) / (1 + lambda), so
    /// N_eff = N (1 + lambda) / (1 - lambda). The Monte Carlo in `tests.rs`
    /// (`the_crb_variance_matches_music_on_the_remembered_covariance`) checks this against
    /// the real covariance stage and MUSIC scanner; the fit uses these only as relative
    /// weights, its interval takes the scale from the residuals.
    pub fn variance(&self, frequency_hz: f64, eigen_ratio_db: f64, snapshots: u32) -> f64 {
        let ms = self.smoothed_size;
        let ratio = 10f64.powf(eigen_ratio_db / 10.0);
        let snr = (ratio - 1.0) / ms;
        let n_eff = f64::from(snapshots.max(1)) * self.memory_gain;
        let kappa = self.kappa_per_hz * frequency_hz;
        let var = 6.0 * (1.0 + ms * snr)
            / (n_eff * ms * ms * snr * snr * (ms * ms - 1.0) * kappa * kappa);
        if var.is_finite() && var > 0.0 {
            var.min(MAX_VARIANCE)
        } else if eigen_ratio_db.is_nan() {
            UNKNOWN_VARIANCE
        } else {
            MAX_VARIANCE
        }
    }
}

/// Var(xi) from a GPS error of `sigma_m` on each axis at range `r_m`: only the component
/// across the line of sight turns the direction, by sigma / r rad, and xi = m . q changes by
/// eta times the across-component of n, sqrt(eta^2 - xi^2). `interp` is the track's noise
/// factor at that point (the sum of the squared weights of the fixes in it).
pub fn gps_variance(sigma_m: f64, r_m: f64, eta: f64, xi: f64, interp: f64) -> f64 {
    if sigma_m == 0.0 || r_m <= 0.0 {
        return 0.0;
    }
    let across = (eta * eta - xi * xi).max(0.0);
    (sigma_m / r_m).powi(2) * across * interp
}
