//! MUSIC bearing estimation on a (smoothed) covariance: Hermitian eigendecomposition,
//! coarse scan of the pseudospectrum over xi in [-1, 1], golden-section refinement of
//! the highest peak (paper section 3, Stoica & Nehorai).

use nalgebra::DMatrix;

use super::eigen::{EigenError, HermitianEigen};
use super::kernels::trigonometric_polynomial;
use super::order::mdl_order;
use super::{steering_vector, C64};

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MusicError {
    #[error("covariance size {size} must exceed the {sources} sources, which must be >= 1")]
    Sources { size: usize, sources: usize },
    #[error("scan step {0} is not in (0, 1]")]
    ScanStep(f64),
    #[error("refine tolerance {0} is not positive")]
    RefineTolerance(f64),
    #[error("{name} {value} is not a positive finite number")]
    Parameter { name: &'static str, value: f64 },
    #[error("covariance is {rows} x {cols}, the scanner expects {size} x {size}")]
    Shape {
        rows: usize,
        cols: usize,
        size: usize,
    },
    #[error("covariance has non-finite entries")]
    NonFinite,
    #[error("covariance has no positive eigenvalue (no signal or silent channels)")]
    Degenerate,
    #[error("eigendecomposition did not converge")]
    NoConvergence,
    #[error("the source count is estimated but the effective snapshot count {0} is not > 1")]
    Snapshots(f64),
}

/// How the scanner sets the signal-subspace dimension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SourceOrder {
    /// Always this many (>= 1).
    Fixed(usize),
    /// Per update, by MDL (`dsp::order`) on the covariance's eigenvalues, from 1 (an order
    /// of 0, noise alone, still scans one) to `cap`.
    Mdl { cap: usize },
}

impl SourceOrder {
    /// The largest dimension it may use.
    pub fn max(self) -> usize {
        match self {
            SourceOrder::Fixed(n) => n,
            SourceOrder::Mdl { cap } => cap,
        }
    }
}

/// One MUSIC estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MusicEstimate {
    /// The refined bearing, in [-1, 1].
    pub xi: f64,
    /// 10 log10(P(xi) / median of P over the coarse scan).
    pub peak_over_floor_db: f64,
    /// 10 log10(largest eigenvalue / mean of the noise eigenvalues).
    pub eigen_ratio_db: f64,
    /// The mean of the noise eigenvalues: the noise power per sensor (>= 0).
    pub noise_power: f64,
    /// The signal-subspace dimension used: the fixed count, or MDL's (at least 1), reduced
    /// to 1 where no weaker peak is [`RESOLVED_BEAMS`] from the highest.
    pub sources: usize,
    /// The order estimate: MDL's (0 when it finds noise alone), or the fixed count.
    pub order: usize,
    /// Weaker peaks (another source: a second ship), strongest first; the first
    /// `other_peaks_len` are set.
    pub other_peaks: [Peak; MAX_OTHER_PEAKS],
    pub other_peaks_len: usize,
}

/// A refined pseudospectrum peak.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Peak {
    pub xi: f64,
    /// 10 log10(P(xi) / median of P over the coarse scan).
    pub peak_over_floor_db: f64,
    /// The eigen ratio a lone source of this peak's power would give, 10 log10(1 + M_s
    /// P / noise) (P from [`source_power`]): what its Cramer-Rao variance needs. 0 when
    /// not known.
    #[serde(default)]
    pub eigen_ratio_db: f64,
    /// Its source's power over the strongest peak's, both from [`source_power`]: the
    /// share of the update's tonal power that is its. 0 when not known.
    #[serde(default)]
    pub relative_power: f64,
}

/// A weaker peak closer to the highest than this many beamwidths (c / (f d M_s) in xi, the
/// Rayleigh width of the smoothed subarray) is the same source's lobe split, not another
/// source: measured 0.02 to 0.05 in xi (0.15 to 0.45 beams) on the default time-domain
/// run, a ship moving through the covariance's memory, where MDL finds 2 sources in 64% of
/// the updates.
pub const RESOLVED_BEAMS: f64 = 0.5;

/// Weaker peaks reported besides the highest: every peak of the most sources "auto"
/// finds.
pub const MAX_OTHER_PEAKS: usize = crate::config::MAX_AUTO_SOURCES - 1;
/// A weaker peak is reported when it stands this far above the scan's median...
pub const OTHER_PEAK_MIN_DB: f64 = 6.0;
/// ...and the pseudospectrum dips this far below it on the way to the highest peak (a lobe
/// of its own, not a ripple on the main peak's skirt).
pub const OTHER_PEAK_DIP_DB: f64 = 3.0;

/// The MUSIC scanner of one frequency, built once: the coarse grid's steering vectors are
/// precomputed and every buffer sized (the eigendecomposition's too), so that an update
/// allocates nothing.
pub struct MusicScanner {
    size: usize,
    order: SourceOrder,
    /// The dimension of the last estimate.
    sources: usize,
    frequency_hz: f64,
    /// The frequency the coarse grid's steering vectors were tabulated at.
    grid_frequency_hz: f64,
    spacing_m: f64,
    sound_speed_mps: f64,
    refine_tolerance: f64,
    /// Coarse grid over [-1, 1], both ends included.
    grid: Vec<f64>,
    /// The phase step of each grid point's steering vector, z_g = a_1(xi_g) (a_m = z_g^m),
    /// real and imaginary parts.
    grid_re: Vec<f64>,
    grid_im: Vec<f64>,
    /// a^H a per grid point.
    grid_norm2: Vec<f64>,
    /// The lag sums r_l of the signal projector (see `scan_with`), l = 0..size, real and
    /// imaginary parts.
    lag_re: Vec<f64>,
    lag_im: Vec<f64>,
    /// Pseudospectrum over the grid, and a copy for the median.
    scan: Vec<f64>,
    /// The scan's values as `f64::total_cmp`'s integer keys (see `total_order_key`).
    scan_sorted: Vec<i64>,
    /// Eigenvectors of the largest eigenvalues, as columns (`order.max()` of them; the
    /// first `sources` are the last estimate's).
    signal: DMatrix<C64>,
    /// l_s - noise of the first `sources` eigenvalues (for [`source_power`]).
    excess: Vec<f64>,
    eigen: HermitianEigen,
    trial: Vec<C64>,
}

impl MusicScanner {
    /// A scanner for `size` x `size` covariances (the smoothed size) of a uniform line of
    /// spacing `spacing_m` at `frequency_hz`.
    pub fn new(
        size: usize,
        sources: usize,
        frequency_hz: f64,
        spacing_m: f64,
        sound_speed_mps: f64,
        scan_step: f64,
        refine_tolerance: f64,
    ) -> Result<Self, MusicError> {
        Self::with_order(
            size,
            SourceOrder::Fixed(sources),
            frequency_hz,
            spacing_m,
            sound_speed_mps,
            scan_step,
            refine_tolerance,
        )
    }

    /// As [`Self::new`] with the dimension fixed or estimated per update.
    pub fn with_order(
        size: usize,
        order: SourceOrder,
        frequency_hz: f64,
        spacing_m: f64,
        sound_speed_mps: f64,
        scan_step: f64,
        refine_tolerance: f64,
    ) -> Result<Self, MusicError> {
        let sources = order.max();
        if sources == 0 || sources >= size {
            return Err(MusicError::Sources { size, sources });
        }
        for (name, value) in [
            ("frequency_hz", frequency_hz),
            ("spacing_m", spacing_m),
            ("sound_speed_mps", sound_speed_mps),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(MusicError::Parameter { name, value });
            }
        }
        if !(scan_step.is_finite() && scan_step > 0.0 && scan_step <= 1.0) {
            return Err(MusicError::ScanStep(scan_step));
        }
        if !(refine_tolerance.is_finite() && refine_tolerance > 0.0) {
            return Err(MusicError::RefineTolerance(refine_tolerance));
        }
        // An even grid of at most `scan_step` spacing with both ends exactly on +-1.
        let intervals = (2.0 / scan_step - 1e-9).ceil().max(1.0) as usize;
        let grid: Vec<f64> = (0..=intervals)
            .map(|g| (-1.0 + 2.0 * g as f64 / intervals as f64).clamp(-1.0, 1.0))
            .collect();
        let points = grid.len();
        let mut scanner = MusicScanner {
            size,
            order,
            sources,
            frequency_hz,
            grid_frequency_hz: frequency_hz,
            spacing_m,
            sound_speed_mps,
            refine_tolerance,
            scan: vec![0.0; points],
            scan_sorted: vec![0; points],
            grid,
            grid_re: vec![0.0; points],
            grid_im: vec![0.0; points],
            grid_norm2: vec![0.0; points],
            lag_re: vec![0.0; size],
            lag_im: vec![0.0; size],
            signal: DMatrix::zeros(size, sources),
            excess: vec![0.0; sources],
            eigen: HermitianEigen::new(size),
            trial: vec![C64::new(0.0, 0.0); size],
        };
        scanner.fill_grid();
        Ok(scanner)
    }

    /// The coarse grid's steering vectors at `grid_frequency_hz`.
    fn fill_grid(&mut self) {
        let scale = 2.0 * std::f64::consts::PI * self.grid_frequency_hz * self.spacing_m
            / self.sound_speed_mps;
        for (g, &xi) in self.grid.iter().enumerate() {
            // a_m = z^m: the scan needs z alone (`scan_with`), and a^H a, summed over the
            // powers as the refinement's `pseudospectrum_at` forms them.
            let step = C64::from_polar(1.0, scale * xi);
            self.grid_re[g] = step.re;
            self.grid_im[g] = step.im;
            let (mut a, mut norm2) = (C64::new(1.0, 0.0), 0.0);
            for _ in 0..self.size {
                norm2 += a.norm_sqr();
                a *= step;
            }
            self.grid_norm2[g] = norm2;
        }
    }

    /// The frequency the scanner's steering vectors are for.
    pub fn frequency_hz(&self) -> f64 {
        self.frequency_hz
    }

    /// Scans at `frequency_hz` from now on (a line whose frequency drifts, or a slot
    /// given to another line). The refinement, the source powers and the beamwidth use it
    /// exactly; the coarse grid is tabulated again (a sincos per sensor and grid point) only
    /// once the frequency has moved more than a quarter of the grid's step, relatively, from the grid's: a grid at f (1 + r) puts
    /// the peak of a source at xi at xi / (1 + r), at most r off, so within a quarter step
    /// and well inside the bracket of one step either side that the refinement searches
    /// (5e-4 at the default 0.002 step: 0.35 Hz at 702 Hz). Allocates nothing.
    pub fn set_frequency(&mut self, frequency_hz: f64) -> Result<(), MusicError> {
        if !(frequency_hz.is_finite() && frequency_hz > 0.0) {
            return Err(MusicError::Parameter {
                name: "frequency_hz",
                value: frequency_hz,
            });
        }
        self.frequency_hz = frequency_hz;
        let step = self.grid.get(1).map_or(2.0, |x| x - self.grid[0]);
        if (frequency_hz - self.grid_frequency_hz).abs() > 0.25 * step * frequency_hz {
            self.grid_frequency_hz = frequency_hz;
            self.fill_grid();
        }
        Ok(())
    }

    /// The coarse grid.
    pub fn grid(&self) -> &[f64] {
        &self.grid
    }

    /// The pseudospectrum over the grid from the last estimate.
    pub fn scan(&self) -> &[f64] {
        &self.scan
    }

    /// The signal subspace (eigenvectors of the largest eigenvalues) of the last estimate.
    pub fn signal_subspace(&self) -> nalgebra::DMatrixView<'_, C64> {
        self.signal.columns(0, self.sources)
    }

    /// Estimates the bearing of the strongest peak of `covariance` (Hermitian,
    /// `size` x `size`) with a fixed source count (an estimated one needs
    /// [`Self::estimate_with_snapshots`]).
    pub fn estimate(&mut self, covariance: &DMatrix<C64>) -> Result<MusicEstimate, MusicError> {
        self.estimate_with_snapshots(covariance, f64::NAN)
    }

    /// Estimates the bearing of the strongest peak of `covariance`, with the source count
    /// estimated for a covariance of `effective_snapshots` (`CovarianceStage::
    /// effective_snapshots`) where the order is [`SourceOrder::Mdl`].
    pub fn estimate_with_snapshots(
        &mut self,
        covariance: &DMatrix<C64>,
        effective_snapshots: f64,
    ) -> Result<MusicEstimate, MusicError> {
        let k = self.size;
        if covariance.nrows() != k || covariance.ncols() != k {
            return Err(MusicError::Shape {
                rows: covariance.nrows(),
                cols: covariance.ncols(),
                size: k,
            });
        }
        if covariance
            .iter()
            .any(|x| !(x.re.is_finite() && x.im.is_finite()))
        {
            return Err(MusicError::NonFinite);
        }
        self.eigen
            .decompose(covariance, self.order.max())
            .map_err(|e| match e {
                EigenError::NonFinite => MusicError::NonFinite,
                _ => MusicError::NoConvergence,
            })?;
        let values = self.eigen.values();
        let largest = values[0];
        if !(largest > 0.0) {
            return Err(MusicError::Degenerate);
        }
        let order = match self.order {
            SourceOrder::Fixed(n) => n,
            SourceOrder::Mdl { cap } => {
                if !(effective_snapshots.is_finite() && effective_snapshots > 1.0) {
                    return Err(MusicError::Snapshots(effective_snapshots));
                }
                mdl_order(values, effective_snapshots, cap)
            }
        };
        let mut estimate = self.scan_with(order.max(1), order);
        let estimated = matches!(self.order, SourceOrder::Mdl { .. });
        // Some dimensions may hold one source spread (a ship moving through the memory of
        // the covariance splits its lobe by a fraction of the beam), not another ship: one
        // dimension per source resolved, as the chain's model of the memory expects; again
        // on the new scan, whose lobes may split in turn (the dimension only falls).
        while estimated && estimate.sources > 1 {
            let resolved = self.resolved(&estimate);
            if resolved >= estimate.sources {
                break;
            }
            estimate = self.scan_with(resolved, order);
        }
        Ok(estimate)
    }

    /// The sources `estimate`'s peaks resolve: peaks closer than [`RESOLVED_BEAMS`]
    /// beamwidths (c / (f d M_s) in xi) to a stronger one are its lobe split, not sources
    /// of their own. At least 1.
    fn resolved(&self, estimate: &MusicEstimate) -> usize {
        let beam = self.sound_speed_mps / (self.frequency_hz * self.spacing_m * self.size as f64);
        let apart = RESOLVED_BEAMS * beam;
        let others = &estimate.other_peaks[..estimate.other_peaks_len];
        let mut heads = [estimate.xi; MAX_OTHER_PEAKS + 1];
        let mut count = 1;
        for p in others {
            if heads[..count].iter().all(|h| (p.xi - h).abs() >= apart) {
                heads[count] = p.xi;
                count += 1;
            }
        }
        count
    }

    /// The scan, the highest peak and the weaker ones with a signal subspace of `sources`
    /// eigenvectors of the last decomposition (`order` is reported as the estimate).
    fn scan_with(&mut self, sources: usize, order: usize) -> MusicEstimate {
        let k = self.size;
        let values = self.eigen.values();
        let largest = values[0];
        self.sources = sources;
        for s in 0..self.sources {
            if let Some(v) = self.eigen.vector(s) {
                self.signal.column_mut(s).copy_from_slice(v);
            }
        }
        let noise_mean = values[self.sources..].iter().sum::<f64>() / (k - self.sources) as f64;
        for (e, &l) in self.excess.iter_mut().zip(values) {
            *e = l - noise_mean;
        }
        // Noise eigenvalues of a rank-deficient matrix may round to <= 0.
        let noise_floor = noise_mean.max(largest * f64::EPSILON);
        let eigen_ratio_db = 10.0 * (largest / noise_floor).log10();

        // ||Es^H a||^2 over the grid as a trigonometric polynomial in z = a_1:
        // sum_s |sum_m conj(e_sm) z^m|^2 = r_0 + 2 Re sum_(l>=1) r_l z^l, with r_l =
        // sum_s sum_n conj(e_s(n+l)) e_sn the lag sums of Es Es^H. One Horner pass over the
        // grid whatever the number of sources, and no table of steering vectors to read
        // (20 slots' tables, 300 kB each, did not stay in cache).
        self.fill_lag_sums();
        trigonometric_polynomial(
            &self.lag_re,
            &self.lag_im,
            &self.grid_re,
            &self.grid_im,
            &mut self.scan,
        );
        for (p, &norm2) in self.scan.iter_mut().zip(&self.grid_norm2) {
            // Guarded against a denominator that rounds to <= 0 at an exact peak.
            *p = 1.0 / (norm2 - *p).max(norm2 * 1e-15);
        }
        let mut best = 0;
        for (g, &p) in self.scan.iter().enumerate() {
            if p > self.scan[best] {
                best = g;
            }
        }
        // The median by integer keys: the same order as `f64::total_cmp` for a selection
        // that compares plain integers.
        for (key, &p) in self.scan_sorted.iter_mut().zip(&self.scan) {
            *key = total_order_key(p);
        }
        let mid = self.scan_sorted.len() / 2;
        let (_, &mut median_key, _) = self.scan_sorted.select_nth_unstable(mid);
        let median = f64::from_bits(total_order_key_inverse(median_key));

        // The highest coarse point's neighbours bracket the peak.
        let lo = self.grid[best.saturating_sub(1)];
        let hi = self.grid[(best + 1).min(self.grid.len() - 1)];
        let (xi, peak) = self.refine(lo, hi);
        let xi = xi.clamp(-1.0, 1.0);
        let mut estimate = MusicEstimate {
            xi,
            peak_over_floor_db: 10.0 * (peak / median).log10(),
            eigen_ratio_db,
            noise_power: noise_mean.max(0.0),
            sources: self.sources,
            order,
            other_peaks: [Peak::default(); MAX_OTHER_PEAKS],
            other_peaks_len: 0,
        };
        let strongest_power = self.source_power(xi);
        self.other_peaks(best, median, &mut estimate);
        let noise = noise_floor;
        for p in &mut estimate.other_peaks[..estimate.other_peaks_len] {
            let power = self.source_power(p.xi);
            p.eigen_ratio_db = 10.0 * (1.0 + k as f64 * power / noise).log10();
            p.relative_power = if strongest_power > 0.0 {
                power / strongest_power
            } else {
                0.0
            };
        }
        estimate
    }

    /// r_l = sum_s sum_n conj(e_s(n+l)) e_sn over the first `sources` signal vectors.
    fn fill_lag_sums(&mut self) {
        let k = self.size;
        for l in 0..k {
            let mut sum = C64::new(0.0, 0.0);
            for s in 0..self.sources {
                let e = self.signal.column(s);
                for n in 0..k - l {
                    sum += e[n + l].conj() * e[n];
                }
            }
            self.lag_re[l] = sum.re;
            self.lag_im[l] = sum.im;
        }
    }

    /// The weaker lobes of the coarse scan (local maxima OTHER_PEAK_MIN_DB over the median
    /// with a dip of OTHER_PEAK_DIP_DB towards the highest point `best`), refined.
    fn other_peaks(&mut self, best: usize, median: f64, estimate: &mut MusicEstimate) {
        let threshold = median * 10f64.powf(OTHER_PEAK_MIN_DB / 10.0);
        let dip = 10f64.powf(-OTHER_PEAK_DIP_DB / 10.0);
        let n = self.scan.len();
        // The strongest candidates by coarse height, kept sorted in a fixed array.
        let mut found = [(0usize, 0.0f64); MAX_OTHER_PEAKS];
        let mut count = 0;
        for g in 0..n {
            let p = self.scan[g];
            let left = g == 0 || self.scan[g - 1] < p;
            let right = g + 1 == n || self.scan[g + 1] <= p;
            if g == best || !(left && right) || p < threshold {
                continue;
            }
            let between = if g < best {
                &self.scan[g..best]
            } else {
                &self.scan[best..=g]
            };
            let lowest = between.iter().copied().fold(f64::INFINITY, f64::min);
            if lowest > p * dip {
                continue;
            }
            let slot = found[..count].partition_point(|&(_, q)| q >= p);
            if slot < MAX_OTHER_PEAKS {
                found.copy_within(slot..MAX_OTHER_PEAKS - 1, slot + 1);
                found[slot] = (g, p);
                count = (count + 1).min(MAX_OTHER_PEAKS);
            }
        }
        for (i, &(g, _)) in found[..count].iter().enumerate() {
            let lo = self.grid[g.saturating_sub(1)];
            let hi = self.grid[(g + 1).min(n - 1)];
            let (xi, p) = self.refine(lo, hi);
            estimate.other_peaks[i] = Peak {
                xi: xi.clamp(-1.0, 1.0),
                peak_over_floor_db: 10.0 * (p / median).log10(),
                ..Peak::default()
            };
        }
        estimate.other_peaks_len = count;
    }

    /// P at `xi` with the steering vector computed exactly there, at the configured
    /// frequency.
    fn pseudospectrum_at(&mut self, xi: f64) -> f64 {
        // a_m = step^m by repeated multiplication: one sincos instead of one per sensor;
        // the rounding grows to ~size ulps, far below the refine tolerance.
        let phase = 2.0 * std::f64::consts::PI * self.frequency_hz * self.spacing_m * xi
            / self.sound_speed_mps;
        let step = C64::from_polar(1.0, phase);
        let mut a = C64::new(1.0, 0.0);
        for x in self.trial.iter_mut() {
            *x = a;
            a *= step;
        }
        pseudospectrum(&self.signal, self.sources, &self.trial)
    }

    /// The power per sensor of a source at `xi` as the last estimate's signal subspace
    /// holds it: 1 / sum_s |e_s^H a|^2 / (l_s - noise) (for one source R = P a a^H +
    /// noise I this is P; for several well apart, each one's P). 0 where it is not
    /// defined.
    pub fn source_power(&mut self, xi: f64) -> f64 {
        steering_vector(
            xi,
            self.frequency_hz,
            self.spacing_m,
            self.sound_speed_mps,
            &mut self.trial,
        );
        let mut inverse = 0.0;
        for s in 0..self.sources {
            let mut dot = C64::new(0.0, 0.0);
            for (e, a) in self.signal.column(s).iter().zip(&self.trial) {
                dot += e.conj() * a;
            }
            let excess = self.excess[s];
            if excess > 0.0 {
                inverse += dot.norm_sqr() / excess;
            }
        }
        if inverse > 0.0 {
            1.0 / inverse
        } else {
            0.0
        }
    }

    /// Golden-section search for the maximum of P on [lo, hi], to the refine tolerance.
    /// Returns the best xi seen and P there.
    fn refine(&mut self, mut lo: f64, mut hi: f64) -> (f64, f64) {
        const INV_PHI: f64 = 0.618_033_988_749_894_8;
        let mut x1 = hi - INV_PHI * (hi - lo);
        let mut x2 = lo + INV_PHI * (hi - lo);
        let mut p1 = self.pseudospectrum_at(x1);
        let mut p2 = self.pseudospectrum_at(x2);
        // Bounded even if the tolerance is below what f64 can resolve.
        for _ in 0..200 {
            if hi - lo <= self.refine_tolerance {
                break;
            }
            if p1 >= p2 {
                hi = x2;
                x2 = x1;
                p2 = p1;
                x1 = hi - INV_PHI * (hi - lo);
                p1 = self.pseudospectrum_at(x1);
            } else {
                lo = x1;
                x1 = x2;
                p1 = p2;
                x2 = lo + INV_PHI * (hi - lo);
                p2 = self.pseudospectrum_at(x2);
            }
        }
        let centre = 0.5 * (lo + hi);
        let pc = self.pseudospectrum_at(centre);
        [(x1, p1), (x2, p2), (centre, pc)]
            .into_iter()
            .fold((centre, pc), |acc, c| if c.1 > acc.1 { c } else { acc })
    }
}

/// `f64::total_cmp`'s key: the bits as an integer, the magnitude bits flipped for a
/// negative sign, so that integers order as `total_cmp` orders the floats.
fn total_order_key(x: f64) -> i64 {
    let bits = x.to_bits() as i64;
    bits ^ ((((bits >> 63) as u64) >> 1) as i64)
}

/// The bits of the float of key `key` (the flip undone: it is its own inverse).
fn total_order_key_inverse(key: i64) -> u64 {
    (key ^ ((((key >> 63) as u64) >> 1) as i64)) as u64
}

/// P = 1 / (a^H a - ||Es^H a||^2) = 1 / (a^H En En^H a) for orthonormal eigenvectors,
/// guarded against a denominator that rounds to <= 0 at an exact peak.
fn pseudospectrum(signal: &DMatrix<C64>, columns: usize, a: &[C64]) -> f64 {
    let norm2: f64 = a.iter().map(|x| x.norm_sqr()).sum();
    let mut projected = 0.0;
    for s in 0..columns.min(signal.ncols()) {
        let e = signal.column(s);
        let mut dot = C64::new(0.0, 0.0);
        for (ei, ai) in e.iter().zip(a) {
            dot += ei.conj() * ai;
        }
        projected += dot.norm_sqr();
    }
    let denominator = (norm2 - projected).max(norm2 * 1e-15);
    1.0 / denominator
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integer_keys_order_as_total_cmp() {
        let values = [
            3.5,
            -0.0,
            0.0,
            -2.25,
            f64::INFINITY,
            1e-300,
            -1e300,
            f64::NAN,
            7.0,
            -f64::NAN,
        ];
        for &a in &values {
            assert_eq!(total_order_key_inverse(total_order_key(a)), a.to_bits());
            for &b in &values {
                assert_eq!(total_order_key(a).cmp(&total_order_key(b)), a.total_cmp(&b));
            }
        }
    }

    #[test]
    fn grid_covers_minus_one_to_one() {
        let s = MusicScanner::new(5, 1, 444.0, 1.0, 1480.0, 0.002, 1e-6).unwrap();
        assert_eq!(s.grid().len(), 1001);
        assert_eq!(s.grid()[0], -1.0);
        assert_eq!(s.grid()[1000], 1.0);
        assert!((s.grid()[650] - 0.3).abs() < 1e-12);
        let s = MusicScanner::new(5, 1, 444.0, 1.0, 1480.0, 0.03, 1e-6).unwrap();
        // 2 / 0.03 = 66.7 -> 67 intervals of 0.02985.
        assert_eq!(s.grid().len(), 68);
        assert!(s.grid().windows(2).all(|w| w[1] - w[0] <= 0.03));
    }

    /// R = a a^H + 0.01 I for a source at `xi` at `f` Hz on `size` sensors 1 m apart.
    fn one_source(size: usize, xi: f64, f: f64) -> DMatrix<C64> {
        let mut a = vec![C64::new(0.0, 0.0); size];
        steering_vector(xi, f, 1.0, 1480.0, &mut a);
        DMatrix::from_fn(size, size, |i, j| {
            a[i] * a[j].conj() + C64::new(if i == j { 0.01 } else { 0.0 }, 0.0)
        })
    }

    #[test]
    fn a_scanner_moved_to_another_frequency_estimates_as_one_built_there() {
        let (size, xi) = (8, 0.4321);
        for f2 in [444.0 * 1.01, 444.0 * (1.0 + 1e-4)] {
            let mut moved = MusicScanner::new(size, 1, 444.0, 1.0, 1480.0, 0.002, 1e-7).unwrap();
            moved.set_frequency(f2).unwrap();
            assert_eq!(moved.frequency_hz(), f2);
            let mut fresh = MusicScanner::new(size, 1, f2, 1.0, 1480.0, 0.002, 1e-7).unwrap();
            let r = one_source(size, xi, f2);
            let (m, f) = (moved.estimate(&r).unwrap(), fresh.estimate(&r).unwrap());
            assert!((f.xi - xi).abs() < 1e-6, "{}", f.xi);
            if f2 > 444.0 * 1.001 {
                // Moved by 1%: the grid is tabulated again, so every number is the same.
                assert_eq!(m, f);
            } else {
                // Moved by 1e-4, under a quarter step: the grid is kept, the refinement
                // at f2 finds the same peak.
                assert!((m.xi - f.xi).abs() < 2e-7, "{} vs {}", m.xi, f.xi);
            }
        }
        let mut s = MusicScanner::new(size, 1, 444.0, 1.0, 1480.0, 0.002, 1e-7).unwrap();
        assert!(matches!(
            s.set_frequency(-1.0),
            Err(MusicError::Parameter { .. })
        ));
        assert_eq!(s.frequency_hz(), 444.0);
    }

    #[test]
    fn rejects_bad_parameters() {
        assert!(matches!(
            MusicScanner::new(5, 5, 444.0, 1.0, 1480.0, 0.002, 1e-6),
            Err(MusicError::Sources { .. })
        ));
        assert!(matches!(
            MusicScanner::new(5, 1, f64::NAN, 1.0, 1480.0, 0.002, 1e-6),
            Err(MusicError::Parameter {
                name: "frequency_hz",
                ..
            })
        ));
        let mut s = MusicScanner::new(5, 1, 444.0, 1.0, 1480.0, 0.002, 1e-6).unwrap();
        assert!(matches!(
            s.estimate(&DMatrix::zeros(4, 4)),
            Err(MusicError::Shape { .. })
        ));
        assert_eq!(
            s.estimate(&DMatrix::zeros(5, 5)),
            Err(MusicError::Degenerate)
        );
        let mut bad = DMatrix::<C64>::identity(5, 5);
        bad[(1, 1)] = C64::new(f64::NAN, 0.0);
        assert_eq!(s.estimate(&bad), Err(MusicError::NonFinite));
    }
}
