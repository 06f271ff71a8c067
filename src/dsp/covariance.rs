//! Spatial covariance of the snapshot spectra (paper sections 3-4, INTERFACE.md
//! section 2): the sample covariance of an update, the remembering factor across updates,
//! forward-backward averaging and spatial smoothing.

use nalgebra::DMatrix;

use super::C64;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CovarianceError {
    #[error("{what}: expected {expected_rows} x {expected_cols}, found {rows} x {cols}")]
    Shape {
        what: &'static str,
        expected_rows: usize,
        expected_cols: usize,
        rows: usize,
        cols: usize,
    },
    #[error("smoothing rank {subarrays} must be at least 1 and less than the {sensors} sensors")]
    SmoothingRank { subarrays: usize, sensors: usize },
    #[error("remembering factor {0} is not in [0, 1)")]
    RememberingFactor(f64),
    #[error("fewer than 2 sensors ({0})")]
    Sensors(usize),
}

fn check_shape(
    what: &'static str,
    m: &DMatrix<C64>,
    rows: usize,
    cols: usize,
) -> Result<(), CovarianceError> {
    if m.nrows() == rows && m.ncols() == cols {
        Ok(())
    } else {
        Err(CovarianceError::Shape {
            what,
            expected_rows: rows,
            expected_cols: cols,
            rows: m.nrows(),
            cols: m.ncols(),
        })
    }
}

/// R_fb = (R + J conj(R) J) / 2, J the exchange matrix: element (i, j) averages with
/// conj(R[n-1-i, n-1-j]).
pub fn forward_backward(r: &DMatrix<C64>, out: &mut DMatrix<C64>) -> Result<(), CovarianceError> {
    let n = r.nrows();
    check_shape("covariance", r, n, n)?;
    check_shape("forward-backward output", out, n, n)?;
    out.copy_from(r);
    forward_backward_in_place(out);
    Ok(())
}

/// Forward-backward averaging in place. In column-major storage, (i, j) at index
/// p = i + j n pairs with (n-1-i, n-1-j) at index n^2 - 1 - p, so the pairs are
/// updated together.
fn forward_backward_in_place(m: &mut DMatrix<C64>) {
    let data = m.as_mut_slice();
    let len = data.len();
    for p in 0..len.div_ceil(2) {
        let q = len - 1 - p;
        let (a, b) = (data[p], data[q]);
        data[p] = (a + b.conj()) * 0.5;
        data[q] = (b + a.conj()) * 0.5;
    }
}

/// Spatial smoothing of rank `subarrays` = L: the average of the L overlapping forward
/// subarray covariances R[l..l+K, l..l+K], K = n - L + 1, divided by L; with
/// `forward_backward` also averaged with their backward counterparts J conj(.) J (then
/// the 2L matrices are divided by 2L). Either way the result has R's scale.
pub fn spatial_smoothing(
    r: &DMatrix<C64>,
    subarrays: usize,
    forward_backward: bool,
    out: &mut DMatrix<C64>,
) -> Result<(), CovarianceError> {
    let n = r.nrows();
    check_shape("covariance", r, n, n)?;
    if subarrays == 0 || subarrays >= n {
        return Err(CovarianceError::SmoothingRank {
            subarrays,
            sensors: n,
        });
    }
    let k = n - subarrays + 1;
    check_shape("smoothed output", out, k, k)?;
    smooth_into(r, subarrays, forward_backward, out);
    Ok(())
}

/// [`spatial_smoothing`] without the checks. The backward subarray covariances are the
/// forward ones of J conj(R) J in reverse order, so smoothing then averaging
/// forward-backward gives the 2L-matrix average.
fn smooth_into(r: &DMatrix<C64>, subarrays: usize, forward_backward: bool, out: &mut DMatrix<C64>) {
    let k = out.nrows();
    let scale = 1.0 / subarrays as f64;
    for j in 0..k {
        for i in 0..k {
            let mut sum = C64::new(0.0, 0.0);
            for l in 0..subarrays {
                sum += r[(l + i, l + j)];
            }
            out[(i, j)] = sum * scale;
        }
    }
    if forward_backward {
        forward_backward_in_place(out);
    }
}

/// The covariance stage of one frequency, built once: accumulates the sample covariance
/// of an update's snapshots, applies the remembering factor and smooths, in preallocated
/// matrices.
#[derive(Debug, Clone)]
pub struct CovarianceStage {
    /// Sum of x x^H over the current update's snapshots.
    sum: DMatrix<C64>,
    snapshots: usize,
    /// R_t, the remembered covariance.
    remembered: DMatrix<C64>,
    has_remembered: bool,
    smoothed: DMatrix<C64>,
    remembering_factor: f64,
    /// trace(Rhat) / M of the last finished update alone (before the memory).
    update_power: f64,
    /// The sum of the squared weights of the snapshots in R_t (each of update t's
    /// (1 - lambda) / S_t, times lambda per update since): 1 / it is the effective
    /// snapshot count.
    weight_sq: f64,
    subarrays: usize,
    forward_backward: bool,
}

impl CovarianceStage {
    pub fn new(
        sensors: usize,
        remembering_factor: f64,
        subarrays: usize,
        forward_backward: bool,
    ) -> Result<Self, CovarianceError> {
        if sensors < 2 {
            return Err(CovarianceError::Sensors(sensors));
        }
        if subarrays == 0 || subarrays >= sensors {
            return Err(CovarianceError::SmoothingRank { subarrays, sensors });
        }
        if !(remembering_factor.is_finite() && (0.0..1.0).contains(&remembering_factor)) {
            return Err(CovarianceError::RememberingFactor(remembering_factor));
        }
        let k = sensors - subarrays + 1;
        Ok(CovarianceStage {
            sum: DMatrix::zeros(sensors, sensors),
            snapshots: 0,
            remembered: DMatrix::zeros(sensors, sensors),
            has_remembered: false,
            smoothed: DMatrix::zeros(k, k),
            remembering_factor,
            update_power: 0.0,
            weight_sq: 0.0,
            subarrays,
            forward_backward,
        })
    }

    /// Sensors M.
    pub fn sensors(&self) -> usize {
        self.sum.nrows()
    }

    /// Size M - L + 1 of the smoothed covariance.
    pub fn smoothed_size(&self) -> usize {
        self.smoothed.nrows()
    }

    /// Snapshots accumulated in the current update.
    pub fn snapshots(&self) -> usize {
        self.snapshots
    }

    /// Adds one snapshot vector x (length M) to the update's sum of x x^H. Returns false,
    /// adding nothing, when the length is not M.
    pub fn add_snapshot(&mut self, x: &[C64]) -> bool {
        let n = self.sum.nrows();
        if x.len() != n {
            return false;
        }
        for j in 0..n {
            let xj = x[j].conj();
            for i in 0..n {
                self.sum[(i, j)] += x[i] * xj;
            }
        }
        self.snapshots += 1;
        true
    }

    /// Ends the update: Rhat = sum / S, R_t = lambda R_{t-1} + (1 - lambda) Rhat (Rhat
    /// alone on the first update), then the smoothed covariance. Returns false, changing
    /// nothing, when no snapshot was added.
    pub fn finish_update(&mut self) -> bool {
        if self.snapshots == 0 {
            return false;
        }
        let inv_s = 1.0 / self.snapshots as f64;
        let n = self.sum.nrows();
        self.update_power = (0..n).map(|i| self.sum[(i, i)].re).sum::<f64>() * inv_s / n as f64;
        if self.has_remembered {
            let lambda = self.remembering_factor;
            let new_weight = (1.0 - lambda) * inv_s;
            for (r, s) in self.remembered.iter_mut().zip(self.sum.iter()) {
                *r = *r * lambda + *s * new_weight;
            }
            self.weight_sq =
                lambda * lambda * self.weight_sq + (1.0 - lambda) * (1.0 - lambda) * inv_s;
        } else {
            for (r, s) in self.remembered.iter_mut().zip(self.sum.iter()) {
                *r = *s * inv_s;
            }
            self.has_remembered = true;
            self.weight_sq = inv_s;
        }
        self.sum.fill(C64::new(0.0, 0.0));
        self.snapshots = 0;
        smooth_into(
            &self.remembered,
            self.subarrays,
            self.forward_backward,
            &mut self.smoothed,
        );
        true
    }

    /// The mean power per sensor of the last finished update's own snapshots,
    /// trace(Rhat) / M: the memory weighs each update's direction by it, so the bearing
    /// stage hands it on for the estimators' model of the memory.
    pub fn update_power(&self) -> f64 {
        self.update_power
    }

    /// The effective number of snapshots in R_t, 1 / sum of their squared weights: S on
    /// the first update, S (1 + lambda) / (1 - lambda) in the steady state of S a
    /// window (0 before the first update). Forward-backward averaging and smoothing do
    /// not add to it: they average the same snapshots.
    pub fn effective_snapshots(&self) -> f64 {
        if self.weight_sq > 0.0 {
            1.0 / self.weight_sq
        } else {
            0.0
        }
    }

    /// R_t after the last [`finish_update`](Self::finish_update).
    pub fn remembered(&self) -> &DMatrix<C64> {
        &self.remembered
    }

    /// The smoothed (and forward-backward averaged, if configured) R_t.
    pub fn smoothed(&self) -> &DMatrix<C64> {
        &self.smoothed
    }

    /// Drops the current update's snapshots, keeping the remembered covariance.
    pub fn discard_update(&mut self) {
        self.sum.fill(C64::new(0.0, 0.0));
        self.snapshots = 0;
    }

    /// Forgets everything: the next update starts from its own sample covariance.
    pub fn reset(&mut self) {
        self.discard_update();
        self.remembered.fill(C64::new(0.0, 0.0));
        self.smoothed.fill(C64::new(0.0, 0.0));
        self.has_remembered = false;
        self.weight_sq = 0.0;
    }

    /// Whether a remembered covariance exists.
    pub fn has_remembered(&self) -> bool {
        self.has_remembered
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn random_matrix(n: usize, seed: u64) -> DMatrix<C64> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        DMatrix::from_fn(n, n, |_, _| {
            C64::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5)
        })
    }

    fn random_vector(n: usize, rng: &mut rand::rngs::StdRng) -> Vec<C64> {
        (0..n)
            .map(|_| C64::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5))
            .collect()
    }

    fn assert_close(a: &DMatrix<C64>, b: &DMatrix<C64>, tol: f64) {
        assert_eq!(a.shape(), b.shape());
        for (x, y) in a.iter().zip(b.iter()) {
            assert!((x - y).norm() < tol, "{x} vs {y}");
        }
    }

    /// J conj(R) J by explicit matrix products with the exchange matrix.
    fn backward(r: &DMatrix<C64>) -> DMatrix<C64> {
        let n = r.nrows();
        let j = DMatrix::from_fn(n, n, |a, b| {
            C64::new(if a + b == n - 1 { 1.0 } else { 0.0 }, 0.0)
        });
        &j * r.map(|x| x.conj()) * &j
    }

    #[test]
    fn forward_backward_of_a_written_out_4x4() {
        // Entries r_ij = (10 i + j) + j (i - 2 j): R_fb[i][j] = (r_ij + conj(r_{3-i,3-j})) / 2.
        let r = DMatrix::from_fn(4, 4, |i, j| {
            C64::new((10 * i + j) as f64, i as f64 - 2.0 * j as f64)
        });
        let mut out = DMatrix::zeros(4, 4);
        forward_backward(&r, &mut out).unwrap();
        // (0,0): r00 = 0, r33 = 33 - 3j -> (33 + 3j) / 2.
        assert!((out[(0, 0)] - C64::new(16.5, 1.5)).norm() < 1e-15);
        // (1,2): r12 = 12 - 3j, r21 = 21 + 0j -> (33 - 3j) / 2.
        assert!((out[(1, 2)] - C64::new(16.5, -1.5)).norm() < 1e-15);
        // (0,3): r03 = 3 - 6j, r30 = 30 + 3j -> (33 - 9j) / 2.
        assert!((out[(0, 3)] - C64::new(16.5, -4.5)).norm() < 1e-15);
        let reference = (&r + backward(&r)) * C64::new(0.5, 0.0);
        assert_close(&out, &reference, 1e-12);
        // Odd size: the centre element becomes its real part.
        let r5 = random_matrix(5, 1);
        let mut out5 = DMatrix::zeros(5, 5);
        forward_backward(&r5, &mut out5).unwrap();
        assert_close(&out5, &((&r5 + backward(&r5)) * C64::new(0.5, 0.0)), 1e-12);
        assert_eq!(out5[(2, 2)].im, 0.0);
    }

    #[test]
    fn spatial_smoothing_against_explicit_subarray_averages() {
        let r = random_matrix(5, 2);
        // L = 2 on 5 sensors: (R[0..4, 0..4] + R[1..5, 1..5]) / 2, element by element.
        let mut out = DMatrix::zeros(4, 4);
        spatial_smoothing(&r, 2, false, &mut out).unwrap();
        for i in 0..4 {
            for j in 0..4 {
                let expected = (r[(i, j)] + r[(i + 1, j + 1)]) / 2.0;
                assert!((out[(i, j)] - expected).norm() < 1e-15);
            }
        }
        // L = 3 with FB: the average of the 3 forward and 3 backward 3x3 subarray
        // covariances, the backward ones J conj(R_l) J.
        let mut fb = DMatrix::zeros(3, 3);
        spatial_smoothing(&r, 3, true, &mut fb).unwrap();
        let mut reference = DMatrix::<C64>::zeros(3, 3);
        for l in 0..3 {
            let block = r.view((l, l), (3, 3)).clone_owned();
            reference += &block + backward(&block);
        }
        reference /= C64::new(6.0, 0.0);
        assert_close(&fb, &reference, 1e-12);
        // Smoothing the FB-averaged matrix gives the same (FB and smoothing commute).
        let mut r_fb = DMatrix::zeros(5, 5);
        forward_backward(&r, &mut r_fb).unwrap();
        let mut smoothed_of_fb = DMatrix::zeros(3, 3);
        spatial_smoothing(&r_fb, 3, false, &mut smoothed_of_fb).unwrap();
        assert_close(&smoothed_of_fb, &reference, 1e-12);
        // Same scale as R: smoothing sigma^2 I gives sigma^2 I.
        let identity = DMatrix::<C64>::identity(5, 5) * C64::new(2.5, 0.0);
        spatial_smoothing(&identity, 3, true, &mut fb).unwrap();
        assert_close(&fb, &(DMatrix::identity(3, 3) * C64::new(2.5, 0.0)), 1e-15);
    }

    #[test]
    fn smoothing_rejects_bad_ranks_and_shapes() {
        let r = random_matrix(4, 3);
        let mut out = DMatrix::zeros(4, 4);
        assert!(matches!(
            spatial_smoothing(&r, 4, false, &mut out),
            Err(CovarianceError::SmoothingRank { .. })
        ));
        assert!(matches!(
            spatial_smoothing(&r, 2, false, &mut out),
            Err(CovarianceError::Shape { .. })
        ));
    }

    #[test]
    fn remembering_factor_and_sample_covariance_by_plain_loops() {
        let (n, lambda, snapshots) = (4, 0.4, 3);
        let mut stage = CovarianceStage::new(n, lambda, 2, true).unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(4);
        let mut updates = Vec::new();
        for _ in 0..2 {
            let xs: Vec<Vec<C64>> = (0..snapshots).map(|_| random_vector(n, &mut rng)).collect();
            for x in &xs {
                assert!(stage.add_snapshot(x));
            }
            assert!(stage.finish_update());
            updates.push(xs);
        }
        // Rhat_t[i][j] = (1/S) sum_s x_s[i] conj(x_s[j]).
        let rhat = |xs: &Vec<Vec<C64>>| {
            let mut m = vec![vec![C64::new(0.0, 0.0); n]; n];
            for x in xs {
                for i in 0..n {
                    for j in 0..n {
                        m[i][j] += x[i] * x[j].conj() / snapshots as f64;
                    }
                }
            }
            m
        };
        let (r1, r2) = (rhat(&updates[0]), rhat(&updates[1]));
        // Weights lambda / 3 and (1 - lambda) / 3 per snapshot: 1 / (3 (0.16 + 0.36) / 9).
        let n_eff = 9.0 / (3.0 * (lambda * lambda + (1.0 - lambda) * (1.0 - lambda)));
        assert!((stage.effective_snapshots() - n_eff).abs() < 1e-12);
        for i in 0..n {
            for j in 0..n {
                let expected = r1[i][j] * lambda + r2[i][j] * (1.0 - lambda);
                assert!((stage.remembered()[(i, j)] - expected).norm() < 1e-14);
            }
        }
        // The smoothed output is the FB-smoothed remembered covariance.
        let mut reference = DMatrix::zeros(3, 3);
        spatial_smoothing(stage.remembered(), 2, true, &mut reference).unwrap();
        assert_close(stage.smoothed(), &reference, 1e-15);
        // After a reset the first update is Rhat alone again.
        stage.reset();
        for x in &updates[1] {
            stage.add_snapshot(x);
        }
        stage.finish_update();
        for i in 0..n {
            for j in 0..n {
                assert!((stage.remembered()[(i, j)] - r2[i][j]).norm() < 1e-14);
            }
        }
        assert!(
            !stage.finish_update(),
            "an update without snapshots is refused"
        );
        assert_eq!(stage.effective_snapshots(), 3.0, "one update of 3");
        assert!(!stage.add_snapshot(&[C64::new(0.0, 0.0); 3]));
    }
}
