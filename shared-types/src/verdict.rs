//! Which terminal conditions a flight met, and for the ones it missed, the physical reason
//! when one is known (`docs/math.md` §1). Used by the monitor's summary and the paper tables.

use serde::{Deserialize, Serialize};

use crate::scenario::{ActuatorFault, Scenario};
use crate::state::{Condition, TerminalErrors};

/// Whether the guidance had to meet a condition or only pursue it; written `primary` or
/// `secondary`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Priority {
    /// The guidance has to meet it.
    Primary,
    /// The guidance pursues it only with steps that keep the primary conditions.
    Secondary,
}

impl Priority {
    /// The name written in records and reports.
    pub fn name(self) -> &'static str {
        match self {
            Priority::Primary => "primary",
            Priority::Secondary => "secondary",
        }
    }
}

impl std::fmt::Display for Priority {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.pad(self.name())
    }
}

/// One terminal condition's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConditionOutcome {
    /// The condition (written by name: `h`, `lon`, `lat`, `V`, `gamma` or `chi`).
    pub condition: Condition,
    /// Whether the guidance had to meet it (primary) or only pursue it (secondary).
    pub priority: Priority,
    /// Signed miss, report units (m, deg, m/s).
    pub miss: f64,
    /// The gate's tolerance, same units.
    pub tolerance: f64,
    /// `|miss| <= tolerance`.
    pub met: bool,
    /// Why it was missed, when the physics says so; `None` when met or unexplained.
    pub reason: Option<String>,
}

/// The outcome of every primary and secondary condition of a guided flight.
pub fn judge(s: &Scenario, e: &TerminalErrors) -> Vec<ConditionOutcome> {
    let t = &s.guidance.tolerances;
    let tol = |c: Condition| match c {
        Condition::H => t.h_m,
        Condition::Lon => t.lon_deg,
        Condition::Lat => t.lat_deg,
        Condition::V => t.v_mps,
        Condition::Gamma => t.gamma_deg,
        Condition::Chi => t.chi_deg,
    };
    let primaries_met = s.primary().iter().all(|&c| e.of(c).abs() <= tol(c));
    let mut out = Vec::new();
    for (priority, set) in [
        (Priority::Primary, s.primary()),
        (Priority::Secondary, s.secondary()),
    ] {
        for &c in set {
            let miss = e.of(c);
            let met = miss.abs() <= tol(c);
            out.push(ConditionOutcome {
                condition: c,
                priority,
                miss,
                tolerance: tol(c),
                met,
                reason: if met {
                    None
                } else {
                    reason(s, c, priority, miss, primaries_met)
                },
            });
        }
    }
    out
}

/// The primary miss of a flight: the 2-norm of its primary conditions' misses in gate
/// tolerances (what the degraded correction and the best-achievable solve minimise).
pub fn primary_miss(s: &Scenario, e: &TerminalErrors) -> f64 {
    judge(s, e)
        .iter()
        .filter(|o| o.priority == Priority::Primary)
        .map(|o| (o.miss / o.tolerance).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn reason(
    s: &Scenario,
    c: Condition,
    priority: Priority,
    miss: f64,
    primaries_met: bool,
) -> Option<String> {
    let p = &s.perturbation;
    let stuck = |f: ActuatorFault| {
        matches!(
            f,
            ActuatorFault::Float
                | ActuatorFault::LockInPlace
                | ActuatorFault::HardOverMax
                | ActuatorFault::HardOverMin
        )
    };
    if c == Condition::Lon && priority == Priority::Secondary && p.k_t < 1.0 && miss > 0.0 {
        return Some(format!(
            "less thrust (kT = {}): the longer burn that the speed needs overflies the target \
             longitude whatever the steering (docs/math.md §1){}",
            p.k_t,
            if primaries_met {
                "; the primary conditions were kept"
            } else {
                ""
            }
        ));
    }
    if stuck(p.alpha_fault) || stuck(p.beta_fault) {
        return Some(
            "an actuator is stuck (float, lock-in-place or hard-over): the remaining \
                     steering authority cannot meet every condition"
                .to_string(),
        );
    }
    if priority == Priority::Secondary && primaries_met {
        return Some(
            "pursued only with steps that keep the primary conditions and command inside the \
             actuator bounds; the steps it needed were too costly, too nonlinear or beyond the \
             bounds before the secondary pursuit stopped"
                .to_string(),
        );
    }
    None
}
