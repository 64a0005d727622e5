//! The campaign's counter-based generator: every random number of a campaign is a pure
//! function of (campaign seed, flight index, dispersion key, draw number), so any flight can
//! be drawn again alone, in any shard, in any order.
//!
//! `u64` number `k` of key `key` for flight `i`:
//!
//! ```text
//! h = mix(seed)
//! h = mix(h ^ i)
//! h = mix(h ^ fnv1a64(key))
//! x = mix(h ^ k)
//! ```
//!
//! where `mix(z)` is SplitMix64's output function applied to `z + 0x9E3779B97F4A7C15`
//! (Steele, Lea and Flood 2014) and `fnv1a64` is the 64-bit FNV-1a hash of the key's dotted
//! path (so adding or removing a dispersion changes no other key's draws). A uniform number
//! in [0, 1) is the top 53 bits of `x` times 2^-53; a normal one is Box-Muller on draws `2j`
//! and `2j + 1`.

use shared_types::service::fnv1a64;

/// SplitMix64's golden-ratio increment.
const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output function of `z + GOLDEN`.
pub fn mix(z: u64) -> u64 {
    let mut z = z.wrapping_add(GOLDEN);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The random numbers of one key of one flight.
#[derive(Debug, Clone, Copy)]
pub struct Stream {
    h: u64,
}

impl Stream {
    /// The stream of `key` for flight `index` of the campaign seeded `seed`.
    pub fn new(seed: u64, index: u64, key: &str) -> Stream {
        let h = mix(mix(mix(seed) ^ index) ^ fnv1a64(key.as_bytes()));
        Stream { h }
    }

    /// Raw number `k`.
    pub fn bits(&self, k: u64) -> u64 {
        mix(self.h ^ k)
    }

    /// Number `k` as a uniform double in [0, 1).
    pub fn uniform(&self, k: u64) -> f64 {
        (self.bits(k) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal number `j` (Box-Muller, cosine branch, on numbers `2j` and `2j + 1`).
    pub fn normal(&self, j: u64) -> f64 {
        // (0, 1]: the logarithm is finite.
        let u1 = 1.0 - self.uniform(2 * j);
        let u2 = self.uniform(2 * j + 1);
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_reference_values() {
        // SplitMix64 seeded 0: its first outputs are mix(0), mix(GOLDEN), ...
        assert_eq!(mix(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(mix(GOLDEN), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn streams_differ_by_seed_index_and_key_and_repeat() {
        let a = Stream::new(1, 7, "perturbation.kT");
        assert_eq!(a.bits(3), Stream::new(1, 7, "perturbation.kT").bits(3));
        assert_ne!(a.bits(0), Stream::new(2, 7, "perturbation.kT").bits(0));
        assert_ne!(a.bits(0), Stream::new(1, 8, "perturbation.kT").bits(0));
        assert_ne!(a.bits(0), Stream::new(1, 7, "initial.h_m").bits(0));
        assert_ne!(a.bits(0), a.bits(1));
    }

    #[test]
    fn uniform_and_normal_moments() {
        let n = 20_000;
        let (mut su, mut sn, mut sn2) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let s = Stream::new(42, i, "k");
            let u = s.uniform(0);
            assert!((0.0..1.0).contains(&u));
            su += u;
            let z = s.normal(0);
            sn += z;
            sn2 += z * z;
        }
        let nf = n as f64;
        assert!((su / nf - 0.5).abs() < 0.01, "{}", su / nf);
        assert!((sn / nf).abs() < 0.03, "{}", sn / nf);
        assert!((sn2 / nf - 1.0).abs() < 0.04, "{}", sn2 / nf);
    }
}
