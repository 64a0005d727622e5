//! The statistics of `campaign.json`. Every sum runs over values in a fixed order (the rows
//! sorted by flight index), so the result does not depend on how the rows were sharded.

use serde::Serialize;

/// z of a two-sided 95 % interval.
const Z95: f64 = 1.959_963_984_540_054;

/// Mean, standard deviation and percentiles of one terminal error.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Summary {
    /// Values (flights with a terminal state).
    pub n: usize,
    /// Mean of the signed error.
    pub mean: f64,
    /// Sample standard deviation (n - 1) of the signed error; 0 for one value.
    pub sd: f64,
    /// Median of |error| (nearest rank).
    pub abs_p50: f64,
    /// 99th percentile of |error| (nearest rank).
    pub abs_p99: f64,
    /// Largest |error|.
    pub abs_max: f64,
}

/// The summary of `values` (in a fixed order); `None` when empty.
pub fn summarize(values: &[f64]) -> Option<Summary> {
    let n = values.len();
    if n == 0 {
        return None;
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    let sd = if n > 1 {
        (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        0.0
    };
    let mut abs: Vec<f64> = values.iter().map(|v| v.abs()).collect();
    abs.sort_by(f64::total_cmp);
    Some(Summary {
        n,
        mean,
        sd,
        abs_p50: nearest_rank(&abs, 0.50),
        abs_p99: nearest_rank(&abs, 0.99),
        abs_max: abs[n - 1],
    })
}

/// The nearest-rank percentile `p` of sorted, non-empty `v`.
pub fn nearest_rank(v: &[f64], p: f64) -> f64 {
    let rank = (p * v.len() as f64).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

/// A proportion with its 95 % Wilson score interval.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Proportion {
    /// Successes.
    pub k: u64,
    /// Trials.
    pub n: u64,
    /// k / n (0 when n = 0).
    pub p: f64,
    /// Lower end of the 95 % Wilson interval.
    pub lo: f64,
    /// Upper end of the 95 % Wilson interval.
    pub hi: f64,
}

/// `k` of `n` with its Wilson interval (Wilson 1927); n = 0 gives p = 0 and [0, 1].
pub fn wilson(k: u64, n: u64) -> Proportion {
    if n == 0 {
        return Proportion {
            k,
            n,
            p: 0.0,
            lo: 0.0,
            hi: 1.0,
        };
    }
    let nf = n as f64;
    let p = k as f64 / nf;
    let z2 = Z95 * Z95;
    let denom = 1.0 + z2 / nf;
    let center = (p + z2 / (2.0 * nf)) / denom;
    let half = Z95 / denom * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
    Proportion {
        k,
        n,
        p,
        lo: (center - half).max(0.0),
        hi: (center + half).min(1.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_known_values() {
        // 8 of 10: the interval is [0.4902, 0.9433] (Newcombe 1998, method 3).
        let w = wilson(8, 10);
        assert!(
            (w.lo - 0.4902).abs() < 1e-4 && (w.hi - 0.9433).abs() < 1e-4,
            "{w:?}"
        );
        // 0 of 20: [0, 0.1611].
        let w = wilson(0, 20);
        assert_eq!(w.lo, 0.0);
        assert!((w.hi - 0.1611).abs() < 1e-4, "{w:?}");
        assert_eq!((wilson(0, 0).lo, wilson(0, 0).hi), (0.0, 1.0));
    }

    #[test]
    fn summary_of_values() {
        let s = summarize(&[1.0, -2.0, 3.0, -4.0]).unwrap();
        assert_eq!(s.mean, -0.5);
        assert!((s.sd - (29.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!((s.abs_p50, s.abs_p99, s.abs_max), (2.0, 4.0, 4.0));
        assert!(summarize(&[]).is_none());
    }
}
