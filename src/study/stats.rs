//! Means and spreads over a study's runs.

/// A mean and a sample standard deviation.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct MeanSd {
    /// The mean.
    pub mean: f64,
    /// The sample standard deviation (divisor `n - 1`); 0 for fewer than two values.
    pub sd: f64,
}

/// The mean and sample standard deviation of `values`; both 0 when there are none.
/// Cost: O(n).
///
/// ```
/// use roadmap_monitor::study::mean_sd;
/// let m = mean_sd(&[1.0, 2.0, 3.0]);
/// assert_eq!((m.mean, m.sd), (2.0, 1.0));
/// assert_eq!(mean_sd(&[]).mean, 0.0);
/// ```
pub fn mean_sd(values: &[f64]) -> MeanSd {
    if values.is_empty() {
        return MeanSd::default();
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let variance = if values.len() > 1 {
        values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    MeanSd {
        mean,
        sd: variance.sqrt(),
    }
}
