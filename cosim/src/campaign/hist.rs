//! The campaign's latency histograms: every flight's `latency.hlog` (the monitor's
//! HdrHistogram interval log), or a memory flight's histograms (what its reports carry, made
//! by the monitor's rules: `crate::batch::memory`), added per mode and histogram, written as
//! one interval log (`hist.hlog`) with one interval per `<mode>.<histogram>` tag.
//!
//! Merging is integer addition bucket by bucket, so its result does not depend on the order
//! of the flights or the shards. The log is written canonically so that equal counts give
//! equal bytes: tags in sorted order, each histogram rebuilt from its buckets in increasing
//! value order into a fresh one (its auto-resized bounds then depend on the counts only),
//! `StartTime`/`BaseTime` 0 and zero-length intervals (no wall clock in the file).

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, SystemTime};

use base64::Engine as _;
use hdrhistogram::Histogram;
use hdrhistogram::errors::{AdditionError, RecordError};
use hdrhistogram::serialization::interval_log::{
    IntervalLogIterator, IntervalLogWriterBuilder, LogEntry, LogIteratorError, Tag,
};
use hdrhistogram::serialization::{Deserializer, V2DeflateSerializer};
use monitor::hist::{HLOG_MAX_VALUE_DIVISOR, new_histogram};

use super::CampaignError;

/// Histograms by `<mode>.<histogram>` tag.
#[derive(Debug, Clone, Default)]
pub struct HistSet {
    hists: BTreeMap<String, Histogram<u64>>,
}

impl HistSet {
    /// Adds every histogram of an interval log, its tags prefixed with `prefix.` (a flight's
    /// `latency.hlog` under its mode) or taken as they are (`prefix` empty: a shard's log).
    pub fn add_log(&mut self, bytes: &[u8], prefix: &str, what: &str) -> Result<(), CampaignError> {
        let bad = |offset: usize, m: String| {
            CampaignError::Input(format!("{what} line {}: {m}", line_of(bytes, offset)))
        };
        for entry in IntervalLogIterator::new(bytes) {
            let entry = entry.map_err(|e| match e {
                LogIteratorError::ParseError { offset } => bad(
                    offset,
                    "not an interval log line (a `#` comment, the legend, or `Tag=<tag>,<start>,<length>,<max>,<histogram>`)".into(),
                ),
            })?;
            let LogEntry::Interval(ilh) = entry else {
                continue;
            };
            let Some(tag) = ilh.tag() else { continue };
            // Where the histogram's text is in `bytes` (it is a slice of them).
            let enc = ilh.encoded_histogram();
            let at = (enc.as_ptr() as usize).saturating_sub(bytes.as_ptr() as usize);
            let raw = base64::engine::general_purpose::STANDARD
                .decode(enc)
                .map_err(|e| {
                    bad(
                        at,
                        format!("tag {}: the histogram is not base64: {e}", tag.as_str()),
                    )
                })?;
            let h: Histogram<u64> =
                Deserializer::new()
                    .deserialize(&mut &raw[..])
                    .map_err(|e| {
                        bad(
                            at,
                            format!("tag {}: not an encoded HdrHistogram: {e:?}", tag.as_str()),
                        )
                    })?;
            let name = if prefix.is_empty() {
                tag.as_str().to_string()
            } else {
                format!("{prefix}.{}", tag.as_str())
            };
            self.add(&name, &h).map_err(|e| bad(at, e.to_string()))?;
        }
        Ok(())
    }

    /// Adds a flight's `latency.hlog` under `mode`; a flight without one adds nothing.
    pub fn add_flight(&mut self, dir: &Path, mode: &str) -> Result<(), CampaignError> {
        let path = dir.join("latency.hlog");
        match std::fs::read(&path) {
            Ok(bytes) => self.add_log(&bytes, mode, &path.display().to_string()),
            Err(_) => Ok(()),
        }
    }

    /// Adds every histogram of a flight the memory engine flew, under `mode` (the names
    /// the monitor gives them in `latency.hlog`), or as they are named (`mode` empty: one
    /// flight's own set).
    pub fn add_histograms(
        &mut self,
        hists: &monitor::hist::Histograms,
        mode: &str,
    ) -> Result<(), CampaignError> {
        for (name, h) in hists.iter() {
            let tag = if mode.is_empty() {
                name.to_string()
            } else {
                format!("{mode}.{name}")
            };
            self.add(&tag, h)
                .map_err(|e| CampaignError::Input(e.to_string()))?;
        }
        Ok(())
    }

    /// Every histogram, by tag in sorted order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &Histogram<u64>)> {
        self.hists.iter().map(|(t, h)| (t.as_str(), h))
    }

    /// Adds `h` to the histogram `tag`.
    fn add(&mut self, tag: &str, h: &Histogram<u64>) -> Result<(), AddError> {
        let acc = self
            .hists
            .entry(tag.to_string())
            .or_insert_with(new_histogram);
        acc.add(h).map_err(|source| AddError {
            tag: tag.to_owned(),
            source,
        })
    }

    /// Adds every histogram of `other`.
    pub fn merge(&mut self, other: &HistSet) -> Result<(), CampaignError> {
        for (tag, h) in &other.hists {
            self.add(tag, h)
                .map_err(|e| CampaignError::Input(e.to_string()))?;
        }
        Ok(())
    }

    /// The interval log, canonical (see the module doc).
    pub fn interval_log(&self) -> Result<Vec<u8>, CampaignError> {
        let enc = |e: String| CampaignError::Output(format!("hist.hlog: {e}"));
        let mut buf = Vec::new();
        let mut serializer = V2DeflateSerializer::new();
        {
            let mut builder = IntervalLogWriterBuilder::new();
            builder.add_comment("[Histogram log format version 1.3]");
            builder.add_comment("cosim campaign: latency histograms, ns, by <mode>.<histogram>");
            builder
                .with_start_time(SystemTime::UNIX_EPOCH)
                .with_base_time(SystemTime::UNIX_EPOCH)
                .with_max_value_divisor(HLOG_MAX_VALUE_DIVISOR);
            let mut w = builder
                .begin_log_with(&mut buf, &mut serializer)
                .map_err(|e| enc(e.to_string()))?;
            for (tag, h) in &self.hists {
                let canonical = canonical(h).map_err(|e| enc(format!("{e:?}")))?;
                let t = Tag::new(tag).ok_or_else(|| enc(format!("bad tag {tag}")))?;
                w.write_histogram(&canonical, Duration::ZERO, Duration::ZERO, Some(t))
                    .map_err(|e| enc(format!("{tag}: {e:?}")))?;
            }
        }
        Ok(buf)
    }
}

/// The 1-based line of byte `offset` in `bytes`.
fn line_of(bytes: &[u8], offset: usize) -> usize {
    1 + bytes[..offset.min(bytes.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
}

/// `h` rebuilt in a fresh histogram from its buckets, lowest value first.
fn canonical(h: &Histogram<u64>) -> Result<Histogram<u64>, RecordError> {
    let mut c = new_histogram();
    for v in h.iter_recorded() {
        c.record_n(v.value_iterated_to(), v.count_at_value())?;
    }
    Ok(c)
}

/// A histogram that cannot be added to the one of its tag (their ranges differ).
#[derive(Debug, thiserror::Error)]
#[error("tag {tag}: {source:?}")]
struct AddError {
    /// The tag.
    tag: String,
    /// Why.
    source: AdditionError,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set(values: &[(&str, u64, u64)]) -> HistSet {
        let mut s = HistSet::default();
        for &(tag, v, n) in values {
            let mut h = new_histogram();
            h.record_n(v, n).unwrap();
            s.add(tag, &h).unwrap();
        }
        s
    }

    #[test]
    fn merge_is_order_free_and_round_trips() {
        let a = set(&[("linear.compute", 1_000, 3), ("qp.compute", 5_000_000, 1)]);
        let b = set(&[
            ("linear.compute", 250_000_000_000, 2),
            ("linear.end_to_end", 7, 1),
        ]);
        let mut ab = a.clone();
        ab.merge(&b).unwrap();
        let mut ba = b.clone();
        ba.merge(&a).unwrap();
        let log = ab.interval_log().unwrap();
        assert_eq!(log, ba.interval_log().unwrap());
        let mut back = HistSet::default();
        back.add_log(&log, "", "t").unwrap();
        assert_eq!(back.interval_log().unwrap(), log);
        let lc = back.hists.get("linear.compute").unwrap();
        assert_eq!(lc.len(), 5);
        assert_eq!(lc.count_at(1_000), 3);
        assert!(back.hists.contains_key("linear.end_to_end"));
    }
}
