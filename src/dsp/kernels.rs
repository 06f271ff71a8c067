//! The inner loops the bearing chain spends its time in, written so the compiler can
//! vectorise them (independent partial sums, no loop-carried reduction), and compiled
//! twice on x86-64: once for the baseline target, once with AVX2 and FMA, chosen at run
//! time. The FMA build rounds differently in the last bits (a fused multiply-add rounds
//! once); on one machine the choice never changes, so results stay reproducible there.

/// Whether this CPU runs the AVX2 + FMA builds (std caches the answer).
#[cfg(target_arch = "x86_64")]
fn has_avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// out[m][r] = sum_t x[m][t] kernel[r][t] for every sensor row m of `x` and kernel row r:
/// the windowed DFT bins of a snapshot, `x` sensor-major with rows of `n` samples,
/// `kernels` with rows of `n`, `out` row-major (sensors x kernel rows). Rows are taken
/// two sensors by up to six kernels at a time, so each loaded sample and kernel value
/// feeds several multiply-adds (the loop is bound by arithmetic, not loads).
pub fn dft_rows(x: &[f32], kernels: &[f64], n: usize, out: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the CPU has the features the function is compiled for.
        return unsafe { dft_rows_avx2_fma(x, kernels, n, out) };
    }
    dft_rows_body::<false>(x, kernels, n, out)
}

/// For every g: out[g] = r_0 + 2 Re sum_(l=1..n) r_l z_g^l (n = r_re.len(), r_l = r_re[l] +
/// j r_im[l]), a real trigonometric polynomial at the points z_g = z_re[g] + j z_im[g] of
/// the unit circle, by Horner's rule: one complex multiply-add per term and point, and
/// nothing read but z and r (a table of the powers z_g^l would be read from memory for
/// every term). Eight points at a time, so the multiply-adds of one term are independent
/// (in the AVX2 build two registers of four points: `polynomial_avx2_fma`).
pub fn trigonometric_polynomial(
    r_re: &[f64],
    r_im: &[f64],
    z_re: &[f64],
    z_im: &[f64],
    out: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the CPU has the features the function is compiled for.
        return unsafe { polynomial_avx2_fma(r_re, r_im, z_re, z_im, out) };
    }
    polynomial_body::<false>(r_re, r_im, z_re, z_im, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn dft_rows_avx2_fma(x: &[f32], kernels: &[f64], n: usize, out: &mut [f64]) {
    dft_rows_body::<true>(x, kernels, n, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn polynomial_avx2_fma(
    r_re: &[f64],
    r_im: &[f64],
    z_re: &[f64],
    z_im: &[f64],
    out: &mut [f64],
) {
    use std::arch::x86_64::{
        _mm256_fmadd_pd, _mm256_fmsub_pd, _mm256_fnmadd_pd, _mm256_loadu_pd, _mm256_set1_pd,
        _mm256_setzero_pd, _mm256_storeu_pd,
    };
    // `polynomial_points::<8, true>`'s operations, four points to a register: the compiler
    // left that body scalar (one point per multiply-add, a quarter of the width). The same
    // fused operations on the same values give the same bits (fnmadd(b, z, r) is
    // fma(-b, z, r); fmsub(h, z, p) is fma(h, z, -p)).
    let points = out.len().min(z_re.len()).min(z_im.len());
    let terms = r_re.len().min(r_im.len());
    let r0 = if terms > 0 { r_re[0] } else { 0.0 };
    let mut g = 0;
    while g + 8 <= points {
        // SAFETY: g + 8 <= points, within all three slices; unaligned loads and stores.
        unsafe {
            let (zr0, zr1) = (
                _mm256_loadu_pd(z_re.as_ptr().add(g)),
                _mm256_loadu_pd(z_re.as_ptr().add(g + 4)),
            );
            let (zi0, zi1) = (
                _mm256_loadu_pd(z_im.as_ptr().add(g)),
                _mm256_loadu_pd(z_im.as_ptr().add(g + 4)),
            );
            let (mut hr0, mut hi0) = if terms > 1 {
                (
                    _mm256_set1_pd(r_re[terms - 1]),
                    _mm256_set1_pd(r_im[terms - 1]),
                )
            } else {
                (_mm256_setzero_pd(), _mm256_setzero_pd())
            };
            let (mut hr1, mut hi1) = (hr0, hi0);
            for l in (1..terms.saturating_sub(1)).rev() {
                let (rr, ri) = (_mm256_set1_pd(r_re[l]), _mm256_set1_pd(r_im[l]));
                let nr0 = _mm256_fmadd_pd(hr0, zr0, _mm256_fnmadd_pd(hi0, zi0, rr));
                let ni0 = _mm256_fmadd_pd(hr0, zi0, _mm256_fmadd_pd(hi0, zr0, ri));
                let nr1 = _mm256_fmadd_pd(hr1, zr1, _mm256_fnmadd_pd(hi1, zi1, rr));
                let ni1 = _mm256_fmadd_pd(hr1, zi1, _mm256_fmadd_pd(hi1, zr1, ri));
                (hr0, hi0, hr1, hi1) = (nr0, ni0, nr1, ni1);
            }
            let (two, r0v) = (_mm256_set1_pd(2.0), _mm256_set1_pd(r0));
            let re0 = _mm256_fmsub_pd(hr0, zr0, std::arch::x86_64::_mm256_mul_pd(hi0, zi0));
            let re1 = _mm256_fmsub_pd(hr1, zr1, std::arch::x86_64::_mm256_mul_pd(hi1, zi1));
            _mm256_storeu_pd(out.as_mut_ptr().add(g), _mm256_fmadd_pd(two, re0, r0v));
            _mm256_storeu_pd(out.as_mut_ptr().add(g + 4), _mm256_fmadd_pd(two, re1, r0v));
        }
        g += 8;
    }
    while g < points {
        polynomial_points::<1, true>(r_re, r_im, z_re, z_im, out, g);
        g += 1;
    }
}

/// x y + acc, fused where the build has FMA (`mul_add` without hardware FMA would call a
/// slow library routine).
#[inline(always)]
fn madd<const FUSED: bool>(x: f64, y: f64, acc: f64) -> f64 {
    if FUSED {
        x.mul_add(y, acc)
    } else {
        x * y + acc
    }
}

/// Sums `acc` pairwise in a fixed order: the same inputs always give the same bits.
#[inline(always)]
fn fold<const LANES: usize>(mut acc: [f64; LANES]) -> f64 {
    let mut width = LANES;
    while width > 1 {
        width /= 2;
        for i in 0..width {
            acc[i] += acc[i + width];
        }
    }
    acc[0]
}

#[inline(always)]
fn dft_rows_body<const FUSED: bool>(x: &[f32], kernels: &[f64], n: usize, out: &mut [f64]) {
    if n == 0 {
        return;
    }
    let (sensors, rows) = (x.len() / n, kernels.len() / n);
    if out.len() < sensors * rows {
        return;
    }
    let mut m = 0;
    while m < sensors {
        let s = if m + 2 <= sensors { 2 } else { 1 };
        let mut r = 0;
        while r < rows {
            let k = (rows - r).min(6);
            let xs = &x[m * n..(m + s) * n];
            let ks = &kernels[r * n..(r + k) * n];
            macro_rules! run {
                ($s:literal, $k:literal) => {{
                    let sums = block::<$s, $k, FUSED>(xs, ks, n);
                    for i in 0..$s {
                        out[(m + i) * rows + r..][..$k].copy_from_slice(&sums[i]);
                    }
                }};
            }
            match (s, k) {
                (2, 6) => run!(2, 6),
                (2, 5) => run!(2, 5),
                (2, 4) => run!(2, 4),
                (2, 3) => run!(2, 3),
                (2, 2) => run!(2, 2),
                (2, _) => run!(2, 1),
                (_, 6) => run!(1, 6),
                (_, 5) => run!(1, 5),
                (_, 4) => run!(1, 4),
                (_, 3) => run!(1, 3),
                (_, 2) => run!(1, 2),
                _ => run!(1, 1),
            }
            r += k;
        }
        m += s;
    }
}

/// S sensor rows against K kernel rows, four samples per step in S x K independent
/// 4-lane partial sums, then the remainder; every sum is folded in a fixed order.
#[inline(always)]
fn block<const S: usize, const K: usize, const FUSED: bool>(
    x: &[f32],
    k: &[f64],
    n: usize,
) -> [[f64; K]; S] {
    const LANES: usize = 4;
    let mut acc = [[[0.0f64; LANES]; K]; S];
    let steps = n / LANES;
    for step in 0..steps {
        let t = step * LANES;
        let mut xv = [[0.0f64; LANES]; S];
        for (i, row) in xv.iter_mut().enumerate() {
            let src = &x[i * n + t..i * n + t + LANES];
            for l in 0..LANES {
                row[l] = f64::from(src[l]);
            }
        }
        for j in 0..K {
            let kv = &k[j * n + t..j * n + t + LANES];
            for i in 0..S {
                for l in 0..LANES {
                    acc[i][j][l] = madd::<FUSED>(xv[i][l], kv[l], acc[i][j][l]);
                }
            }
        }
    }
    let mut sums = [[0.0f64; K]; S];
    for i in 0..S {
        for j in 0..K {
            let mut tail = 0.0;
            for t in steps * LANES..n {
                tail = madd::<FUSED>(f64::from(x[i * n + t]), k[j * n + t], tail);
            }
            sums[i][j] = fold(acc[i][j]) + tail;
        }
    }
    sums
}

#[inline(always)]
fn polynomial_body<const FUSED: bool>(
    r_re: &[f64],
    r_im: &[f64],
    z_re: &[f64],
    z_im: &[f64],
    out: &mut [f64],
) {
    let points = out.len().min(z_re.len()).min(z_im.len());
    let mut g = 0;
    while g + 8 <= points {
        polynomial_points::<8, FUSED>(r_re, r_im, z_re, z_im, out, g);
        g += 8;
    }
    while g < points {
        polynomial_points::<1, FUSED>(r_re, r_im, z_re, z_im, out, g);
        g += 1;
    }
}

/// Points g..g + W of [`trigonometric_polynomial`] (all within the slices).
#[inline(always)]
fn polynomial_points<const W: usize, const FUSED: bool>(
    r_re: &[f64],
    r_im: &[f64],
    z_re: &[f64],
    z_im: &[f64],
    out: &mut [f64],
    g: usize,
) {
    let terms = r_re.len().min(r_im.len());
    let r0 = if terms > 0 { r_re[0] } else { 0.0 };
    let (zr, zi) = (&z_re[g..g + W], &z_im[g..g + W]);
    // h = r_(n-1); h = h z + r_l down to l = 1; then h z: sum_(l>=1) r_l z^l.
    let (mut hr, mut hi) = if terms > 1 {
        ([r_re[terms - 1]; W], [r_im[terms - 1]; W])
    } else {
        ([0.0; W], [0.0; W])
    };
    for l in (1..terms.saturating_sub(1)).rev() {
        for i in 0..W {
            let (a, b) = (hr[i], hi[i]);
            hr[i] = madd::<FUSED>(a, zr[i], madd::<FUSED>(-b, zi[i], r_re[l]));
            hi[i] = madd::<FUSED>(a, zi[i], madd::<FUSED>(b, zr[i], r_im[l]));
        }
    }
    for i in 0..W {
        let re = madd::<FUSED>(hr[i], zr[i], -hi[i] * zi[i]);
        out[g + i] = madd::<FUSED>(2.0, re, r0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dft_rows_is_every_row_dot_every_kernel() {
        for (sensors, rows, n) in [(1, 1, 3), (3, 6, 17), (5, 7, 64), (23, 6, 1024), (2, 13, 5)] {
            let x: Vec<f32> = (0..sensors * n).map(|i| (i as f32 * 0.3).sin()).collect();
            let k: Vec<f64> = (0..rows * n).map(|i| (i as f64 * 0.2).cos()).collect();
            let mut out = vec![f64::NAN; sensors * rows];
            dft_rows(&x, &k, n, &mut out);
            for m in 0..sensors {
                for r in 0..rows {
                    let want: f64 = (0..n).map(|t| f64::from(x[m * n + t]) * k[r * n + t]).sum();
                    let got = out[m * rows + r];
                    assert!(
                        (got - want).abs() < 1e-10,
                        "{sensors}x{rows}x{n} m {m} r {r}"
                    );
                }
            }
        }
    }

    /// Against the sum of the powers written out, for 0 to 19 terms and point counts
    /// with and without a remainder of the eight-point blocks.
    #[test]
    fn the_polynomial_is_the_sum_of_its_terms() {
        use num_complex::Complex;
        for (terms, points) in [(0, 3), (1, 5), (2, 8), (5, 13), (19, 1001)] {
            let r: Vec<Complex<f64>> = (0..terms)
                .map(|l| Complex::new((l as f64 * 0.7).cos(), (l as f64 * 1.3).sin()))
                .collect();
            let (r_re, r_im): (Vec<f64>, Vec<f64>) = r.iter().map(|c| (c.re, c.im)).unzip();
            let z: Vec<Complex<f64>> = (0..points)
                .map(|g| Complex::from_polar(1.0, -2.5 + 5.0 * g as f64 / points as f64))
                .collect();
            let (z_re, z_im): (Vec<f64>, Vec<f64>) = z.iter().map(|c| (c.re, c.im)).unzip();
            let mut out = vec![f64::NAN; points];
            trigonometric_polynomial(&r_re, &r_im, &z_re, &z_im, &mut out);
            for g in 0..points {
                let mut want = r.first().map_or(0.0, |c| c.re);
                for (l, rl) in r.iter().enumerate().skip(1) {
                    want += 2.0 * (rl * z[g].powi(l as i32)).re;
                }
                let got = out[g];
                assert!(
                    (got - want).abs() < 1e-12,
                    "{terms} terms, point {g}: {got} vs {want}"
                );
            }
        }
    }

    /// The AVX2 path gives the portable fused body's bits: the same fused operations in
    /// the same order (`mul_add` without the hardware is exactly rounded). A CPU without
    /// AVX2 + FMA runs the unfused body, whose bits differ by design: nothing to compare.
    #[test]
    fn the_vector_path_gives_the_portable_bits() {
        #[cfg(target_arch = "x86_64")]
        if !has_avx2_fma() {
            return;
        }
        #[cfg(not(target_arch = "x86_64"))]
        return;
        for (terms, points) in [(0, 9), (1, 8), (2, 17), (19, 1001), (7, 4)] {
            let r_re: Vec<f64> = (0..terms).map(|l| (l as f64 * 0.37).sin() * 3.0).collect();
            let r_im: Vec<f64> = (0..terms).map(|l| (l as f64 * 0.91).cos() - 0.2).collect();
            let z_re: Vec<f64> = (0..points)
                .map(|g| (g as f64 * 0.011 - 1.3).cos())
                .collect();
            let z_im: Vec<f64> = (0..points)
                .map(|g| (g as f64 * 0.011 - 1.3).sin())
                .collect();
            let mut got = vec![f64::NAN; points];
            let mut want = vec![f64::NAN; points];
            trigonometric_polynomial(&r_re, &r_im, &z_re, &z_im, &mut got);
            polynomial_body::<true>(&r_re, &r_im, &z_re, &z_im, &mut want);
            for g in 0..points {
                assert_eq!(
                    got[g].to_bits(),
                    want[g].to_bits(),
                    "{terms} terms, point {g}"
                );
            }
        }
    }
}
