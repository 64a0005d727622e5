//! Exact nearest-rank selection over a stream too long to hold: the value of rank `r` among
//! `n` doubles, found in a few passes over the same values in bounded memory.
//!
//! Each double maps to a 64-bit key whose unsigned order is [`f64::total_cmp`]'s order (the
//! order `summarize` sorts by), so selecting a key is selecting the value. The first pass
//! counts the values by their top [`DIGIT`] bits and keeps the first [`KEEP`] keys; once `n`
//! is known the rank falls in one bucket, whose bits are then fixed. Every later pass either
//! keeps the keys that share the fixed bits (when at most [`KEEP`] do: they are sorted and
//! the rank read off) or counts them by their next [`DIGIT`] bits. Nothing is approximated:
//! the answer is the element a full sort would put at the rank.

/// Bits of the key fixed per counting pass.
const DIGIT: u32 = 12;
/// Buckets of one counting pass.
const BUCKETS: usize = 1 << DIGIT;
/// The most keys kept to be sorted in one pass.
pub const KEEP: usize = 1 << 12;

/// The key of `v`: unsigned order is `f64::total_cmp` order.
pub fn key(v: f64) -> u64 {
    let b = v.to_bits();
    if b >> 63 == 1 { !b } else { b | 1 << 63 }
}

/// The value of key `k` (the inverse of [`key`]).
pub fn value(k: u64) -> f64 {
    f64::from_bits(if k >> 63 == 1 { k & !(1 << 63) } else { !k })
}

/// The 1-based nearest rank of percentile `p` (in [0, 1]) among `n` > 0 values.
pub fn nearest_rank(p: f64, n: u64) -> u64 {
    ((p * n as f64).ceil() as u64).clamp(1, n)
}

/// The selection of one percentile, pass by pass.
#[derive(Debug, Clone)]
pub struct RankSelect {
    /// The percentile, in [0, 1].
    p: f64,
    /// Values seen in the first pass.
    n: u64,
    /// The rank sought among the keys sharing `prefix` (1-based; set after the first pass).
    rank: u64,
    /// The fixed top bits of the sought key.
    prefix: u64,
    /// How many top bits are fixed.
    bits: u32,
    /// Keys sharing `prefix`.
    count: u64,
    /// Counts by the next digit (a counting pass).
    hist: Vec<u64>,
    /// Keys sharing `prefix` (a keeping pass, or the first pass's first keys).
    kept: Vec<u64>,
    /// Passes ended.
    passes: u32,
    /// The answer, once found.
    answer: Option<u64>,
}

impl RankSelect {
    /// The selection of percentile `p` (nearest rank, as `summarize`).
    pub fn new(p: f64) -> RankSelect {
        RankSelect {
            p,
            n: 0,
            rank: 0,
            prefix: 0,
            bits: 0,
            count: 0,
            hist: vec![0; BUCKETS],
            kept: Vec::new(),
            passes: 0,
            answer: None,
        }
    }

    /// Whether another pass is needed (no answer yet and values were seen).
    pub fn needs_pass(&self) -> bool {
        self.answer.is_none() && (self.passes == 0 || self.n > 0)
    }

    /// The value found, once found (`None` for no values).
    pub fn answer(&self) -> Option<f64> {
        self.answer.map(value)
    }

    /// One value of the current pass; the values of every pass must be the same.
    pub fn offer(&mut self, v: f64) {
        if self.answer.is_some() {
            return;
        }
        let k = key(v);
        if self.passes == 0 {
            self.n += 1;
            self.hist[(k >> (64 - DIGIT)) as usize] += 1;
            if self.kept.len() < KEEP {
                self.kept.push(k);
            }
            return;
        }
        if k >> (64 - self.bits) != self.prefix {
            return;
        }
        if self.keeping() {
            self.kept.push(k);
        } else {
            let d = self.digit();
            self.hist[((k >> (64 - self.bits - d)) as usize) & ((1 << d) - 1)] += 1;
        }
    }

    /// Bits the next counting pass fixes: a digit, or what is left of the key.
    fn digit(&self) -> u32 {
        DIGIT.min(64 - self.bits)
    }

    /// Whether this pass keeps the keys sharing the prefix (few enough) rather than counting.
    fn keeping(&self) -> bool {
        self.count as usize <= KEEP
    }

    /// Ends a pass: the answer if it is now known, else the next bits fixed.
    pub fn end_pass(&mut self) {
        if self.answer.is_some() {
            return;
        }
        let first = self.passes == 0;
        self.passes += 1;
        if first {
            if self.n == 0 {
                return;
            }
            self.rank = nearest_rank(self.p, self.n);
            self.count = self.n;
            if self.keeping() {
                return self.read_kept();
            }
            self.kept = Vec::new();
        } else if self.keeping() {
            return self.read_kept();
        }
        // The bucket holding the rank: its bits are fixed, the rank taken within it.
        let d = if first { DIGIT } else { self.digit() };
        let mut below = 0;
        for (b, &c) in self.hist.iter().enumerate() {
            if below + c >= self.rank {
                self.prefix = (self.prefix << d) | b as u64;
                self.bits += d;
                self.rank -= below;
                self.count = c;
                break;
            }
            below += c;
        }
        self.hist.iter_mut().for_each(|c| *c = 0);
        if self.bits == 64 {
            // Every bit fixed: the keys left are all equal.
            self.answer = Some(self.prefix);
        }
    }

    /// The answer from the kept keys (every key sharing the prefix).
    fn read_kept(&mut self) {
        self.kept.sort_unstable();
        self.answer = self.kept.get(self.rank as usize - 1).copied();
        self.kept = Vec::new();
        self.hist = Vec::new();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The answer of a selection fed `values` pass after pass.
    fn select(values: &[f64], p: f64) -> Option<f64> {
        let mut s = RankSelect::new(p);
        let mut passes = 0;
        while s.needs_pass() {
            values.iter().for_each(|&v| s.offer(v));
            s.end_pass();
            passes += 1;
            assert!(passes <= 8, "no answer after {passes} passes");
        }
        s.answer()
    }

    /// The nearest-rank percentile by sorting (as `summarize` computes it).
    fn sorted(values: &[f64], p: f64) -> f64 {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        v[nearest_rank(p, v.len() as u64) as usize - 1]
    }

    /// A deterministic stream of doubles (splitmix64).
    fn stream(seed: u64) -> impl FnMut() -> u64 {
        let mut s = seed;
        move || {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
    }

    #[test]
    fn keys_order_as_total_cmp() {
        let v = [
            f64::NEG_INFINITY,
            -1.5,
            -0.0,
            0.0,
            f64::MIN_POSITIVE / 2.0,
            1e-300,
            2.0,
            f64::INFINITY,
        ];
        for w in v.windows(2) {
            assert!(key(w[0]) < key(w[1]), "{w:?}");
        }
        for x in v {
            assert_eq!(value(key(x)).to_bits(), x.to_bits());
        }
    }

    #[test]
    fn small_sets_equal_sorting_with_ties_and_zeros() {
        let sets: [&[f64]; 4] = [
            &[3.0],
            &[0.0, -0.0, 0.0, -0.0],
            &[2.0, 1.0, 2.0, 2.0, 1.0, 5.0, 5.0],
            &[1e-9, 0.0, 1e9, -0.0, 1e-9, 7.25],
        ];
        for set in sets {
            for p in [0.0, 0.01, 0.5, 0.99, 1.0] {
                let got = select(set, p).unwrap();
                assert_eq!(got.to_bits(), sorted(set, p).to_bits(), "{set:?} p {p}");
            }
        }
        assert_eq!(select(&[], 0.5), None);
    }

    #[test]
    fn large_sets_equal_sorting() {
        let mut next = stream(7);
        // |error|-like values over many binades, with heavy ties and both zeros.
        let values: Vec<f64> = (0..60_000)
            .map(|i| {
                let r = next();
                match i % 7 {
                    0 => 0.0,
                    1 => -0.0,
                    2 => (r % 16) as f64 * 0.25,
                    _ => (r >> 11) as f64 / (1u64 << 53) as f64 * 10f64.powi((r % 9) as i32 - 4),
                }
            })
            .collect();
        for p in [0.5, 0.99, 0.999, 1.0] {
            let got = select(&values, p).unwrap();
            assert_eq!(got.to_bits(), sorted(&values, p).to_bits(), "p {p}");
        }
        // Many values in one narrow bucket: the counting passes go deep into the mantissa.
        let narrow: Vec<f64> = (0..30_000u64)
            .map(|i| f64::from_bits(1.0f64.to_bits() + (next() % 5_000) + i % 3))
            .collect();
        for p in [0.5, 0.99] {
            let got = select(&narrow, p).unwrap();
            assert_eq!(got.to_bits(), sorted(&narrow, p).to_bits(), "narrow p {p}");
        }
        // Every value equal: the prefix fills all 64 bits.
        let same = vec![4.5; KEEP * 3];
        assert_eq!(select(&same, 0.99), Some(4.5));
    }
}
