//! The guidance between cycles: its state and buffers, its construction and what it tells.

use super::*;

/// One guidance instance: the settings, the current profile and the estimates, with every
/// buffer the cycle needs allocated once.
#[derive(Debug, Clone)]
pub struct Pmpc {
    pub(super) settings: PmpcSettings,
    pub(super) grid: LgGrid,
    pub(super) profile: ControlProfile,
    pub(super) target: State,
    pub(super) scaling: Scaling,
    pub(super) kt_est: f64,
    pub(super) kc_est: [f64; 2],
    /// Time and angles of the previous measurement, to tell a rate-limited actuator.
    pub(super) last_flown: Option<(f64, Control)>,
    /// This cycle's prediction starts the actuator following the profile: the measurement of
    /// tick 0 in a scenario without an initial deflection, whose state the plant sent before
    /// the start-up command put its actuator (see [`ActuatorStart::FollowingProfile`]).
    pub(super) start_follows: bool,
    /// Per-axis actuator fault detection (off when the axes' models are given, offline).
    pub(super) detector: FaultDetector,
    pub(super) detect_faults: bool,
    /// What the detector is told flew each guidance period (see [`FlownCommands`]).
    pub(super) flown_cmds: FlownCommands,
    /// How each axis flies: `Follows` until a fault is detected (or given).
    pub(super) axes: [AxisModel; 2],
    /// The degraded correction keeps met conditions met (see [`Pmpc::correct_degraded`]).
    pub(super) keep_met: bool,
    /// The judged conditions the degraded correction holds: each one its prediction has met
    /// or nearly met (within [`HOLD_NEAR`] tolerances) since the first degraded correction.
    /// Once held, always held: a condition the last step kept just inside its tolerance can
    /// be predicted just outside it in the next cycle (the prediction and the plant differ
    /// a little), and dropping it then lets it drift away step by step.
    pub(super) held: [bool; NC],
    /// The axis models the last fault re-plan was made for (see [`Pmpc::replan_fault`]).
    pub(super) replanned_for: Option<[AxisModel; 2]>,
    /// The axis models the cut-off was last scanned over the whole horizon for (see
    /// [`Pmpc::scan_cutoff`]).
    pub(super) cutoff_scanned_for: Option<[AxisModel; 2]>,
    /// The last secondary step tried gained nothing on the secondary conditions in the
    /// nonlinear prediction (an unreachable longitude): while it holds, a cycle whose primary
    /// misses are inside the gate keeps its profile (see [`Pmpc::cycle`]).
    pub(super) secondary_stalled: bool,
    /// The thrust estimate changed (by more than [`super::estimate::REPLAN_KT_CHANGE`]
    /// between two measurements) and the primary misses have not been back within the
    /// drift ceiling since: the burn is being re-planned (see
    /// [`Pmpc::corrections_allowed`]). Where the primary conditions stay out of reach (a
    /// large thrust loss), it holds for the whole burn and the QP's pursuing cycles make
    /// their primary steps at the pace throughout (in real time within the pursuit's
    /// budget). A change spread over many measurements, each below the threshold, does not
    /// set it.
    pub(super) replanning: bool,
    /// The thrust estimate changed during the burn at this cycle's measurement: the cycle
    /// re-plans to convergence (see [`Pmpc::cycle`]).
    pub(super) replan_now: bool,
    pub(super) pred: Prediction,
    pub(super) trial: Prediction,
    pub(super) lin: LinearModel,
    pub(super) ws: SensitivityWorkspace,
    /// Every buffer of the correction, allocated once (the cycle itself does not allocate in
    /// linear mode).
    pub(super) buf: CorrectionBuffers,
}

/// Preallocated specs, vectors and a candidate profile of [`Pmpc::correct`].
#[derive(Debug, Clone)]
pub(super) struct CorrectionBuffers {
    /// Primary conditions only.
    pub(super) spec_primary: CorrectionSpec,
    /// Primary and secondary.
    pub(super) spec_full: CorrectionSpec,
    /// Primary then secondary (the gate's set).
    pub(super) constrained: Vec<usize>,
    pub(super) w: DVector<f64>,
    pub(super) z0: DVector<f64>,
    pub(super) z_primary: DVector<f64>,
    pub(super) z_full: DVector<f64>,
    /// The degraded correction's step at each of [`DEGRADED_DAMPINGS`]: solved for the whole
    /// steps, then reused for the shorter ones (the step's direction depends on the damping
    /// only).
    pub(super) z_degraded: [DVector<f64>; DEGRADED_DAMPINGS.len()],
    /// The buffers of its least-squares solves.
    pub(super) ls: LsWorkspace,
    /// The profile being tried.
    pub(super) cand: ControlProfile,
    /// The previous profile while it is re-sampled.
    pub(super) remap: ControlProfile,
    /// The profile a fault re-plan starts from, and the best it found (see
    /// [`Pmpc::replan_fault`]).
    pub(super) replan_start: ControlProfile,
    pub(super) replan_best: ControlProfile,
    /// The profile the guidance started from (the reference): one more start of a fault
    /// re-plan.
    pub(super) initial: ControlProfile,
    /// The QP's horizon ends: the Lagrange weights at tau = -1 and +1 are fixed by the grid,
    /// so they are computed once; the times are set per call.
    pub(super) qp_ends: QpEnds,
    /// Node times of the current horizon (QP rate rows).
    pub(super) node_t: Vec<f64>,
    /// The QP solver of the primary-only step and of the full step: one per spec, because
    /// the two patterns differ (no secondary block, or a dense one) and a correction solves
    /// both, so a single shared solver would be set up again on every call. A clone of the
    /// `Pmpc` starts with empty ones (Clarabel's solver cannot be cloned).
    pub(super) qp_primary: QpWorkspace,
    pub(super) qp_full: QpWorkspace,
    /// Inequality rows (bounds, rates, dtf) active in the last QP of the primary and of the
    /// full step: 0 in linear mode.
    pub(super) active_primary: usize,
    pub(super) active_full: usize,
    /// Linear mode: the command values its secondary step pins onto a bound.
    pub(super) pins: Pins,
    /// Where the secondary step's command values and changes are checked against what the
    /// actuator can fly.
    pub(super) checks: BoundChecks,
}

pub(super) fn ns_since(t: Instant) -> u64 {
    u64::try_from(t.elapsed().as_nanos()).unwrap_or(u64::MAX)
}

impl Pmpc {
    /// A guidance aiming at `target` (all seven components; mass is reported, not
    /// constrained), starting from `profile`.
    pub fn new(
        settings: PmpcSettings,
        target: State,
        profile: ControlProfile,
    ) -> Result<Pmpc, GuidanceError> {
        let grid = LgGrid::new(settings.nodes)?;
        if profile.u.len() != grid.n || !profile.is_valid() {
            return Err(GuidanceError::BadHorizon {
                t0_s: profile.t0_s,
                tf_s: profile.tf_s,
            });
        }
        if !target.iter().all(|v| v.is_finite()) {
            return Err(GuidanceError::NonFinite { what: "target" });
        }
        let n = grid.n;
        let spec_full = settings.correction.clone();
        let spec_primary = CorrectionSpec {
            secondary: Vec::new(),
            secondary_weight: 0.0,
            ..spec_full.clone()
        };
        let nz = spec_full.nz(n);
        let mut constrained = spec_full.primary.clone();
        constrained.extend_from_slice(&spec_full.secondary);
        let buf = CorrectionBuffers {
            spec_primary,
            spec_full,
            constrained,
            w: DVector::zeros(nz),
            z0: DVector::zeros(nz),
            z_primary: DVector::zeros(nz),
            z_full: DVector::zeros(nz),
            z_degraded: std::array::from_fn(|_| DVector::zeros(nz)),
            ls: LsWorkspace::default(),
            cand: profile.clone(),
            remap: profile.clone(),
            replan_start: profile.clone(),
            replan_best: profile.clone(),
            initial: profile.clone(),
            // The horizon is set per cycle.
            qp_ends: QpEnds::of(&grid, 0.0, 0.0),
            node_t: vec![0.0; n],
            qp_primary: QpWorkspace::new(),
            qp_full: QpWorkspace::new(),
            active_primary: 0,
            active_full: 0,
            pins: Pins::default(),
            checks: BoundChecks::new(&grid),
        };
        let detector = FaultDetector::new(settings.bounds);
        let flown_cmds = FlownCommands::new(&profile);
        Ok(Pmpc {
            buf,
            scaling: Scaling::at(&target),
            settings,
            profile,
            target,
            kt_est: 1.0,
            kc_est: [1.0, 1.0],
            last_flown: None,
            start_follows: false,
            detector,
            detect_faults: true,
            flown_cmds,
            axes: [AxisModel::Follows; 2],
            keep_met: true,
            held: [false; NC],
            replanned_for: None,
            cutoff_scanned_for: None,
            secondary_stalled: false,
            replanning: false,
            replan_now: false,
            pred: Prediction::with_nodes(n),
            trial: Prediction::with_nodes(n),
            lin: LinearModel::with_nodes(n),
            ws: SensitivityWorkspace::with_nodes(n),
            grid,
        })
    }

    /// The current profile.
    pub fn profile(&self) -> &ControlProfile {
        &self.profile
    }

    /// The LG grid.
    pub fn grid(&self) -> &LgGrid {
        &self.grid
    }

    /// The target state.
    pub fn target(&self) -> &State {
        &self.target
    }

    /// The settings.
    pub fn settings(&self) -> &PmpcSettings {
        &self.settings
    }

    /// How the QP mode solves its QPs (both workspaces use the same settings).
    pub fn qp_solver_settings(&self) -> QpSolverSettings {
        self.buf.qp_full.solver_settings()
    }

    /// Replaces how the QP mode solves its QPs (the cycle benchmark's A/B variants); the next
    /// QPs set up new Clarabel solvers.
    pub fn set_qp_solver_settings(&mut self, tuning: QpSolverSettings) {
        self.buf.qp_primary.set_solver_settings(tuning);
        self.buf.qp_full.set_solver_settings(tuning);
    }

    /// The thrust-scale estimate.
    pub fn kt_est(&self) -> f64 {
        self.kt_est
    }

    /// The effectiveness estimates per axis.
    pub fn kc_est(&self) -> [f64; 2] {
        self.kc_est
    }

    /// The detected actuator faults per axis (a fault stays detected).
    pub fn fault_detections(&self) -> [Option<Detection>; 2] {
        self.detector.detections()
    }

    /// How each axis is predicted to fly.
    pub fn axes(&self) -> [AxisModel; 2] {
        self.axes
    }

    /// The prediction model with the current estimates.
    ///
    /// The actuator is the shared model, each axis following with the effectiveness estimate;
    /// it starts at the measured deflection, or following the profile before any measurement
    /// and at the first one of a scenario without an initial deflection.
    pub fn model(&self) -> PredictionModel {
        let start = match self.last_flown {
            Some((_, u)) if !self.start_follows => ActuatorStart::At(u),
            _ => ActuatorStart::FollowingProfile,
        };
        PredictionModel {
            propulsion: self.settings.vehicle.nominal().scaled(self.kt_est),
            actuator: ActuatorModel {
                limits: self.settings.bounds,
                axes: [
                    self.axes[0].behaviour(self.kc_est[0]),
                    self.axes[1].behaviour(self.kc_est[1]),
                ],
            },
            // After a detected fault, the finer RK4 steps of the best-achievable solve: with
            // an axis held, floating or driven onto a bound, the other axis's larger commands
            // and the kinks of the faulty one make the 4-substep prediction scatter by about
            // a latitude tolerance (1e-5 deg) from cycle to cycle, and a held latitude then
            // drifts out of it (the actuator-fault cases: 2 of 48 flights short with 4, none
            // with 16). A nominal flight keeps the configured substeps.
            substeps: if self.degraded() {
                self.settings.substeps.max(DEGRADED_SUBSTEPS)
            } else {
                self.settings.substeps
            },
            start,
        }
    }

    /// The command bounds `(lower, upper)` per axis of the QP mode: the commands whose
    /// deflection `kc_est u` flies inside the deflection bounds, within the command range
    /// (`shared_types::actuator::ActuatorLimits::command_bounds`).
    pub fn command_bounds(&self) -> ([f64; 2], [f64; 2]) {
        self.settings.bounds.command_bounds(self.kc_est)
    }

    /// Predicted misses of `profile` from state `x` (SI/rad, state order).
    pub fn predicted_miss(
        &mut self,
        x: &State,
        profile: &ControlProfile,
    ) -> Result<[f64; NC], GuidanceError> {
        let model = self.model();
        predict(&self.grid, &model, x, profile, &mut self.trial)?;
        Ok(miss(&self.target, &self.trial.xf))
    }

    /// The predicted state at cut-off of the current profile flown from `x` (at the
    /// profile's start), with the prediction model of the cycle (the thrust and axis models
    /// of [`Pmpc::set_known`] when set, else the estimates).
    pub fn predicted_final(&mut self, x: &State) -> Result<State, GuidanceError> {
        let model = self.model();
        predict(&self.grid, &model, x, &self.profile, &mut self.trial)?;
        Ok(self.trial.xf)
    }
}
