//! The offline best-achievable solve: the best terminal miss any guidance could still reach,
//! with perfect knowledge of the perturbation (thrust scale, effectiveness, the fault and its
//! time) and the actuator's bounds and rate limit, ranked as the gate ranks misses
//! ([`order::MissOrder`]): every primary condition met first, then the secondary
//! (longitude) miss; with a primary condition out of reach, the primary miss in gate
//! tolerances (the 2-norm of the primary misses over their tolerances).
//!
//! It starts where the flight can no longer be told apart from another: at the fault, at a
//! thrust change during the burn (the later of the two), else at t = 0. Two solves:
//!
//! - [`best_from_flight`], from a flown flight's own state and actuator positions at that
//!   tick (`trajectory.csv`), a lock holding the angle as flown. It is the bound a flight is
//!   judged against: the flown flight is one of its candidates, so the flight never beats it.
//! - [`best_achievable`], from the state the flight would have reached had it flown the
//!   reference open loop until the start (what the scenario alone says).
//!
//! Method ([`search`]): several starts (the reference re-sampled over the rest of the burn,
//! and for a flown flight its flown command profile), each corrected twice by damped least
//! squares ([`crate::least_squares`]): keeping the conditions met at the start met (as the
//! guidance does), and minimising the primary miss alone. Each is iterated to convergence on
//! the guidance's nonlinear prediction, then on the plant's own tick ([`replay`]: its
//! integrator, actuator chain, faults and thrust change), which judges the candidates, so the
//! numbers are those of a flight the plant would fly. It is the best within the guidance's
//! own parametrisation (`N` nodes over the remaining horizon) and a local optimum.

pub mod closed_loop;
pub mod flight;
pub mod order;
pub mod replay;
pub mod search;

use shared_types::actuator::AxisBehaviour;
use shared_types::records::{BestRecord, ReferenceBest};
use shared_types::scenario::{ActuatorFault, ClockMode, GuidanceConfig, Scenario};
use shared_types::state::{MASS, State, TerminalErrors};

use crate::correction::{NC, miss};
use crate::driver::Mission;
use crate::error::GuidanceError;
use crate::gauss::LgGrid;
use crate::predict::AxisModel;
use crate::profile::ControlProfile;
use crate::settings::PmpcSettings;
use flight::FlownFlight;
use order::MissOrder;
use replay::{PlantReplay, ReplayStart};
use search::{Known, Search, Solved};

pub use search::{CONVERGENCE, CONVERGENCE_RELATIVE, MAX_CORRECTIONS};

/// RK4 sub-steps per segment of the solve's predictions: finer than the guidance's 4 (and
/// the guidance's own once it has detected a fault, [`crate::pmpc::Pmpc::model`]).
pub const SUBSTEPS: usize = 16;

/// The candidate that is the flown flight itself.
pub const THE_FLIGHT: &str = "the flight itself: no better profile found";

/// The result of a best-achievable solve.
#[derive(Debug, Clone, PartialEq)]
pub struct BestAchievable {
    /// Time the solve starts from, s (a plant tick's).
    pub from_s: f64,
    /// Each axis's model from then on.
    pub axes: [AxisModel; 2],
    /// The best misses, `target - achieved` (state order, SI/rad), on the plant's tick.
    pub miss: [f64; NC],
    /// The primary miss in gate tolerances (2-norm).
    pub primary_miss: f64,
    /// The secondary miss in gate tolerances (the largest; 0 without one).
    pub secondary_miss: f64,
    /// Every primary condition within its tolerance.
    pub primary_met: bool,
    /// The primary miss of the reference flown open loop from the start (what the solve
    /// improves).
    pub open_loop_miss: f64,
    /// Corrections made by the winning candidate.
    pub corrections: u32,
    /// The cut-off of the best, s.
    pub tf_s: f64,
    /// The mass at that cut-off, kg.
    pub m_kg: f64,
    /// Which candidate won.
    pub candidate: String,
    /// The winning start's last phase converged (no correction gained more than
    /// [`CONVERGENCE`] gate tolerances) rather than reaching its correction limit.
    pub converged: bool,
}

/// The own-state solve of a flight, and the solve from the reference state beside it.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightBest {
    /// From the flight's own state at the start.
    pub own: BestAchievable,
    /// Had it flown the reference open loop until the start (`None` when the start is t = 0:
    /// the two are the same).
    pub reference: Option<BestAchievable>,
}

/// When the solve starts: at the fault (with `from_fault`, when the scenario has one), at a
/// thrust change during the burn (`kT != 1` from `kT_start_s > 0`), the later of the two;
/// else 0.
pub fn start_time(s: &Scenario, from_fault: bool) -> f64 {
    let p = &s.perturbation;
    let faulty = [p.alpha_fault, p.beta_fault]
        .iter()
        .any(|f| *f != ActuatorFault::None);
    let mut t: f64 = 0.0;
    if from_fault && faulty {
        t = t.max(p.fault_start_s);
    }
    if p.k_t != 1.0 && p.k_t_start_s > 0.0 {
        t = t.max(p.k_t_start_s);
    }
    t
}

/// The guidance's model of an axis whose plant behaviour is `b`: its effectiveness and its
/// model.
fn axis_model(b: AxisBehaviour) -> (f64, AxisModel) {
    match b {
        AxisBehaviour::Follows { kc } => (kc, AxisModel::Follows),
        AxisBehaviour::Held(v) => (1.0, AxisModel::Held(v)),
        AxisBehaviour::Floating => (1.0, AxisModel::Floating),
        AxisBehaviour::DrivenTo(v) => (1.0, AxisModel::Driven(v)),
    }
}

/// What is known at `start` (time `t_s`).
fn known(s: &Scenario, start: ReplayStart, t_s: f64) -> Known {
    let p = &s.perturbation;
    let behaviour = start.faulted.unwrap_or([AxisBehaviour::HEALTHY; 2]);
    let mut kc = [1.0; 2];
    let mut axes = [AxisModel::Follows; 2];
    for c in 0..2 {
        (kc[c], axes[c]) = axis_model(behaviour[c]);
    }
    Known {
        kt: if t_s >= p.k_t_start_s { p.k_t } else { 1.0 },
        kc,
        axes,
        start,
        t_s,
    }
}

/// The solve's settings: the scenario's guidance with the finer substeps.
fn settings(s: &Scenario) -> PmpcSettings {
    let mut settings = PmpcSettings::from_scenario(s, ClockMode::Lockstep);
    settings.substeps = SUBSTEPS;
    settings
}

/// The search of scenario `s` toward `target` from `start` (at `t0`, s) on `plant` and its
/// grid.
fn search_at<'a>(
    s: &Scenario,
    settings: &'a PmpcSettings,
    target: State,
    plant: &'a PlantReplay<'a>,
    start: ReplayStart,
    t0: f64,
) -> Search<'a> {
    Search {
        settings,
        target,
        plant,
        grid: plant.grid(),
        order: MissOrder::of(settings),
        known: known(s, start, t0),
    }
}

/// The reference re-sampled over the rest of the burn from `t_s`.
fn reference_from(grid: &LgGrid, reference: &ControlProfile, t_s: f64) -> ControlProfile {
    reference.remapped(grid, t_s, reference.tf_s.max(t_s + 1.0))
}

/// One candidate of the solve.
struct Candidate {
    solved: Solved,
    name: String,
}

/// Solves from every start (each twice: keeping met conditions, and not) and returns them.
fn solve_all(
    search: &Search,
    starts: &[(&str, ControlProfile)],
) -> Result<Vec<Candidate>, GuidanceError> {
    let mut out = Vec::new();
    for (name, p) in starts {
        for keep in [true, false] {
            let solved = search.solve(p, keep)?;
            let how = if keep {
                "keeping met conditions met"
            } else {
                "the primary miss alone"
            };
            out.push(Candidate {
                solved,
                name: format!("{name} from t = {:.2} s, {how}", search.known.t_s),
            });
        }
    }
    Ok(out)
}

/// The closed-loop candidate flown from `start` ([`closed_loop::fly`]) and the polish of its
/// flown profile, into `out`. A closed loop that cannot be flown adds nothing.
fn closed_loop_candidates(
    search: &Search,
    settings: &PmpcSettings,
    period_ticks: u32,
    from: &str,
    start: &ControlProfile,
    out: &mut Vec<Candidate>,
) -> Result<(), GuidanceError> {
    let Ok((solved, _)) = closed_loop::fly(search, settings, start, period_ticks) else {
        return Ok(());
    };
    let t = search.known.t_s;
    let profile = solved.profile.clone();
    out.push(Candidate {
        solved,
        name: format!(
            "the QP guidance flown from t = {t:.2} s with {} corrections a cycle, from {from}",
            closed_loop::corrections_per_cycle(settings, period_ticks)
        ),
    });
    if profile.tf_s > t + 1.0 {
        let solved = search.solve(&profile, true)?;
        out.push(Candidate {
            solved,
            name: format!(
                "the QP guidance's flown profile (from {from}) from t = {t:.2} s, keeping met conditions met"
            ),
        });
    }
    Ok(())
}

/// The secondary step caps (`guidance.secondary_step_deg`) the closed-loop candidates also
/// fly after a change during the burn, beside the flight's own and the default 1 deg.
/// Measured over the thrust-change family (kT 0.90-1.15 from 10-40 s, both modes): from a
/// kT 1.10 change at 40 s the law at 1 deg ended at -0.013996 deg, at 2 and 3 deg at
/// -0.013637 and -0.013603 deg (the primary conditions met in each); from t = 0 the three
/// differ by less than 0.01 % of the longitude, so the probes fly only after a change during
/// the burn that leaves every axis steering (a thrust change, or a loss of effectiveness:
/// not a lock, float or hard-over, whose degraded correction takes no pursuit step).
const PROBE_STEPS_DEG: [f64; 2] = [2.0, 3.0];

/// The guidance settings the closed-loop candidates fly, each with what its candidates'
/// names add: the flight's own, and where the flight's pursuit is tuned away from the
/// defaults (`guidance.secondary_weight`, `secondary_step_deg`, `secondary_stop_s`,
/// `secondary_drift`), the defaults' too. The bound must not move with the tuning of the
/// guidance it judges: from one state at a kT 1.10 change at 40 s the QP law flown with
/// `secondary_stop_s` 5, 4 and 3 ended at -0.0140, -0.0125 and -0.0147 deg, and the best
/// of the flight at 3 quoted the last. With `after_change` (the solve starts during the
/// burn) the defaults with each of [`PROBE_STEPS_DEG`] too: with few cycles left, a larger
/// step reaches further.
fn closed_loop_settings(s: &Scenario, after_change: bool) -> Vec<(String, PmpcSettings)> {
    let own = PmpcSettings::from_scenario(s, ClockMode::Lockstep);
    // Without a secondary condition the pursuit's tuning flies nothing.
    if s.secondary().is_empty() {
        return vec![(String::new(), own)];
    }
    let d = GuidanceConfig::default();
    let mut defaults = s.clone();
    let dg = &mut defaults.guidance;
    dg.secondary_weight = d.secondary_weight;
    dg.secondary_step_deg = d.secondary_step_deg;
    dg.secondary_stop_s = d.secondary_stop_s;
    dg.secondary_drift = d.secondary_drift;
    let mut tunings = vec![(String::new(), s.guidance.clone())];
    if defaults.guidance != s.guidance {
        tunings.push((
            ", with the default pursuit settings".to_owned(),
            defaults.guidance.clone(),
        ));
    }
    if after_change {
        for step in PROBE_STEPS_DEG {
            let mut g = defaults.guidance.clone();
            g.secondary_step_deg = step;
            if tunings.iter().all(|(_, t)| *t != g) {
                tunings.push((
                    format!(", with the default pursuit settings but a {step} deg step"),
                    g,
                ));
            }
        }
    }
    tunings
        .into_iter()
        .map(|(name, g)| {
            let mut t = s.clone();
            t.guidance = g;
            (name, PmpcSettings::from_scenario(&t, ClockMode::Lockstep))
        })
        .collect()
}

/// Restart rounds after a thrust change during the burn: the closed-loop candidates flown
/// again from the best candidate's profile, each round from the new best, until a round
/// finds no better one (at most [`RESTART_ROUNDS`]). The pursuit is a local method and
/// where it ends depends on where it starts: from one state at a kT 1.10 change at 40 s the
/// default law ended at -0.0175 deg from the reference, -0.0140 from the flown profile of
/// the 1 deg flight and -0.0121 from that of a flight at 3 deg.
fn restart_rounds(
    search: &Search,
    tunings: &[(String, PmpcSettings)],
    period_ticks: u32,
    candidates: &mut Vec<Candidate>,
) -> Result<(), GuidanceError> {
    let o = &search.order;
    let t0 = search.known.t_s;
    for round in 1..=RESTART_ROUNDS {
        let Some(best) = best_of(o, candidates) else {
            return Ok(());
        };
        if best.solved.profile.tf_s <= t0 + 1.0 {
            return Ok(());
        }
        let (start, was) = (best.solved.profile.clone(), best.solved.miss);
        let from = if round == 1 {
            "the best profile so far".to_owned()
        } else {
            format!("the best profile after restart {}", round - 1)
        };
        for (tuning, settings) in tunings {
            closed_loop_candidates(
                search,
                settings,
                period_ticks,
                &format!("{from}{tuning}"),
                &start,
                candidates,
            )?;
        }
        if !candidates
            .iter()
            .any(|c| o.better(&c.solved.miss, &was, 0.0))
        {
            return Ok(());
        }
    }
    Ok(())
}

/// At most this many restart rounds ([`restart_rounds`]).
const RESTART_ROUNDS: u32 = 3;

/// The best of `candidates` in the gate's order, the first of equals.
fn best_of<'a>(o: &MissOrder, candidates: &'a [Candidate]) -> Option<&'a Candidate> {
    candidates.iter().reduce(|b, c| {
        if o.better(&c.solved.miss, &b.solved.miss, 0.0) {
            c
        } else {
            b
        }
    })
}

/// The best of `candidates` (the first of equals), as a [`BestAchievable`].
fn pick(
    search: &Search,
    candidates: Vec<Candidate>,
    open_loop_miss: f64,
) -> Result<BestAchievable, GuidanceError> {
    let o = &search.order;
    let b = best_of(o, &candidates).ok_or(GuidanceError::NonFinite {
        what: "best-achievable solve",
    })?;
    let d = &b.solved.miss;
    Ok(BestAchievable {
        from_s: search.known.t_s,
        axes: search.known.axes,
        miss: *d,
        primary_miss: o.primary_miss(d),
        secondary_miss: o.secondary_miss(d),
        primary_met: o.primary_met(d),
        open_loop_miss,
        corrections: b.solved.corrections,
        tf_s: b.solved.profile.tf_s,
        m_kg: b.solved.xf[MASS],
        candidate: b.name.clone(),
        converged: b.solved.converged,
    })
}

/// The best-achievable solve of a validated scenario and its mission from the state reached
/// by flying the reference open loop until the start ([`start_time`]; the fault time only
/// with `from_fault`).
///
/// From t = 0 with a fault that starts later, the axis would change its model mid-horizon,
/// which the prediction cannot represent: that is an error naming `--from-fault`.
pub fn best_achievable(
    s: &Scenario,
    mission: &Mission,
    from_fault: bool,
) -> Result<BestAchievable, GuidanceError> {
    let p = &s.perturbation;
    let faulty = [p.alpha_fault, p.beta_fault]
        .iter()
        .any(|f| *f != ActuatorFault::None);
    let t_start = start_time(s, from_fault);
    if faulty && p.fault_start_s > t_start {
        return Err(GuidanceError::Unsupported {
            what: "an actuator fault after the start of the solve (use --from-fault)",
        });
    }
    let settings = settings(s);
    let grid = LgGrid::new(settings.nodes)?;
    let plant = PlantReplay::new(s, &grid);
    let reference = &mission.reference.profile;
    let k = plant.tick_at(t_start);
    let t0 = plant.time_of(k);
    if t0 >= reference.tf_s {
        return Err(GuidanceError::BadHorizon {
            t0_s: t0,
            tf_s: reference.tf_s,
        });
    }
    let end = plant.fly(&plant.flight_start(reference), reference, Some(k));
    if end.cut_off {
        return Err(GuidanceError::BadHorizon {
            t0_s: t0,
            tf_s: end.t_s,
        });
    }
    let start = ReplayStart {
        tick: k,
        x: end.x,
        position: end.position,
        faulted: end.faulted.or_else(|| plant.faults_at(t0, end.position)),
    };
    let search = search_at(s, &settings, mission.target, &plant, start, t0);
    let from_ref = reference_from(&grid, reference, t0);
    let open = search.order.primary_miss(&search.plant_miss(&from_ref).0);
    let candidates = solve_all(&search, &[("the reference", from_ref)])?;
    pick(&search, candidates, open)
}

/// The best-achievable solve from a flown flight's own state at the start ([`start_time`],
/// from the fault): the state and actuator positions of that tick, each faulty axis as the
/// plant flies it (a lock holds the angle flown at the fault). Starts: the reference
/// re-sampled over the rest of the burn and the flown command profile (the flown angles over
/// the effectiveness, re-sampled at the nodes, with the flown cut-off); the flown flight
/// itself is a candidate too. Beside it, [`best_achievable`] from the reference state when
/// the start is after t = 0.
pub fn best_from_flight(
    s: &Scenario,
    mission: &Mission,
    flown: &FlownFlight,
) -> Result<FlightBest, GuidanceError> {
    let settings = settings(s);
    let grid = LgGrid::new(settings.nodes)?;
    let plant = PlantReplay::new(s, &grid);
    let t_start = start_time(s, true);
    let k = plant.tick_at(t_start);
    let t0 = plant.time_of(k);
    let flight_miss = miss(&mission.target, &flown.final_state());
    let last = flown.ticks.len() - 1;
    let reference = &mission.reference.profile;
    let ki = usize::try_from(k).unwrap_or(usize::MAX);
    let here = flown.ticks.get(ki).filter(|_| ki < last);
    let Some(here) = here else {
        // The flight cut off before the start: nothing was left to choose.
        return Ok(FlightBest {
            own: the_flight_alone(&MissOrder::of(&settings), flown, t0, flight_miss),
            reference: None,
        });
    };
    let p = &s.perturbation;
    let position = [here.u[0], here.u[1]];
    let faulted = if t0 >= p.fault_start_s {
        let kf = usize::try_from(plant.tick_at(p.fault_start_s)).unwrap_or(usize::MAX);
        let at_fault = flown.ticks.get(kf).map_or(position, |r| [r.u[0], r.u[1]]);
        plant.faults_at(t0, at_fault)
    } else {
        None
    };
    let start = ReplayStart {
        tick: k,
        x: here.x,
        position,
        faulted,
    };
    let search = search_at(s, &settings, mission.target, &plant, start, t0);
    let kn = search.known;
    let from_ref = reference_from(&grid, reference, t0);
    let open = search.order.primary_miss(&search.plant_miss(&from_ref).0);
    let mut starts = vec![("the reference", from_ref)];
    let t_cut = flown.cutoff_s();
    if t_cut > t0 + 1.0 {
        starts.push((
            "the flown profile",
            flown_profile(&grid, flown, kn.kc, t0, t_cut),
        ));
    }
    let mut candidates = solve_all(&search, &starts)?;
    let period = s.guidance.period_ticks;
    // Probes after a change during the burn that leaves every axis steering: where one is
    // held, floats or is driven, the degraded correction flies, which no step cap steers.
    let steers = |b: &AxisBehaviour| matches!(b, AxisBehaviour::Follows { .. });
    let after_change = t0 > 0.0 && faulted.is_none_or(|f| f.iter().all(steers));
    let tunings = closed_loop_settings(s, after_change);
    for (tuning, flight_settings) in &tunings {
        for (name, start) in &starts {
            closed_loop_candidates(
                &search,
                flight_settings,
                period,
                &format!("{name}{tuning}"),
                start,
                &mut candidates,
            )?;
        }
    }
    if after_change {
        restart_rounds(&search, &tunings, period, &mut candidates)?;
    }
    candidates.push(Candidate {
        solved: Solved {
            miss: flight_miss,
            xf: flown.final_state(),
            profile: ControlProfile::constant(grid.n, t0, t_cut.max(t0 + 1e-3), [0.0; 2]),
            open_loop: flight_miss,
            corrections: 0,
            converged: true,
        },
        name: THE_FLIGHT.to_string(),
    });
    let mut own = pick(&search, candidates, open)?;
    if own.candidate == THE_FLIGHT {
        own.tf_s = t_cut;
    }
    let reference = if k > 0 {
        Some(best_achievable(s, mission, true)?)
    } else {
        None
    };
    Ok(FlightBest { own, reference })
}

/// The best of a flight that cut off before the solve's start: the flight itself, nothing
/// being left to choose.
fn the_flight_alone(
    order: &MissOrder,
    flown: &FlownFlight,
    t0: f64,
    d: [f64; NC],
) -> BestAchievable {
    BestAchievable {
        from_s: t0,
        axes: [AxisModel::Follows; 2],
        miss: d,
        primary_miss: order.primary_miss(&d),
        secondary_miss: order.secondary_miss(&d),
        primary_met: order.primary_met(&d),
        open_loop_miss: order.primary_miss(&d),
        corrections: 0,
        tf_s: flown.cutoff_s(),
        m_kg: flown.final_state()[MASS],
        candidate: THE_FLIGHT.to_string(),
        converged: true,
    }
}

/// The flown command profile over `[t0, t_cut]`: the flown angles at the nodes over each
/// axis's effectiveness `kc` (an axis of no effectiveness taken as 1).
fn flown_profile(
    grid: &LgGrid,
    flown: &FlownFlight,
    kc: [f64; 2],
    t0: f64,
    t_cut: f64,
) -> ControlProfile {
    let mut p = ControlProfile::constant(grid.n, t0, t_cut, [0.0; 2]);
    let times = p.node_times(grid);
    for (u, t) in p.u.iter_mut().zip(times) {
        let a = flown.angles_at(t);
        for c in 0..2 {
            let k = if kc[c].abs() > 1e-6 { kc[c] } else { 1.0 };
            u[c] = a[c] / k;
        }
    }
    p
}

/// What the solve starts after, for a sentence: `a float of alpha at t = 20.0 s` (faults
/// and a thrust change during the burn joined by `and`, at the start time), or `t = 0`.
pub fn after_text(s: &Scenario, from_s: f64) -> String {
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
    if p.k_t != 1.0 && p.k_t_start_s > 0.0 {
        kinds.push(format!("a thrust change to kT = {}", p.k_t));
    }
    if kinds.is_empty() {
        return "t = 0".to_string();
    }
    format!("{} at t = {from_s:.1} s", kinds.join(" and "))
}

/// The terminal errors of best `b` aiming at `target`, report units.
fn errors(target: &State, b: &BestAchievable) -> TerminalErrors {
    let mut achieved = *target;
    for c in 0..NC {
        achieved[c] -= b.miss[c];
    }
    achieved[MASS] = b.m_kg;
    TerminalErrors::between(&achieved, target)
}

/// The part of `best.json` that the solve from the reference state fills.
fn reference_best(s: &Scenario, target: &State, b: &BestAchievable) -> ReferenceBest {
    ReferenceBest {
        from_s: b.from_s,
        after: after_text(s, b.from_s),
        errors: errors(target, b),
        primary_miss: b.primary_miss,
        secondary_miss: b.secondary_miss,
        primary_met: b.primary_met,
        open_loop_miss: b.open_loop_miss,
        tf_s: b.tf_s,
        candidate: b.candidate.clone(),
    }
}

/// The `best.json` record of solve `b` of scenario `s` aiming at `target`, from `start`
/// (`this flight's state` or `the reference flown open loop`), with the solve from the
/// reference state beside it when there is one.
pub fn record(
    s: &Scenario,
    target: &State,
    b: &BestAchievable,
    start: &str,
    reference: Option<&BestAchievable>,
) -> BestRecord {
    BestRecord {
        schema: BestRecord::SCHEMA,
        from_s: b.from_s,
        after: after_text(s, b.from_s),
        errors: errors(target, b),
        primary_miss: b.primary_miss,
        open_loop_miss: b.open_loop_miss,
        corrections: b.corrections,
        tf_s: b.tf_s,
        start: start.to_string(),
        candidate: b.candidate.clone(),
        primary_met: b.primary_met,
        secondary_miss: b.secondary_miss,
        convergence_tolerance: CONVERGENCE,
        convergence_relative: CONVERGENCE_RELATIVE,
        converged: b.converged,
        had_it_flown_the_reference: reference.map(|r| reference_best(s, target, r)),
    }
}

#[cfg(test)]
mod tests {
    use super::flight::FlownTick;
    use super::*;
    use crate::driver::mission;

    /// A flight of `p` flown open loop on the plant's tick from t = 0, tick by tick, as
    /// `trajectory.csv` records it.
    fn flown(s: &Scenario, p: &ControlProfile) -> FlownFlight {
        let grid = LgGrid::new(s.guidance.nodes).unwrap();
        let plant = PlantReplay::new(s, &grid);
        let mut at = plant.flight_start(p);
        let mut ticks = vec![FlownTick {
            t_s: 0.0,
            x: at.x,
            u: at.position.into(),
        }];
        loop {
            let end = plant.fly(&at, p, Some(at.tick + 1));
            ticks.push(FlownTick {
                t_s: end.t_s,
                x: end.x,
                u: end.position.into(),
            });
            if end.cut_off {
                return FlownFlight { ticks };
            }
            at = end.next_start();
        }
    }

    /// The reference with alpha offset by `deg` everywhere.
    fn offset(p: &ControlProfile, deg: f64) -> ControlProfile {
        let mut q = p.clone();
        for u in q.u.iter_mut() {
            u[0] += deg.to_radians();
        }
        q
    }

    /// The closed-loop candidates fly the flight's own settings, and the defaults' too where
    /// its pursuit is tuned away from them (and only its pursuit's keys are reset).
    #[test]
    fn a_tuned_pursuit_adds_closed_loop_candidates_at_the_defaults() {
        let s = Scenario::default();
        let own = closed_loop_settings(&s, false);
        assert_eq!(own.len(), 1);
        assert_eq!(own[0].0, "");
        let mut tuned = s.clone();
        tuned.guidance.secondary_stop_s = 3.0;
        tuned.guidance.coast_s = 1.5;
        let both = closed_loop_settings(&tuned, false);
        assert_eq!(both.len(), 2);
        assert_eq!(both[0].1.secondary_stop_s, 3.0);
        assert_eq!(both[1].1.secondary_stop_s, s.guidance.secondary_stop_s);
        assert!(
            both[1].0.contains("default pursuit settings"),
            "{}",
            both[1].0
        );
        // Not a pursuit key: the flight's own stays in both.
        assert_eq!(both[1].1.coast_s, 1.5);
    }

    /// After a change during the burn the closed-loop candidates also fly the probes' step
    /// caps, each once (not again where the flight's own is one).
    #[test]
    fn after_a_change_the_probes_step_caps_fly_too() {
        let s = Scenario::default();
        let steps = |v: &[(String, PmpcSettings)]| {
            v.iter()
                .map(|(_, p)| p.secondary_step_rad.to_degrees())
                .collect::<Vec<_>>()
        };
        let probed = closed_loop_settings(&s, true);
        let got = steps(&probed);
        assert_eq!(got.len(), 3, "{got:?}");
        for (g, want) in got.iter().zip([1.0, 2.0, 3.0]) {
            assert!((g - want).abs() < 1e-12, "{got:?}");
        }
        assert!(probed[1].0.contains("2 deg step"), "{}", probed[1].0);
        let mut tuned = s.clone();
        tuned.guidance.secondary_step_deg = 2.0;
        let got = steps(&closed_loop_settings(&tuned, true));
        assert_eq!(got.len(), 3, "own 2, the defaults' 1, the probe 3: {got:?}");
        // No secondary condition: only the flight's own.
        let mut none = s.clone();
        none.guidance.secondary.clear();
        assert_eq!(closed_loop_settings(&none, true).len(), 1);
    }

    /// Replayed tick by tick or in one go, the plant flies the same flight.
    #[test]
    fn the_replay_is_the_same_in_one_go_and_tick_by_tick() {
        let s = Scenario::default();
        let m = mission(&s).unwrap();
        let p = &m.reference.profile;
        let f = flown(&s, p);
        let grid = LgGrid::new(s.guidance.nodes).unwrap();
        let plant = PlantReplay::new(&s, &grid);
        let end = plant.fly(&plant.flight_start(p), p, None);
        assert!(end.cut_off);
        assert_eq!(end.x, f.final_state());
        assert_eq!(end.t_s, f.cutoff_s());
        assert_eq!(plant.tick_at(25.0), 2500);
        assert_eq!(plant.tick_at(0.0), 0);
    }

    /// Nothing wrong: the flight of the reference is its own best from t = 0 (every primary
    /// condition met, and the best no worse than the flight); from the scenario alone the
    /// solve meets them too.
    #[test]
    fn the_nominal_flight_is_its_own_best() {
        let s = Scenario::default();
        let m = mission(&s).unwrap();
        let f = flown(&s, &m.reference.profile);
        let b = best_from_flight(&s, &m, &f).unwrap();
        assert_eq!(b.own.from_s, 0.0);
        assert!(b.reference.is_none(), "from t = 0 the two solves are one");
        assert!(b.own.primary_met, "{:?}", b.own);
        let o = MissOrder::of(&settings(&s));
        let flight_miss = miss(&m.target, &f.final_state());
        assert!(!o.better(&flight_miss, &b.own.miss, 0.0), "{:?}", b.own);
        let r = best_achievable(&s, &m, true).unwrap();
        assert!(r.primary_met && r.primary_miss < 1.0, "{r:?}");
    }

    /// A lock of alpha at 25 s in a flight that flew 3 deg off the reference: the own-state
    /// solve holds alpha at the angle flown at the fault, the reference-state solve at the
    /// reference's, and both improve on flying on open loop. The record names both.
    #[test]
    fn a_lock_holds_the_angle_as_flown() {
        let mut s = Scenario::default();
        s.perturbation.alpha_fault = ActuatorFault::LockInPlace;
        s.perturbation.fault_start_s = 25.0;
        let m = mission(&s).unwrap();
        let f = flown(&s, &offset(&m.reference.profile, 3.0));
        let b = best_from_flight(&s, &m, &f).unwrap();
        let held = f.ticks[2500].u[0];
        assert_eq!(b.own.from_s, 25.0);
        assert!(
            matches!(b.own.axes[0], AxisModel::Held(v) if v == held),
            "{:?}",
            b.own.axes
        );
        assert_eq!(b.own.axes[1], AxisModel::Follows);
        let r = b
            .reference
            .as_ref()
            .expect("the solve from the reference state");
        let AxisModel::Held(held_ref) = r.axes[0] else {
            panic!("{:?}", r.axes)
        };
        assert!(
            (held - held_ref - 3f64.to_radians()).abs() < 1e-3,
            "{held} {held_ref}"
        );
        assert!(
            b.own.primary_miss < 0.995 * b.own.open_loop_miss,
            "{:?}",
            b.own
        );
        assert!(r.primary_miss < 0.995 * r.open_loop_miss, "{r:?}");
        let rec = record(&s, &m.target, &b.own, "this flight's state", Some(r));
        assert_eq!(rec.after, "a lock in place of alpha at t = 25.0 s");
        assert_eq!(rec.start, "this flight's state");
        assert!((rec.errors.dh_m + b.own.miss[0]).abs() < 1e-6);
        let h = rec.had_it_flown_the_reference.expect("beside it");
        assert_eq!(h.primary_miss, r.primary_miss);
        // From t = 0 the later fault cannot be represented.
        assert!(matches!(
            best_achievable(&s, &m, false),
            Err(GuidanceError::Unsupported { .. })
        ));
    }

    /// An initial deflection and a lock at t = 0: alpha stays at the initial angle, not at
    /// the reference's.
    #[test]
    fn a_lock_at_the_start_holds_the_initial_deflection() {
        let mut s = Scenario::default();
        s.actuator.initial_alpha_deg = Some(-5.0);
        s.actuator.initial_beta_deg = Some(0.0);
        s.perturbation.alpha_fault = ActuatorFault::LockInPlace;
        let m = mission(&s).unwrap();
        let f = flown(&s, &m.reference.profile);
        let b = best_from_flight(&s, &m, &f).unwrap();
        assert_eq!(b.own.from_s, 0.0);
        assert!(
            matches!(b.own.axes[0], AxisModel::Held(v) if (v + 5f64.to_radians()).abs() < 1e-12),
            "{:?}",
            b.own.axes
        );
        let r = best_achievable(&s, &m, true).unwrap();
        assert_eq!(r.axes, b.own.axes);
    }

    /// A 15 % thrust excess from 30 s on: the longitude needs alpha along its bound late in
    /// the burn. The polished open-loop start misses it (from a QP flight's state the
    /// polished starts stopped at -0.0744 deg); the QP law flown closed loop from the
    /// reference meets it.
    #[test]
    fn a_closed_loop_candidate_reaches_what_polished_open_loop_starts_do_not() {
        let mut s = Scenario::default();
        s.perturbation.k_t = 1.15;
        s.perturbation.k_t_start_s = 30.0;
        let m = mission(&s).unwrap();
        let f = flown(&s, &m.reference.profile);
        let b = best_from_flight(&s, &m, &f).unwrap();
        assert!(b.own.primary_met, "{:?}", b.own);
        let lon_tol = s
            .guidance
            .tolerances
            .si(shared_types::state::Condition::Lon);
        assert!(b.own.miss[1].abs() <= lon_tol, "{:?}", b.own);
        assert!(
            b.own.candidate.contains("QP guidance"),
            "{}",
            b.own.candidate
        );
        // The candidate is a flight on the plant's tick: its miss is its last state's.
        let settings = settings(&s);
        let grid = LgGrid::new(settings.nodes).unwrap();
        let plant = PlantReplay::new(&s, &grid);
        let k = plant.tick_at(30.0);
        let here = f.ticks[usize::try_from(k).unwrap()];
        let start = ReplayStart {
            tick: k,
            x: here.x,
            position: [here.u[0], here.u[1]],
            faulted: None,
        };
        let search = search_at(&s, &settings, m.target, &plant, start, plant.time_of(k));
        let flight_settings = PmpcSettings::from_scenario(&s, ClockMode::Lockstep);
        let start = reference_from(&grid, &m.reference.profile, plant.time_of(k));
        let (solved, flight) =
            closed_loop::fly(&search, &flight_settings, &start, s.guidance.period_ticks).unwrap();
        let last = flight.ticks.last().unwrap();
        assert_eq!(solved.miss, miss(&m.target, &last.x));
        let open = solve_all(&search, &[("the reference", start.clone())]).unwrap();
        assert!(
            open.iter().all(|c| c.solved.miss[1].abs() > 10.0 * lon_tol),
            "an open-loop start met it: the test no longer shows the need"
        );
        assert_eq!(solved.xf, last.x);
        assert!(flight.ticks.windows(2).all(|w| w[1].t_s > w[0].t_s));
        assert_eq!(flight.ticks[0].x, here.x);
    }

    /// After a thrust change late in the burn the restart rounds fly the closed-loop
    /// candidates again from the best profile found, and end better than the first round
    /// did (the pursuit ends where its start leads it), never worse.
    #[test]
    fn restarts_from_the_best_profile_tighten_a_late_change_s_bound() {
        let mut s = Scenario::default();
        s.perturbation.k_t = 1.10;
        s.perturbation.k_t_start_s = 40.0;
        let m = mission(&s).unwrap();
        let settings = settings(&s);
        let grid = LgGrid::new(settings.nodes).unwrap();
        let plant = PlantReplay::new(&s, &grid);
        let k = plant.tick_at(40.0);
        let end = plant.fly(
            &plant.flight_start(&m.reference.profile),
            &m.reference.profile,
            Some(k),
        );
        let start = ReplayStart {
            tick: k,
            x: end.x,
            position: end.position,
            faulted: None,
        };
        let t0 = plant.time_of(k);
        let search = search_at(&s, &settings, m.target, &plant, start, t0);
        let from_ref = reference_from(&grid, &m.reference.profile, t0);
        let tunings = closed_loop_settings(&s, true);
        let mut candidates = Vec::new();
        for (tuning, st) in &tunings {
            closed_loop_candidates(
                &search,
                st,
                10,
                &format!("the reference{tuning}"),
                &from_ref,
                &mut candidates,
            )
            .unwrap();
        }
        let o = &search.order;
        let first = best_of(o, &candidates).unwrap().solved.miss;
        let n = candidates.len();
        restart_rounds(&search, &tunings, 10, &mut candidates).unwrap();
        assert!(candidates.len() > n, "no restart flown");
        let after = best_of(o, &candidates).unwrap().solved.miss;
        assert!(o.primary_met(&after), "{after:?}");
        assert!(
            o.better(&after, &first, 0.0),
            "restarts found nothing better: lon {} deg after, {} deg first",
            after[1].to_degrees(),
            first[1].to_degrees()
        );
    }

    /// A thrust change during the burn gets a best, from the change: 5 % less thrust from
    /// 20 s leaves every primary condition reachable.
    #[test]
    fn a_thrust_change_during_the_burn_is_solved_from_the_change() {
        let mut s = Scenario::default();
        s.perturbation.k_t = 0.95;
        s.perturbation.k_t_start_s = 20.0;
        let m = mission(&s).unwrap();
        assert_eq!(start_time(&s, false), 20.0);
        let f = flown(&s, &m.reference.profile);
        let b = best_from_flight(&s, &m, &f).unwrap();
        assert_eq!(b.own.from_s, 20.0);
        assert!(b.own.primary_met, "{:?}", b.own);
        assert_ne!(b.own.candidate, THE_FLIGHT);
        let r = best_achievable(&s, &m, false).unwrap();
        assert_eq!(r.from_s, 20.0);
        assert!(r.primary_met, "{r:?}");
        assert_eq!(
            after_text(&s, b.own.from_s),
            "a thrust change to kT = 0.95 at t = 20.0 s"
        );
    }
}
