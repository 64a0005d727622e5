//! Percentiles exactly as the monitor computes them, and formatting.

use hdrhistogram::Histogram;
use monitor::LatencyStats;
use monitor::hist::{new_histogram, record};

/// Count and the percentiles the tables show, ns.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Pct {
    pub count: u64,
    pub p50: u64,
    pub p99: u64,
    pub max: u64,
}

impl Pct {
    /// From a histogram, with the monitor's [`LatencyStats`] rules.
    pub fn of(h: &Histogram<u64>) -> Pct {
        let s = LatencyStats::of(h);
        Pct {
            count: s.count,
            p50: s.p50,
            p99: s.p99,
            max: s.max,
        }
    }

    /// From raw samples (recorded into a monitor histogram first).
    pub fn of_samples(v: &[u64]) -> Pct {
        let mut h = new_histogram();
        for &x in v {
            record(&mut h, x);
        }
        Pct::of(&h)
    }

    /// From a `latency_ns.<name>` object of `summary.json`.
    pub fn of_json(v: &serde_json::Value) -> Option<Pct> {
        let g = |k: &str| v.get(k).and_then(serde_json::Value::as_u64);
        Some(Pct {
            count: g("count")?,
            p50: g("p50")?,
            p99: g("p99")?,
            max: g("max")?,
        })
    }
}

/// `12.3 us`, `950 ns`, `4.21 ms`.
pub fn fmt_ns(ns: u64) -> String {
    let v = ns as f64;
    if ns < 1_000 {
        format!("{ns} ns")
    } else if ns < 1_000_000 {
        format!("{:.2} us", v / 1e3)
    } else {
        format!("{:.2} ms", v / 1e6)
    }
}

/// `a / b` as `1.23x`.
pub fn ratio(a: u64, b: u64) -> String {
    if b == 0 {
        "-".to_string()
    } else {
        format!("{:.2}x", a as f64 / b as f64)
    }
}

/// The median (mean of the middle two for an even count); NaN when empty.
pub fn median(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let m = s.len() / 2;
    if s.len() % 2 == 1 {
        s[m]
    } else {
        0.5 * (s[m - 1] + s[m])
    }
}
