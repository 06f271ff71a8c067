//! Small statistics the estimators share: the median, the robust sigma of residuals
//! (1.4826 times their median absolute value) and the Student-t quantile that an
//! interval needs when its scale was itself estimated from few independent residuals.

/// The ratio of a Gaussian's sigma to its median absolute deviation, 1 / Phi^-1(3/4).
pub const MAD_TO_SIGMA: f64 = 1.482_602_218_505_602;

/// The median of `values` (the mean of the middle two of an even count), sorting them;
/// None when there are none. NaNs sort to an end (`f64::total_cmp`: by their sign).
pub fn median(values: &mut [f64]) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    Some(if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    })
}

/// The sigma of zero-mean Gaussian residuals from their absolute values, robustly:
/// [`MAD_TO_SIGMA`] times their median (a few outliers do not move it). Sorts `abs`.
pub fn robust_sigma(abs: &mut [f64]) -> Option<f64> {
    median(abs).map(|m| MAD_TO_SIGMA * m)
}

/// z of a two-sided 95% interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// The fewest degrees of freedom [`student_t_975`] takes: below 2 the expansion is off by
/// more than 1%, and an interval's scale measured on less is not worth refining.
pub const MIN_T_DOF: f64 = 2.0;

/// The two-sided 95% quantile of Student's t with `dof` degrees of freedom (real,
/// floored at [`MIN_T_DOF`]; the Gaussian's 1.96 when infinite): the Cornish-Fisher
/// expansion of t in the Gaussian's z to 1 / dof^4 (Abramowitz and Stegun 26.7.5), within
/// 1% of the exact value from 2 degrees of freedom on and within 1e-4 from 10.
pub fn student_t_975(dof: f64) -> f64 {
    const Z: f64 = Z95;
    if dof.is_nan() {
        return f64::NAN;
    }
    let n = dof.max(MIN_T_DOF);
    let z2 = Z * Z;
    let (z3, z5, z7, z9) = (Z * z2, Z * z2 * z2, Z * z2 * z2 * z2, Z * z2 * z2 * z2 * z2);
    let g1 = (z3 + Z) / 4.0;
    let g2 = (5.0 * z5 + 16.0 * z3 + 3.0 * Z) / 96.0;
    let g3 = (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * Z) / 384.0;
    let g4 = (79.0 * z9 + 776.0 * z7 + 1482.0 * z5 - 1920.0 * z3 - 945.0 * Z) / 92160.0;
    Z + g1 / n + g2 / (n * n) + g3 / (n * n * n) + g4 / (n * n * n * n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_counts_and_none() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(median(&mut []), None);
        assert_eq!(robust_sigma(&mut [1.0, 3.0, 2.0]), Some(2.0 * MAD_TO_SIGMA));
    }

    /// The quantile against a printed table of t (Fisher and Yates; any statistics
    /// text's t table, two-sided 0.05), not against the expansion's own terms.
    #[test]
    fn student_t_against_the_printed_table() {
        let table = [
            (2.0, 4.303),
            (3.0, 3.182),
            (4.0, 2.776),
            (5.0, 2.571),
            (7.0, 2.365),
            (10.0, 2.228),
            (15.0, 2.131),
            (30.0, 2.042),
            (120.0, 1.980),
        ];
        for (dof, t) in table {
            let got = student_t_975(dof);
            let tol = if dof >= 10.0 { 6e-4 } else { 0.01 * t };
            assert!((got - t).abs() <= tol, "dof {dof}: {got} against {t}");
        }
        assert!((student_t_975(f64::INFINITY) - 1.959_964).abs() < 1e-6);
        // Floored: fewer degrees of freedom take the quantile of 2.
        assert_eq!(student_t_975(0.5), student_t_975(2.0));
    }
}
