//! One guidance cycle: estimate, re-map, predict, gate, correct, check, update.

use super::*;

impl Pmpc {
    /// One guidance cycle on a measurement: the paper's steps 1-6.
    pub fn cycle(&mut self, m: &Measurement) -> Result<CycleOutcome, GuidanceError> {
        let started = Instant::now();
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
        // Taken here: a cycle that returns early must not leave it for a later one.
        let replan_now = std::mem::take(&mut self.replan_now);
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
        // Re-sampling a bounded profile onto the shorter horizon can overshoot a bound at a
        // node (the polynomial between the old nodes is not bounded). The QP mode never
        // commands a node beyond a bound, so the node is put back on it, before the
        // prediction, which then flies what will be commanded.
        self.clip_profile_in_qp();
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
        if self.detect_faults && self.degraded() && self.replanned_for != Some(self.axes) {
            self.replanned_for = Some(self.axes);
            if self.replan_fault(&m.x, started, &mut outcome) {
                outcome.corrections += 1;
            }
        }
        let mut allowed = self.corrections_allowed(&outcome.miss_after);
        // The cycle that first sees a thrust change during the burn re-plans the rest of it
        // there and then (in real time within the pursuit's budget): a change 6 s before
        // cut-off leaves few cycles to do it in. Measured (lockstep, linear): kT 1.05 from
        // 40 s ended at -0.0094 deg instead of -0.0118, kT 1.15 from 40 s at -0.0218
        // instead of -0.0252.
        if replan_now && !self.degraded() {
            allowed = allowed.max(REPLAN_CORRECTIONS);
        }
        if self.primary_measure(&outcome.miss_after) <= self.ceiling(true) {
            self.replanning = false;
        }
        let mut tried = 0;
        loop {
            let over_budget = tried >= self.settings.max_corrections
                && self
                    .settings
                    .pursuit_budget_s
                    .is_some_and(|b| started.elapsed().as_secs_f64() > b);
            if tried >= allowed || over_budget || self.keeps_profile(&outcome.miss_after) {
                break;
            }
            tried += 1;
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

    /// How many corrections a cycle that starts at miss `d` may make: `max_corrections`, or
    /// `secondary_corrections` when it pursues the secondary conditions (each correction a
    /// primary step where the primary misses are beyond the drift ceiling, a capped
    /// secondary step within it).
    ///
    /// In QP mode the primary steps of such a cycle take the pace too while the burn is
    /// re-planned after a change of the thrust estimate (until the primary misses are back
    /// within the drift ceiling), and in the last `secondary_stop_s`, where the drift left
    /// by the pursuit must be taken back: one primary correction a cycle spent a second of
    /// the six left after a kT 1.05 change at 40 s (-0.0116 deg; met at the pace), and
    /// after a kT 1.10 change at 40 s it left the flight-path angle 1.05 tolerances out.
    /// Not otherwise: an actuator fault not yet detected leaves the model wrong, and a
    /// dozen primary steps a cycle against it moved where a hard-over of alpha at 10 s
    /// ended (the heading the best meets, missed). In linear mode only a cycle that starts
    /// within the drift ceiling takes the pace: its primary steps may command past a bound,
    /// and a dozen of them a cycle chattered against it late in the burn (kT 1.10 from 30 s
    /// then missed the speed by 2.3 tolerances; met at one a cycle). The cycle that first
    /// sees a thrust change during the burn may make more, in either mode ([`Pmpc::cycle`]).
    pub(super) fn corrections_allowed(&self, d: &[f64; NC]) -> u32 {
        let s = &self.settings;
        let primary_steps_too = (s.qp() && (self.replanning || self.drift_stopped()))
            || self.primary_measure(d) <= self.ceiling(true);
        if !self.degraded() && self.pursues_secondary(d) && primary_steps_too {
            s.max_corrections.max(s.secondary_corrections)
        } else {
            s.max_corrections
        }
    }

    /// Whether an axis does not follow its command (a detected or given fault): the
    /// corrections are then damped least-squares steps over what still steers.
    pub(super) fn degraded(&self) -> bool {
        !self.axes.iter().all(AxisModel::follows)
    }

    /// Commands axis `c` where its fault model flies it (held angle, 0 or the bound): its
    /// command no longer steers, and one left where the guidance last drove it (hundreds of
    /// degrees, before the fault was seen) would only be a wrong report.
    pub(super) fn command_as_flown(&mut self, c: usize) {
        let b = self.settings.bounds;
        let v = self.axes[c].value_rad();
        if v.is_finite() {
            for u in self.profile.u.iter_mut() {
                u[c] = v.clamp(b.u_min[c], b.u_max[c]);
            }
        }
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

    /// Offline: how many corrections a cycle may make, primary and pursuing (the
    /// best-achievable solve's closed-loop candidate changes them mid-flight).
    pub fn set_corrections(&mut self, primary: u32, pursuit: u32) {
        self.settings.max_corrections = primary;
        self.settings.secondary_corrections = pursuit;
    }

    /// Whether the degraded correction keeps the conditions it meets met (the default) or
    /// minimises the primary miss alone (the best-achievable solve tries both).
    pub fn set_keep_met(&mut self, keep: bool) {
        self.keep_met = keep;
    }

    /// Re-plans the rest of the burn in the cycle a fault is detected: the degraded
    /// correction repeated on the prediction until none lowers the primary miss (at most
    /// [`REPLAN_CORRECTIONS`]), from the current profile and from the reference re-sampled
    /// over the rest of the burn, each once holding the conditions met and once not; the
    /// lowest primary miss is taken. In real time plan `i` of the four runs until
    /// `(i + 1) / 4` of `pursuit_budget_s` has passed since the cycle `started` (checked
    /// between corrections). One degraded correction a cycle follows the miss's local slope
    /// from where the fault left the profile, and with a few seconds of burn left that is a
    /// few steps: a hard-over of alpha at 39.1 s ended 29 % above the best achievable from
    /// the fault, holding the latitude and heading met while the speed and flight-path
    /// angle were thousands of tolerances off; re-planned, 9.9 % above. Which hold rule is
    /// better depends on the case, as in the best-achievable solve, which tries both.
    ///
    /// A plan is taken only if it takes no condition farther outside its tolerance that is
    /// held or that the current profile meets or nearly meets ([`Pmpc::near_met`]), and the
    /// corrections after it hold the conditions met again: without that rule the re-plan
    /// traded conditions the unguided flight meets (the altitude after a lock of beta at
    /// 10 s) for a lower primary miss, and 34 of the table's 176 guided fault flights fell
    /// short of the fault criterion (7 before the re-plan). Where the cut-off is the only
    /// choice left, [`Pmpc::scan_cutoff`] judges the primary miss alone, and the plans
    /// differ only in where they start. Returns whether the profile changed; `outcome` gets
    /// the miss and the time spent.
    pub(super) fn replan_fault(
        &mut self,
        x: &State,
        started: Instant,
        outcome: &mut CycleOutcome,
    ) -> bool {
        let d0 = outcome.miss_after;
        let mut best_norm = self.tolerance_norm(&d0);
        let (keep_was, held_was) = (self.keep_met, self.held);
        let kept = self.near_met(&d0, held_was);
        self.buf.replan_start.clone_from(&self.profile);
        let mut best = None;
        let (t0, burnout) = (
            self.profile.t0_s,
            self.burnout_time(self.profile.t0_s, x[MASS]),
        );
        const PLANS: [(bool, bool); 4] =
            [(false, true), (false, false), (true, true), (true, false)];
        for (i, (from_initial, keep)) in PLANS.into_iter().enumerate() {
            if !keep && self.cutoff_alone() {
                continue;
            }
            let share = (i + 1) as f64 / PLANS.len() as f64;
            let budget = self.settings.pursuit_budget_s.map(|b| (started, share * b));
            if from_initial {
                // The reference over the rest of its own horizon, where one is left.
                let tf = self.buf.initial.tf_s.min(burnout);
                if tf <= t0 + 1.0 {
                    continue;
                }
                let (initial, profile) = (&self.buf.initial, &mut self.profile);
                initial.remap_into(&self.grid, t0, tf, profile);
                self.clip_profile_in_qp();
                for c in 0..2 {
                    self.command_as_flown(c);
                }
            } else {
                self.profile.clone_from(&self.buf.replan_start);
            }
            (self.keep_met, self.held) = (keep, held_was);
            // Each plan scans the cut-off afresh where that is the only choice.
            self.cutoff_scanned_for = None;
            let refined = self.refine_within(x, REPLAN_CORRECTIONS, budget, &mut outcome.timings);
            if let Ok((d, _)) = refined {
                let norm = self.tolerance_norm(&d);
                if norm < best_norm && !self.gives_up(&d, &d0, &kept) {
                    best_norm = norm;
                    best = Some(self.held);
                    self.buf.replan_best.clone_from(&self.profile);
                }
            }
        }
        if self.cutoff_alone() {
            self.cutoff_scanned_for = Some(self.axes);
        }
        // The refines left their own predictions: the cycle goes on from the profile's.
        let model = self.model();
        if let Some(held) = best {
            self.profile.clone_from(&self.buf.replan_best);
            let t = Instant::now();
            let predicted = predict(&self.grid, &model, x, &self.profile, &mut self.pred);
            outcome.timings.predict_ns += ns_since(t);
            if predicted.is_ok() {
                (self.keep_met, self.held) = (keep_was, held);
                outcome.miss_after = miss(&self.target, &self.pred.xf);
                return true;
            }
        }
        self.profile.clone_from(&self.buf.replan_start);
        (self.keep_met, self.held) = (keep_was, held_was);
        let t = Instant::now();
        // The profile the cycle predicted before the re-plan: it predicts again.
        let _ = predict(&self.grid, &model, x, &self.profile, &mut self.pred);
        outcome.timings.predict_ns += ns_since(t);
        false
    }

    /// In QP mode, puts every node of the profile that a re-sampling took past an actuator
    /// bound back on it (the QP never commands past one).
    fn clip_profile_in_qp(&mut self) {
        if self.settings.qp() {
            let (lo, hi) = self.command_bounds();
            clip_nodes(&mut self.profile, lo, hi);
        }
    }

    /// Whether miss `d` takes one of the conditions in `kept` farther outside its
    /// tolerance than miss `d0` does.
    pub(super) fn gives_up(&self, d: &[f64; NC], d0: &[f64; NC], kept: &[bool; NC]) -> bool {
        (0..NC).any(|c| kept[c] && self.excess(d, c) > self.excess(d0, c))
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
        self.refine_within(x, max_corrections, None, &mut CycleTimings::default())
    }

    /// [`Pmpc::refine`], stopping also once `budget` (a start and seconds) is spent, its
    /// time added to `timings`.
    fn refine_within(
        &mut self,
        x: &State,
        max_corrections: u32,
        budget: Option<(Instant, f64)>,
        timings: &mut CycleTimings,
    ) -> Result<([f64; NC], u32), GuidanceError> {
        let model = self.model();
        let t = Instant::now();
        let predicted = predict(&self.grid, &model, x, &self.profile, &mut self.pred);
        timings.predict_ns += ns_since(t);
        predicted?;
        let before = miss(&self.target, &self.pred.xf);
        let mut outcome = CycleOutcome::gate_skip(before, *timings);
        while outcome.corrections < max_corrections
            && !budget.is_some_and(|(t0, b)| t0.elapsed().as_secs_f64() > b)
        {
            if self.correct_degraded(x, &model, &mut outcome).is_err() {
                break;
            }
            outcome.corrections += 1;
        }
        *timings = outcome.timings;
        Ok((outcome.miss_after, outcome.corrections))
    }
}
/// Most corrections of each plan of a fault re-plan ([`Pmpc::replan_fault`]), and of the
/// cycle that first sees a thrust change during the burn.
pub(super) const REPLAN_CORRECTIONS: u32 = 200;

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
