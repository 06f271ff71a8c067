//! The DSP stages together: the steering vector, and MUSIC against exact covariances
//! and the Cramér-Rao bound.

use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};

use super::covariance::CovarianceStage;
use super::music::MusicScanner;
use super::{steering_vector, C64};

const F: f64 = 444.0;
const D: f64 = 1.0;
const C: f64 = 1480.0;

fn steering(xi: f64, n: usize) -> Vec<C64> {
    let mut a = vec![C64::new(0.0, 0.0); n];
    steering_vector(xi, F, D, C, &mut a);
    a
}

#[test]
fn steering_vector_phases_written_out() {
    // a_m = exp(+j 2 pi f m d xi / c): at xi = 0.5, m = 3 the phase is 2 pi 444 1.5 / 1480.
    let a = steering(0.5, 4);
    let phase = 2.0 * std::f64::consts::PI * 444.0 * 1.5 / 1480.0;
    assert!((a[3] - C64::new(phase.cos(), phase.sin())).norm() < 1e-15);
    assert_eq!(a[0], C64::new(1.0, 0.0));
}

#[test]
fn exact_rank_one_plus_noise_gives_the_true_bearing() {
    let (k, power, sigma2) = (19, 2.0, 0.5);
    let mut scanner = MusicScanner::new(k, 1, F, D, C, 0.002, 1e-6).unwrap();
    for xi0 in [0.312_345_7, -0.876_543_2, 0.0, 0.999_5] {
        // R = P a a^H + sigma^2 I.
        let a = steering(xi0, k);
        let r = DMatrix::from_fn(k, k, |i, j| {
            a[i] * a[j].conj() * power
                + if i == j {
                    C64::new(sigma2, 0.0)
                } else {
                    C64::new(0.0, 0.0)
                }
        });
        let est = scanner.estimate(&r).unwrap();
        assert!((est.xi - xi0).abs() < 1e-6, "xi {} vs {xi0}", est.xi);
        // The signal eigenvector is a / |a|: the noise subspace is orthogonal to a, i.e.
        // |e^H a|^2 = a^H a = K.
        let subspace = scanner.signal_subspace();
        let e = subspace.column(0);
        let dot: C64 = e.iter().zip(&a).map(|(e, a)| e.conj() * a).sum();
        assert!(
            (dot.norm_sqr() - k as f64).abs() < 1e-9,
            "{}",
            dot.norm_sqr()
        );
        // Eigenvalues K P + sigma^2 and sigma^2 (K - 1 times): both ends of the sort.
        let expected_db = 10.0 * ((k as f64 * power + sigma2) / sigma2).log10();
        assert!((est.eigen_ratio_db - expected_db).abs() < 1e-9);
        assert!(est.peak_over_floor_db > 40.0);
    }
}

#[test]
fn two_sources_give_the_stronger_peak() {
    // Two uncorrelated sources; with sources = 2 the highest peak is one of them, each
    // refined exactly.
    let k = 19;
    let (a, b) = (steering(0.41, k), steering(-0.2, k));
    let r = DMatrix::from_fn(k, k, |i, j| {
        a[i] * a[j].conj() * 3.0
            + b[i] * b[j].conj() * 1.0
            + if i == j {
                C64::new(0.1, 0.0)
            } else {
                C64::new(0.0, 0.0)
            }
    });
    let mut scanner = MusicScanner::new(k, 2, F, D, C, 0.002, 1e-6).unwrap();
    let est = scanner.estimate(&r).unwrap();
    assert!(
        (est.xi - 0.41).abs() < 1e-6 || (est.xi + 0.2).abs() < 1e-6,
        "{}",
        est.xi
    );
    // The other source is reported as the weaker peak, refined as exactly.
    assert_eq!(est.other_peaks_len, 1, "{est:?}");
    let other = est.other_peaks[0].xi;
    assert!(
        (other - 0.41).abs() < 1e-6 || (other + 0.2).abs() < 1e-6,
        "{other}"
    );
    assert!((other - est.xi).abs() > 0.5);
}

#[test]
fn one_source_has_no_other_peak_and_a_second_ship_one() {
    // One plane wave in white noise: the scan has one lobe (sidelobes of the noise
    // subspace never stand 6 dB above the median with a 3 dB dip).
    let k = 19;
    let a = steering(0.3, k);
    let one = DMatrix::from_fn(k, k, |i, j| {
        a[i] * a[j].conj() * 10.0
            + if i == j {
                C64::new(1.0, 0.0)
            } else {
                C64::new(0.0, 0.0)
            }
    });
    let mut scanner = MusicScanner::new(k, 1, F, D, C, 0.002, 1e-6).unwrap();
    let est = scanner.estimate(&one).unwrap();
    assert!((est.xi - 0.3).abs() < 1e-6);
    assert_eq!(est.other_peaks_len, 0, "{est:?}");
    // A second ship 10 dB weaker at xi = -0.5. With sources = 1 the pseudospectrum has
    // no lobe there (the one-vector signal subspace is the first ship's); with
    // sources = 2 (configure it where other ships are expected) it has, reported as the
    // weaker peak.
    let b = steering(-0.5, k);
    let two = DMatrix::from_fn(k, k, |i, j| one[(i, j)] + b[i] * b[j].conj() * 1.0);
    assert_eq!(scanner.estimate(&two).unwrap().other_peaks_len, 0);
    // (MUSIC's peak heights do not follow the sources' powers: with an exact covariance
    // both are singular; either may come first.)
    let mut scanner = MusicScanner::new(k, 2, F, D, C, 0.002, 1e-6).unwrap();
    let est = scanner.estimate(&two).unwrap();
    assert_eq!(est.other_peaks_len, 1, "{est:?}");
    let mut both = [est.xi, est.other_peaks[0].xi];
    both.sort_by(f64::total_cmp);
    assert!(
        (both[0] + 0.5).abs() < 1e-6 && (both[1] - 0.3).abs() < 1e-6,
        "{est:?}"
    );
}

fn complex_gaussian(rng: &mut rand::rngs::StdRng, variance: f64) -> C64 {
    let s = (variance / 2.0).sqrt();
    let re: f64 = StandardNormal.sample(rng);
    let im: f64 = StandardNormal.sample(rng);
    C64::new(re * s, im * s)
}

/// One update (the first, so the remembering factor is inactive) of M = 23 sensors,
/// N = 16 snapshots, FB + smoothing L = 5, one source at xi = 0.3, complex Gaussian
/// source of power P and noise of power sigma^2 at 10 dB per-sensor SNR.
///
/// Stochastic CRB (Stoica & Nehorai 1990) for one source:
///   CRB = sigma^2 / (2N) / Re{ (d^H P_a^perp d) (P^2 a^H R^-1 a) },
/// with d = da/dxi = j kappa diag(0..M-1) a, kappa = 2 pi f d / c. Then
///   d^H P_a^perp d = kappa^2 (sum m^2 - (sum m)^2 / M) = kappa^2 M (M^2 - 1) / 12,
/// and with R = P a a^H + sigma^2 I, a^H a = M (matrix inversion lemma):
///   a^H R^-1 a = M / (sigma^2 + M P),
/// so CRB = sigma^2/(2N) / (P^2 M/(sigma^2 + M P) * kappa^2 M (M^2-1)/12).
#[test]
fn monte_carlo_rmse_is_near_the_cramer_rao_bound() {
    let (m, l, n, trials) = (23usize, 5usize, 16usize, 200usize);
    let (sigma2, power, xi0) = (1.0, 10.0, 0.3);
    let kappa = 2.0 * std::f64::consts::PI * F * D / C;
    let mf = m as f64;
    let crb = sigma2
        / (2.0 * n as f64)
        / (power * power * mf / (sigma2 + mf * power) * kappa * kappa * mf * (mf * mf - 1.0)
            / 12.0);

    let a = steering(xi0, m);
    let mut stage = CovarianceStage::new(m, 0.4, l, true).unwrap();
    let mut scanner = MusicScanner::new(m - l + 1, 1, F, D, C, 0.002, 1e-6).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(20240611);
    let mut x = vec![C64::new(0.0, 0.0); m];
    let mut sum_sq = 0.0;
    for _ in 0..trials {
        stage.reset();
        for _ in 0..n {
            let s = complex_gaussian(&mut rng, power);
            for (xm, am) in x.iter_mut().zip(&a) {
                *xm = am * s + complex_gaussian(&mut rng, sigma2);
            }
            assert!(stage.add_snapshot(&x));
        }
        assert!(stage.finish_update());
        let est = scanner.estimate(stage.smoothed()).unwrap();
        sum_sq += (est.xi - xi0).powi(2);
    }
    let rmse = (sum_sq / trials as f64).sqrt();
    let bound = crb.sqrt();
    // sqrt(CRB) = 9.3e-4 here.
    assert!((bound - 9.34e-4).abs() < 0.01e-4, "sqrt CRB {bound}");
    assert!(rmse <= 3.0 * bound, "RMSE {rmse} vs sqrt CRB {bound}");
    assert!(rmse >= 0.9 * bound, "RMSE {rmse} below sqrt CRB {bound}");
}

/// The coarse scan (a trigonometric polynomial in the phase, `MusicScanner::scan_with`;
/// the grid tabulated by recurrence, `fill_grid`) against the pseudospectrum written out,
/// 1 / sum over the noise eigenvectors of |e^H a|^2, with nalgebra's own Hermitian
/// eigendecomposition and `steering_vector`'s exact phases, at every grid point, for 1 to
/// 3 signal vectors of a two-source sample covariance on 19 sensors.
#[test]
fn coarse_scan_is_the_noise_projection_written_out() {
    let k = 19;
    let mut rng = rand::rngs::StdRng::seed_from_u64(15);
    let mut normal = || -> f64 { StandardNormal.sample(&mut rng) };
    let (a1, a2) = (steering(0.4321, k), steering(-0.2468, k));
    let mut r = DMatrix::<C64>::zeros(k, k);
    for _ in 0..40 {
        let (s1, s2) = (
            C64::new(normal(), normal()),
            C64::new(normal(), normal()) * 0.5,
        );
        let x: Vec<C64> = (0..k)
            .map(|m| a1[m] * s1 + a2[m] * s2 + C64::new(normal(), normal()) * 0.3)
            .collect();
        for i in 0..k {
            for j in 0..k {
                r[(i, j)] += x[i] * x[j].conj() / 40.0;
            }
        }
    }
    let eigen = r.clone().symmetric_eigen();
    let mut order: Vec<usize> = (0..k).collect();
    order.sort_by(|&p, &q| eigen.eigenvalues[q].total_cmp(&eigen.eigenvalues[p]));
    for sources in 1..=3 {
        let mut scanner = MusicScanner::new(k, sources, F, D, C, 0.002, 1e-7).unwrap();
        scanner.estimate(&r).unwrap();
        let mut worst: f64 = 0.0;
        for (g, &xi) in scanner.grid().iter().enumerate() {
            let a = steering(xi, k);
            let denominator: f64 = order[sources..]
                .iter()
                .map(|&i| {
                    let e = eigen.eigenvectors.column(i);
                    e.iter()
                        .zip(&a)
                        .map(|(e, a)| e.conj() * a)
                        .sum::<C64>()
                        .norm_sqr()
                })
                .sum();
            let want = 1.0 / denominator;
            worst = worst.max((scanner.scan()[g] - want).abs() / want);
        }
        assert!(
            worst < 1e-9,
            "{sources} sources: worst relative error {worst:e}"
        );
    }
}
