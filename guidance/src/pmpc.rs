//! The PMPC guidance cycle (paper Sec. 3.3, Fig. 1; design-math 6.4): estimate, re-map,
//! predict, gate, linearise, correct, check, update.

use crate::timing::Instant;

use nalgebra::{DVector, Vector3};
use shared_types::actuator::{ActuatorModel, MAX_EFFECTIVENESS, MIN_EFFECTIVENESS};
use shared_types::messages::{CycleStatus, FallbackReason};
use shared_types::state::{Control, MASS, State};

use crate::bound_checks::{BoundChecks, CommandLimits, excess, secondary_crosses};
use crate::correction::{
    CorrectionSpec, MAX_PINS, NC, NZ_MAX, Pins, SensitivityWorkspace, miss, sensitivity,
    solve_condensed_into, solve_pinned_into,
};
use crate::error::GuidanceError;
use crate::fault_detect::{Detection, FaultDetector};
use crate::gauss::LgGrid;
use crate::least_squares::{LsProblem, LsWorkspace, solve_ls};
use crate::linearize::{LinearModel, linearize};
use crate::predict::{ActuatorStart, AxisModel, Prediction, PredictionModel, predict};
use crate::profile::ControlProfile;
use crate::qp::{QpBounds, QpEnds, QpProblem, QpSolverSettings, QpWorkspace};
use crate::scaling::Scaling;
use crate::settings::PmpcSettings;

/// What the guidance measures at the start of a cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Simulated time of the state, s.
    pub t_s: f64,
    /// Measured state.
    pub x: State,
    /// Sensed non-gravitational acceleration in the velocity frame, m/s^2.
    pub accel_sensed: Vector3<f64>,
    /// The measured deflection `[alpha, beta]` (the state sample's `u_applied`), rad.
    pub u_flown: Control,
}

/// Wall-clock split of one cycle's compute, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CycleTimings {
    /// Predictions (the first and every trial step).
    pub predict_ns: u64,
    /// Linearisation and sensitivity.
    pub linearize_ns: u64,
    /// The step (linear solve or QP).
    pub solve_ns: u64,
    /// Of `solve_ns`, the time inside the QP calls (matrix fill, Clarabel setup or in-place
    /// update, and solve).
    pub qp_ns: u64,
}

/// The outcome of one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleOutcome {
    /// How the cycle ended: corrected, gate skip, coast or fallback (never `Initial`, which
    /// only the driver's first command carries).
    pub status: CycleStatus,
    /// Why it fell back (`None` unless `status` is `Fallback`).
    pub fallback: FallbackReason,
    /// Corrections accepted in this cycle.
    pub corrections: u32,
    /// Predicted misses `target - predicted` (state order, SI/rad) before the cycle.
    pub miss_before: [f64; NC],
    /// Predicted misses with the profile the cycle ends with.
    pub miss_after: [f64; NC],
    /// Compute split.
    pub timings: CycleTimings,
    /// QP iterations (0 in linear mode).
    pub qp_iterations: u32,
    /// Inequality rows (node bounds, rates, dtf) active at the QP solution, the most of the
    /// cycle's QPs (0 in linear mode).
    pub qp_active_bounds: u32,
    /// Linear mode: command values its secondary step pinned onto a bound, the most of the
    /// cycle's steps (0 in QP mode and when no secondary step was tried).
    pub secondary_pins: u32,
}

impl CycleOutcome {
    /// A cycle that has changed nothing yet: predicted miss `miss` before and after, no
    /// correction, no QP.
    fn gate_skip(miss: [f64; NC], timings: CycleTimings) -> CycleOutcome {
        CycleOutcome {
            status: CycleStatus::GateSkip,
            fallback: FallbackReason::None,
            corrections: 0,
            miss_before: miss,
            miss_after: miss,
            timings,
            qp_iterations: 0,
            qp_active_bounds: 0,
            secondary_pins: 0,
        }
    }
}

/// One guidance instance: the settings, the current profile and the estimates, with every
/// buffer the cycle needs allocated once.
#[derive(Debug, Clone)]
pub struct Pmpc {
    settings: PmpcSettings,
    grid: LgGrid,
    profile: ControlProfile,
    target: State,
    scaling: Scaling,
    kt_est: f64,
    kc_est: [f64; 2],
    /// Time and angles of the previous measurement, to tell a rate-limited actuator.
    last_flown: Option<(f64, Control)>,
    /// This cycle's prediction starts the actuator following the profile: the measurement of
    /// tick 0 in a scenario without an initial deflection, whose state the plant sent before
    /// the start-up command put its actuator (see [`ActuatorStart::FollowingProfile`]).
    start_follows: bool,
    /// Per-axis actuator fault detection (off when the axes' models are given, offline).
    detector: FaultDetector,
    detect_faults: bool,
    /// How each axis flies: `Follows` until a fault is detected (or given).
    axes: [AxisModel; 2],
    /// The degraded correction keeps met conditions met (see [`Pmpc::correct_degraded`]).
    keep_met: bool,
    /// The judged conditions the degraded correction holds: each one its prediction has met
    /// or nearly met (within [`HOLD_NEAR`] tolerances) since the first degraded correction.
    /// Once held, always held: a condition the last step kept just inside its tolerance can
    /// be predicted just outside it in the next cycle (the prediction and the plant differ
    /// a little), and dropping it then lets it drift away step by step.
    held: [bool; NC],
    /// The last secondary step tried gained nothing on the secondary conditions in the
    /// nonlinear prediction (an unreachable longitude): while it holds, a cycle whose primary
    /// misses are inside the gate keeps its profile (see [`Pmpc::cycle`]).
    secondary_stalled: bool,
    pred: Prediction,
    trial: Prediction,
    lin: LinearModel,
    ws: SensitivityWorkspace,
    /// Every buffer of the correction, allocated once (the cycle itself does not allocate in
    /// linear mode).
    buf: CorrectionBuffers,
}

/// Preallocated specs, vectors and a candidate profile of [`Pmpc::correct`].
#[derive(Debug, Clone)]
struct CorrectionBuffers {
    /// Primary conditions only.
    spec_primary: CorrectionSpec,
    /// Primary and secondary.
    spec_full: CorrectionSpec,
    /// Primary then secondary (the gate's set).
    constrained: Vec<usize>,
    w: DVector<f64>,
    z0: DVector<f64>,
    z_primary: DVector<f64>,
    z_full: DVector<f64>,
    /// The degraded correction's step at each of [`DEGRADED_DAMPINGS`]: solved for the whole
    /// steps, then reused for the shorter ones (the step's direction depends on the damping
    /// only).
    z_degraded: [DVector<f64>; DEGRADED_DAMPINGS.len()],
    /// The buffers of its least-squares solves.
    ls: LsWorkspace,
    /// The profile being tried.
    cand: ControlProfile,
    /// The previous profile while it is re-sampled.
    remap: ControlProfile,
    /// The QP's horizon ends: the Lagrange weights at tau = -1 and +1 are fixed by the grid,
    /// so they are computed once; the times are set per call.
    qp_ends: QpEnds,
    /// Node times of the current horizon (QP rate rows).
    node_t: Vec<f64>,
    /// The QP solver of the primary-only step and of the full step: one per spec, because
    /// the two patterns differ (no secondary block, or a dense one) and a correction solves
    /// both, so a single shared solver would be set up again on every call. A clone of the
    /// `Pmpc` starts with empty ones (Clarabel's solver cannot be cloned).
    qp_primary: QpWorkspace,
    qp_full: QpWorkspace,
    /// Inequality rows (bounds, rates, dtf) active in the last QP of the primary and of the
    /// full step: 0 in linear mode.
    active_primary: usize,
    active_full: usize,
    /// Linear mode: the command values its secondary step pins onto a bound.
    pins: Pins,
    /// Where the secondary step's command values and changes are checked against what the
    /// actuator can fly.
    checks: BoundChecks,
}

fn ns_since(t: Instant) -> u64 {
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
            axes: [AxisModel::Follows; 2],
            keep_met: true,
            held: [false; NC],
            secondary_stalled: false,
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
            // drifts out of it (issue 13's fault family: 2 of 48 flights short with 4, none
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

    /// Updates the thrust and effectiveness estimates from a measurement, rescaling the
    /// remaining horizon when the thrust estimate changes so that the planned cut-off mass is
    /// kept (design-math 6.4, "Thrust estimate").
    fn estimate(&mut self, m: &Measurement) {
        // The fault detector compares the flown angles with the profile that was flown,
        // before the thrust estimate rescales it.
        if self.detect_faults {
            let u_cmd = self.profile.eval(&self.grid, m.t_s);
            let new =
                self.detector
                    .observe(m.t_s, [u_cmd[0], u_cmd[1]], [m.u_flown[0], m.u_flown[1]]);
            self.axes = self.detector.models();
            for (c, &is_new) in new.iter().enumerate() {
                if is_new {
                    self.command_as_flown(c);
                }
            }
        }
        let s = &self.settings;
        if s.estimate_thrust {
            let a = m.accel_sensed.norm();
            let kt = a * m.x[MASS] / s.vehicle.thrust_n;
            if kt.is_finite() && kt > 0.05 && (kt / self.kt_est - 1.0).abs() > 1e-9 {
                let t_go = self.profile.tf_s - m.t_s;
                if t_go > 0.0 {
                    self.profile.tf_s = m.t_s + t_go * self.kt_est / kt;
                }
                self.kt_est = kt;
            }
        }
        if s.estimate_effectiveness {
            // Per axis, only where the ratio flown/commanded is the effectiveness: the command
            // is large enough to observe it, and the actuator follows it freely. A flown angle
            // at a bound or still slewing says nothing about kc, and taking it anyway biases
            // the estimate toward bound/command, which then hides the saturation from the
            // prediction and lets the command run away (kc 1.25 with kT 1.10 did exactly
            // that). "Slewing": it moved more than half its rate limit since the last sample,
            // so it was rate-limited for part of the interval (at 0.9 such samples biased
            // kc_est by 2 % late in the kT 1.10 burn). Never the first measurement: the
            // actuator has flown no command yet (its flown/commanded of 0 set alpha's estimate
            // to 0.6 for good, and kc 1.1-1.3 missed longitude by 0.01-0.02 deg). Kept in a
            // sane range (a pooled estimate collapses under lock-in-place or hard-over).
            let u_cmd = self.profile.eval(&self.grid, m.t_s);
            let b = &s.bounds;
            let margin = 0.1_f64.to_radians();
            for c in 0..2 {
                let flown = m.u_flown[c];
                let at_bound = flown <= b.u_min[c] + margin || flown >= b.u_max[c] - margin;
                let rate_limited = self.last_flown.is_some_and(|(t0, u0)| {
                    let dt = m.t_s - t0;
                    dt > 0.0 && (flown - u0[c]).abs() >= 0.5 * b.rate_max_rps * dt
                });
                if self.last_flown.is_some()
                    && self.axes[c].follows()
                    && u_cmd[c].abs() > 0.5_f64.to_radians()
                    && !at_bound
                    && !rate_limited
                {
                    let k = flown / u_cmd[c];
                    if k.is_finite() {
                        let k = k.clamp(MIN_EFFECTIVENESS, MAX_EFFECTIVENESS);
                        self.kc_est[c] += 0.5 * (k - self.kc_est[c]);
                    }
                }
            }
        }
        // Only the state of tick 0 predates the plant's start-up deflection; a guidance that
        // joins a flight under way (a restarted one) sees a measured deflection at once.
        self.start_follows =
            self.last_flown.is_none() && s.initial_deflection.is_none() && m.t_s == 0.0;
        self.last_flown = Some((m.t_s, m.u_flown));
    }

    /// Latest cut-off the propellant allows from mass `m_kg` at time `t_s`.
    fn burnout_time(&self, t_s: f64, m_kg: f64) -> f64 {
        t_s + 0.999 * self.settings.vehicle.time_to_burnout_s(m_kg, self.kt_est)
    }

    fn within_tolerance(&self, d: &[f64; NC], set: &[usize]) -> bool {
        set.iter()
            .all(|&c| d[c].abs() <= self.settings.tolerances[c])
    }

    /// The primary miss measured in tolerances: below 1 means met.
    fn primary_measure(&self, d: &[f64; NC]) -> f64 {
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
    fn secondary_gained(&self, before: &[f64; NC], after: &[f64; NC]) -> bool {
        let set = &self.settings.correction.secondary;
        self.within_tolerance(after, set)
            || self.measure(after, set) <= self.measure(before, set) - 1.0
    }

    /// The primary miss as a scaled 2-norm (each component an equivalent km): the Newton merit.
    fn primary_merit(&self, d: &[f64; NC]) -> f64 {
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
    fn keeps_profile(&self, d: &[f64; NC]) -> bool {
        self.within_tolerance(d, &self.buf.constrained)
            || (self.secondary_stalled
                && self.within_tolerance(d, &self.settings.correction.primary))
    }

    /// Whether a correction at miss `d` also tries a step toward the secondary conditions:
    /// there are some, they are not met, and more than `secondary_stop_s` of the horizon is
    /// left (late in the burn the step's curvature costs more than it gains).
    fn pursues_secondary(&self, d: &[f64; NC]) -> bool {
        let s = &self.settings;
        !s.correction.secondary.is_empty()
            && self.profile.tf_s - self.profile.t0_s > s.secondary_stop_s
            && !self.within_tolerance(d, &s.correction.secondary)
    }

    /// The primary measure a step may end at (the drift ceiling, see [`Pmpc::try_candidate`]):
    /// the gate (1) for a primary step, `secondary_drift` for one that also pursues the
    /// secondary conditions.
    fn ceiling(&self, full: bool) -> f64 {
        if full {
            self.settings.secondary_drift
        } else {
            1.0
        }
    }

    /// Whether a step from primary measure `before` to `after` is accepted on the measure:
    /// it falls, or it stays below the step's ceiling.
    fn measure_accepts(&self, full: bool, before: f64, after: f64) -> bool {
        after < before.max(self.ceiling(full))
    }

    /// One guidance cycle on a measurement: the paper's steps 1-6.
    pub fn cycle(&mut self, m: &Measurement) -> Result<CycleOutcome, GuidanceError> {
        if !(m.t_s.is_finite()
            && m.x.iter().all(|v| v.is_finite())
            && m.accel_sensed.iter().all(|v| v.is_finite())
            && m.u_flown.iter().all(|v| v.is_finite()))
        {
            return Err(GuidanceError::NonFinite {
                what: "measurement",
            });
        }
        let mut timings = CycleTimings::default();
        self.estimate(m);
        // Re-map the profile onto the horizon that starts now; clamp the cut-off to burnout.
        let tf = self.profile.tf_s.min(self.burnout_time(m.t_s, m.x[MASS]));
        if tf <= m.t_s {
            return Err(GuidanceError::BadHorizon {
                t0_s: m.t_s,
                tf_s: tf,
            });
        }
        if m.t_s != self.profile.t0_s || tf != self.profile.tf_s {
            self.buf.remap.clone_from(&self.profile);
            self.buf
                .remap
                .remap_into(&self.grid, m.t_s, tf, &mut self.profile);
        }
        if self.settings.qp() {
            // Re-sampling a bounded profile onto the shorter horizon can overshoot a bound at
            // a node (the polynomial between the old nodes is not bounded). The QP mode never
            // commands a node beyond a bound, so the node is put back on it, before the
            // prediction, which then flies what will be commanded.
            let (lo, hi) = self.command_bounds();
            clip_nodes(&mut self.profile, lo, hi);
        }
        let model = self.model();
        let t = Instant::now();
        predict(&self.grid, &model, &m.x, &self.profile, &mut self.pred)?;
        timings.predict_ns += ns_since(t);
        let before = miss(&self.target, &self.pred.xf);
        let mut outcome = CycleOutcome::gate_skip(before, timings);
        if tf - m.t_s < self.settings.coast_s {
            outcome.status = CycleStatus::Coast;
            return Ok(outcome);
        }
        for _ in 0..self.settings.max_corrections {
            if self.keeps_profile(&outcome.miss_after) {
                break;
            }
            let step = if self.degraded() {
                self.correct_degraded(&m.x, &model, &mut outcome)
            } else {
                self.correct(&m.x, &model, &mut outcome)
            };
            match step {
                Ok(()) => outcome.corrections += 1,
                Err(e) => {
                    if outcome.corrections == 0 {
                        outcome.status = CycleStatus::Fallback;
                        outcome.fallback = fallback_reason(&e);
                    }
                    break;
                }
            }
        }
        if outcome.corrections > 0 {
            outcome.status = CycleStatus::Corrected;
        }
        Ok(outcome)
    }

    /// Whether an axis does not follow its command (a detected or given fault): the
    /// corrections are then damped least-squares steps over what still steers.
    fn degraded(&self) -> bool {
        !self.axes.iter().all(AxisModel::follows)
    }

    /// Commands axis `c` where its fault model flies it (held angle, 0 or the bound): its
    /// command no longer steers, and one left where the guidance last drove it (hundreds of
    /// degrees, before the fault was seen) would only be a wrong report.
    fn command_as_flown(&mut self, c: usize) {
        let b = self.settings.bounds;
        let v = self.axes[c].value_rad();
        if v.is_finite() {
            for u in self.profile.u.iter_mut() {
                u[c] = v.clamp(b.u_min[c], b.u_max[c]);
            }
        }
    }

    /// The primary miss as the 2-norm of the misses in gate tolerances: what the degraded
    /// correction and the best-achievable solve minimise.
    pub fn tolerance_norm(&self, d: &[f64; NC]) -> f64 {
        self.primary_norm(d, |c| self.settings.tolerances[c])
    }

    /// Gives the guidance the truth (offline, for the best-achievable solve): the thrust
    /// scale, the effectiveness, each axis's model and the angles flown at `t_s`; estimation
    /// and fault detection are off from then on.
    pub fn set_known(
        &mut self,
        kt: f64,
        kc: [f64; 2],
        axes: [AxisModel; 2],
        flown: (f64, Control),
    ) {
        self.settings.estimate_thrust = false;
        self.settings.estimate_effectiveness = false;
        self.detect_faults = false;
        self.kt_est = kt;
        self.kc_est = kc;
        self.axes = axes;
        self.last_flown = Some(flown);
        for c in 0..2 {
            self.command_as_flown(c);
        }
    }

    /// Whether the degraded correction keeps the conditions it meets met (the default) or
    /// minimises the primary miss alone (the best-achievable solve tries both).
    pub fn set_keep_met(&mut self, keep: bool) {
        self.keep_met = keep;
    }

    /// Offline: from state `x` at the profile's start, repeats damped least-squares
    /// corrections (with the full nonlinear prediction judging each) until none lowers the
    /// primary miss in tolerances or `max_corrections` were made; returns the predicted
    /// misses and the corrections made.
    pub fn refine(
        &mut self,
        x: &State,
        max_corrections: u32,
    ) -> Result<([f64; NC], u32), GuidanceError> {
        let model = self.model();
        predict(&self.grid, &model, x, &self.profile, &mut self.pred)?;
        let before = miss(&self.target, &self.pred.xf);
        let mut outcome = CycleOutcome::gate_skip(before, CycleTimings::default());
        while outcome.corrections < max_corrections {
            if self.correct_degraded(x, &model, &mut outcome).is_err() {
                break;
            }
            outcome.corrections += 1;
        }
        Ok((outcome.miss_after, outcome.corrections))
    }

    /// How far the held conditions lie outside their tolerances, summed in tolerances (0
    /// when every held one is met).
    fn held_excess(&self, d: &[f64; NC]) -> f64 {
        let tol = self.settings.tolerances;
        (0..NC)
            .filter(|&c| self.held[c])
            .map(|c| (d[c].abs() / tol[c] - 1.0).max(0.0))
            .sum()
    }

    /// One damped least-squares correction (see [`crate::least_squares`]) over the axes that
    /// follow their command and the cut-off, minimising the primary miss in gate tolerances:
    /// with one axis faulty the conditions cannot all be met, and the equality step then asks
    /// for hundreds of degrees. The damping starts small and grows until the nonlinear
    /// prediction confirms that the miss falls; node values stay inside the command limits.
    fn correct_degraded(
        &mut self,
        x0: &State,
        model: &PredictionModel,
        outcome: &mut CycleOutcome,
    ) -> Result<(), GuidanceError> {
        let n = self.grid.n;
        let dpsi = self.linearized_miss(model, outcome)?;
        let d = outcome.miss_after;
        let mut weight = [0.0; NC];
        // A condition the prediction meets, or nearly meets, is held: its row weighs
        // KEEP_MET_WEIGHT times more, and a step may not take it farther outside its
        // tolerance. Without that the 2-norm trades a met condition (a latitude the fault of
        // alpha hardly moves, inside its 1e-5 deg) for a sliver of the large misses, and ends
        // worse in it than flying on unguided would. "Nearly": a longitude predicted at 1.06
        // tolerances when the fault is detected is one the unguided flight meets.
        let tol = self.settings.tolerances;
        let judged = |c: usize| {
            self.settings.correction.primary.contains(&c)
                || self.settings.correction.secondary.contains(&c)
        };
        if self.keep_met {
            for c in 0..NC {
                if judged(c) && d[c].abs() <= HOLD_NEAR * tol[c] {
                    self.held[c] = true;
                }
            }
        }
        for &c in &self.settings.correction.primary {
            weight[c] = self.scaling.sx[c] / tol[c];
        }
        for c in 0..NC {
            if self.keep_met && self.held[c] {
                weight[c] = KEEP_MET_WEIGHT * self.scaling.sx[c] / tol[c];
            }
        }
        let nz = self.buf.z_primary.len();
        let mut free = [false; NZ_MAX];
        for (j, f) in free.iter_mut().enumerate().take(nz) {
            *f = if j < 2 * n {
                self.axes[j % 2].follows()
            } else {
                self.settings.correction.free_tf
            };
        }
        let judge = DegradedJudge {
            before: self.tolerance_norm(&d),
            excess_before: self.held_excess(&d),
            burnout: self.burnout_time(self.profile.t0_s, x0[MASS]),
            limits: self.deflection_limits(),
        };
        let mut best = f64::INFINITY;
        // Whole steps at every damping first; then shorter steps along the same directions:
        // the miss is nonlinear in a large cut-off change, and a held condition the linear
        // step keeps can leave its tolerance at full length while a fraction of the step
        // keeps it and still lowers the miss (a hard-over late in the burn, that wants a
        // cut-off seconds earlier, gets there over several cycles).
        for (i, fraction) in DEGRADED_STEP_FRACTIONS.into_iter().enumerate() {
            for (k, damping) in DEGRADED_DAMPINGS.into_iter().enumerate() {
                if i == 0 {
                    let t = Instant::now();
                    let solved = solve_ls(
                        &LsProblem {
                            g: &self.ws.g,
                            dpsi: &dpsi,
                            row_weight: &weight,
                            free: &free[..nz],
                            damping,
                        },
                        &mut self.buf.ls,
                        &mut self.buf.z_degraded[k],
                    );
                    outcome.timings.solve_ns += ns_since(t);
                    solved?;
                }
                self.buf.z_primary.copy_from(&self.buf.z_degraded[k]);
                let (scale, dtf_s) = self.first_scale(false);
                match self.try_degraded(x0, model, &judge, scale * fraction, dtf_s, outcome) {
                    Ok(()) => return Ok(()),
                    Err(norm) => best = best.min(norm),
                }
            }
        }
        Err(GuidanceError::MissGrew {
            before: judge.before,
            after: best,
        })
    }

    /// Predicts the current profile plus `scale` times the degraded step and takes it when
    /// [`DegradedJudge::accepts`] it; otherwise returns the primary miss it would have
    /// (infinite when it cannot be flown or predicted).
    fn try_degraded(
        &mut self,
        x0: &State,
        model: &PredictionModel,
        judge: &DegradedJudge,
        scale: f64,
        dtf_s: f64,
        outcome: &mut CycleOutcome,
    ) -> Result<(), f64> {
        self.fill_candidate(false, scale, dtf_s, judge.burnout);
        let l = &judge.limits;
        for u in self.buf.cand.u.iter_mut() {
            for (c, v) in u.iter_mut().enumerate() {
                *v = v.clamp(l.u_min[c], l.u_max[c]);
            }
        }
        if !self.buf.cand.is_valid() {
            return Err(f64::INFINITY);
        }
        let t = Instant::now();
        let ok = predict(&self.grid, model, x0, &self.buf.cand, &mut self.trial);
        outcome.timings.predict_ns += ns_since(t);
        if ok.is_err() {
            return Err(f64::INFINITY);
        }
        let after = miss(&self.target, &self.trial.xf);
        let norm = self.tolerance_norm(&after);
        if !judge.accepts(self.keep_met, norm, self.held_excess(&after)) {
            return Err(norm);
        }
        std::mem::swap(&mut self.profile, &mut self.buf.cand);
        std::mem::swap(&mut self.pred, &mut self.trial);
        outcome.miss_after = after;
        Ok(())
    }

    /// Solves one step in the configured mode (linear solve or QP) into `z_full` (`full`) or
    /// `z_primary`.
    fn solve_step(
        &mut self,
        full: bool,
        dpsi: &[f64; NC],
        outcome: &mut CycleOutcome,
    ) -> Result<(), GuidanceError> {
        let t = Instant::now();
        let b = &mut self.buf;
        let spec = if full { &b.spec_full } else { &b.spec_primary };
        spec.weights_into(
            &self.grid,
            &self.profile.u,
            self.lin.t_ref_s,
            &mut b.w,
            &mut b.z0,
        );
        let out = if full {
            &mut b.z_full
        } else {
            &mut b.z_primary
        };
        // QP mode too: the linear step is the QP's answer when it meets every row
        // (`QpWorkspace::solve_from`), and costs ~1 % of a Clarabel solve.
        let linear = solve_condensed_into(spec, &self.ws.g, &b.w, &b.z0, dpsi, out);
        if self.settings.qp() {
            self.solve_qp_step(full, dpsi, linear.is_ok(), outcome)?;
        } else {
            linear?;
        }
        outcome.timings.solve_ns += ns_since(t);
        Ok(())
    }

    /// QP mode's step into `z_full` (`full`) or `z_primary`, whose linear step (when
    /// `linear_ok`) is already there and is kept if it meets every row of the QP.
    fn solve_qp_step(
        &mut self,
        full: bool,
        dpsi: &[f64; NC],
        linear_ok: bool,
        outcome: &mut CycleOutcome,
    ) -> Result<(), GuidanceError> {
        let s = &self.settings;
        let b = &mut self.buf;
        let spec = if full { &b.spec_full } else { &b.spec_primary };
        // The rows bound the deflection the plant will fly, `kc_est u`, not the
        // command (issue 13): with kc 0.55 a command at the 60 deg bound flies only
        // 33 deg. The rate limit acts on the deflection alike; one rate for both axes
        // takes the larger effectiveness.
        let (u_min, u_max) = s.bounds.command_bounds(self.kc_est);
        let kc_max = self.kc_est[0].max(self.kc_est[1]);
        let bounds = QpBounds {
            u_min,
            u_max,
            rate_max_rps: s.bounds.rate_max_rps / kc_max,
            dtf_max_s: s.qp_dtf_max_s.min(s.max_dtf_s),
            slack_weight: s.qp_slack_weight,
            // Infinite in lockstep: no wall clock is read for a decision there.
            time_limit_s: s.qp_time_limit_s.unwrap_or(f64::INFINITY),
            max_iter: s.qp_max_iter,
        };
        self.grid
            .node_times(self.profile.t0_s, self.profile.tf_s, &mut b.node_t);
        b.qp_ends.t0_s = self.profile.t0_s;
        b.qp_ends.tf_s = self.profile.tf_s;
        let (qp, out) = if full {
            (&mut b.qp_full, &mut b.z_full)
        } else {
            (&mut b.qp_primary, &mut b.z_primary)
        };
        let tq = Instant::now();
        let step = qp.solve_from(
            &QpProblem {
                spec,
                g_all: &self.ws.g,
                w: &b.w,
                z0: &b.z0,
                dpsi,
                u: &self.profile.u,
                node_t_s: &b.node_t,
                t_ref_s: self.lin.t_ref_s,
                bounds: &bounds,
                ends: Some(&b.qp_ends),
            },
            linear_ok.then_some(&*out),
        );
        outcome.timings.qp_ns += ns_since(tq);
        let step = step?;
        outcome.qp_iterations += step.iterations;
        // The most rows any QP of the cycle had active.
        outcome.qp_active_bounds = outcome
            .qp_active_bounds
            .max(u32::try_from(step.active_bounds).unwrap_or(u32::MAX));
        out.copy_from(qp.z());
        if full {
            b.active_full = step.active_bounds;
        } else {
            b.active_primary = step.active_bounds;
        }
        Ok(())
    }

    /// Linearises at the current prediction and computes the terminal sensitivities (into
    /// `self.lin`, `self.ws`); returns the cycle's current miss scaled as the correction
    /// solves it.
    fn linearized_miss(
        &mut self,
        model: &PredictionModel,
        outcome: &mut CycleOutcome,
    ) -> Result<[f64; NC], GuidanceError> {
        let h = 0.5 * (self.profile.tf_s - self.profile.t0_s);
        let t = Instant::now();
        linearize(model, &self.pred, &self.scaling, h, &mut self.lin);
        sensitivity(&self.grid, &self.lin, &mut self.ws)?;
        outcome.timings.linearize_ns += ns_since(t);
        let d = outcome.miss_after;
        Ok(std::array::from_fn(|c| d[c] / self.scaling.sx[c]))
    }

    /// One correction from the current profile (which `self.pred` predicts): linearise, solve,
    /// cap, check against the nonlinear prediction, accept or fall back.
    fn correct(
        &mut self,
        x0: &State,
        model: &PredictionModel,
        outcome: &mut CycleOutcome,
    ) -> Result<(), GuidanceError> {
        let dpsi = self.linearized_miss(model, outcome)?;
        let d = outcome.miss_after;
        let before = self.primary_measure(&d);
        let pursue_secondary = self.pursues_secondary(&d);
        self.solve_step(false, &dpsi, outcome)?;
        let mut best = f64::INFINITY;
        if pursue_secondary {
            // The secondary conditions are pursued only with steps that do not spoil the
            // primary ones: their contribution (in the primary conditions' null space in the
            // linear model) is capped so the step stays near-linear, and if the nonlinear
            // check rejects it, the primary step alone is tried. In QP mode both steps meet
            // the bounds, so every point between them does too.
            self.solve_step(true, &dpsi, outcome)?;
            let mut cap = self.secondary_cap();
            if !self.settings.qp() {
                let t = Instant::now();
                cap = self.pin_inside_bounds(&dpsi, cap);
                outcome.timings.solve_ns += ns_since(t);
                outcome.secondary_pins = outcome
                    .secondary_pins
                    .max(u32::try_from(self.buf.pins.len()).unwrap_or(u32::MAX));
            }
            let b = &mut self.buf;
            // z_full <- z_primary + cap (z_full - z_primary)
            for j in 0..b.z_full.len() {
                b.z_full[j] = b.z_primary[j] + cap * (b.z_full[j] - b.z_primary[j]);
            }
            match self.try_candidate(x0, model, outcome, before, true) {
                Ok(()) => return Ok(()),
                Err(after) => best = after,
            }
        }
        match self.try_candidate(x0, model, outcome, before, false) {
            Ok(()) => Ok(()),
            Err(after) => Err(GuidanceError::MissGrew {
                before,
                after: after.min(best),
            }),
        }
    }

    /// What the secondary step's commands must keep to. QP mode: its constraints, the
    /// commands whose deflection `kc_est u` is inside the bounds ([`Pmpc::command_bounds`]).
    /// Linear mode: also where the estimated effectiveness makes the flown
    /// angle saturate, `kc_est u_cmd` at a bound (with `kc > 1` inside the command bounds:
    /// kc 1.25 saturates at 48 deg of the 60 deg bound); pinned values sit half a degree
    /// inside (the polynomial between check points overshoots by a fraction of a degree).
    /// Measured (lockstep flights): pinned at the bound itself, the kT 1.10 linear flight
    /// left longitude at 2e-3 deg; pinned 0.25, 0.5 or 1 deg inside, it met it to 1e-7.
    fn command_limits(&self) -> CommandLimits {
        let b = self.settings.bounds;
        let mut l = CommandLimits {
            u_min: b.u_min,
            u_max: b.u_max,
            margin: 0.0,
        };
        if self.settings.qp() {
            (l.u_min, l.u_max) = self.command_bounds();
        } else {
            for c in 0..2 {
                let k = self.kc_est[c];
                if k > 1.0 {
                    l.u_min[c] = b.u_min[c].max(b.u_min[c] / k);
                    l.u_max[c] = b.u_max[c].min(b.u_max[c] / k);
                }
            }
            l.margin = 0.5_f64.to_radians();
        }
        l
    }

    /// The degraded correction's command limits: the commands at which the estimated
    /// effectiveness flies the deflection to its bound, `u_bound / kc_est` (a command past
    /// that only saturates; with kc 0.55 a 60 deg bound allows 109 deg of command, and
    /// clipping the command at 60 deg would leave 27 deg of deflection unused), within the
    /// command range: [`Pmpc::command_bounds`].
    fn deflection_limits(&self) -> CommandLimits {
        let (u_min, u_max) = self.command_bounds();
        CommandLimits {
            u_min,
            u_max,
            margin: 0.0,
        }
    }

    /// The fraction of the secondary part of the step (`z_full - z_primary`) that keeps its
    /// largest node change within `secondary_step_rad`.
    fn secondary_cap(&self) -> f64 {
        let b = &self.buf;
        let dmax = (0..2 * self.grid.n)
            .map(|j| (b.z_full[j] - b.z_primary[j]).abs())
            .fold(0.0, f64::max);
        if dmax > self.settings.secondary_step_rad {
            self.settings.secondary_step_rad / dmax
        } else {
            1.0
        }
    }

    /// Linear mode: where the capped secondary step would push a command value (at a check
    /// point of `bound_checks`: a node, a horizon end or a midpoint) further past an actuator
    /// bound than the primary step does, re-solves the full step with that value pinned half
    /// a degree inside the bound, until no value crosses (at most `MAX_PINS` pins); returns
    /// the cap to use. The linear mode has no
    /// inequality constraints, so without this a secondary step that wants to go past a
    /// bound is refused whole (a command past the bound would not fly as predicted) and the
    /// secondary condition is never pursued where the flight runs along a bound (kT > 1:
    /// alpha at its 60 deg bound at cut-off). A pinned value is an equality on the step,
    /// not an inequality: an active-set step, not the QP's optimum, and every later check
    /// (nonlinear prediction, `secondary_crosses`) still applies.
    fn pin_inside_bounds(&mut self, dpsi: &[f64; NC], mut cap: f64) -> f64 {
        let n = self.grid.n;
        let limits = self.command_limits();
        self.buf.pins.clear();
        for _ in 0..MAX_PINS {
            let mut added = false;
            for q in 0..self.buf.checks.len() {
                for c in 0..2 {
                    let b = &self.buf;
                    let w = b.checks.weights(q);
                    let (mut now, mut dp, mut df) = (0.0, 0.0, 0.0);
                    for (k, &a) in w.iter().enumerate() {
                        now += a * self.profile.u[k][c];
                        dp += a * b.z_primary[2 * k + c];
                        df += a * b.z_full[2 * k + c];
                    }
                    let (lo, hi) = (limits.u_min[c], limits.u_max[c]);
                    let primary_end = now + dp;
                    let capped_end = primary_end + cap * (df - dp);
                    if excess(capped_end, lo, hi) <= excess(primary_end, lo, hi) {
                        continue;
                    }
                    // Inside with the primary step alone: pin it inside the bound. Beyond
                    // it already (the linear primary step may go there): the secondary part
                    // adds nothing to it.
                    let (pin_lo, pin_hi) = limits.pin_range(c);
                    let target = if primary_end > hi || primary_end < lo {
                        primary_end
                    } else if capped_end > hi {
                        pin_hi
                    } else {
                        pin_lo
                    };
                    let mut coef = [0.0; NZ_MAX];
                    for (k, &a) in w.iter().enumerate() {
                        coef[2 * k + c] = a;
                    }
                    let rhs = dp + (target - primary_end) / cap;
                    if self.buf.pins.push(&coef[..2 * n], rhs) {
                        added = true;
                    }
                }
            }
            if !added {
                return cap;
            }
            let b = &mut self.buf;
            let solved = solve_pinned_into(
                &b.spec_full,
                &self.ws.g,
                &b.w,
                &b.z0,
                dpsi,
                &b.pins,
                &mut b.z_full,
            );
            if solved.is_err() {
                // Too many pins for the conditions (singular): the unpinned step, which the
                // bound check will then refuse.
                b.pins.clear();
                if solve_condensed_into(&b.spec_full, &self.ws.g, &b.w, &b.z0, dpsi, &mut b.z_full)
                    .is_err()
                {
                    b.z_full.copy_from(&b.z_primary);
                }
                return cap;
            }
            // A smaller cap keeps every pinned value inside (it moves less toward its pin).
            cap = cap.min(self.secondary_cap());
            if self.buf.pins.len() == MAX_PINS {
                return cap;
            }
        }
        cap
    }

    /// Tries the step in `z_full` (`full`) or `z_primary`, capped and halved, until the
    /// nonlinear prediction confirms that the primary measure falls or stays below a ceiling,
    /// and accepts it. Returns the best primary measure seen when no length passes.
    ///
    /// The ceiling is the gate (1) for a primary step, and `secondary_drift` gate tolerances
    /// for a step that also pursues the secondary conditions: the secondary part
    /// lies in the primary conditions' null space only in the linear model, so its curvature
    /// moves the primary misses a little (the Maratos effect of SQP methods), and the next
    /// correction, whose primary rows are equalities, takes that back. Measured (lockstep,
    /// Table 4 kT 1.15 linear): a 1 deg secondary step left the primary misses at ~2 gate
    /// tolerances through most of the burn, so with the gate as the ceiling (drift 1) every
    /// secondary step was halved or refused and longitude stopped at 0.056 deg; drift 2:
    /// 4.5e-3 deg; drift 3 to 16: met (the whole table alike, EXPERIMENTS.md).
    fn try_candidate(
        &mut self,
        x0: &State,
        model: &PredictionModel,
        outcome: &mut CycleOutcome,
        before: f64,
        full: bool,
    ) -> Result<(), f64> {
        let (mut scale, dtf_s) = self.first_scale(full);
        let burnout = self.burnout_time(self.profile.t0_s, x0[MASS]);
        let merit_before = self.primary_merit(&outcome.miss_after);
        let limits = self.command_limits();
        let ceiling = self.ceiling(full);
        let mut best = f64::INFINITY;
        for _ in 0..4 {
            self.fill_candidate(full, scale, dtf_s, burnout);
            if self.flyable(full, &limits, scale) && self.buf.cand.is_valid() {
                let t = Instant::now();
                let ok = predict(&self.grid, model, x0, &self.buf.cand, &mut self.trial);
                outcome.timings.predict_ns += ns_since(t);
                if ok.is_ok() {
                    let after = miss(&self.target, &self.trial.xf);
                    let measure = self.primary_measure(&after);
                    let qp_progress = self.qp_progress(full, before, merit_before, &after);
                    if full && before <= ceiling {
                        // The primary misses are within the drift ceiling, so the step is
                        // mostly secondary: if the nonlinear prediction shows no secondary
                        // progress (an unreachable longitude: kT < 1), it would only stir
                        // the controls, and a shorter one gains no more. The primary step
                        // alone is tried. With a large primary correction to make, the
                        // secondary miss before the step is no yardstick (the primary part
                        // moves it too): measured, judging such steps too refused the
                        // benchmarked thrust-loss cycle's full step and cost it one more
                        // prediction (42.6 -> 51.3 us at N = 10).
                        self.secondary_stalled =
                            !self.secondary_gained(&outcome.miss_after, &after);
                        if self.secondary_stalled {
                            break;
                        }
                    }
                    if self.measure_accepts(full, before, measure) || qp_progress {
                        std::mem::swap(&mut self.profile, &mut self.buf.cand);
                        std::mem::swap(&mut self.pred, &mut self.trial);
                        outcome.miss_after = after;
                        return Ok(());
                    }
                    best = best.min(measure);
                }
            }
            scale *= 0.5;
        }
        Err(best)
    }

    /// The first length of the step in `z_full` (`full`) or `z_primary`, and its cut-off
    /// change `dtf_s` (s, at full length): the globalisation caps the largest angle change at
    /// `max_step_rad` and the cut-off change at `max_dtf_s`.
    fn first_scale(&self, full: bool) -> (f64, f64) {
        let n = self.grid.n;
        let z = if full {
            &self.buf.z_full
        } else {
            &self.buf.z_primary
        };
        let mut scale = 1.0_f64;
        let du_max = (0..2 * n).map(|j| z[j].abs()).fold(0.0, f64::max);
        if du_max > self.settings.max_step_rad {
            scale = self.settings.max_step_rad / du_max;
        }
        let dtf_s = if self.settings.correction.free_tf {
            z[2 * n] * self.lin.t_ref_s
        } else {
            0.0
        };
        if dtf_s.abs() * scale > self.settings.max_dtf_s {
            scale = self.settings.max_dtf_s / dtf_s.abs();
        }
        (scale, dtf_s)
    }

    /// The candidate profile: the current one plus `scale` times the step, its cut-off no
    /// later than `burnout`.
    fn fill_candidate(&mut self, full: bool, scale: f64, dtf_s: f64, burnout: f64) {
        let n = self.grid.n;
        let z = if full {
            &self.buf.z_full
        } else {
            &self.buf.z_primary
        };
        let cand = &mut self.buf.cand;
        cand.t0_s = self.profile.t0_s;
        cand.u.copy_from_slice(&self.profile.u);
        for k in 0..n {
            cand.u[k][0] += scale * z[2 * k];
            cand.u[k][1] += scale * z[2 * k + 1];
        }
        cand.tf_s = (self.profile.tf_s + scale * dtf_s).min(burnout);
        if self.settings.qp() {
            // The interior-point solution meets the bounds to the solver's tolerance; a
            // hair beyond is still beyond.
            let (lo, hi) = self.settings.bounds.command_bounds(self.kc_est);
            clip_nodes(&mut self.buf.cand, lo, hi);
        }
    }

    /// Whether the candidate flies as predicted. A secondary step that commands past an
    /// actuator bound (at a node, or at the horizon's extrapolated ends) would not: the plant
    /// saturates. Only the primary step may do that (linear mode ignores bounds by design),
    /// so the full step may take no command value further past a bound than the primary
    /// step of the same length does.
    fn flyable(&self, full: bool, limits: &CommandLimits, scale: f64) -> bool {
        !full
            || !secondary_crosses(
                &self.buf.checks,
                limits,
                &self.profile.u,
                self.buf.z_primary.as_slice(),
                scale,
                &self.buf.cand.u,
            )
    }

    /// QP mode: the bounds may make the conditions unreachable (the slack takes the rest):
    /// then the bounded step is the best there is, and it is accepted when it lowers the
    /// scaled miss norm (from `merit_before` to that of `after`) even if one condition's
    /// tolerance-normalised miss does not fall. Only when a bound is active in that QP: with
    /// none, the QP step is the linear one and is judged alike (so the two modes fly the same
    /// flight, issue 4).
    fn qp_progress(&self, full: bool, before: f64, merit_before: f64, after: &[f64; NC]) -> bool {
        let active = if full {
            self.buf.active_full
        } else {
            self.buf.active_primary
        };
        self.settings.qp() && active > 0 && before > 1.0 && self.primary_merit(after) < merit_before
    }
}

/// How much more a condition the prediction meets weighs in the degraded correction than
/// one it misses (see [`Pmpc::correct_degraded`]).
const KEEP_MET_WEIGHT: f64 = 1e3;

/// RK4 substeps per node interval of the prediction once a fault is detected (see
/// [`Pmpc::model`]): the best-achievable solve's.
const DEGRADED_SUBSTEPS: usize = crate::best::SUBSTEPS;

/// The fractions of a degraded step tried, longest first (see [`Pmpc::correct_degraded`]).
const DEGRADED_STEP_FRACTIONS: [f64; 3] = [1.0, 0.3, 0.1];

/// The Levenberg-Marquardt dampings of a degraded correction, tried in this order at each
/// step fraction (relative to the normal matrix's largest diagonal entry).
const DEGRADED_DAMPINGS: [f64; 4] = [1e-9, 1e-6, 1e-3, 1e-1];

/// What a degraded step is judged against: the miss before it and where it may go.
struct DegradedJudge {
    /// The primary miss in tolerances before the step.
    before: f64,
    /// The held conditions' excess before the step (see [`Pmpc::held_excess`]).
    excess_before: f64,
    /// The latest cut-off (burnout).
    burnout: f64,
    /// The command limits of the degraded correction.
    limits: CommandLimits,
}

impl DegradedJudge {
    /// Held conditions first: a step may not take one farther outside its tolerance; one
    /// that brings a held condition back in is taken even if the primary miss grows a
    /// little, one that does not must lower it. Without holding, the miss must fall.
    fn accepts(&self, keep_met: bool, norm: f64, excess_after: f64) -> bool {
        if keep_met {
            excess_after < self.excess_before
                || (excess_after <= self.excess_before && norm < self.before)
        } else {
            norm < self.before
        }
    }
}

/// A judged condition predicted within this many tolerances is held by the degraded
/// correction (see [`Pmpc::correct_degraded`]).
const HOLD_NEAR: f64 = 2.0;

/// Puts every node value inside the command bounds `lo .. hi`.
fn clip_nodes(p: &mut ControlProfile, lo: [f64; 2], hi: [f64; 2]) {
    for u in p.u.iter_mut() {
        for (c, v) in u.iter_mut().enumerate() {
            *v = v.clamp(lo[c], hi[c]);
        }
    }
}

/// The fallback reason a cycle reports for the error that ended its first correction.
pub(crate) fn fallback_reason(e: &GuidanceError) -> FallbackReason {
    match e {
        GuidanceError::Singular { .. } => FallbackReason::Singular,
        GuidanceError::QpStatus {
            time_limit: true, ..
        } => FallbackReason::TimeLimit,
        GuidanceError::QpStatus { .. } | GuidanceError::QpSetup(_) => FallbackReason::SolverStatus,
        GuidanceError::MissGrew { .. } => FallbackReason::MissGrew,
        _ => FallbackReason::NonFinite,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::driver::mission;
    use shared_types::messages::GuidanceMode;
    use shared_types::scenario::{ClockMode, Scenario};

    /// A guidance on the built-in scenario and its first measurement (state at t = 0 with the
    /// nominal thrust's sensed acceleration).
    fn start() -> (Pmpc, Measurement) {
        let s = Scenario::default();
        let m = mission(&s).unwrap();
        let settings = PmpcSettings::from_scenario(&s, ClockMode::Lockstep);
        let thrust_accel = s.vehicle.thrust_n / s.initial.to_state()[MASS];
        let pmpc = Pmpc::new(settings, m.target, m.reference.profile.clone()).unwrap();
        let meas = Measurement {
            t_s: 0.0,
            x: s.initial.to_state(),
            accel_sensed: Vector3::new(thrust_accel, 0.0, 0.0),
            u_flown: Control::zeros(),
        };
        (pmpc, meas)
    }

    /// `start()` with the first prediction made: the guidance, its measurement and the
    /// cycle's outcome so far (miss before = miss after = the reference profile's).
    fn predicted() -> (Pmpc, Measurement, CycleOutcome) {
        let (mut g, m) = start();
        let model = g.model();
        predict(&g.grid, &model, &m.x, &g.profile, &mut g.pred).unwrap();
        let d = miss(&g.target, &g.pred.xf);
        let outcome = CycleOutcome {
            status: CycleStatus::GateSkip,
            fallback: FallbackReason::None,
            corrections: 0,
            miss_before: d,
            miss_after: d,
            timings: CycleTimings::default(),
            qp_iterations: 0,
            qp_active_bounds: 0,
            secondary_pins: 0,
        };
        (g, m, outcome)
    }

    /// A miss of `k` tolerances on condition `c` and none elsewhere.
    fn miss_of(g: &Pmpc, c: usize, k: f64) -> [f64; NC] {
        let mut d = [0.0; NC];
        d[c] = k * g.settings.tolerances[c];
        d
    }

    #[test]
    fn the_secondary_is_pursued_only_when_unmet_with_horizon_left() {
        let (mut g, _) = start();
        let lon = shared_types::state::LON;
        assert_eq!(g.settings.correction.secondary, vec![lon]);
        assert!(g.profile.tf_s - g.profile.t0_s > g.settings.secondary_stop_s);
        assert!(g.pursues_secondary(&miss_of(&g, lon, 10.0)));
        assert!(!g.pursues_secondary(&miss_of(&g, lon, 0.5)), "met");
        // Primary misses alone do not make a secondary step.
        assert!(!g.pursues_secondary(&miss_of(&g, 0, 10.0)));
        // Less than secondary_stop_s left.
        g.profile.tf_s = g.profile.t0_s + 0.5 * g.settings.secondary_stop_s;
        assert!(!g.pursues_secondary(&miss_of(&g, lon, 10.0)), "late");
        let (mut g, _) = start();
        g.settings.correction.secondary.clear();
        assert!(!g.pursues_secondary(&miss_of(&g, lon, 10.0)), "none");
    }

    #[test]
    fn the_drift_ceiling_lets_only_a_secondary_step_raise_the_primary_measure() {
        let (g, _) = start();
        let drift = g.settings.secondary_drift;
        assert!(drift > 1.5, "{drift}");
        assert_eq!(g.ceiling(false), 1.0);
        assert_eq!(g.ceiling(true), drift);
        // From a met primary (0.5 tolerances): a secondary step may end anywhere below the
        // drift ceiling, a primary step only below the gate.
        assert!(g.measure_accepts(true, 0.5, drift - 0.01));
        assert!(!g.measure_accepts(true, 0.5, drift + 0.01));
        assert!(!g.measure_accepts(false, 0.5, 1.01));
        assert!(g.measure_accepts(false, 0.5, 0.99));
        // Above the ceiling, either step must lower the measure.
        let big = drift + 5.0;
        assert!(g.measure_accepts(false, big, big - 0.1));
        assert!(g.measure_accepts(true, big, big - 0.1));
        assert!(!g.measure_accepts(false, big, big + 0.1));
        assert!(!g.measure_accepts(true, big, big + 0.1));
    }

    #[test]
    fn a_stalled_secondary_keeps_a_profile_whose_primary_is_met() {
        let (mut g, _) = start();
        let lon = shared_types::state::LON;
        // Secondary gained: its miss falls by at least one tolerance, or is met.
        let before = miss_of(&g, lon, 10.0);
        assert!(g.secondary_gained(&before, &miss_of(&g, lon, 8.9)));
        assert!(!g.secondary_gained(&before, &miss_of(&g, lon, 9.5)));
        assert!(!g.secondary_gained(&before, &miss_of(&g, lon, 10.5)));
        assert!(g.secondary_gained(&before, &miss_of(&g, lon, 0.5)));
        // The gate: the primary met and the secondary not keeps the profile only when
        // the secondary pursuit is stalled; a primary miss is corrected either way.
        assert!(g.keeps_profile(&[0.0; NC]));
        g.secondary_stalled = false;
        assert!(!g.keeps_profile(&before));
        g.secondary_stalled = true;
        assert!(g.keeps_profile(&before));
        let mut both = before;
        both[0] = 2.0 * g.settings.tolerances[0];
        assert!(!g.keeps_profile(&both));
    }

    #[test]
    fn try_candidate_accepts_a_step_inside_the_gate_and_refuses_one_that_spoils_it() {
        let (mut g, m, mut outcome) = predicted();
        let model = g.model();
        let before = g.primary_measure(&outcome.miss_after);
        assert!(before < 1.0, "the reference meets the primary: {before}");
        let u0 = g.profile.u.clone();
        // No step: the miss stays inside the gate, accepted, the profile unchanged.
        g.buf.z_primary.fill(0.0);
        assert_eq!(
            g.try_candidate(&m.x, &model, &mut outcome, before, false),
            Ok(())
        );
        assert_eq!(g.profile.u, u0);
        // 1 rad on alpha at every node: capped to max_step_rad, then halved three times;
        // every length spoils the primary, so it is refused, nothing changes, and the best
        // measure seen is returned.
        g.buf.z_primary.fill(0.0);
        for k in 0..g.grid.n {
            g.buf.z_primary[2 * k] = 1.0;
        }
        let miss_before = outcome.miss_after;
        let predict_ns = outcome.timings.predict_ns;
        let best = g
            .try_candidate(&m.x, &model, &mut outcome, before, false)
            .unwrap_err();
        assert!(best > 1.0, "{best}");
        assert_eq!(g.profile.u, u0);
        assert_eq!(outcome.miss_after, miss_before);
        assert!(
            outcome.timings.predict_ns > predict_ns,
            "it predicted the trials"
        );
    }

    #[test]
    fn try_candidate_stalls_a_secondary_step_that_gains_nothing() {
        let (mut g, m, mut outcome) = predicted();
        let lon = shared_types::state::LON;
        // An out-of-reach longitude: the target moved 10 tolerances; the primary is met.
        g.target[lon] += 10.0 * g.settings.tolerances[lon];
        outcome.miss_after = miss(&g.target, &g.pred.xf);
        let model = g.model();
        let before = g.primary_measure(&outcome.miss_after);
        assert!(before < 1.0, "{before}");
        // A zero secondary step leaves the longitude where it was: no gain, stalled, refused
        // after one prediction (a shorter one would gain no more).
        g.buf.z_full.fill(0.0);
        g.secondary_stalled = false;
        assert!(
            g.try_candidate(&m.x, &model, &mut outcome, before, true)
                .is_err()
        );
        assert!(g.secondary_stalled);
        assert!(g.keeps_profile(&outcome.miss_after));
        // The same step as a primary one is judged on the primary measure alone: accepted.
        g.buf.z_primary.fill(0.0);
        assert_eq!(
            g.try_candidate(&m.x, &model, &mut outcome, before, false),
            Ok(())
        );
    }

    /// The capped value of check point `q`, axis `c`, of the primary step and of the full
    /// step at `cap`.
    fn check_values(g: &Pmpc, q: usize, c: usize, cap: f64) -> (f64, f64) {
        let w = g.buf.checks.weights(q);
        let (mut now, mut dp, mut df) = (0.0, 0.0, 0.0);
        for (k, &a) in w.iter().enumerate() {
            now += a * g.profile.u[k][c];
            dp += a * g.buf.z_primary[2 * k + c];
            df += a * g.buf.z_full[2 * k + c];
        }
        (now + dp, now + dp + cap * (df - dp))
    }

    #[test]
    fn pin_inside_bounds_pins_what_the_secondary_step_pushes_past_a_bound() {
        let (mut g, _, _) = predicted();
        assert_eq!(g.settings.mode, GuidanceMode::Linear);
        let model = g.model();
        let h = 0.5 * (g.profile.tf_s - g.profile.t0_s);
        linearize(&model, &g.pred, &g.scaling, h, &mut g.lin);
        sensitivity(&g.grid, &g.lin, &mut g.ws).unwrap();
        let b = &mut g.buf;
        b.spec_full
            .weights_into(&g.grid, &g.profile.u, g.lin.t_ref_s, &mut b.w, &mut b.z0);
        let dpsi = [0.0; NC];
        // Nothing crosses: no pin, the cap unchanged.
        g.buf.z_primary.fill(0.0);
        g.buf.z_full.fill(0.0);
        assert_eq!(g.pin_inside_bounds(&dpsi, 0.7), 0.7);
        assert!(g.buf.pins.is_empty());
        // A secondary step taking alpha at the last node 0.1 rad past its command limit.
        let n = g.grid.n;
        let limits = g.command_limits();
        let hi = limits.u_max[0];
        g.buf.z_full[2 * (n - 1)] = hi - g.profile.u[n - 1][0] + 0.1;
        let crossing = (0..g.buf.checks.len())
            .filter(|&q| check_values(&g, q, 0, 1.0).1 > hi)
            .count();
        assert!(crossing > 0);
        let cap = g.pin_inside_bounds(&dpsi, 1.0);
        assert!(!g.buf.pins.is_empty(), "pinned");
        assert!(cap > 0.0 && cap <= 1.0, "{cap}");
        // Now no check point goes further past a bound than the primary step takes it.
        for q in 0..g.buf.checks.len() {
            for c in 0..2 {
                let (lo, hi) = (limits.u_min[c], limits.u_max[c]);
                let (primary, capped) = check_values(&g, q, c, cap);
                assert!(
                    excess(capped, lo, hi) <= excess(primary, lo, hi) + 1e-9,
                    "check {q} axis {c}: {capped} past [{lo}, {hi}]"
                );
            }
        }
    }

    #[test]
    fn the_first_measurement_says_nothing_about_effectiveness() {
        // At t = 0 the actuator has not flown any command yet: the flown angles are its
        // initial position. Taking flown/commanded there set kc_est to 0.6 for good (the
        // alpha command stayed rate-limited or small afterwards), and the kc 1.10-1.30 flights
        // then missed longitude by 0.01-0.02 deg.
        let (mut g, m) = start();
        let u0 = g.profile().eval(g.grid(), 0.0);
        assert!(u0.iter().any(|u| u.abs() > 0.5_f64.to_radians()), "{u0:?}");
        g.cycle(&m).unwrap();
        assert_eq!(g.kc_est(), [1.0, 1.0]);
    }

    /// The first prediction starts the actuator where the plant's start-up puts it (following
    /// the profile at t = 0): the nominal reference is predicted on target and the gate keeps
    /// it. Starting it at the measured 0 deg instead (a scenario whose initial deflection is
    /// 0) predicts a miss of hundreds of metres (issue 13: -910 m).
    #[test]
    fn the_first_prediction_starts_the_actuator_where_the_plant_does() {
        let (mut g, m) = start();
        let out = g.cycle(&m).unwrap();
        assert_eq!(out.status, CycleStatus::GateSkip, "{out:?}");
        assert!(out.miss_before[0].abs() < 0.01, "dh {}", out.miss_before[0]);
        let (mut g, m) = start();
        g.settings.initial_deflection = Some(Control::zeros());
        let out = g.cycle(&m).unwrap();
        assert!(
            out.miss_before[0].abs() > 100.0,
            "dh {}",
            out.miss_before[0]
        );
    }

    #[test]
    fn effectiveness_is_estimated_from_a_settled_actuator_and_not_from_a_slewing_one() {
        let (mut g, m0) = start();
        g.cycle(&m0).unwrap();
        // 0.1 s later the actuator flies 1.2 x the command on both axes and was there at the
        // last measurement too (settled): each estimate moves half-way, to 1.1.
        let mut m = m0;
        m.t_s = 0.1;
        let u = g.profile().eval(g.grid(), m.t_s);
        assert!(u.iter().all(|v| v.abs() > 0.5_f64.to_radians()), "{u:?}");
        let flown = Control::new(1.2 * u[0], 1.2 * u[1]);
        g.last_flown = Some((0.0, flown));
        m.u_flown = flown;
        g.estimate(&m);
        let k = g.kc_est();
        assert!(
            k.iter().all(|k| (k - 1.1).abs() < 1e-9),
            "half-way to 1.2: {k:?}"
        );
        // Now both moved 0.03 rad in 0.1 s (17 deg/s), more than half the 20 deg/s rate limit:
        // the actuator was slewing, the sample says nothing about kc and is skipped.
        m.t_s = 0.2;
        let u = g.profile().eval(g.grid(), m.t_s);
        let flown = Control::new(0.5 * u[0], 0.5 * u[1]);
        g.last_flown = Some((0.1, flown - Control::new(0.03, 0.03)));
        assert!(0.03 >= 0.5 * g.settings().bounds.rate_max_rps * 0.1);
        m.u_flown = flown;
        g.estimate(&m);
        assert_eq!(g.kc_est(), k);
    }

    /// The clock is an input of the settings: a QP time limit of 1 ns, which always runs out
    /// (Clarabel's clock includes its setup), falls the real-time cycle back with reason
    /// `TimeLimit`, while the lockstep settings of the same scenario have no wall-clock limit
    /// and the same cycle's QP solves and corrects.
    #[test]
    fn a_lockstep_qp_has_an_iteration_limit_only() {
        let (g, m) = crate::bench_case::thrust_loss_case(10, GuidanceMode::Qp).unwrap();
        let mut s = Scenario::default();
        s.guidance.mode = GuidanceMode::Qp;
        s.qp.time_limit_s = 1e-9;
        let cycle = |clock| {
            let settings = PmpcSettings::from_scenario(&s, clock);
            assert_eq!(settings.mode, GuidanceMode::Qp);
            let mut p = Pmpc::new(settings, *g.target(), g.profile().clone()).unwrap();
            p.cycle(&m).unwrap()
        };
        assert_eq!(
            PmpcSettings::from_scenario(&s, ClockMode::Realtime).qp_time_limit_s,
            Some(1e-9)
        );
        assert_eq!(
            PmpcSettings::from_scenario(&s, ClockMode::Lockstep).qp_time_limit_s,
            None
        );
        let rt = cycle(ClockMode::Realtime);
        assert_eq!(rt.status, CycleStatus::Fallback, "real time: {rt:?}");
        assert_eq!(rt.fallback, FallbackReason::TimeLimit, "real time: {rt:?}");
        assert_eq!(rt.corrections, 0, "real time: {rt:?}");
        let ls = cycle(ClockMode::Lockstep);
        assert_eq!(ls.status, CycleStatus::Corrected, "lockstep: {ls:?}");
        assert!(ls.qp_iterations > 0, "lockstep: {ls:?}");
        assert!(
            ls.miss_after[0].abs() < ls.miss_before[0].abs(),
            "lockstep: {ls:?}"
        );
    }

    /// The degraded correction's rule for held conditions: a step may not take a held
    /// condition farther outside its tolerance; bringing one back in is taken even at a
    /// slightly larger primary miss; otherwise the miss must fall. Without holding, only
    /// the miss counts.
    #[test]
    fn a_degraded_step_never_takes_a_held_condition_farther_out() {
        let j = DegradedJudge {
            before: 100.0,
            excess_before: 0.5,
            burnout: 50.0,
            limits: CommandLimits {
                u_min: [-1.0; 2],
                u_max: [1.0; 2],
                margin: 0.0,
            },
        };
        assert!(j.accepts(true, 90.0, 0.5), "lower miss, held as it was");
        assert!(
            j.accepts(true, 101.0, 0.2),
            "a held condition brought back in"
        );
        assert!(!j.accepts(true, 101.0, 0.5), "no gain at all");
        assert!(!j.accepts(true, 50.0, 0.6), "a held condition farther out");
        assert!(
            j.accepts(false, 50.0, 9.0),
            "without holding the miss alone counts"
        );
        assert!(!j.accepts(false, 101.0, 0.0));
    }

    /// Held conditions stay held: a condition the prediction meets (or nearly meets) at the
    /// first degraded correction counts in the excess later even once it is predicted out.
    #[test]
    fn held_conditions_stay_held_and_count_their_excess() {
        let (mut g, m) = start();
        let tol = g.settings.tolerances;
        let mut d = [0.0; NC];
        for c in 0..NC {
            d[c] = 10.0 * tol[c];
        }
        // Latitude nearly met (1.5 tolerances), the rest far out.
        d[2] = 1.5 * tol[2];
        g.axes = [AxisModel::Held(0.1), AxisModel::Follows];
        let model = g.model();
        predict(&g.grid, &model, &m.x, &g.profile, &mut g.pred).unwrap();
        let mut outcome = CycleOutcome::gate_skip(d, CycleTimings::default());
        let _ = g.correct_degraded(&m.x, &model, &mut outcome);
        assert!(g.held[2], "latitude within {HOLD_NEAR} tolerances is held");
        assert!(!g.held[0], "altitude 10 tolerances out is not");
        let mut later = [0.0; NC];
        later[2] = 3.0 * tol[2];
        assert!((g.held_excess(&later) - 2.0).abs() < 1e-9);
    }
}
