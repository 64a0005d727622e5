//! The statistics of `campaign.json`. Every sum runs over values in a fixed order (the rows
//! sorted by flight index), so the result does not depend on how the rows were sharded.
//! [`summarize`] holds the values; [`StreamSummary`] gets the same doubles from passes over
//! values it does not hold.

use serde::Serialize;

use super::select::{self, RankSelect};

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

/// [`summarize`] of values streamed in the same order on every pass, in bounded memory: the
/// first pass sums them (the mean), the second sums the squared deviations (the sd), and
/// the percentiles are selected exactly ([`RankSelect`]) in as many passes as they need. The
/// sums are the same additions in the same order as `summarize`'s, so the doubles are equal.
#[derive(Debug, Clone)]
pub struct StreamSummary {
    /// Passes ended.
    passes: u32,
    /// Values of the first pass.
    n: usize,
    /// Sum of the values (from -0.0, as `Iterator::sum` starts).
    sum: f64,
    /// Sum of the squared deviations from the mean.
    squares: f64,
    /// The largest key of |value| (`select::key`).
    max: u64,
    /// Nearest-rank median of |value|.
    p50: RankSelect,
    /// Nearest-rank 99th percentile of |value|.
    p99: RankSelect,
}

impl Default for StreamSummary {
    fn default() -> Self {
        StreamSummary {
            passes: 0,
            n: 0,
            sum: -0.0,
            squares: -0.0,
            max: 0,
            p50: RankSelect::new(0.50),
            p99: RankSelect::new(0.99),
        }
    }
}

impl StreamSummary {
    /// One value of the current pass.
    pub fn offer(&mut self, v: f64) {
        match self.passes {
            0 => {
                self.n += 1;
                self.sum += v;
                self.max = self.max.max(select::key(v.abs()));
            }
            1 => self.squares += (v - self.mean()).powi(2),
            _ => {}
        }
        self.p50.offer(v.abs());
        self.p99.offer(v.abs());
    }

    /// Ends a pass.
    pub fn end_pass(&mut self) {
        self.passes += 1;
        self.p50.end_pass();
        self.p99.end_pass();
    }

    /// Whether another pass is needed.
    pub fn needs_pass(&self) -> bool {
        if self.passes == 0 {
            return true;
        }
        self.n > 0 && (self.passes < 2 || self.p50.needs_pass() || self.p99.needs_pass())
    }

    fn mean(&self) -> f64 {
        self.sum / self.n as f64
    }

    /// The summary, once no pass is needed; `None` for no values.
    pub fn summary(&self) -> Option<Summary> {
        if self.n == 0 || self.needs_pass() {
            return None;
        }
        let sd = if self.n > 1 {
            (self.squares / (self.n - 1) as f64).sqrt()
        } else {
            0.0
        };
        Some(Summary {
            n: self.n,
            mean: self.mean(),
            sd,
            abs_p50: self.p50.answer()?,
            abs_p99: self.p99.answer()?,
            abs_max: select::value(self.max),
        })
    }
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

    /// `StreamSummary` fed `values` pass after pass.
    fn streamed(values: &[f64]) -> Option<Summary> {
        let mut s = StreamSummary::default();
        while s.needs_pass() {
            values.iter().for_each(|&v| s.offer(v));
            s.end_pass();
        }
        s.summary()
    }

    #[test]
    fn streamed_summary_equals_summarize() {
        // Signed values over several binades, with ties, both zeros and a long run of equal
        // values: more than the selection keeps, so its counting passes run.
        let mut x: u64 = 1;
        let mut values: Vec<f64> = (0..20_000)
            .map(|i| {
                x = x
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                let u = (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                match i % 11 {
                    0 => 0.0,
                    1 => -0.0,
                    2 => 0.125,
                    3 => -0.125,
                    _ => u * 10f64.powi((i % 5) - 2),
                }
            })
            .collect();
        values.extend(std::iter::repeat_n(-3.5, 5_000));
        for set in [&values[..], &values[..1], &values[..2], &[-0.0, -0.0], &[]] {
            let (a, b) = (summarize(set), streamed(set));
            assert_eq!(format!("{a:?}"), format!("{b:?}"), "{} values", set.len());
            if let (Some(a), Some(b)) = (a, b) {
                let bits =
                    |s: &Summary| [s.mean, s.sd, s.abs_p50, s.abs_p99, s.abs_max].map(f64::to_bits);
                assert_eq!(bits(&a), bits(&b), "{} values", set.len());
            }
        }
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
