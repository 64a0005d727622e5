//! The offline best-achievable solve: from the state at the fault (or at t = 0),
//! with perfect knowledge of the perturbation (thrust scale, effectiveness, the fault and its
//! time) and the actuator's bounds and rate limit, the least primary miss any guidance can
//! reach, in the gate's tolerance units (the 2-norm of the primary misses over their
//! tolerances).
//!
//! Method: the state at the start is predicted from the initial state with the reference
//! profile flown open loop (the unguided flight: before the fault the guidance has nothing to
//! correct); from there the same damped least-squares corrections the guidance makes after a
//! detected fault ([`crate::least_squares`]) are iterated to convergence on the full nonlinear
//! prediction, over the axes that still follow and the cut-off time, every node inside the
//! bounds. It is the best within the guidance's own parametrisation (`N` nodes over the
//! remaining horizon) and a local optimum: a guided flight re-plans `N` nodes on every shorter
//! horizon and can end slightly below it.

use shared_types::actuator::ActuatorModel;
use shared_types::records::BestRecord;
use shared_types::scenario::{ActuatorFault, ClockMode, Scenario};
use shared_types::state::{Control, MASS, State, TerminalErrors};

use crate::correction::NC;
use crate::driver::Mission;
use crate::error::GuidanceError;
use crate::gauss::LgGrid;
use crate::pmpc::Pmpc;
use crate::predict::{ActuatorStart, AxisModel, Prediction, PredictionModel, predict};
use crate::profile::ControlProfile;
use crate::settings::PmpcSettings;

/// Corrections the solve may make (each must lower the miss; it stops earlier when none
/// does).
pub const MAX_CORRECTIONS: u32 = 200;
/// RK4 sub-steps per segment of the solve's predictions: finer than the guidance's 4 (and
/// the guidance's own once it has detected a fault, [`crate::pmpc::Pmpc::model`]).
pub const SUBSTEPS: usize = 16;

/// The result of a best-achievable solve.
#[derive(Debug, Clone, PartialEq)]
pub struct BestAchievable {
    /// Time the solve starts from, s (the fault time, or 0).
    pub from_s: f64,
    /// Each axis's model from then on.
    pub axes: [AxisModel; 2],
    /// The best misses, `target - achieved` (state order, SI/rad).
    pub miss: [f64; NC],
    /// The primary miss in gate tolerances (2-norm).
    pub primary_miss: f64,
    /// The same for the reference flown open loop from the start (what the solve improves).
    pub open_loop_miss: f64,
    /// Corrections made.
    pub corrections: u32,
    /// The cut-off of the best profile, s.
    pub tf_s: f64,
    /// The mass at that cut-off, kg (predicted, as the misses).
    pub m_kg: f64,
}

/// How axis `c` flies from the fault on, with its angle `u_f` at the fault time: the
/// effectiveness (1 unless a loss of effectiveness) and the model.
fn axis_of(fault: ActuatorFault, u_f: f64, lo: f64, hi: f64) -> (f64, AxisModel) {
    match fault {
        ActuatorFault::None => (1.0, AxisModel::Follows),
        ActuatorFault::Loe { kc } => (kc, AxisModel::Follows),
        ActuatorFault::Float => (1.0, AxisModel::Floating),
        ActuatorFault::LockInPlace => (1.0, AxisModel::Held(u_f.clamp(lo, hi))),
        ActuatorFault::HardOverMax => (1.0, AxisModel::Driven(hi)),
        ActuatorFault::HardOverMin => (1.0, AxisModel::Driven(lo)),
    }
}

/// The state and flown angles at `t_s` of the reference flown open loop from the initial
/// state, before any fault, with the thrust scale from `k_t_start_s` on.
fn open_loop_until(
    s: &Scenario,
    settings: &PmpcSettings,
    reference: &ControlProfile,
    t_s: f64,
) -> Result<(State, Control), GuidanceError> {
    let grid = LgGrid::new(settings.nodes)?;
    let p = &s.perturbation;
    let mut x = s.initial.to_state();
    let mut u0 = reference.eval(&grid, 0.0);
    let mut t = 0.0;
    let mut cuts = vec![t_s];
    if p.k_t_start_s > 0.0 && p.k_t_start_s < t_s {
        cuts.insert(0, p.k_t_start_s);
    }
    let mut seg = reference.clone();
    let mut out = Prediction::with_nodes(grid.n);
    for t1 in cuts {
        if t1 <= t {
            continue;
        }
        reference.remap_into(&grid, t, t1, &mut seg);
        let k = if t >= p.k_t_start_s { p.k_t } else { 1.0 };
        let model = PredictionModel {
            start: ActuatorStart::At(u0),
            ..known_model(settings, k, [1.0; 2], [AxisModel::Follows; 2])
        };
        predict(&grid, &model, &x, &seg, &mut out)?;
        x = out.xf;
        u0 = model.effective(&reference.eval(&grid, t1));
        t = t1;
    }
    Ok((x, u0))
}

fn known_model(
    settings: &PmpcSettings,
    kt: f64,
    kc: [f64; 2],
    axes: [AxisModel; 2],
) -> PredictionModel {
    PredictionModel {
        propulsion: settings.vehicle.nominal().scaled(kt),
        actuator: ActuatorModel {
            limits: settings.bounds,
            axes: [axes[0].behaviour(kc[0]), axes[1].behaviour(kc[1])],
        },
        substeps: SUBSTEPS,
        start: ActuatorStart::Settled,
    }
}

/// The best-achievable solve of a validated scenario and its mission, from the fault time
/// (`from_fault`, when the scenario has a fault) or from t = 0.
///
/// From t = 0 with a fault that starts later, the axis would change its model mid-horizon,
/// which the prediction cannot represent: that is an error naming `--from-fault`. A thrust
/// change after the start is likewise refused.
pub fn best_achievable(
    s: &Scenario,
    mission: &Mission,
    from_fault: bool,
) -> Result<BestAchievable, GuidanceError> {
    let p = &s.perturbation;
    let faults = [p.alpha_fault, p.beta_fault];
    let faulty = faults.iter().any(|f| *f != ActuatorFault::None);
    let from_s = if from_fault && faulty {
        p.fault_start_s.max(0.0)
    } else {
        0.0
    };
    if faulty && p.fault_start_s > from_s {
        return Err(GuidanceError::Unsupported {
            what: "an actuator fault after the start of the solve (use --from-fault)",
        });
    }
    if p.k_t != 1.0 && p.k_t_start_s > from_s {
        return Err(GuidanceError::Unsupported {
            what: "a thrust change after the start of the solve",
        });
    }
    let mut settings = PmpcSettings::from_scenario(s, ClockMode::Lockstep);
    settings.substeps = SUBSTEPS;
    let reference = &mission.reference.profile;
    if from_s >= reference.tf_s {
        return Err(GuidanceError::BadHorizon {
            t0_s: from_s,
            tf_s: reference.tf_s,
        });
    }
    let (x, u_f) = open_loop_until(s, &settings, reference, from_s)?;
    let b = settings.bounds;
    let mut kc = [1.0; 2];
    let mut axes = [AxisModel::Follows; 2];
    for c in 0..2 {
        (kc[c], axes[c]) = axis_of(faults[c], u_f[c], b.u_min[c], b.u_max[c]);
    }
    let grid = LgGrid::new(settings.nodes)?;
    let mut start = reference.clone();
    reference.remap_into(&grid, from_s, reference.tf_s, &mut start);
    // Twice: keeping the conditions met at the start met (as the guidance does), and
    // minimising the primary miss alone; the lower miss is the best. Keeping can stop the
    // solve early (every step gives a met condition up) and minimising alone can trade a
    // met condition for a sliver of the others.
    let mut best: Option<BestAchievable> = None;
    for keep in [true, false] {
        let mut g = Pmpc::new(settings.clone(), mission.target, start.clone())?;
        g.set_known(p.k_t, kc, axes, (from_s, u_f));
        g.set_keep_met(keep);
        // The open-loop miss from here, with the same model: what the solve starts from.
        let open = g.predicted_miss(&x, &start)?;
        let open_loop_miss = g.tolerance_norm(&open);
        let (miss, corrections) = g.refine(&x, MAX_CORRECTIONS)?;
        let m_kg = g.predicted_final(&x)?[MASS];
        let b = BestAchievable {
            from_s,
            axes,
            primary_miss: g.tolerance_norm(&miss),
            miss,
            open_loop_miss,
            corrections,
            tf_s: g.profile().tf_s,
            m_kg,
        };
        if best
            .as_ref()
            .is_none_or(|o| b.primary_miss < o.primary_miss)
        {
            best = Some(b);
        }
    }
    best.ok_or(GuidanceError::NonFinite {
        what: "best-achievable solve",
    })
}

/// What the solve starts after, for a sentence: `a float of alpha at t = 20.0 s` (faults
/// on both axes joined by `and`), or `t = 0`.
pub fn after_text(s: &Scenario, b: &BestAchievable) -> String {
    let p = &s.perturbation;
    let mut kinds = Vec::new();
    for (axis, f) in [("alpha", p.alpha_fault), ("beta", p.beta_fault)] {
        let kind = match f {
            ActuatorFault::None => continue,
            ActuatorFault::Loe { kc } => format!("a loss of effectiveness kc = {kc} of {axis}"),
            ActuatorFault::Float => format!("a float of {axis}"),
            ActuatorFault::LockInPlace => format!("a lock in place of {axis}"),
            ActuatorFault::HardOverMax => format!("a hard-over of {axis} to its upper bound"),
            ActuatorFault::HardOverMin => format!("a hard-over of {axis} to its lower bound"),
        };
        kinds.push(kind);
    }
    if kinds.is_empty() {
        return "t = 0".to_string();
    }
    format!("{} at t = {:.1} s", kinds.join(" and "), b.from_s)
}

/// The `best.json` record of a solve of scenario `s` aiming at `target`.
pub fn record(s: &Scenario, target: &State, b: &BestAchievable) -> BestRecord {
    let mut achieved = *target;
    for c in 0..NC {
        achieved[c] -= b.miss[c];
    }
    achieved[MASS] = b.m_kg;
    BestRecord {
        schema: BestRecord::SCHEMA,
        from_s: b.from_s,
        after: after_text(s, b),
        errors: TerminalErrors::between(&achieved, target),
        primary_miss: b.primary_miss,
        open_loop_miss: b.open_loop_miss,
        corrections: b.corrections,
        tf_s: b.tf_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::mission;

    /// A lock of alpha at 25 s: the solve starts at the fault with alpha held where the
    /// reference had it, and ends no worse than the reference flown on (and better: beta and
    /// the cut-off still steer). From t = 0 the later fault cannot be represented.
    #[test]
    fn a_lock_from_the_fault_time_improves_on_open_loop_and_from_zero_is_refused() {
        let mut s = Scenario::default();
        s.perturbation.alpha_fault = ActuatorFault::LockInPlace;
        s.perturbation.fault_start_s = 25.0;
        let m = mission(&s).unwrap();
        let b = best_achievable(&s, &m, true).unwrap();
        assert_eq!(b.from_s, 25.0);
        let held = m
            .reference
            .profile
            .eval(&LgGrid::new(s.guidance.nodes).unwrap(), 25.0)[0];
        assert!(matches!(b.axes[0], AxisModel::Held(v) if (v - held).abs() < 1e-12));
        assert_eq!(b.axes[1], AxisModel::Follows);
        assert!(
            b.corrections > 0 && b.primary_miss < 0.995 * b.open_loop_miss,
            "{b:?}"
        );
        let r = record(&s, &m.target, &b);
        assert_eq!(r.after, "a lock in place of alpha at t = 25.0 s");
        // The record's errors are the solve's misses, achieved - target, in report units.
        assert!((r.errors.dh_m + b.miss[0]).abs() < 1e-6);
        assert!((r.errors.dgamma_deg + b.miss[4].to_degrees()).abs() < 1e-9);
        // The mass error is the cut-off mass against the target's (the reference's cut-off
        // mass). The engine burns at the constant nominal rate here (kT = 1), so the cut-off
        // mass is the initial mass less that rate times the best profile's burn time.
        assert_eq!(s.perturbation.k_t, 1.0);
        let mdot = s.vehicle.nominal().mdot_kgps;
        let expected = s.initial.m_kg - mdot * b.tf_s - m.target[MASS];
        assert!(
            r.errors.dm_kg != 0.0 && (r.errors.dm_kg - expected).abs() < 1e-6,
            "dm {} against {expected}",
            r.errors.dm_kg
        );
        assert!(matches!(
            best_achievable(&s, &m, false),
            Err(GuidanceError::Unsupported { .. })
        ));
    }

    /// Nothing wrong: from t = 0 the reference itself is on target, and the solve keeps it
    /// there (every primary miss inside its tolerance).
    #[test]
    fn the_nominal_flight_is_its_own_best() {
        let s = Scenario::default();
        let m = mission(&s).unwrap();
        let b = best_achievable(&s, &m, true).unwrap();
        assert_eq!(b.from_s, 0.0);
        assert!(b.primary_miss <= b.open_loop_miss, "{b:?}");
        assert!(b.primary_miss < 1.0, "{b:?}");
    }
}
