//! The gate: how far a predicted miss is from the target, in tolerances, and whether a step
//! improves it.

use super::*;

impl Pmpc {
    fn within_tolerance(&self, d: &[f64; NC], set: &[usize]) -> bool {
        set.iter()
            .all(|&c| d[c].abs() <= self.settings.tolerances[c])
    }

    /// The primary miss measured in tolerances: below 1 means met.
    pub(super) fn primary_measure(&self, d: &[f64; NC]) -> f64 {
        self.measure(d, &self.settings.correction.primary)
    }

    /// The largest miss of the conditions `set`, in their tolerances.
    fn measure(&self, d: &[f64; NC], set: &[usize]) -> f64 {
        set.iter()
            .map(|&c| d[c].abs() / self.settings.tolerances[c])
            .fold(0.0, f64::max)
    }

    /// Whether a step from miss `before` to `after` brings the secondary conditions closer:
    /// their largest miss (in tolerances) falls by at least one tolerance, or all are met.
    pub(super) fn secondary_gained(&self, before: &[f64; NC], after: &[f64; NC]) -> bool {
        let set = &self.settings.correction.secondary;
        self.within_tolerance(after, set)
            || self.measure(after, set) <= self.measure(before, set) - 1.0
    }

    /// The primary miss as a scaled 2-norm (each component an equivalent km): the Newton merit.
    pub(super) fn primary_merit(&self, d: &[f64; NC]) -> f64 {
        self.primary_norm(d, |c| self.scaling.sx[c])
    }

    /// The 2-norm of the primary misses, each divided by `unit(condition)`.
    fn primary_norm(&self, d: &[f64; NC], unit: impl Fn(usize) -> f64) -> f64 {
        self.settings
            .correction
            .primary
            .iter()
            .map(|&c| (d[c] / unit(c)).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// Whether a cycle at miss `d` keeps its profile (the gate, paper step 2): every
    /// constrained condition met, or the primary ones met while the secondary pursuit is
    /// stalled (an unreachable secondary condition would otherwise only stir the controls).
    pub(super) fn keeps_profile(&self, d: &[f64; NC]) -> bool {
        self.within_tolerance(d, &self.buf.constrained)
            || (self.secondary_stalled
                && self.within_tolerance(d, &self.settings.correction.primary))
    }

    /// Whether a correction at miss `d` also tries a step toward the secondary conditions:
    /// there are some and they are not met (the cycles of the last `coast_s` make none).
    pub(super) fn pursues_secondary(&self, d: &[f64; NC]) -> bool {
        let s = &self.settings;
        !s.correction.secondary.is_empty() && !self.within_tolerance(d, &s.correction.secondary)
    }

    /// Whether less than `secondary_stop_s` is left to cut-off: the pursuit's steps may then
    /// no longer let the primary misses drift (too few cycles are left to take a drift back).
    pub(super) fn drift_stopped(&self) -> bool {
        self.profile.tf_s - self.profile.t0_s <= self.settings.secondary_stop_s
    }

    /// The primary measure a step may end at (the drift ceiling, see [`Pmpc::try_candidate`]):
    /// the gate (1) for a primary step, `secondary_drift` for one that also pursues the
    /// secondary conditions, and the gate again for those in the last `secondary_stop_s`.
    /// Measured (lockstep, a thrust change to kT 1.05 at 40 s, 6 s before cut-off): with
    /// the pursuit stopped at `secondary_stop_s` the QP flight left longitude at
    /// -0.0116 deg; pursued on inside the gate until `coast_s`, it meets it.
    pub(super) fn ceiling(&self, full: bool) -> f64 {
        if full && !self.drift_stopped() {
            self.settings.secondary_drift
        } else {
            1.0
        }
    }

    /// Whether a step from primary measure `before` to `after` is accepted on the measure:
    /// it falls, or it stays below the step's ceiling.
    pub(super) fn measure_accepts(&self, full: bool, before: f64, after: f64) -> bool {
        after < before.max(self.ceiling(full))
    }

    /// The primary miss as the 2-norm of the misses in gate tolerances: what the degraded
    /// correction and the best-achievable solve minimise.
    pub fn tolerance_norm(&self, d: &[f64; NC]) -> f64 {
        self.primary_norm(d, |c| self.settings.tolerances[c])
    }
}
