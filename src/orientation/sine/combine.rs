//! The combination over frequencies: the mean of the per-frequency orientations weighted by
//! their own (not common) variances, leaving out a frequency that disagrees with the others
//! beyond their uncertainties.

use crate::base::angle::wrap_deg;
use crate::base::events;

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

/// One frequency's orientation: alpha, its sigma and the share of its variance that the
/// frequencies have in common (the GPS error of the one track they all use).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Entry {
    pub alpha_deg: f64,
    pub sigma_deg: f64,
    pub common_share: f64,
}

impl Entry {
    /// The variance of its own (not shared with the other frequencies).
    fn own_var(&self) -> f64 {
        let v = self.sigma_deg * self.sigma_deg;
        (v * (1.0 - self.common_share)).max(1e-6 * v)
    }

    /// The sigma of the shared part.
    fn common_sigma(&self) -> f64 {
        self.sigma_deg * self.common_share.sqrt()
    }
}

/// The reference angle all differences are wrapped about: the first entry in `mask`.
fn reference(entries: &[Entry], mask: u64) -> Option<f64> {
    Some(
        entries
            .iter()
            .enumerate()
            .find(|(i, _)| mask & (1 << i) != 0)?
            .1
            .alpha_deg,
    )
}

/// The mean over `mask` weighted by the own variances, and its own variance.
fn own_mean(entries: &[Entry], mask: u64) -> Option<(f64, f64)> {
    let r = reference(entries, mask)?;
    let (mut sw, mut swx) = (0.0, 0.0);
    for (i, e) in entries.iter().enumerate() {
        if mask & (1 << i) != 0 {
            let w = 1.0 / e.own_var();
            sw += w;
            swx += w * wrap_deg(e.alpha_deg - r);
        }
    }
    (sw > 0.0).then(|| (wrap_deg(r + swx / sw), 1.0 / sw))
}

/// The mean over `mask` weighted by the own variances D, and its variance for the
/// covariance D + s s^T (own variances D, common sigmas s): sum w_i^2 d_i + (sum w_i s_i)^2
/// with the weights normalised, returned as its own and its common part. Not the
/// generalised least-squares mean of that covariance: when the common part is most of each
/// variance, GLS weights the small differences of the own parts against each other and
/// extrapolates (measured 0.09 deg outside three frequencies that agreed to 0.004 deg); a
/// weighted mean stays among them, and its variance keeps the common part whole.
fn mean_with_common(entries: &[Entry], mask: u64) -> Option<(f64, f64, f64)> {
    let (alpha, _) = own_mean(entries, mask)?;
    let sw: f64 = entries
        .iter()
        .enumerate()
        .filter(|(i, _)| mask & (1 << i) != 0)
        .map(|(_, e)| 1.0 / e.own_var())
        .sum();
    let (mut own, mut common) = (0.0, 0.0);
    for (i, e) in entries.iter().enumerate() {
        if mask & (1 << i) != 0 {
            let w = 1.0 / e.own_var() / sw;
            own += w * w * e.own_var();
            common += w * e.common_sigma();
        }
    }
    (sw > 0.0).then_some((alpha, own, common * common))
}

/// Combines up to 64 frequencies. With three or more, the frequency most at odds with the
/// others is left out when its chi-square (on their own variances: the common part cancels
/// in the difference) exceeds `CHI2_1_999`, and again while one does (two cannot say
/// which is wrong: both stay). The combination is the mean weighted by the own
/// variances, its variance with the common part correlated across frequencies (it does
/// not average out: `mean_with_common`); the spread of those kept scales its own part when
/// it exceeds their own sigmas (Birge ratio; the common part does not show in the spread).
pub fn combine(entries: &[Entry]) -> Option<Combined> {
    let k = entries.len().min(64);
    let entries = &entries[..k];
    if entries.iter().any(|e| {
        !(e.alpha_deg.is_finite()
            && e.sigma_deg.is_finite()
            && e.sigma_deg > 0.0
            && (0.0..=1.0).contains(&e.common_share))
    }) {
        return None;
    }
    let mut mask: u64 = if k == 64 { u64::MAX } else { (1u64 << k) - 1 };
    while mask.count_ones() >= 3 {
        let mut worst = (0.0, 0usize);
        for (i, e) in entries.iter().enumerate() {
            if mask & (1 << i) == 0 {
                continue;
            }
            let (others, vo) = own_mean(entries, mask & !(1 << i))?;
            let chi2 = wrap_deg(e.alpha_deg - others).powi(2) / (e.own_var() + vo);
            if chi2 > worst.0 {
                worst = (chi2, i);
            }
        }
        if worst.0 <= CHI2_1_999 {
            break;
        }
        tracing::debug!(
            event = events::FREQUENCY_LEFT_OUT,
            index = worst.1,
            chi2 = worst.0,
            "a frequency disagrees with the others"
        );
        mask &= !(1 << worst.1);
    }
    let (alpha, own_var, common_var) = mean_with_common(entries, mask)?;
    let kept = mask.count_ones();
    let mut birge = 1.0f64;
    if kept >= 2 {
        let (own, _) = own_mean(entries, mask)?;
        let chi2: f64 = entries
            .iter()
            .enumerate()
            .filter(|(i, _)| mask & (1 << i) != 0)
            .map(|(_, e)| wrap_deg(e.alpha_deg - own).powi(2) / e.own_var())
            .sum();
        birge = (chi2 / f64::from(kept - 1)).max(1.0);
    }
    Some(Combined {
        alpha_deg: alpha,
        sigma_deg: (own_var * birge + common_var).sqrt(),
        included: mask,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_variance_mean_across_the_wrap() {
        let c = combine(&entries(&[(179.0, 1.0), (-179.0, 1.0)], 0.0)).unwrap();
        assert!((c.alpha_deg.abs() - 180.0).abs() < 1e-9, "{c:?}");
        let c = combine(&entries(&[(10.0, 1.0), (12.0, 2.0)], 0.0)).unwrap();
        // (10 + 12 / 4) / (1 + 1/4) = 10.4; sigma 1 / sqrt(1.25), no excess spread.
        assert!((c.alpha_deg - 10.4).abs() < 1e-12);
        assert!((c.sigma_deg - 1.25f64.powf(-0.5)).abs() < 1e-12);
        assert_eq!(c.included, 0b11);
    }

    #[test]
    fn a_disagreeing_frequency_is_left_out() {
        let c = combine(&entries(
            &[(-35.2, 0.05), (-35.25, 0.05), (-34.0, 0.05), (-35.22, 0.06)],
            0.0,
        ))
        .unwrap();
        assert_eq!(c.included, 0b1011);
        assert!((c.alpha_deg + 35.22).abs() < 0.03, "{c:?}");
        // Within their sigmas: all kept.
        let c = combine(&entries(
            &[(-35.2, 0.05), (-35.25, 0.05), (-35.15, 0.05)],
            0.0,
        ))
        .unwrap();
        assert_eq!(c.included, 0b111);
        assert!(combine(&entries(&[(1.0, f64::NAN)], 0.0)).is_none());
    }

    #[test]
    fn a_common_error_does_not_average_out() {
        // Three equal frequencies whose error is all common: the mean is as uncertain as
        // one of them; all own: sqrt(3) better; half and half: sqrt(1/2 + 1/6).
        let e = [(1.0, 0.1), (1.0, 0.1), (1.0, 0.1)];
        let c = combine(&entries(&e, 1.0 - 1e-12)).unwrap();
        assert!((c.sigma_deg - 0.1).abs() < 1e-6, "{c:?}");
        let c = combine(&entries(&e, 0.0)).unwrap();
        assert!((c.sigma_deg - 0.1 / 3f64.sqrt()).abs() < 1e-9);
        let c = combine(&entries(&e, 0.5)).unwrap();
        assert!(
            (c.sigma_deg - 0.1 * (0.5f64 + 0.5 / 3.0).sqrt()).abs() < 1e-9,
            "{c:?}"
        );
    }

    fn entries(e: &[(f64, f64)], share: f64) -> Vec<Entry> {
        e.iter()
            .map(|&(alpha_deg, sigma_deg)| Entry {
                alpha_deg,
                sigma_deg,
                common_share: share,
            })
            .collect()
    }
}
