//! Small statistics the estimators share: the median and the robust sigma of residuals
//! (1.4826 times their median absolute value).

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
}
