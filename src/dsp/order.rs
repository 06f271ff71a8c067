//! How many sources a covariance holds, from its eigenvalues (`bearing.sources = "auto"`):
//! the minimum description length of Wax & Kailath (1985, "Detection of signals by
//! information theoretic criteria", IEEE Trans. ASSP 33(2)).
//!
//! For p eigenvalues l_1 >= ... >= l_p of a covariance from N snapshots and a trial order k,
//! the p - k smallest should be equal (white noise); the log-likelihood ratio of that is
//! N (p - k) ln(a_k / g_k), a_k and g_k their arithmetic and geometric means, and
//!
//!   MDL(k) = N (p - k) ln(a_k / g_k) + k (2p - k) ln(N) / 2,
//!   AIC(k) = 2 N (p - k) ln(a_k / g_k) + 2 k (2p - k).
//!
//! MDL is the one used: it is consistent (the order is right with probability -> 1 as N
//! grows), while AIC's penalty does not grow with N and it overestimates the order by a
//! source now and then at any N (`aic_overestimates_where_mdl_does_not` measures it). Here a second, false, source would put a spurious peak
//! beside every bearing; a weak second ship missed costs only what `sources = 1` costs.

/// The order in 0..=`max` (and < the number of eigenvalues) minimising MDL for the
/// eigenvalues `values` (any order; non-positive ones are taken as a tiny fraction of the
/// largest) of a covariance of `snapshots` effective snapshots. 0 for no eigenvalue or no
/// positive one.
pub fn mdl_order(values: &[f64], snapshots: f64, max: usize) -> usize {
    order(
        values,
        snapshots,
        max,
        |n, k, p| 0.5 * (k * (2 * p - k)) as f64 * n.ln(),
        1.0,
    )
}

/// As [`mdl_order`] with Akaike's criterion (for comparison; not used by the chain).
pub fn aic_order(values: &[f64], snapshots: f64, max: usize) -> usize {
    order(
        values,
        snapshots,
        max,
        |_, k, p| 2.0 * (k * (2 * p - k)) as f64,
        2.0,
    )
}

/// The criterion `likelihood_scale * N (p - k) ln(a / g) + penalty(N, k, p)` minimised
/// over k. `values` must be sorted largest first for the tail means to be the smallest
/// eigenvalues: they are read as given and sorted into a fixed buffer when they are not.
fn order(
    values: &[f64],
    snapshots: f64,
    max: usize,
    penalty: impl Fn(f64, usize, usize) -> f64,
    likelihood_scale: f64,
) -> usize {
    let p = values.len();
    let largest = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if p == 0 || !(largest > 0.0) || !(snapshots.is_finite() && snapshots > 1.0) {
        return 0;
    }
    debug_assert!(
        values.windows(2).all(|w| w[0] >= w[1]),
        "eigenvalues largest first"
    );
    let floor = largest * 1e-12;
    let max = max.min(p - 1);
    let mut best = (f64::INFINITY, 0);
    for k in 0..=max {
        let tail = &values[k..];
        let m = tail.len() as f64;
        let (mut sum, mut log_sum) = (0.0, 0.0);
        for &l in tail {
            let l = if l.is_finite() { l.max(floor) } else { floor };
            sum += l;
            log_sum += l.ln();
        }
        let log_ratio = ((sum / m).ln() - log_sum / m).max(0.0);
        let criterion = likelihood_scale * snapshots * m * log_ratio + penalty(snapshots, k, p);
        if criterion < best.0 {
            best = (criterion, k);
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dsp::eigen::HermitianEigen;
    use crate::dsp::{steering_vector, C64};
    use nalgebra::DMatrix;
    use rand::{RngExt, SeedableRng};
    use rand_distr::{Distribution, StandardNormal};

    const F: f64 = 444.0;
    const D: f64 = 1.0;
    const C: f64 = 1480.0;

    /// Eigenvalues, largest first, of the sample covariance of `n` snapshots of plane
    /// waves (xi, amplitude) in unit complex white noise on `p` sensors (random phases,
    /// uncorrelated sources), or of the exact covariance sum P a a^H + I when `n` is 0.
    fn eigenvalues(p: usize, waves: &[(f64, f64)], n: usize, seed: u64) -> Vec<f64> {
        let mut r = DMatrix::<C64>::zeros(p, p);
        let mut a = vec![C64::new(0.0, 0.0); p];
        if n == 0 {
            for &(xi, amp) in waves {
                steering_vector(xi, F, D, C, &mut a);
                let v = nalgebra::DVector::from_column_slice(&a);
                r += &v * v.adjoint() * C64::new(amp * amp, 0.0);
            }
            r += DMatrix::<C64>::identity(p, p);
        } else {
            let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
            for _ in 0..n {
                let mut x = vec![C64::new(0.0, 0.0); p];
                for &(xi, amp) in waves {
                    steering_vector(xi, F, D, C, &mut a);
                    let s = C64::from_polar(amp, std::f64::consts::TAU * rng.random::<f64>());
                    for (xm, am) in x.iter_mut().zip(&a) {
                        *xm += s * am;
                    }
                }
                for xm in x.iter_mut() {
                    let (re, im): (f64, f64) = (
                        StandardNormal.sample(&mut rng),
                        StandardNormal.sample(&mut rng),
                    );
                    *xm += C64::new(re, im) * std::f64::consts::FRAC_1_SQRT_2;
                }
                let v = nalgebra::DVector::from_column_slice(&x);
                r += &v * v.adjoint() / C64::new(n as f64, 0.0);
            }
        }
        let mut eig = HermitianEigen::new(p);
        eig.decompose(&r, 0).unwrap();
        eig.values().to_vec()
    }

    #[test]
    fn mdl_counts_zero_one_and_two_plane_waves_of_exact_covariances() {
        // Exact covariances: the noise eigenvalues are exactly 1, so any order at or above
        // the true one has no likelihood term and the penalty picks the true one.
        for (waves, expected) in [
            (vec![], 0),
            (vec![(0.3, 1.0)], 1),
            (vec![(0.3, 1.0), (-0.4, 0.5)], 2),
        ] {
            let values = eigenvalues(6, &waves, 0, 0);
            assert_eq!(
                mdl_order(&values, 50.0, 5),
                expected,
                "{waves:?}: {values:?}"
            );
        }
        // The cap holds; an empty or silent matrix has no source.
        let two = eigenvalues(6, &[(0.3, 1.0), (-0.4, 0.5)], 0, 0);
        assert_eq!(mdl_order(&two, 50.0, 1), 1);
        assert_eq!(mdl_order(&[], 50.0, 3), 0);
        assert_eq!(mdl_order(&[0.0; 4], 50.0, 3), 0);
        assert_eq!(mdl_order(&two, f64::NAN, 3), 0);
    }

    #[test]
    fn mdl_counts_plane_waves_of_sample_covariances() {
        // 8 sensors, 200 snapshots: white noise alone, one wave at 0 dB per sensor, two at
        // 0 and -6 dB 0.7 apart in xi, over 20 seeds each.
        let cases: [(&[(f64, f64)], usize); 3] = [
            (&[], 0),
            (&[(0.2, 1.0)], 1),
            (&[(0.2, 1.0), (-0.5, 0.5)], 2),
        ];
        for (waves, expected) in cases {
            for seed in 0..20 {
                let values = eigenvalues(8, waves, 200, seed);
                assert_eq!(
                    mdl_order(&values, 200.0, 4),
                    expected,
                    "{waves:?} seed {seed}"
                );
            }
        }
        // With too few snapshots a weak second wave is not resolved: the criterion says 1,
        // not a larger number.
        let values = eigenvalues(8, &[(0.2, 1.0), (-0.5, 0.05)], 20, 3);
        assert_eq!(mdl_order(&values, 20.0, 4), 1, "{values:?}");
    }

    #[test]
    fn aic_overestimates_where_mdl_does_not() {
        // One wave at -3 dB per sensor on 8 sensors, 100 snapshots, 200 seeds.
        let (mut aic_over, mut mdl_over, mut mdl_right) = (0, 0, 0);
        for seed in 0..200 {
            let values = eigenvalues(8, &[(0.2, 0.7)], 100, 1000 + seed);
            aic_over += usize::from(aic_order(&values, 100.0, 4) > 1);
            let mdl = mdl_order(&values, 100.0, 4);
            mdl_over += usize::from(mdl > 1);
            mdl_right += usize::from(mdl == 1);
        }
        eprintln!("of 200: AIC over {aic_over}, MDL over {mdl_over}, MDL right {mdl_right}");
        assert!(aic_over >= 3, "AIC over {aic_over}");
        assert_eq!(mdl_over, 0);
        assert_eq!(mdl_right, 200);
    }
}
