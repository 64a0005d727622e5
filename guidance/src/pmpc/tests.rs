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
fn the_secondary_is_pursued_only_when_unmet_and_late_without_drift() {
    let (mut g, _) = start();
    let lon = shared_types::state::LON;
    assert_eq!(g.settings.correction.secondary, vec![lon]);
    assert!(g.profile.tf_s - g.profile.t0_s > g.settings.secondary_stop_s);
    assert!(g.pursues_secondary(&miss_of(&g, lon, 10.0)));
    assert!(!g.pursues_secondary(&miss_of(&g, lon, 0.5)), "met");
    // Primary misses alone do not make a secondary step.
    assert!(!g.pursues_secondary(&miss_of(&g, 0, 10.0)));
    assert_eq!(g.ceiling(true), g.settings.secondary_drift);
    // Less than secondary_stop_s left: still pursued, but its steps keep the primary
    // misses inside the gate.
    g.profile.tf_s = g.profile.t0_s + 0.5 * g.settings.secondary_stop_s;
    assert!(g.pursues_secondary(&miss_of(&g, lon, 10.0)), "late");
    assert_eq!(g.ceiling(true), 1.0, "no drift late in the burn");
    assert_eq!(g.ceiling(false), 1.0);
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
    let (now, dp, df) = g.step_values(g.buf.checks.weights(q), c);
    (now + dp, now + dp + cap * (df - dp))
}

/// The linear-mode guidance of [`predicted`], linearised at its prediction with the full
/// step's weights set: ready for a secondary step written into `buf.z_full`.
fn linearized() -> Pmpc {
    let (mut g, _, _) = predicted();
    assert_eq!(g.settings.mode, GuidanceMode::Linear);
    let model = g.model();
    let h = 0.5 * (g.profile.tf_s - g.profile.t0_s);
    linearize(&model, &g.pred, &g.scaling, h, &mut g.lin);
    sensitivity(&g.grid, &g.lin, &mut g.ws).unwrap();
    let b = &mut g.buf;
    b.spec_full
        .weights_into(&g.grid, &g.profile.u, g.lin.t_ref_s, &mut b.w, &mut b.z0);
    g
}

#[test]
fn pin_inside_bounds_pins_what_the_secondary_step_pushes_past_a_bound() {
    let mut g = linearized();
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

/// The change of axis `c` between the check points of pair `pair` (0: the horizon's start
/// and node 1; `n`: node N and the horizon's end; else nodes `pair` and `pair + 1`) after
/// the primary step and after the secondary step at `cap`, and the pair's spacing in s.
fn pair_values(g: &mut Pmpc, pair: usize, c: usize, cap: f64) -> (f64, f64, f64) {
    let n = g.grid.n;
    g.grid
        .node_times(g.profile.t0_s, g.profile.tf_s, &mut g.buf.node_t);
    let mut w = vec![0.0; n];
    let dt = g.rate_pair(pair, &mut w);
    let (now, dp, df) = g.step_values(&w, c);
    (now + dp, now + dp + cap * (df - dp), dt)
}

#[test]
fn the_linear_secondary_step_is_pinned_inside_the_rate_limit() {
    let mut g = linearized();
    let dpsi = [0.0; NC];
    let n = g.grid.n;
    // A slow actuator, so that a step past the rate stays well inside the angle bounds.
    g.settings.bounds.rate_max_rps = 1.0_f64.to_radians();
    let rate = g.settings.bounds.rate_max_rps / g.kc_est[0].max(g.kc_est[1]);
    // A secondary step that moves alpha at a middle node by a degree more than the rate
    // allows over the shorter of its two spacings.
    let k = n / 2;
    g.buf.z_primary.fill(0.0);
    g.buf.z_full.fill(0.0);
    let (_, _, dt_before) = pair_values(&mut g, k, 0, 1.0);
    let (_, _, dt_after) = pair_values(&mut g, k + 1, 0, 1.0);
    g.buf.z_full[2 * k] = rate * dt_before.min(dt_after) + 1.0_f64.to_radians();
    let over = |g: &mut Pmpc, cap: f64| {
        (0..=n)
            .filter(|&p| {
                let (primary, capped, dt) = pair_values(g, p, 0, cap);
                capped.abs() > (rate * dt).max(primary.abs()) + 1e-9
            })
            .count()
    };
    assert!(
        over(&mut g, 1.0) > 0,
        "the test's step does not cross the rate"
    );
    // No angle bound is crossed: the pins the step gets are the rate's.
    let limits = g.command_limits();
    for q in 0..g.buf.checks.len() {
        for c in 0..2 {
            let (_, capped) = check_values(&g, q, c, 1.0);
            assert!(
                excess(capped, limits.u_min[c], limits.u_max[c]) == 0.0,
                "check {q} axis {c}: the test's step crosses an angle bound ({capped} rad)"
            );
        }
    }
    let cap = g.pin_inside_bounds(&dpsi, 1.0);
    assert!(!g.buf.pins.is_empty(), "pinned");
    assert!(cap > 0.0 && cap <= 1.0, "{cap}");
    assert_eq!(over(&mut g, cap), 0, "a pair still past the rate limit");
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
/// 0) predicts a miss of hundreds of metres (measured: -910 m).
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
    assert!(
        !j.accepts(true, 800.0, 0.0),
        "a held condition back in, but the miss eight times larger"
    );
    assert!(j.accepts(true, 102.0, 0.2), "closer, the miss 2 % larger");
    assert!(
        !j.accepts(true, 102.5, 0.2),
        "closer, the miss 2.5 % larger"
    );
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

#[test]
fn a_cycle_that_pursues_the_secondary_may_make_more_corrections() {
    let (mut g, _) = start();
    let lon = shared_types::state::LON;
    g.settings.max_corrections = 1;
    g.settings.secondary_corrections = 12;
    let drift = g.settings.secondary_drift;
    // Primary within the drift ceiling, longitude missed: the pursuit's pace.
    let mut d = miss_of(&g, lon, 10.0);
    d[0] = 0.5 * drift * g.settings.tolerances[0];
    assert_eq!(g.corrections_allowed(&d), 12);
    // A primary miss above the ceiling: the primary count, in either mode, unless a QP
    // guidance re-plans after a thrust change (its primary steps first, at the pace).
    d[0] = 2.0 * drift * g.settings.tolerances[0];
    assert_eq!(g.corrections_allowed(&d), 1);
    g.settings.mode = GuidanceMode::Qp;
    assert_eq!(
        g.corrections_allowed(&d),
        1,
        "no thrust change: the model may be wrong"
    );
    g.replanning = true;
    assert_eq!(g.corrections_allowed(&d), 12);
    g.settings.mode = GuidanceMode::Linear;
    assert_eq!(g.corrections_allowed(&d), 1, "linear mode never");
    g.replanning = false;
    // A primary miss alone, or everything met: no pursuit, the primary count.
    assert_eq!(g.corrections_allowed(&miss_of(&g, 0, 10.0)), 1);
    assert_eq!(g.corrections_allowed(&[0.0; NC]), 1);
    // Late in the burn the pursuit goes on (without drift), at its pace.
    g.profile.tf_s = g.profile.t0_s + 0.5 * g.settings.secondary_stop_s;
    assert_eq!(g.corrections_allowed(&miss_of(&g, lon, 10.0)), 12);
    // Never fewer than the primary count.
    let (mut g, _) = start();
    g.settings.max_corrections = 3;
    g.settings.secondary_corrections = 1;
    assert_eq!(g.corrections_allowed(&miss_of(&g, lon, 10.0)), 3);
}

/// A change of the thrust estimate starts a re-planning of the burn; a cycle that starts
/// with the primary misses within the drift ceiling ends it. In the last secondary_stop_s
/// a QP cycle takes the pace for its primary steps too.
#[test]
fn a_thrust_change_replans_and_the_qp_takes_the_pace_late() {
    let (mut g, mut m) = start();
    g.settings.mode = GuidanceMode::Qp;
    g.estimate(&m);
    assert!(!g.replanning, "the nominal thrust");
    m.accel_sensed *= 1.05;
    g.estimate(&m);
    assert!(g.replanning, "kT 1.05");
    let c = g.cycle(&m).expect("a cycle");
    assert!(c.corrections >= 1);
    // Settled within the drift ceiling: no longer re-planning.
    let mut settled = false;
    for _ in 0..20 {
        let c = g.cycle(&m).expect("a cycle");
        if g.primary_measure(&c.miss_before) <= g.ceiling(true) {
            settled = true;
            break;
        }
    }
    assert!(settled && !g.replanning);
    // Late in the burn a QP cycle beyond the gate makes its primary steps at the pace.
    let lon = shared_types::state::LON;
    let mut d = miss_of(&g, lon, 10.0);
    d[0] = 2.0 * g.settings.secondary_drift * g.settings.tolerances[0];
    g.settings.max_corrections = 1;
    g.settings.secondary_corrections = 12;
    assert_eq!(g.corrections_allowed(&d), 1);
    g.profile.tf_s = g.profile.t0_s + 0.5 * g.settings.secondary_stop_s;
    assert_eq!(g.corrections_allowed(&d), 12);
}

#[test]
fn the_pursuit_pace_is_per_second_of_flight() {
    use crate::settings::{MAX_PURSUIT_CORRECTIONS, pursuit_corrections};
    assert_eq!(pursuit_corrections(120.0, 0.1), 12);
    assert_eq!(pursuit_corrections(120.0, 0.01), 2);
    assert_eq!(pursuit_corrections(120.0, 0.001), 1);
    assert_eq!(pursuit_corrections(10.0, 0.1), 1);
    assert_eq!(pursuit_corrections(1e4, 10.0), MAX_PURSUIT_CORRECTIONS);
    let s = Scenario::default();
    let g = PmpcSettings::from_scenario(&s, ClockMode::Lockstep);
    assert_eq!(
        g.secondary_corrections, 12,
        "the 10 Hz guidance of the built-in scenario"
    );
}

#[test]
fn the_pursuit_budget_is_real_time_only() {
    let s = Scenario::default();
    assert_eq!(
        PmpcSettings::from_scenario(&s, ClockMode::Lockstep).pursuit_budget_s,
        None
    );
    let b = PmpcSettings::from_scenario(&s, ClockMode::Realtime).pursuit_budget_s;
    let deadline_s = f64::from(s.plant.deadline_ticks) / f64::from(s.plant.rate_hz);
    assert_eq!(b, Some(0.5 * deadline_s));
}

/// The predicted primary miss of `g`'s profile cut off at `tf_s`, from `x`.
fn norm_cut_at(g: &Pmpc, x: &State, tf_s: f64) -> f64 {
    let mut p = g.profile.clone();
    p.tf_s = tf_s;
    let mut pred = g.pred.clone();
    predict(&g.grid, &g.model(), x, &p, &mut pred).unwrap();
    g.tolerance_norm(&miss(&g.target, &pred.xf))
}

#[test]
fn with_only_the_cut_off_left_the_degraded_step_takes_the_least_predicted_miss() {
    let (mut g, m) = start();
    g.axes = [AxisModel::Held(0.08), AxisModel::Held(-0.03)];
    for c in 0..2 {
        g.command_as_flown(c);
    }
    let model = g.model();
    predict(&g.grid, &model, &m.x, &g.profile, &mut g.pred).unwrap();
    let before = g.tolerance_norm(&miss(&g.target, &g.pred.xf));
    let mut outcome = CycleOutcome::gate_skip(miss(&g.target, &g.pred.xf), CycleTimings::default());
    g.correct_degraded(&m.x, &model, &mut outcome)
        .expect("a better cut-off");
    let after = g.tolerance_norm(&outcome.miss_after);
    assert!(after < before, "{after} against {before}");
    assert_eq!(
        after,
        norm_cut_at(&g, &m.x, g.profile.tf_s),
        "the prediction kept is the cut-off's"
    );
    // No cut-off over the horizon is predicted better (the scan's resolution aside).
    let burnout = g.burnout_time(m.t_s, m.x[MASS]);
    for k in 1..=400 {
        let tf = m.t_s + (burnout - m.t_s) * f64::from(k) / 400.0;
        let norm = norm_cut_at(&g, &m.x, tf);
        assert!(
            norm >= after * (1.0 - 1e-6),
            "cut at {tf:.3} s: {norm} < {after}"
        );
    }
    // The node values stay where the held axes are.
    assert!(g.profile.u.iter().all(|u| u[0] == 0.08 && u[1] == -0.03));
    // Scanned once: the next step searches around this cut-off and finds nothing better.
    assert_eq!(g.cutoff_scanned_for, Some(g.axes));
    let again = g.correct_degraded(&m.x, &model, &mut outcome);
    assert!(
        matches!(again, Err(GuidanceError::MissGrew { .. })),
        "{again:?}"
    );
}

/// The degraded refine of `g` from profile `p` holding met conditions (`keep`) or not: its
/// predicted primary miss, and whether it gives up a condition of `kept` against `d0`.
fn refined_from(
    g: &Pmpc,
    x: &State,
    p: &ControlProfile,
    keep: bool,
    d0: &[f64; NC],
    kept: &[bool; NC],
) -> (f64, bool) {
    let mut h = g.clone();
    h.profile.clone_from(p);
    h.keep_met = keep;
    let (d, _) = h.refine(x, super::cycle::REPLAN_CORRECTIONS).unwrap();
    (h.tolerance_norm(&d), h.gives_up(&d, d0, kept))
}

#[test]
fn a_detected_fault_replans_to_the_lowest_plan_that_gives_up_no_met_condition() {
    let (mut g, m) = start();
    g.axes = [AxisModel::Follows, AxisModel::Held(0.02)];
    g.command_as_flown(1);
    // A reference that differs from the current profile (alpha 0.6 deg off), so that the
    // four plans start from two places.
    let mut reference = g.profile.clone();
    for u in reference.u.iter_mut() {
        u[0] += 0.01;
    }
    g.buf.initial.clone_from(&reference);
    let model = g.model();
    predict(&g.grid, &model, &m.x, &g.profile, &mut g.pred).unwrap();
    let d = miss(&g.target, &g.pred.xf);
    let before = g.tolerance_norm(&d);
    let kept = g.near_met(&d, g.held);
    assert!(
        kept.iter().any(|k| *k),
        "some condition is met at the fault"
    );
    let current = g.profile.clone();
    let plans = [
        refined_from(&g, &m.x, &current, true, &d, &kept),
        refined_from(&g, &m.x, &current, false, &d, &kept),
        refined_from(&g, &m.x, &reference, true, &d, &kept),
        refined_from(&g, &m.x, &reference, false, &d, &kept),
    ];
    let lowest = plans
        .iter()
        .filter(|(_, gives_up)| !gives_up)
        .map(|(n, _)| *n)
        .fold(before, f64::min);
    let mut outcome = CycleOutcome::gate_skip(d, CycleTimings::default());
    assert!(g.replan_fault(&m.x, Instant::now(), &mut outcome));
    let after = g.tolerance_norm(&outcome.miss_after);
    assert_eq!(
        after, lowest,
        "the lowest plan that gives up nothing: {plans:?}"
    );
    assert!(
        plans.iter().any(|(n, gives_up)| *gives_up && *n < after),
        "here a lower plan gives up a met condition, and is not taken: {plans:?}"
    );
    assert!(!g.gives_up(&outcome.miss_after, &d, &kept));
    assert!(
        g.keep_met,
        "the corrections after it hold the met conditions again"
    );
    assert_eq!(
        outcome.miss_after,
        miss(&g.target, &g.pred.xf),
        "the cycle goes on from the re-planned profile's prediction"
    );
    assert!(
        g.profile.u.iter().all(|u| u[1] == 0.02),
        "the held axis as flown"
    );
}
