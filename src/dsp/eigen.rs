//! Eigendecomposition of a small Hermitian matrix with every buffer sized up front, so that
//! the per-update path of MUSIC allocates nothing (nalgebra's `SymmetricEigen` consumes
//! its input and allocates its workspace on each call, and returns unsorted values).
//!
//! Householder reduction to a Hermitian tridiagonal T = Q^H A Q, a diagonal phase scaling
//! D that makes it real symmetric S = D^H T D, the implicit QL iteration with Wilkinson
//! shifts on S (EISPACK tql2 / Numerical Recipes tqli), and back-transformation
//! V = Q D Z of only the eigenvectors asked for. Eigenvalues come back sorted, largest
//! first.

use nalgebra::DMatrix;

use super::C64;

/// QL sweeps allowed per eigenvalue (two or three are usual).
const MAX_SWEEPS: usize = 60;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EigenError {
    #[error("matrix is {rows} x {cols}, the solver was built for {size} x {size}")]
    Shape {
        rows: usize,
        cols: usize,
        size: usize,
    },
    #[error("matrix has non-finite entries")]
    NonFinite,
    #[error("QL iteration did not converge for eigenvalue {index}")]
    NoConvergence { index: usize },
}

/// The solver for `size` x `size` Hermitian matrices; holds the last decomposition.
#[derive(Debug, Clone)]
pub struct HermitianEigen {
    size: usize,
    /// Working copy of the matrix, column-major; reduced in place.
    work: Vec<C64>,
    /// Householder vectors: step k's unit vector in column k, rows k+1..size.
    reflectors: Vec<C64>,
    /// Whether step k applied a reflection (false where the column was already zero).
    reflected: Vec<bool>,
    /// The phase scaling D.
    phases: Vec<C64>,
    /// Diagonal and off-diagonal of S (QL works on them in place).
    diagonal: Vec<f64>,
    off_diagonal: Vec<f64>,
    /// Eigenvectors of S, column-major.
    z: Vec<f64>,
    /// Eigenvalue indices, largest value first.
    order: Vec<usize>,
    values: Vec<f64>,
    /// Back-transformed eigenvectors (in `order`), column-major, `vectors` columns used.
    vectors: Vec<C64>,
    computed_vectors: usize,
}

impl HermitianEigen {
    pub fn new(size: usize) -> Self {
        let zero = C64::new(0.0, 0.0);
        HermitianEigen {
            size,
            work: vec![zero; size * size],
            reflectors: vec![zero; size * size],
            reflected: vec![false; size],
            phases: vec![zero; size],
            diagonal: vec![0.0; size],
            off_diagonal: vec![0.0; size],
            z: vec![0.0; size * size],
            order: (0..size).collect(),
            values: vec![0.0; size],
            vectors: vec![zero; size * size],
            computed_vectors: 0,
        }
    }

    pub fn size(&self) -> usize {
        self.size
    }

    /// Decomposes the Hermitian matrix `a` (only its lower triangle is read, the upper is
    /// taken as its conjugate) and back-transforms the eigenvectors of the `vectors`
    /// largest eigenvalues (at most `size`).
    pub fn decompose(&mut self, a: &DMatrix<C64>, vectors: usize) -> Result<(), EigenError> {
        let n = self.size;
        if a.nrows() != n || a.ncols() != n {
            return Err(EigenError::Shape {
                rows: a.nrows(),
                cols: a.ncols(),
                size: n,
            });
        }
        if a.iter().any(|x| !(x.re.is_finite() && x.im.is_finite())) {
            return Err(EigenError::NonFinite);
        }
        self.computed_vectors = 0;
        // Hermitian by construction: mirror the lower triangle so rounding in the caller's
        // upper triangle cannot make the reduction non-Hermitian.
        for j in 0..n {
            for i in 0..n {
                self.work[i + j * n] = if i >= j { a[(i, j)] } else { a[(j, i)].conj() };
            }
            self.work[j + j * n].im = 0.0;
        }
        self.tridiagonalize();
        self.ql()?;
        for (i, o) in self.order.iter_mut().enumerate() {
            *o = i;
        }
        let d = &self.diagonal;
        self.order.sort_unstable_by(|&p, &q| d[q].total_cmp(&d[p]));
        for (v, &i) in self.values.iter_mut().zip(&self.order) {
            *v = d[i];
        }
        let wanted = vectors.min(n);
        for column in 0..wanted {
            self.back_transform(column);
        }
        self.computed_vectors = wanted;
        Ok(())
    }

    /// Eigenvalues of the last decomposition, largest first.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// The unit eigenvector of the `i`-th largest eigenvalue, if it was asked for.
    pub fn vector(&self, i: usize) -> Option<&[C64]> {
        (i < self.computed_vectors).then(|| &self.vectors[i * self.size..(i + 1) * self.size])
    }

    /// Householder steps k = 0..n-3 zero column k below its subdiagonal; the matrix left
    /// in `work` is Hermitian tridiagonal. Then S's diagonal, off-diagonal and D.
    fn tridiagonalize(&mut self) {
        let n = self.size;
        let w = &mut self.work;
        for k in 0..n.saturating_sub(2) {
            let m = n - k - 1;
            let col = (k + 1) + k * n;
            let sigma = w[col..col + m]
                .iter()
                .map(|x| x.norm_sqr())
                .sum::<f64>()
                .sqrt();
            let tail: f64 = w[col + 1..col + m].iter().map(|x| x.norm_sqr()).sum();
            let v = &mut self.reflectors[col..col + m];
            if tail == 0.0 || sigma == 0.0 {
                // Already tridiagonal in this column: no reflection.
                self.reflected[k] = false;
                continue;
            }
            self.reflected[k] = true;
            let x0 = w[col];
            let phase = if x0.norm() > 0.0 {
                x0 / x0.norm()
            } else {
                C64::new(1.0, 0.0)
            };
            // alpha = -phase sigma; u = x - alpha e1, so u0 = x0 + phase sigma (no cancellation).
            let alpha = -phase * sigma;
            v.copy_from_slice(&w[col..col + m]);
            v[0] += phase * sigma;
            let norm = v.iter().map(|x| x.norm_sqr()).sum::<f64>().sqrt();
            for x in v.iter_mut() {
                *x /= norm;
            }
            // Column and row k: H x = alpha e1.
            w[col] = alpha;
            for i in 1..m {
                w[col + i] = C64::new(0.0, 0.0);
            }
            for i in 0..m {
                w[k + (k + 1 + i) * n] = w[col + i].conj();
            }
            // Trailing block B (rows/cols k+1..n): HBH = B - 2 v w^H - 2 w v^H with
            // p = B v, w = p - (v^H p) v. `phases` is free scratch here. Only B's lower
            // triangle is kept: the update rounds to exactly Hermitian (conj(a b) is
            // conj(a) conj(b) and sums commute in floating point), so reading the upper
            // as the lower's conjugate gives the same p, bit for bit, for half the update.
            let p = &mut self.phases[..m];
            for (i, pi) in p.iter_mut().enumerate() {
                let mut s = C64::new(0.0, 0.0);
                for (j, vj) in v.iter().enumerate() {
                    let b = if j <= i {
                        w[(k + 1 + i) + (k + 1 + j) * n]
                    } else {
                        w[(k + 1 + j) + (k + 1 + i) * n].conj()
                    };
                    s += b * vj;
                }
                *pi = s;
            }
            let vhp: f64 = v
                .iter()
                .zip(p.iter())
                .map(|(vi, pi)| (vi.conj() * pi).re)
                .sum();
            for (pi, vi) in p.iter_mut().zip(v.iter()) {
                *pi -= vi * vhp;
            }
            for j in 0..m {
                let (vj, pj) = (v[j].conj(), p[j].conj());
                for i in j..m {
                    let e = &mut w[(k + 1 + i) + (k + 1 + j) * n];
                    *e -= (v[i] * pj + p[i] * vj) * 2.0;
                }
            }
        }
        // S = D^H T D with delta_(k+1) = delta_k e_k / |e_k| has off-diagonal |e_k|.
        let mut delta = C64::new(1.0, 0.0);
        for k in 0..n {
            self.diagonal[k] = w[k + k * n].re;
            self.phases[k] = delta;
            if k + 1 < n {
                let e = w[(k + 1) + k * n];
                let magnitude = e.norm();
                self.off_diagonal[k] = magnitude;
                if magnitude > 0.0 {
                    delta *= e / magnitude;
                }
            } else {
                self.off_diagonal[k] = 0.0;
            }
        }
    }

    /// Implicit QL with shifts on (diagonal, off_diagonal), accumulating Z (tqli).
    fn ql(&mut self) -> Result<(), EigenError> {
        let n = self.size;
        let (d, e, z) = (&mut self.diagonal, &mut self.off_diagonal, &mut self.z);
        z.fill(0.0);
        for i in 0..n {
            z[i + i * n] = 1.0;
        }
        for l in 0..n {
            let mut sweeps = 0;
            loop {
                // The first negligible off-diagonal at or after l splits the matrix.
                let mut m = l;
                while m + 1 < n {
                    let dd = d[m].abs() + d[m + 1].abs();
                    if e[m].abs() <= f64::EPSILON * dd {
                        break;
                    }
                    m += 1;
                }
                if m == l {
                    break;
                }
                sweeps += 1;
                if sweeps > MAX_SWEEPS {
                    return Err(EigenError::NoConvergence { index: l });
                }
                let mut g = (d[l + 1] - d[l]) / (2.0 * e[l]);
                let mut r = hypot(g, 1.0);
                g = d[m] - d[l] + e[l] / (g + r.copysign(g));
                let (mut s, mut c, mut p) = (1.0, 1.0, 0.0);
                let mut underflow = false;
                for i in (l..m).rev() {
                    let f = s * e[i];
                    let b = c * e[i];
                    r = hypot(f, g);
                    e[i + 1] = r;
                    if r == 0.0 {
                        // Recover from underflow: deflate and sweep again.
                        d[i + 1] -= p;
                        e[m] = 0.0;
                        underflow = true;
                        break;
                    }
                    s = f / r;
                    c = g / r;
                    g = d[i + 1] - p;
                    r = (d[i] - g) * s + 2.0 * c * b;
                    p = s * r;
                    d[i + 1] = g + p;
                    g = c * r - b;
                    let (left, right) = z.split_at_mut((i + 1) * n);
                    let zi = &mut left[i * n..];
                    for (a, b) in zi.iter_mut().zip(right[..n].iter_mut()) {
                        let f = *b;
                        *b = s * *a + c * f;
                        *a = c * *a - s * f;
                    }
                }
                if underflow {
                    continue;
                }
                d[l] -= p;
                e[l] = g;
                e[m] = 0.0;
            }
        }
        Ok(())
    }

    /// Eigenvector `column` (in sorted order) of A: y = H_0 ... H_(n-3) D z.
    fn back_transform(&mut self, column: usize) {
        let n = self.size;
        let source = self.order[column];
        let y = &mut self.vectors[column * n..(column + 1) * n];
        for (i, yi) in y.iter_mut().enumerate() {
            *yi = self.phases[i] * self.z[i + source * n];
        }
        for k in (0..n.saturating_sub(2)).rev() {
            if !self.reflected[k] {
                continue;
            }
            let col = (k + 1) + k * n;
            let v = &self.reflectors[col..col + n - k - 1];
            let tail = &mut y[k + 1..];
            let mut dot = C64::new(0.0, 0.0);
            for (vi, yi) in v.iter().zip(tail.iter()) {
                dot += vi.conj() * yi;
            }
            for (vi, yi) in v.iter().zip(tail.iter_mut()) {
                *yi -= vi * dot * 2.0;
            }
        }
    }
}

/// sqrt(a^2 + b^2): directly where the squares cannot overflow or underflow (the QL
/// loop calls this ~1000 times per decomposition and libm's hypot is several times
/// slower), libm's careful `hypot` otherwise.
#[inline]
fn hypot(a: f64, b: f64) -> f64 {
    let m = a.abs().max(b.abs());
    if m > 1e-150 && m < 1e150 {
        (a * a + b * b).sqrt()
    } else {
        a.hypot(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::SymmetricEigen;
    use proptest::prelude::*;
    use rand::{RngExt, SeedableRng};

    fn random_hermitian(n: usize, seed: u64) -> DMatrix<C64> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let b = DMatrix::from_fn(n, n, |_, _| {
            C64::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5)
        });
        (&b + b.adjoint()) * C64::new(0.5, 0.0)
    }

    /// Residual, norm and orthogonality of every vector against the matrix, and the
    /// values against nalgebra's (sorted there by hand).
    fn check(a: &DMatrix<C64>, solver: &mut HermitianEigen) {
        let n = a.nrows();
        solver.decompose(a, n).unwrap();
        let scale = a.norm().max(1e-300);
        let reference = SymmetricEigen::new(a.clone());
        let mut expected: Vec<f64> = reference.eigenvalues.iter().copied().collect();
        expected.sort_by(|p, q| q.total_cmp(p));
        for (got, want) in solver.values().iter().zip(&expected) {
            assert!((got - want).abs() <= 1e-12 * scale, "{got} vs {want}");
        }
        assert!(solver.values().windows(2).all(|w| w[0] >= w[1]));
        for i in 0..n {
            let v = nalgebra::DVector::from_column_slice(solver.vector(i).unwrap());
            let residual = (a * &v - &v * C64::new(solver.values()[i], 0.0)).norm();
            assert!(
                residual <= 1e-12 * scale,
                "n {n} vector {i}: residual {residual}"
            );
            assert!((v.norm() - 1.0).abs() < 1e-12);
            for j in 0..i {
                let w = nalgebra::DVector::from_column_slice(solver.vector(j).unwrap());
                assert!(
                    w.dotc(&v).norm() < 1e-12,
                    "vectors {j} and {i} not orthogonal"
                );
            }
        }
    }

    #[test]
    fn matches_nalgebra_on_random_hermitian_matrices() {
        for n in [1, 2, 3, 5, 19, 24] {
            let mut solver = HermitianEigen::new(n);
            for seed in 0..5 {
                check(&random_hermitian(n, seed), &mut solver);
            }
        }
    }

    #[test]
    fn handles_degenerate_diagonal_and_rank_one_matrices() {
        let n = 19;
        let mut solver = HermitianEigen::new(n);
        check(&DMatrix::identity(n, n), &mut solver);
        check(&DMatrix::zeros(n, n), &mut solver);
        let diag = DMatrix::from_fn(n, n, |i, j| {
            C64::new(if i == j { (i % 4) as f64 } else { 0.0 }, 0.0)
        });
        check(&diag, &mut solver);
        // A plane wave plus white noise: one large eigenvalue, 18 equal ones.
        let mut a_vec = vec![C64::new(0.0, 0.0); n];
        crate::dsp::steering_vector(0.3, 444.0, 1.0, 1480.0, &mut a_vec);
        let a = nalgebra::DVector::from_column_slice(&a_vec);
        let r = &a * a.adjoint() * C64::new(100.0, 0.0) + DMatrix::identity(n, n);
        check(&r, &mut solver);
        solver.decompose(&r, 1).unwrap();
        assert!((solver.values()[0] - (100.0 * n as f64 + 1.0)).abs() < 1e-9);
        assert!(solver.values()[1..].iter().all(|&v| (v - 1.0).abs() < 1e-9));
        // The signal eigenvector is the steering vector up to a phase.
        let v = nalgebra::DVector::from_column_slice(solver.vector(0).unwrap());
        assert!((v.dotc(&a).norm() - (n as f64).sqrt()).abs() < 1e-9);
        assert!(solver.vector(1).is_none());
    }

    #[test]
    fn refuses_wrong_shapes_and_non_finite_entries() {
        let mut solver = HermitianEigen::new(3);
        assert!(matches!(
            solver.decompose(&DMatrix::zeros(2, 2), 1),
            Err(EigenError::Shape { .. })
        ));
        let mut bad = DMatrix::<C64>::identity(3, 3);
        bad[(2, 0)] = C64::new(f64::INFINITY, 0.0);
        assert_eq!(solver.decompose(&bad, 1), Err(EigenError::NonFinite));
    }

    proptest! {
        #[test]
        fn residuals_stay_small_for_any_hermitian_matrix(
            n in 2usize..12,
            seed in any::<u64>(),
            scale in -6i32..6,
        ) {
            let a = random_hermitian(n, seed) * C64::new(10f64.powi(scale), 0.0);
            let mut solver = HermitianEigen::new(n);
            check(&a, &mut solver);
        }
    }
}
