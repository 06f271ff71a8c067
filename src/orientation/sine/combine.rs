//! The combination over frequencies: the inverse-variance weighted mean of the
//! per-frequency orientations, leaving out a frequency that disagrees with the others
//! beyond their uncertainties.

use crate::orientation::wrap_deg;

/// chi-square with one degree of freedom at 99.9%: a frequency this many variances away
/// from the combination of the others is left out.
pub const CHI2_1_999: f64 = 10.828;

/// The combined orientation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Combined {
    pub alpha_deg: f64,
    pub sigma_deg: f64,
    /// Frequencies (bit i: entry i of the input) in the combination.
    pub included: u64,
}

/// Inverse-variance mean of `(alpha_deg, sigma_deg)` with the wrap handled about the
/// first entry, over the entries whose bit is set in `mask`.
fn mean(entries: &[(f64, f64)], mask: u64) -> Option<(f64, f64)> {
    let reference = entries
        .iter()
        .enumerate()
        .find(|(i, _)| mask & (1 << i) != 0)?
        .1
         .0;
    let (mut sw, mut swx) = (0.0, 0.0);
    for (i, &(a, s)) in entries.iter().enumerate() {
        if mask & (1 << i) == 0 {
            continue;
        }
        let w = 1.0 / (s * s);
        sw += w;
        swx += w * wrap_deg(a - reference);
    }
    (sw > 0.0).then(|| (wrap_deg(reference + swx / sw), (1.0 / sw).sqrt()))
}

/// Combines up to 64 frequencies. With three or more, the frequency most at odds with the
/// combination of the others is left out when its chi-square exceeds `CHI2_1_999`, and
/// again while one does (two cannot say which is wrong: both stay). The spread of those
/// kept then scales the combined sigma when it exceeds their own sigmas (Birge ratio):
/// errors the frequencies share (GPS, the lever arm) do not average out.
pub fn combine(entries: &[(f64, f64)]) -> Option<Combined> {
    let k = entries.len().min(64);
    let entries = &entries[..k];
    if entries
        .iter()
        .any(|&(a, s)| !(a.is_finite() && s.is_finite() && s > 0.0))
    {
        return None;
    }
    let mut mask: u64 = if k == 64 { u64::MAX } else { (1u64 << k) - 1 };
    while mask.count_ones() >= 3 {
        let mut worst = (0.0, 0usize);
        for (i, &(a, s)) in entries.iter().enumerate() {
            if mask & (1 << i) == 0 {
                continue;
            }
            let (others, so) = mean(entries, mask & !(1 << i))?;
            let chi2 = wrap_deg(a - others).powi(2) / (s * s + so * so);
            if chi2 > worst.0 {
                worst = (chi2, i);
            }
        }
        if worst.0 <= CHI2_1_999 {
            break;
        }
        tracing::debug!(
            event = "frequency_left_out",
            index = worst.1,
            chi2 = worst.0,
            "a frequency disagrees with the others"
        );
        mask &= !(1 << worst.1);
    }
    let (alpha, sigma) = mean(entries, mask)?;
    let kept = mask.count_ones();
    let mut birge = 1.0f64;
    if kept >= 2 {
        let chi2: f64 = entries
            .iter()
            .enumerate()
            .filter(|(i, _)| mask & (1 << i) != 0)
            .map(|(_, &(a, s))| (wrap_deg(a - alpha) / s).powi(2))
            .sum();
        birge = (chi2 / f64::from(kept - 1)).max(1.0);
    }
    Some(Combined {
        alpha_deg: alpha,
        sigma_deg: sigma * birge.sqrt(),
        included: mask,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_variance_mean_across_the_wrap() {
        let c = combine(&[(179.0, 1.0), (-179.0, 1.0)]).unwrap();
        assert!((c.alpha_deg.abs() - 180.0).abs() < 1e-9, "{c:?}");
        let c = combine(&[(10.0, 1.0), (12.0, 2.0)]).unwrap();
        // (10 + 12 / 4) / (1 + 1/4) = 10.4; sigma 1 / sqrt(1.25), no excess spread.
        assert!((c.alpha_deg - 10.4).abs() < 1e-12);
        assert!((c.sigma_deg - 1.25f64.powf(-0.5)).abs() < 1e-12);
        assert_eq!(c.included, 0b11);
    }

    #[test]
    fn a_disagreeing_frequency_is_left_out() {
        let c = combine(&[(-35.2, 0.05), (-35.25, 0.05), (-34.0, 0.05), (-35.22, 0.06)]).unwrap();
        assert_eq!(c.included, 0b1011);
        assert!((c.alpha_deg + 35.22).abs() < 0.03, "{c:?}");
        // Within their sigmas: all kept.
        let c = combine(&[(-35.2, 0.05), (-35.25, 0.05), (-35.15, 0.05)]).unwrap();
        assert_eq!(c.included, 0b111);
        assert!(combine(&[(1.0, f64::NAN)]).is_none());
    }
}
