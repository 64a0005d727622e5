//! The references of a job's memory flights, cached as the guidance process's worker caches
//! them: by what they depend on ([`guidance::driver::mission_key`]), so that draws that
//! disperse only the thrust, the actuators or a fault solve their reference once.

use guidance::driver::{Mission, mission, mission_key};
use guidance::error::GuidanceError;
use shared_types::scenario::Scenario;

/// The newest references solved, by their key.
#[derive(Debug, Default)]
pub struct ReferenceCache {
    entries: Vec<(String, Mission)>,
}

impl ReferenceCache {
    /// At most this many references are kept (the oldest goes first), as the guidance's.
    pub const SIZE: usize = 8;

    /// The reference of `s`, solved on a miss by the function the guidance process calls.
    pub fn get(&mut self, s: &Scenario) -> Result<Mission, GuidanceError> {
        let key = mission_key(s);
        if let Some((_, m)) = self.entries.iter().find(|(k, _)| *k == key) {
            return Ok(m.clone());
        }
        let m = mission(s)?;
        if self.entries.len() >= Self::SIZE {
            self.entries.remove(0);
        }
        self.entries.push((key, m.clone()));
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_thrust_draw_shares_the_reference_and_an_initial_state_does_not() {
        let mut cache = ReferenceCache::default();
        let base = Scenario::default();
        let a = cache.get(&base).unwrap();
        let mut thrust = base.clone();
        thrust.perturbation.k_t = 0.93;
        assert_eq!(mission_key(&thrust), mission_key(&base));
        assert_eq!(cache.get(&thrust).unwrap(), a);
        assert_eq!(cache.entries.len(), 1);
        let mut high = base.clone();
        high.initial.h_m += 50.0;
        assert_ne!(mission_key(&high), mission_key(&base));
        cache.get(&high).unwrap();
        assert_eq!(cache.entries.len(), 2);
    }
}
