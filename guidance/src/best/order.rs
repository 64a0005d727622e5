//! The order of two terminal misses, as the gate ranks them: every primary condition met
//! beats any miss that leaves one unmet; with both met, the lower secondary miss; with
//! neither, the lower primary miss (the 2-norm in gate tolerances).

use crate::correction::NC;
use crate::settings::PmpcSettings;

/// The conditions judged and their tolerances.
#[derive(Debug, Clone, PartialEq)]
pub struct MissOrder {
    /// Gate tolerance of each condition (state order, SI/rad).
    pub tolerances: [f64; NC],
    /// The primary conditions.
    pub primary: Vec<usize>,
    /// The secondary ones.
    pub secondary: Vec<usize>,
}

impl MissOrder {
    /// The order of a guidance's settings.
    pub fn of(settings: &PmpcSettings) -> MissOrder {
        MissOrder {
            tolerances: settings.tolerances,
            primary: settings.correction.primary.clone(),
            secondary: settings.correction.secondary.clone(),
        }
    }

    /// The primary miss: the 2-norm of the primary misses in their tolerances.
    pub fn primary_miss(&self, d: &[f64; NC]) -> f64 {
        self.primary
            .iter()
            .map(|&c| (d[c] / self.tolerances[c]).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// Every primary condition within its tolerance.
    pub fn primary_met(&self, d: &[f64; NC]) -> bool {
        self.primary
            .iter()
            .all(|&c| d[c].abs() <= self.tolerances[c])
    }

    /// The secondary miss: the largest secondary miss in its tolerance (0 without secondary
    /// conditions).
    pub fn secondary_miss(&self, d: &[f64; NC]) -> f64 {
        self.secondary
            .iter()
            .map(|&c| d[c].abs() / self.tolerances[c])
            .fold(0.0, f64::max)
    }

    /// Whether miss `a` is better than miss `b`, by more than `margin` gate tolerances in
    /// the quantity compared.
    pub fn better(&self, a: &[f64; NC], b: &[f64; NC], margin: f64) -> bool {
        match (self.primary_met(a), self.primary_met(b)) {
            (true, false) => true,
            (false, true) => false,
            (true, true) => self.secondary_miss(a) < self.secondary_miss(b) - margin,
            (false, false) => self.primary_miss(a) < self.primary_miss(b) - margin,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn order() -> MissOrder {
        MissOrder {
            tolerances: [1.0, 1e-5, 1e-5, 0.01, 1e-4, 1e-4],
            primary: vec![0, 2, 3, 4, 5],
            secondary: vec![1],
        }
    }

    /// Met beats unmet whatever the secondary; both met: the lower longitude; neither: the
    /// lower primary norm, whatever the longitude.
    #[test]
    fn met_first_then_secondary_else_primary_norm() {
        let o = order();
        let met_far = [0.5, 0.3, 0.0, 0.0, 0.0, 0.0];
        let met_near = [0.9, 0.1, 0.0, 0.0, 0.0, 0.0];
        let unmet_small = [1.5, 0.0, 0.0, 0.0, 0.0, 0.0];
        let unmet_large = [3.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert!(o.better(&met_far, &unmet_small, 0.0));
        assert!(!o.better(&unmet_small, &met_far, 0.0));
        assert!(o.better(&met_near, &met_far, 0.0));
        assert!(!o.better(&met_far, &met_near, 0.0));
        assert!(o.better(&unmet_small, &unmet_large, 0.0));
        assert!(
            !o.better(&unmet_small, &unmet_large, 2.0),
            "within the margin"
        );
        assert!((o.primary_miss(&unmet_large) - 3.0).abs() < 1e-12);
        assert!((o.secondary_miss(&met_far) - 3e4).abs() < 1e-6);
    }
}
