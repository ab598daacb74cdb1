//! Confidence intervals for coverage and connectivity (docs/convergence.md).
//!
//! The witnesses are independent uniform samples of the free space, so coverage is a
//! binomial proportion and connectivity a U-statistic of order two: the mean, over all
//! pairs of witnesses, of the kernel "both see one same usable component". Both estimate
//! the roadmap's coverage and connectivity of the whole free space.

use statrs::distribution::{ContinuousCDF, Normal};

/// The two-sided standard normal quantile `z` of a confidence level in (0, 1).
///
/// ```
/// let z = roadmap_monitor::confidence::normal_quantile(0.95);
/// assert!((z - 1.959964).abs() < 1e-5);
/// ```
///
/// # Panics
///
/// Never: a level outside (0, 1) gives NaN (the config refuses one before).
pub fn normal_quantile(confidence: f64) -> f64 {
    match Normal::standard() {
        n if confidence > 0.0 && confidence < 1.0 => n.inverse_cdf(0.5 + confidence / 2.0),
        _ => f64::NAN,
    }
}

/// The Wilson score interval of a proportion `p` estimated from `n` trials (`n` may be an
/// effective, non-integer size), at normal quantile `z`. `[0, 1]` when `n` is 0.
///
/// ```
/// let (lo, hi) = roadmap_monitor::confidence::wilson_interval(0.5, 100.0, 1.96);
/// assert!((lo - 0.4038).abs() < 1e-3 && (hi - 0.5962).abs() < 1e-3);
/// ```
pub fn wilson_interval(p: f64, n: f64, z: f64) -> (f64, f64) {
    if n.is_nan() || n <= 0.0 {
        return (0.0, 1.0);
    }
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    // The estimate lies inside its interval; rounding must not push an end past it.
    ((centre - half).clamp(0.0, p), (centre + half).clamp(p, 1.0))
}

/// The interval of connectivity from `pairs` connectable witness pairs out of the
/// `W (W - 1) / 2` pairs of `witnesses`, where `partner_pairs` is the sum over witnesses
/// of `d (d - 1)` for `d` the witnesses it shares a usable component with.
///
/// The variance of a U-statistic of order two is
/// `(2 (W - 2) zeta1 + zeta2) / (W (W - 1) / 2)`, with `zeta2 = theta (1 - theta)` and
/// `zeta1` the variance of a witness's chance to be connectable with another;
/// `partner_pairs / (W (W - 1) (W - 2))` estimates `zeta1 + theta^2`. The interval is
/// Wilson's at the effective size `theta (1 - theta) / variance`, which Hoeffding's bound
/// on the variance of a U-statistic keeps between `W / 2` and `W (W - 1) / 2`; when the
/// estimate is 0 or 1 the conservative `W / 2` is used. `[0, 1]` when `W < 2`.
///
/// ```
/// use roadmap_monitor::confidence::{connectivity_interval, normal_quantile};
/// // 100 witnesses, all in one component: the estimate 1, an interval below it.
/// let (lo, hi) = connectivity_interval(4950, 100, 100 * 99 * 98, normal_quantile(0.95));
/// assert_eq!(hi, 1.0);
/// assert!(lo > 0.9 && lo < 1.0);
/// ```
pub fn connectivity_interval(pairs: u64, witnesses: u64, partner_pairs: u64, z: f64) -> (f64, f64) {
    if witnesses < 2 {
        return (0.0, 1.0);
    }
    let w = witnesses as f64;
    let all = w * (w - 1.0) / 2.0;
    let theta = pairs as f64 / all;
    let spread = theta * (1.0 - theta);
    let low_n = w / 2.0;
    let n = if spread <= 0.0 || witnesses < 3 {
        low_n
    } else {
        let zeta1 = (partner_pairs as f64 / (w * (w - 1.0) * (w - 2.0)) - theta * theta)
            .clamp(0.0, spread / 2.0);
        let variance = (2.0 * (w - 2.0) * zeta1 + spread) / all;
        (spread / variance).clamp(low_n, all)
    };
    wilson_interval(theta, n, z)
}
