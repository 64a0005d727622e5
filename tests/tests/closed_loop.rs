//! Closed loop without IPC: the plant model and the guidance driver alternate as the processes
//! do in lockstep. The paper's Table 4 cases kT = 1.05 and 0.90 and Table 5's kc = 0.70.

use guidance::driver::mission;
use shared_types::messages::GuidanceMode;
use shared_types::scenario::Scenario;
use shared_types::state::Condition;
use shared_types::verdict::Priority;
use tests::fly_without_ipc;

fn scenario(k_t: f64, kc: f64) -> Scenario {
    let mut s = Scenario::default();
    s.perturbation.k_t = k_t;
    s.perturbation = s.perturbation.with_kc(kc);
    s
}

/// [`check_mode`] in linear and in QP mode, in one lockstep slot.
fn check(k_t: f64, kc: f64) {
    let _slot = tests::cpu::lockstep_slot();
    check_mode(k_t, kc, GuidanceMode::Linear);
    check_mode(k_t, kc, GuidanceMode::Qp);
}

fn check_mode(k_t: f64, kc: f64, mode: GuidanceMode) {
    let s = scenario(k_t, kc);
    let m = mission(&s).unwrap();
    let unguided = fly_without_ipc(&s, &m, GuidanceMode::Unguided).unwrap();
    let f = fly_without_ipc(&s, &m, mode).unwrap();
    eprintln!("mode {mode:?}");
    eprintln!(
        "kT {k_t} kc {kc}: unguided {:?}\n  guided {:?} cutoff {:.3} corr {} fb {} maxangle {:.2} deg",
        unguided.errors,
        f.errors,
        f.cutoff_s,
        f.corrections,
        f.fallbacks,
        f.max_node_angle_rad.to_degrees()
    );
    assert!(f.errors.dh_m.abs() < 1.0, "dh {}", f.errors.dh_m);
    assert!(f.errors.dV_mps.abs() < 0.01, "dV {}", f.errors.dV_mps);
    assert!(unguided.errors.dh_m.abs() > 10.0 * f.errors.dh_m.abs());
    // Every primary condition met; an unmet secondary one is reported with its reason.
    let verdict = shared_types::verdict::judge(&s, &f.errors);
    for v in &verdict {
        eprintln!(
            "  {} {}: miss {:.3e} tol {:.1e} met {} {:?}",
            v.priority, v.condition, v.miss, v.tolerance, v.met, v.reason
        );
        if v.priority == Priority::Primary {
            assert!(v.met, "{v:?}");
        } else if !v.met {
            assert!(v.reason.is_some(), "{v:?}");
        }
    }
    if k_t < 1.0 {
        let lon = verdict
            .iter()
            .find(|v| v.condition == Condition::Lon)
            .unwrap();
        assert!(
            !lon.met
                && lon
                    .reason
                    .as_deref()
                    .is_some_and(|r| r.contains("overflies")),
            "{lon:?}"
        );
    }
}

#[test]
fn nominal_unguided_flies_to_the_target() {
    let _slot = tests::cpu::lockstep_slot();
    let s = Scenario::default();
    let m = mission(&s).unwrap();
    let f = fly_without_ipc(&s, &m, GuidanceMode::Unguided).unwrap();
    eprintln!("nominal unguided {:?} cutoff {}", f.errors, f.cutoff_s);
    assert!(f.errors.dh_m.abs() < 1.0);
}

/// Nothing wrong, guided: the guidance predicts the actuator from
/// where the plant starts it (following the start-up command, not at 0 deg), so the first
/// prediction of the reference is on target, no cycle corrects, and the flight ends within
/// 0.01 m and 1e-4 m/s of the target and no farther from it than the same profile flown
/// unguided, condition by condition. (A prediction from 0 deg would see dh -910 m at t = 0
/// and correct three times.)
#[test]
fn nominal_guided_is_no_worse_than_unguided() {
    let _slot = tests::cpu::lockstep_slot();
    let s = Scenario::default();
    let m = mission(&s).unwrap();
    let u = fly_without_ipc(&s, &m, GuidanceMode::Unguided)
        .unwrap()
        .errors;
    for mode in [GuidanceMode::Linear, GuidanceMode::Qp] {
        let f = fly_without_ipc(&s, &m, mode).unwrap();
        let g = f.errors;
        eprintln!("nominal {mode:?}: {g:?} corrections {}", f.corrections);
        assert_eq!(f.corrections, 0, "{mode:?}: nothing to correct");
        assert!(g.dh_m.abs() < 0.01, "{mode:?}: dh {}", g.dh_m);
        assert!(g.dV_mps.abs() < 1e-4, "{mode:?}: dV {}", g.dV_mps);
        let pairs = [
            ("h", g.dh_m, u.dh_m),
            ("lon", g.dlon_deg, u.dlon_deg),
            ("lat", g.dlat_deg, u.dlat_deg),
            ("V", g.dV_mps, u.dV_mps),
            ("gamma", g.dgamma_deg, u.dgamma_deg),
            ("chi", g.dchi_deg, u.dchi_deg),
        ];
        for (name, guided, unguided) in pairs {
            // The guided flight flies the reference re-sampled onto each cycle's horizon:
            // equal to the reference but for round-off (measured: gamma 3e-7 relative).
            assert!(
                guided.abs() <= unguided.abs() * (1.0 + 1e-6) + 1e-12,
                "{mode:?} {name}: guided {guided:e} farther than unguided {unguided:e}"
            );
        }
    }
}

/// An initial deflection from the scenario: the plant starts its actuator there and the
/// guidance predicts from it (the state sample carries it). Started at 0 deg, 20 deg/s away
/// from the reference's start, the guided flight still meets every primary condition.
#[test]
fn a_given_initial_deflection_is_flown_and_predicted() {
    let _slot = tests::cpu::lockstep_slot();
    let mut s = Scenario::default();
    s.actuator.initial_alpha_deg = Some(0.0);
    s.actuator.initial_beta_deg = Some(0.0);
    let m = mission(&s).unwrap();
    let f = fly_without_ipc(&s, &m, GuidanceMode::Linear).unwrap();
    eprintln!(
        "initial deflection 0: {:?} corrections {}",
        f.errors, f.corrections
    );
    let verdict = shared_types::verdict::judge(&s, &f.errors);
    for v in verdict.iter().filter(|v| v.priority == Priority::Primary) {
        assert!(v.met, "{v:?}");
    }
    let u = fly_without_ipc(&s, &m, GuidanceMode::Unguided).unwrap();
    assert!(
        u.errors.dh_m.abs() > 10.0 * f.errors.dh_m.abs().max(0.1),
        "starting at 0 deg matters unguided: {:?}",
        u.errors
    );
}

#[test]
fn thrust_plus_5_percent() {
    check(1.05, 1.0);
}

#[test]
fn thrust_minus_10_percent() {
    check(0.90, 1.0);
}

#[test]
fn effectiveness_70_percent() {
    check(1.0, 0.70);
}

/// The guidance predicts with 4 RK4 sub-steps per node segment (settings.rs); its terminal
/// prediction error against a converged integration must stay far below the gate tolerances:
/// at the configured sub-steps, ~1e-5 m and ~4e-6 m/s as settings.rs states, and every
/// condition at least 1e3 below its tolerance (measured: h 1e5, V 2.5e3, gamma 2.7e3, lon
/// 1e5 below). The error falls as the sub-steps grow (RK4: ~1/16 per doubling).
#[test]
fn prediction_substeps_are_accurate_enough() {
    let _slot = tests::cpu::lockstep_slot();
    use guidance::gauss::LgGrid;
    use guidance::predict::{Prediction, PredictionModel, predict};
    use guidance::settings::PmpcSettings;
    use shared_types::scenario::ClockMode;
    let s = Scenario::default();
    let m = mission(&s).unwrap();
    let grid = LgGrid::new(10).unwrap();
    let x0 = s.initial.to_state();
    let mut out = Prediction::with_nodes(10);
    let truth = {
        let model = PredictionModel::unbounded(s.vehicle.nominal(), [1.0, 1.0], 2048);
        predict(&grid, &model, &x0, &m.reference.profile, &mut out).unwrap();
        out.xf
    };
    let configured = PmpcSettings::from_scenario(&s, ClockMode::Lockstep).substeps;
    assert_eq!(configured, 4, "the documented accuracy is for 4 sub-steps");
    let tol = &s.guidance.tolerances;
    // State order: h, lon, lat, V, gamma, chi (SI and rad).
    let tolerance = [
        tol.h_m,
        tol.lon_deg.to_radians(),
        tol.lat_deg.to_radians(),
        tol.v_mps,
        tol.gamma_deg.to_radians(),
        tol.chi_deg.to_radians(),
    ];
    let mut last = [f64::INFINITY; 2];
    for sub in [1, 2, 3, 4, 6, 8, 16] {
        let model = PredictionModel::unbounded(s.vehicle.nominal(), [1.0, 1.0], sub);
        predict(&grid, &model, &x0, &m.reference.profile, &mut out).unwrap();
        let d = out.xf - truth;
        eprintln!(
            "substeps {sub}: dh {:.3e} m dV {:.3e} m/s dgamma {:.3e} deg dlon {:.3e} deg",
            d[0],
            d[3],
            d[4].to_degrees(),
            d[1].to_degrees()
        );
        let now = [d[0].abs(), d[3].abs()];
        assert!(
            now[0] < last[0] && now[1] < last[1],
            "substeps {sub}: the error must fall with more sub-steps: {now:?} after {last:?}"
        );
        last = now;
        if sub == configured {
            assert!(d[0].abs() < 2e-5, "substeps {sub}: dh {:e} m", d[0]);
            assert!(d[3].abs() < 5e-6, "substeps {sub}: dV {:e} m/s", d[3]);
            for (c, t) in tolerance.iter().enumerate() {
                assert!(
                    d[c].abs() < 1e-3 * t,
                    "substeps {sub}: condition {c} error {:e} not 1e3 below its tolerance {t:e}",
                    d[c]
                );
            }
        }
    }
}

#[test]
fn thrust_plus_10_and_15_percent_linear() {
    let _slot = tests::cpu::lockstep_slot();
    check_mode(1.10, 1.0, GuidanceMode::Linear);
    check_mode(1.15, 1.0, GuidanceMode::Linear);
}

/// Table 6's (kc 1.25, kT 1.10), both modes: the flown angle reaches the actuator bound, and
/// late in the burn the profile moves faster than the actuator's rate limit. Two faults
/// would make it miss V by 0.3-4 m/s: effectiveness samples taken at a bound (flown/commanded
/// = bound/commanded biased kc low, hid the saturation and let the command run to 246 deg),
/// and a prediction that ignored the rate limit. This flight catches either.
#[test]
fn more_effectiveness_and_thrust_meets_every_primary_condition() {
    check(1.10, 1.25);
}

/// Every one of the six conditions, the secondary longitude too (`judge` with the gate's
/// tolerances: 1e-5 deg), met by both modes.
fn check_all_six(k_t: f64, kc: f64, mode: GuidanceMode) -> tests::Flight {
    let s = scenario(k_t, kc);
    let m = mission(&s).unwrap();
    let f = fly_without_ipc(&s, &m, mode).unwrap();
    let verdict = shared_types::verdict::judge(&s, &f.errors);
    let unmet: Vec<_> = verdict.iter().filter(|v| !v.met).collect();
    assert!(
        unmet.is_empty(),
        "kT {k_t} kc {kc} {mode:?}: {unmet:?} ({:?})",
        f.errors
    );
    f
}

/// Table 5's kc = 1.10 and 1.30, both modes, all six conditions. An effectiveness estimate
/// that took the first measurement (t = 0, where the actuator has flown no command yet:
/// flown/commanded = 0, clamped to 0.2) would keep alpha's estimate at 0.6 for the rest of
/// the flight and leave the longitude at 0.010-0.020 deg.
#[test]
fn more_effectiveness_meets_every_condition_longitude_too() {
    let _slot = tests::cpu::lockstep_slot();
    for kc in [1.10, 1.30] {
        check_all_six(1.0, kc, GuidanceMode::Linear);
        check_all_six(1.0, kc, GuidanceMode::Qp);
    }
}

/// Table 4's kT = 1.10 in linear mode, all six conditions: the longitude needs alpha along
/// its 60 deg bound late in the burn, and the linear correction (no bounds) reaches it only
/// because its secondary step pins the command values that would cross half a degree inside
/// the bound (`guidance::bound_checks`). Before, such steps were refused whole and the
/// longitude stayed at 0.12 deg. Checked too: the pins were needed (7 pinned cycles at the
/// default pace of twelve pursuit corrections a cycle, more than ten at one).
#[test]
fn more_thrust_meets_longitude_in_linear_mode_by_pinning_at_the_bounds() {
    let _slot = tests::cpu::lockstep_slot();
    let f = check_all_six(1.10, 1.0, GuidanceMode::Linear);
    assert!(f.pinned_cycles > 0, "pinned in {} cycles", f.pinned_cycles);
    let qp = check_all_six(1.10, 1.0, GuidanceMode::Qp);
    assert_eq!(qp.pinned_cycles, 0);
}

/// Table 4's kT = 1.15, both modes, all six conditions; and why the linear flight needs
/// `guidance.secondary_drift`: with the gate as the ceiling of the primary misses a secondary
/// step may leave (drift 1, the rule before), the curvature of each 1 deg secondary step
/// moved the primary misses to ~2 gate tolerances, so the steps were halved or refused and
/// the longitude stopped at 0.056 deg. That is at one pursuit correction a cycle (10 a
/// second at 10 Hz); at the default 120 a second the halved steps add up and drift 1 meets
/// the longitude too, so the check flies the slower pace.
#[test]
fn most_thrust_meets_longitude_in_both_modes_with_primary_drift_allowed() {
    let _slot = tests::cpu::lockstep_slot();
    check_all_six(1.15, 1.0, GuidanceMode::Linear);
    check_all_six(1.15, 1.0, GuidanceMode::Qp);
    let mut s = scenario(1.15, 1.0);
    s.guidance.secondary_drift = 1.0;
    s.guidance.secondary_corrections_per_s = 10.0;
    s.validate().unwrap();
    let m = mission(&s).unwrap();
    let f = fly_without_ipc(&s, &m, GuidanceMode::Linear).unwrap();
    assert!(
        f.errors.dlon_deg.abs() > 1e-3,
        "drift 1: dlon {} deg",
        f.errors.dlon_deg
    );
}

/// With less thrust the longitude is out of reach (docs/math.md §1). Its secondary steps then
/// gain nothing in the nonlinear prediction; taken anyway they would correct in nearly every
/// cycle (512 corrections in 532 cycles at kT 0.90), which in QP mode moves beta by up to
/// the actuator's rate limit from tick to tick. A secondary step without gain stalls the
/// pursuit, and the gate keeps the profile while the primary misses are inside it: few
/// corrections, every primary condition still met.
#[test]
fn an_unreachable_longitude_does_not_make_every_cycle_correct() {
    let _slot = tests::cpu::lockstep_slot();
    for mode in [GuidanceMode::Linear, GuidanceMode::Qp] {
        let s = scenario(0.90, 1.0);
        let m = mission(&s).unwrap();
        let f = fly_without_ipc(&s, &m, mode).unwrap();
        let verdict = shared_types::verdict::judge(&s, &f.errors);
        for v in verdict.iter().filter(|v| v.priority == Priority::Primary) {
            assert!(v.met, "{mode:?}: {v:?}");
        }
        assert!(
            f.corrections < 50,
            "{mode:?}: {} corrections ({:?})",
            f.corrections,
            f.errors
        );
    }
}

/// With no bound active the QP correction is the linear one, so the
/// two modes fly the same flight. "No bound active" needs two things here: actuator bounds
/// widened to +-90 deg and 1000 deg/s, and no secondary condition (an unreachable longitude
/// pursued by least squares drives the full step into whatever bound there is, so with it a
/// bound is active in nearly every cycle and the modes part). Checked: no QP of the flight
/// had an inequality row active; every terminal error agrees to 1e-6 of the unguided error
/// of the same condition (the size of what the guidance corrected); the cut-off time to 1e-6
/// relative. Measured: 1e-9 and 1e-11.
#[test]
fn with_no_bound_active_qp_and_linear_fly_the_same_flight() {
    let _slot = tests::cpu::lockstep_slot();
    for k_t in [0.90, 1.05] {
        let mut s = scenario(k_t, 1.0);
        s.actuator.alpha_min_deg = -90.0;
        s.actuator.alpha_max_deg = 90.0;
        s.actuator.beta_min_deg = -90.0;
        s.actuator.beta_max_deg = 90.0;
        s.actuator.rate_max_dps = 1000.0;
        s.guidance.secondary.clear();
        s.validate().unwrap();
        let m = mission(&s).unwrap();
        let unguided = fly_without_ipc(&s, &m, GuidanceMode::Unguided).unwrap();
        let lin = fly_without_ipc(&s, &m, GuidanceMode::Linear).unwrap();
        let qp = fly_without_ipc(&s, &m, GuidanceMode::Qp).unwrap();
        assert_eq!(
            qp.qp_active_cycles, 0,
            "kT {k_t}: a bound was active in {} cycles",
            qp.qp_active_cycles
        );
        let e = |f: &tests::Flight| {
            let x = &f.errors;
            [
                x.dh_m,
                x.dlon_deg,
                x.dlat_deg,
                x.dV_mps,
                x.dgamma_deg,
                x.dchi_deg,
            ]
        };
        let (el, eq, eu) = (e(&lin), e(&qp), e(&unguided));
        for c in 0..6 {
            let rel = (el[c] - eq[c]).abs() / eu[c].abs();
            eprintln!(
                "kT {k_t} condition {c}: linear {:+.6e} qp {:+.6e} unguided {:+.3e} -> {rel:.2e} of unguided",
                el[c], eq[c], eu[c]
            );
            assert!(
                rel <= 1e-6,
                "kT {k_t} condition {c}: {rel:.2e} of the unguided error"
            );
        }
        let dt = (lin.cutoff_s - qp.cutoff_s).abs() / lin.cutoff_s;
        eprintln!(
            "kT {k_t} cut-off linear {} qp {} ({dt:.2e} relative)",
            lin.cutoff_s, qp.cutoff_s
        );
        assert!(dt <= 1e-6, "kT {k_t}: cut-off differs by {dt:.2e}");
    }
}
