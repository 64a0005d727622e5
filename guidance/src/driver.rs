//! The guidance side of one flight, without IPC: turns state samples into commands and cycle
//! reports. The `guidance` binary and the IPC-free closed loop of the tests both use it, so
//! they fly the same law.

use nalgebra::Vector3;
use shared_types::messages::{
    CycleReport, CycleStatus, FallbackReason, GuidanceCommand, GuidanceMode, MAX_NODES, StateSample,
};
use shared_types::scenario::{ClockMode, InitialGuess, Scenario};
use shared_types::state::{Control, State};

use crate::correction::miss;
use crate::error::GuidanceError;
use crate::peg::{Peg, PegOutcome, PegSettings};
use crate::pmpc::{CycleOutcome, Measurement, Pmpc};
use crate::profile::ControlProfile;
use crate::reference::{Reference, ReferenceProblem, generate_reference};
use crate::settings::PmpcSettings;

/// The target and the reference profile of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    /// The converged reference (profile, end state, convergence table).
    pub reference: Reference,
    /// The target state (mass: the planned cut-off mass).
    pub target: State,
}

/// Computes the reference of a validated scenario, and the target: the reference's end state,
/// or the scenario's explicit target.
pub fn mission(s: &Scenario) -> Result<Mission, GuidanceError> {
    let mut problem = ReferenceProblem::from_scenario(s);
    if let (false, Some(t)) = (s.target.compute_reference, s.target.target) {
        problem.values = t.to_state();
    }
    let reference = generate_reference(&problem)?;
    let target = match (s.target.compute_reference, s.target.target) {
        (false, Some(t)) => t.to_state(),
        _ => reference.end_state,
    };
    Ok(Mission { reference, target })
}

/// What [`mission`] depends on, as a key for a cache of references: the reference problem
/// (vehicle, initial state, conditions, search settings), the explicit target, the vehicle
/// and the initial state. `{:?}` prints every f64 so that it reads back to the same value, so
/// equal keys mean equal inputs (draws that disperse only the thrust, the actuator or a fault
/// share one reference).
pub fn mission_key(s: &Scenario) -> String {
    format!(
        "{:?}|{:?}|{:?}|{:?}|{:?}",
        ReferenceProblem::from_scenario(s),
        s.target.compute_reference,
        s.target.target,
        s.vehicle,
        s.initial
    )
}

/// Angles actually flown, recovered from the sensed thrust direction.
pub fn flown_angles(a: &Vector3<f64>) -> Control {
    let norm = a.norm();
    if norm > 0.0 {
        Control::new(a.y.atan2(a.x), (a.z / norm).clamp(-1.0, 1.0).asin())
    } else {
        Control::zeros()
    }
}

/// Runs the guidance law (or, unguided, replays the reference) on each state it is given.
#[derive(Debug, Clone)]
pub struct GuidanceDriver {
    pmpc: Pmpc,
    /// The PEG law in `peg` mode (the PMPC instance then only lends its grid and target).
    peg: Option<Peg>,
    /// What the last PEG cycle did (time to go, passes), for commands.csv.
    peg_outcome: Option<PegOutcome>,
    mode: GuidanceMode,
    reference: ControlProfile,
    /// Scratch profile for the unguided mode's prediction.
    scratch: ControlProfile,
    run_id: u64,
    seq: u64,
}

impl GuidanceDriver {
    /// A driver for `mode` (unguided replays the reference profile, cut off at its time),
    /// flown under `clock`: in lockstep no wall clock decides anything (the QP has an
    /// iteration limit only, see [`PmpcSettings::from_scenario`]).
    pub fn new(
        s: &Scenario,
        mission: &Mission,
        mode: GuidanceMode,
        clock: ClockMode,
        run_id: u64,
    ) -> Result<GuidanceDriver, GuidanceError> {
        let mut settings = PmpcSettings::from_scenario(s, clock);
        settings.mode = mode;
        let start = match s.guidance.initial_guess {
            InitialGuess::Reference => mission.reference.profile.clone(),
            InitialGuess::Constant {
                alpha_deg,
                beta_deg,
                tf_s,
            } => ControlProfile::constant(
                s.guidance.nodes,
                0.0,
                tf_s,
                [alpha_deg.to_radians(), beta_deg.to_radians()],
            ),
        };
        let pmpc = Pmpc::new(settings, mission.target, start.clone())?;
        let peg = (mode == GuidanceMode::Peg).then(|| {
            Peg::new(
                PegSettings::from_scenario(s),
                &mission.target,
                pmpc.grid().clone(),
                start,
            )
        });
        Ok(GuidanceDriver {
            pmpc,
            peg,
            peg_outcome: None,
            mode,
            reference: mission.reference.profile.clone(),
            scratch: mission.reference.profile.clone(),
            run_id,
            seq: 0,
        })
    }

    /// The guidance law's state (profile, estimates).
    pub fn pmpc(&self) -> &Pmpc {
        &self.pmpc
    }

    /// The PEG law, in `peg` mode.
    pub fn peg(&self) -> Option<&Peg> {
        self.peg.as_ref()
    }

    /// What the last PEG cycle did, in `peg` mode once a cycle ran.
    pub fn peg_outcome(&self) -> Option<&PegOutcome> {
        self.peg_outcome.as_ref()
    }

    /// The thrust scale estimate of the law flown.
    pub fn kt_est(&self) -> f64 {
        self.peg.as_ref().map_or(self.pmpc.kt_est(), Peg::kt_est)
    }

    /// One cycle on a state sample: the command to publish and its report. Timestamps are
    /// left for the caller to fill; compute times are measured here.
    pub fn on_state(
        &mut self,
        s: &StateSample,
    ) -> Result<(GuidanceCommand, CycleReport), GuidanceError> {
        let outcome = self.run_cycle(s)?;
        self.seq += 1;
        let cmd = self.command(s, &outcome)?;
        let rep = self.report(s, &outcome);
        Ok((cmd, rep))
    }

    /// The final cycle report: the guidance saw the plant's last state (tick `tick`) and
    /// stops. No cycle ran for it (no correction, no compute time; status `coast`: the
    /// profile flown to the cut-off is kept); it carries the target, the thrust estimate and
    /// the cut-off of the profile flown, and a `seq` after every command and report.
    pub fn final_report(&mut self, tick: u64) -> CycleReport {
        self.seq += 1;
        let mut rep = CycleReport::zeroed();
        rep.run_id = self.run_id;
        rep.seq = self.seq;
        rep.answers_tick = tick;
        rep.status = CycleStatus::Coast.as_u8();
        rep.last = 1;
        rep.target.copy_from_slice(self.pmpc.target().as_slice());
        rep.kt_est = self.kt_est();
        rep.tf_s = self.commanded_profile().tf_s;
        rep
    }

    /// The guidance law's cycle on `s`; unguided, the reference's predicted miss only.
    fn run_cycle(&mut self, s: &StateSample) -> Result<CycleOutcome, GuidanceError> {
        let x = s.state();
        let a = Vector3::new(s.accel_sensed[0], s.accel_sensed[1], s.accel_sensed[2]);
        let m = Measurement {
            t_s: s.t_s,
            x,
            accel_sensed: a,
            // The measured deflection the plant sends (at tick 0: its initial deflection,
            // or none yet when the start-up command will put it, see `Pmpc::model`).
            u_flown: Control::new(s.u_applied[0], s.u_applied[1]),
        };
        if let Some(peg) = self.peg.as_mut() {
            let o = peg.cycle(&m)?;
            self.peg_outcome = Some(o);
            let d = miss(self.pmpc.target(), &o.predicted_end);
            return Ok(CycleOutcome {
                status: o.status,
                // A PEG pass fails where the law is undefined (a burn past the propellant:
                // a non-finite time to go), the closest code of the message.
                fallback: match o.status {
                    CycleStatus::Fallback => FallbackReason::NonFinite,
                    _ => FallbackReason::None,
                },
                corrections: u32::from(o.status == CycleStatus::Corrected),
                miss_before: d,
                miss_after: d,
                timings: o.timings,
                qp_iterations: 0,
                qp_active_bounds: 0,
                secondary_pins: 0,
            });
        }
        if self.mode != GuidanceMode::Unguided {
            return self.pmpc.cycle(&m);
        }
        // Open loop: the reference as it is, cut off at its own time.
        self.reference.remap_into(
            self.pmpc.grid(),
            s.t_s,
            self.reference.tf_s,
            &mut self.scratch,
        );
        let miss = self.pmpc.predicted_miss(&x, &self.scratch)?;
        Ok(CycleOutcome {
            status: CycleStatus::GateSkip,
            fallback: FallbackReason::None,
            corrections: 0,
            miss_before: miss,
            miss_after: miss,
            timings: Default::default(),
            qp_iterations: 0,
            qp_active_bounds: 0,
            secondary_pins: 0,
        })
    }

    /// The profile commanded: the reference when unguided, else the guidance law's.
    fn commanded_profile(&self) -> &ControlProfile {
        match (self.mode, &self.peg) {
            (_, Some(peg)) => peg.profile(),
            (GuidanceMode::Unguided, None) => &self.reference,
            _ => self.pmpc.profile(),
        }
    }

    /// The command answering `s`: the commanded profile at its node times, and the cycle's
    /// compute split.
    fn command(
        &self,
        s: &StateSample,
        outcome: &CycleOutcome,
    ) -> Result<GuidanceCommand, GuidanceError> {
        let profile = self.commanded_profile();
        let mut cmd = GuidanceCommand {
            run_id: self.run_id,
            seq: self.seq,
            answers_tick: s.tick,
            mode: self.mode.as_u8(),
            status: outcome.status.as_u8(),
            ..GuidanceCommand::zeroed()
        };
        let mut times = [0.0; MAX_NODES];
        let n = profile.u.len().min(MAX_NODES);
        self.pmpc
            .grid()
            .node_times(profile.t0_s, profile.tf_s, &mut times[..n]);
        if cmd
            .set_profile(profile.t0_s, profile.tf_s, &times[..n], &profile.u[..n])
            .is_err()
        {
            return Err(GuidanceError::BadHorizon {
                t0_s: profile.t0_s,
                tf_s: profile.tf_s,
            });
        }
        cmd.stamp_state_published_ns = s.stamp_published_ns;
        cmd.predict_ns = outcome.timings.predict_ns;
        cmd.linearize_ns = outcome.timings.linearize_ns;
        cmd.solve_ns = outcome.timings.solve_ns;
        Ok(cmd)
    }

    /// The cycle report answering `s`.
    fn report(&self, s: &StateSample, outcome: &CycleOutcome) -> CycleReport {
        let mut rep = CycleReport::zeroed();
        rep.run_id = self.run_id;
        rep.seq = self.seq;
        rep.answers_tick = s.tick;
        rep.status = outcome.status.as_u8();
        rep.fallback_reason = outcome.fallback.as_u8();
        rep.corrections = outcome.corrections;
        rep.predicted_miss = outcome.miss_before;
        rep.predicted_miss_after = outcome.miss_after;
        rep.target.copy_from_slice(self.pmpc.target().as_slice());
        rep.kt_est = self.kt_est();
        rep.tf_s = self.commanded_profile().tf_s;
        rep.predict_ns = outcome.timings.predict_ns;
        rep.linearize_ns = outcome.timings.linearize_ns;
        rep.solve_ns = outcome.timings.solve_ns;
        rep.compute_ns =
            outcome.timings.predict_ns + outcome.timings.linearize_ns + outcome.timings.solve_ns;
        rep.qp_iterations = outcome.qp_iterations;
        rep.qp_active_rows = outcome.qp_active_bounds;
        rep.secondary_pins = u8::try_from(outcome.secondary_pins).unwrap_or(u8::MAX);
        rep
    }
}
