//! The monitor's HDR histograms, their percentile summary and their two standard file formats:
//! the HdrHistogram percentile distribution (`.hgrm`, the text of Java's
//! `outputPercentileDistribution`) and the interval log (`.hlog`, base64 V2-deflate histograms).

use std::fmt::Write as _;
use std::time::{Duration, SystemTime};

use hdrhistogram::Histogram;
use hdrhistogram::serialization::V2DeflateSerializer;
use hdrhistogram::serialization::interval_log::{IntervalLogWriterBuilder, Tag};
use serde::{Deserialize, Serialize};

/// Significant decimal digits kept by every histogram.
pub const SIGFIG: u8 = 3;
/// Lowest discernible value, ns.
pub const LOWEST_NS: u64 = 1;
/// Initial highest trackable value, ns (100 s); the histograms auto-resize beyond it.
pub const HIGHEST_NS: u64 = 100_000_000_000;
/// Scaling ratio of the `.hgrm` files: values are written in microseconds (ns / 1000).
pub const HGRM_SCALING_RATIO: f64 = 1000.0;
/// Percentile ticks per half distance of the `.hgrm` files (HdrHistogram's default).
pub const HGRM_TICKS_PER_HALF_DISTANCE: u32 = 5;
/// Divisor of the per-interval max column of the interval log: ns / 1e6 = ms, as Java's
/// `HistogramLogWriter` does by default.
pub const HLOG_MAX_VALUE_DIVISOR: f64 = 1_000_000.0;

/// Names of all histograms, in report order. Every name is also the file stem of its
/// `hist/<name>.hgrm` file and its tag in `latency.hlog`.
pub const HISTOGRAM_NAMES: [&str; 10] = [
    "wake_lateness",
    "state_to_guidance",
    "compute",
    "compute_predict",
    "compute_linearize",
    "compute_solve",
    "command_to_plant",
    "end_to_end",
    "deadline_slack",
    "deadline_overrun",
];

/// A fresh histogram: u64 ns, 3 significant digits, 1 ns .. 1e11 ns, auto-resizing.
pub fn new_histogram() -> Histogram<u64> {
    let mut h = Histogram::<u64>::new_with_bounds(LOWEST_NS, HIGHEST_NS, SIGFIG)
        .expect("constant histogram bounds are valid");
    h.auto(true);
    h
}

/// Records `value_ns`; a value beyond what even a resized histogram can hold is clamped.
pub fn record(h: &mut Histogram<u64>, value_ns: u64) {
    if h.record(value_ns).is_err() {
        h.saturating_record(value_ns);
    }
}

/// All latency histograms of one run, in nanoseconds.
#[derive(Debug, Clone)]
pub struct Histograms {
    /// Plant wake-up lateness, `max(0, TickReport::wake_lateness_ns)`.
    pub wake_lateness: Histogram<u64>,
    /// State published by the plant → received by the guidance.
    pub state_to_guidance: Histogram<u64>,
    /// Guidance compute time per cycle (`CycleReport::compute_ns`).
    pub compute: Histogram<u64>,
    /// Prediction part of the compute time (non-zero values only).
    pub compute_predict: Histogram<u64>,
    /// Linearisation part of the compute time (non-zero values only).
    pub compute_linearize: Histogram<u64>,
    /// Solver part of the compute time (non-zero values only).
    pub compute_solve: Histogram<u64>,
    /// Command published by the guidance → taken by the plant.
    pub command_to_plant: Histogram<u64>,
    /// State published → the command answering it taken by the plant.
    pub end_to_end: Histogram<u64>,
    /// Non-negative deadline slack of due ticks.
    pub deadline_slack: Histogram<u64>,
    /// Magnitude of negative deadline slack (how late a due command was).
    pub deadline_overrun: Histogram<u64>,
}

impl Default for Histograms {
    fn default() -> Self {
        Self::new()
    }
}

impl Histograms {
    /// Ten empty histograms.
    pub fn new() -> Self {
        Histograms {
            wake_lateness: new_histogram(),
            state_to_guidance: new_histogram(),
            compute: new_histogram(),
            compute_predict: new_histogram(),
            compute_linearize: new_histogram(),
            compute_solve: new_histogram(),
            command_to_plant: new_histogram(),
            end_to_end: new_histogram(),
            deadline_slack: new_histogram(),
            deadline_overrun: new_histogram(),
        }
    }

    /// `(name, histogram)` for every histogram, in [`HISTOGRAM_NAMES`] order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, &Histogram<u64>)> {
        [
            &self.wake_lateness,
            &self.state_to_guidance,
            &self.compute,
            &self.compute_predict,
            &self.compute_linearize,
            &self.compute_solve,
            &self.command_to_plant,
            &self.end_to_end,
            &self.deadline_slack,
            &self.deadline_overrun,
        ]
        .into_iter()
        .enumerate()
        .map(|(i, h)| (HISTOGRAM_NAMES[i], h))
    }

    /// The histogram called `name`.
    pub fn get(&self, name: &str) -> Option<&Histogram<u64>> {
        self.iter().find(|(n, _)| *n == name).map(|(_, h)| h)
    }
}

/// Percentile summary of one histogram, ns. All zeros for an empty histogram.
///
/// `min` is the lowest equivalent value of the smallest sample; the percentiles and `max` are
/// highest equivalent values (HdrHistogram's convention), so `p50 <= p90 <= p99 <= p999 <= max`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LatencyStats {
    /// Number of samples.
    pub count: u64,
    /// Smallest sample.
    pub min: u64,
    /// Median.
    pub p50: u64,
    /// 90th percentile.
    pub p90: u64,
    /// 99th percentile.
    pub p99: u64,
    /// 99.9th percentile.
    pub p999: u64,
    /// Largest sample.
    pub max: u64,
    /// Mean.
    pub mean: f64,
}

impl LatencyStats {
    /// Summarises `h`. The percentiles are made monotone explicitly (running maximum), so the
    /// ordering holds by construction and not only by the histogram's properties.
    pub fn of(h: &Histogram<u64>) -> LatencyStats {
        if h.is_empty() {
            return LatencyStats::default();
        }
        let p50 = h.value_at_quantile(0.50);
        let p90 = h.value_at_quantile(0.90).max(p50);
        let p99 = h.value_at_quantile(0.99).max(p90);
        let p999 = h.value_at_quantile(0.999).max(p99);
        let max = h.max().max(p999);
        LatencyStats {
            count: h.len(),
            min: h.min().min(p50),
            p50,
            p90,
            p99,
            p999,
            max,
            mean: h.mean(),
        }
    }
}

/// HdrHistogram's sub-bucket count for `sigfig` significant digits (Java `subBucketCount`).
fn sub_bucket_count(sigfig: u8) -> u64 {
    let largest_single_unit = 2 * 10_u64.pow(u32::from(sigfig));
    let magnitude = (largest_single_unit as f64).log2().ceil() as u32;
    let half_magnitude = magnitude.max(1) - 1;
    1_u64 << (half_magnitude + 1)
}

/// The percentile distribution of `h` in the exact text format of HdrHistogram's
/// `outputPercentileDistribution(out, ticks_per_half_distance, scaling_ratio)` (Java), as
/// written by `HistogramLogProcessor` into `.hgrm` files: a header, one row per percentile
/// step (`Value Percentile TotalCount 1/(1-Percentile)`), the last row (percentile 1.0)
/// without the last column, then the `#[Mean ...]`, `#[Max ...]` and `#[Buckets ...]` footer.
/// Values are divided by `scaling_ratio` and printed with `sigfig` decimals.
pub fn percentile_distribution(
    h: &Histogram<u64>,
    ticks_per_half_distance: u32,
    scaling_ratio: f64,
) -> String {
    let digits = usize::from(h.sigfig());
    let mut out = String::new();
    let _ = write!(
        out,
        "{:>12} {:>14} {:>10} {:>14}\n\n",
        "Value", "Percentile", "TotalCount", "1/(1-Percentile)"
    );
    if !h.is_empty() {
        let mut total = 0_u64;
        for v in h.iter_quantiles(ticks_per_half_distance.max(1)) {
            total += v.count_since_last_iteration();
            let value = v.value_iterated_to() as f64 / scaling_ratio;
            let q = v.quantile_iterated_to();
            if q < 1.0 {
                let _ = writeln!(
                    out,
                    "{value:12.digits$} {q:2.12} {total:10} {:14.2}",
                    1.0 / (1.0 - q)
                );
            } else {
                let _ = writeln!(out, "{value:12.digits$} {q:2.12} {total:10}");
            }
        }
    }
    let (max, mean, stdev) = if h.is_empty() {
        (0.0, 0.0, 0.0)
    } else {
        (h.max() as f64, h.mean(), h.stdev())
    };
    let _ = writeln!(
        out,
        "#[Mean    = {:12.digits$}, StdDeviation   = {:12.digits$}]",
        mean / scaling_ratio,
        stdev / scaling_ratio
    );
    let _ = writeln!(
        out,
        "#[Max     = {:12.digits$}, Total count    = {:12}]",
        max / scaling_ratio,
        h.len()
    );
    let _ = writeln!(
        out,
        "#[Buckets = {:12}, SubBuckets     = {:12}]",
        h.buckets(),
        sub_bucket_count(h.sigfig())
    );
    out
}

/// Failure to encode the interval log.
#[derive(Debug, thiserror::Error)]
#[error("cannot encode histogram {name:?} for the interval log: {message}")]
pub struct IntervalLogError {
    /// The histogram.
    pub name: &'static str,
    /// The encoder's reason.
    pub message: String,
}

/// An HdrHistogram interval log (format version 1.3, as written by Java's
/// `HistogramLogWriter`) holding one interval per histogram, tagged with its name, each a
/// base64 V2-deflate encoded histogram in ns. `StartTime` and `BaseTime` are `start`;
/// every interval starts at 0 s (relative to `BaseTime`) and lasts `duration`. The max column
/// is in ms ([`HLOG_MAX_VALUE_DIVISOR`]). `comments` become `#` lines at the top.
pub fn interval_log(
    histograms: &Histograms,
    start: SystemTime,
    duration: Duration,
    comments: &[String],
) -> Result<Vec<u8>, IntervalLogError> {
    let io_err = |e: std::io::Error| IntervalLogError {
        name: "header",
        message: e.to_string(),
    };
    let mut buf = Vec::new();
    let mut serializer = V2DeflateSerializer::new();
    {
        let mut builder = IntervalLogWriterBuilder::new();
        builder.add_comment("[Histogram log format version 1.3]");
        for c in comments {
            builder.add_comment(c);
        }
        builder.with_start_time(start).with_base_time(start);
        builder
            .begin_log_with(&mut buf, &mut serializer)
            .map_err(io_err)?;
    }
    // The column legend Java's writer emits (readers skip it).
    buf.extend_from_slice(
        b"\"StartTimestamp\",\"Interval_Length\",\"Interval_Max\",\"Interval_Compressed_Histogram\"\n",
    );
    let mut writer = IntervalLogWriterBuilder::new()
        .with_max_value_divisor(HLOG_MAX_VALUE_DIVISOR)
        .begin_log_with(&mut buf, &mut serializer)
        .map_err(io_err)?;
    for (name, h) in histograms.iter() {
        writer
            .write_histogram(h, Duration::ZERO, duration, Tag::new(name))
            .map_err(|e| IntervalLogError {
                name,
                message: e.to_string(),
            })?;
    }
    drop(writer);
    Ok(buf)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hdrhistogram::serialization::Deserializer;
    use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};

    fn sample_histogram() -> Histogram<u64> {
        let mut h = new_histogram();
        for i in 1..=10_000_u64 {
            record(&mut h, i * 1_000);
        }
        record(&mut h, 5_000_000_000);
        h
    }

    #[test]
    fn percentiles_are_ordered() {
        let stats = LatencyStats::of(&sample_histogram());
        assert_eq!(stats.count, 10_001);
        assert!(stats.min <= stats.p50);
        assert!(stats.p50 <= stats.p90);
        assert!(stats.p90 <= stats.p99);
        assert!(stats.p99 <= stats.p999);
        assert!(stats.p999 <= stats.max);
        assert!((stats.p50 as f64 - 5.0e6).abs() / 5.0e6 < 1e-3, "{stats:?}");
        assert!(stats.max >= 5_000_000_000);
        // Several orders of magnitude and a single sample are ordered too.
        let mut h = new_histogram();
        record(&mut h, 7);
        let s = LatencyStats::of(&h);
        assert_eq!((s.count, s.min, s.p50, s.max), (1, 7, 7, 7));
    }

    #[test]
    fn empty_histogram_stats_are_zero() {
        assert_eq!(LatencyStats::of(&new_histogram()), LatencyStats::default());
    }

    #[test]
    fn huge_values_resize_or_clamp_but_never_fail() {
        let mut h = new_histogram();
        record(&mut h, HIGHEST_NS * 10);
        record(&mut h, u64::MAX);
        record(&mut h, 0);
        assert_eq!(h.len(), 3);
    }

    #[test]
    fn names_and_iteration_agree() {
        let hs = Histograms::new();
        let names: Vec<&str> = hs.iter().map(|(n, _)| n).collect();
        assert_eq!(names, HISTOGRAM_NAMES);
        assert!(hs.get("end_to_end").is_some());
        assert!(hs.get("nope").is_none());
    }

    #[test]
    fn sub_buckets_match_java() {
        assert_eq!(sub_bucket_count(3), 2048);
        assert_eq!(sub_bucket_count(2), 256);
        assert_eq!(sub_bucket_count(1), 32);
    }

    #[test]
    fn hgrm_format_header_rows_footer() {
        let h = sample_histogram();
        let text = percentile_distribution(&h, 5, 1000.0);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(
            lines[0],
            "       Value     Percentile TotalCount 1/(1-Percentile)"
        );
        assert_eq!(lines[1], "");
        let footer = &lines[lines.len() - 3..];
        assert!(footer[0].starts_with("#[Mean    = "), "{}", footer[0]);
        assert!(footer[0].contains(", StdDeviation   = "));
        assert!(footer[1].starts_with("#[Max     = "));
        assert!(footer[1].ends_with(&format!("Total count    = {:12}]", 10_001)));
        assert_eq!(
            footer[2],
            format!(
                "#[Buckets = {:12}, SubBuckets     = {:12}]",
                h.buckets(),
                2048
            )
        );
        let rows = &lines[2..lines.len() - 3];
        assert!(rows.len() > 20);
        let mut prev = (f64::MIN, -1.0, 0_u64);
        for (i, row) in rows.iter().enumerate() {
            let cols: Vec<&str> = row.split_whitespace().collect();
            let last = i == rows.len() - 1;
            assert_eq!(cols.len(), if last { 3 } else { 4 }, "{row}");
            let v: f64 = cols[0].parse().unwrap();
            let p: f64 = cols[1].parse().unwrap();
            let n: u64 = cols[2].parse().unwrap();
            assert!(v >= prev.0 && p >= prev.1 && n >= prev.2, "{row}");
            // Java's column layout: %12.3f %2.12f %10d %14.2f
            assert_eq!(cols[0].split('.').nth(1).unwrap().len(), 3, "{row}");
            assert_eq!(cols[1].split('.').nth(1).unwrap().len(), 12, "{row}");
            assert_eq!(&row[12..13], " ");
            prev = (v, p, n);
        }
        assert_eq!(prev.1, 1.0);
        assert_eq!(prev.2, 10_001);
        // Values are in microseconds: the median of 1..10 ms is about 5000 us.
        let median_row = rows
            .iter()
            .find(|r| r.split_whitespace().nth(1) == Some("0.500000000000"))
            .unwrap();
        let v: f64 = median_row
            .split_whitespace()
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!((v - 5000.0).abs() < 10.0, "{median_row}");
    }

    #[test]
    fn hgrm_of_empty_histogram_has_header_and_zero_footer() {
        let text = percentile_distribution(&new_histogram(), 5, 1000.0);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 5);
        assert_eq!(
            lines[2],
            "#[Mean    =        0.000, StdDeviation   =        0.000]"
        );
        assert_eq!(
            lines[3],
            "#[Max     =        0.000, Total count    =            0]"
        );
    }

    #[test]
    fn interval_log_round_trips() {
        let mut hs = Histograms::new();
        for v in [10_u64, 20, 30_000] {
            record(&mut hs.end_to_end, v);
        }
        record(&mut hs.compute, 1_234_567);
        let start = SystemTime::UNIX_EPOCH + Duration::from_secs(1_700_000_000);
        let bytes =
            interval_log(&hs, start, Duration::from_millis(2500), &["run x".into()]).unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(text.starts_with("#[Histogram log format version 1.3]\n#run x\n"));
        assert!(text.contains("#[StartTime: 1700000000.000 (seconds since epoch)]"));
        assert!(text.contains("#[BaseTime: 1700000000.000 (seconds since epoch)]"));
        let mut seen = Vec::new();
        for entry in IntervalLogIterator::new(&bytes) {
            if let LogEntry::Interval(ilh) = entry.unwrap() {
                let tag = ilh.tag().unwrap().as_str().to_owned();
                assert_eq!(ilh.duration(), Duration::from_millis(2500));
                let raw = base64_decode(ilh.encoded_histogram());
                let h: Histogram<u64> = Deserializer::new().deserialize(&mut &raw[..]).unwrap();
                assert_eq!(h.len(), hs.get(&tag).unwrap().len(), "{tag}");
                seen.push(tag);
            }
        }
        assert_eq!(seen, HISTOGRAM_NAMES);
    }

    /// Minimal standard base64 decoder for the test (the crate's own base64 is private).
    fn base64_decode(s: &str) -> Vec<u8> {
        const ALPHABET: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
        let mut out = Vec::new();
        let (mut acc, mut bits) = (0_u32, 0);
        for c in s.bytes().filter(|&c| c != b'=') {
            let v = ALPHABET.iter().position(|&a| a == c).unwrap() as u32;
            acc = (acc << 6) | v;
            bits += 6;
            if bits >= 8 {
                bits -= 8;
                out.push((acc >> bits) as u8);
                acc &= (1 << bits) - 1;
            }
        }
        out
    }
}
