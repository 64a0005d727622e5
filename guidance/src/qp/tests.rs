use super::*;
use crate::correction::solve_condensed;
use crate::gauss::LgGrid;
use crate::profile::ControlProfile;

const N: usize = 10;
const DEG: f64 = std::f64::consts::PI / 180.0;
/// Scaled misses whose linear step is a realistic correction (peak |U + dU| ~ 25 deg).
const DPSI: [f64; NC] = [0.016, -0.006, 0.004, 0.03, -0.014, 0.008];

/// The problem of the correction tests: Table 3 initial state, a smooth profile, predicted,
/// linearised, and its sensitivity.
struct Setup {
    grid: LgGrid,
    profile: ControlProfile,
    node_t: Vec<f64>,
    t_ref: f64,
    g: DMatrix<f64>,
}

/// Angles within +-8 degrees and rates within 1 degree/s: bounds that the linear step of
/// [`setup`]'s problem for [`DPSI`] does not meet.
fn tight_bounds() -> QpBounds {
    QpBounds {
        u_min: [-8.0 * DEG, -8.0 * DEG],
        u_max: [8.0 * DEG, 8.0 * DEG],
        rate_max_rps: DEG,
        ..QpBounds::default()
    }
}

fn setup() -> Setup {
    let (base, ws) = crate::correction::tests::sensitized(N);
    let node_t = base.profile.node_times(&base.grid);
    Setup {
        t_ref: base.scaling.t_ref_s,
        grid: base.grid,
        profile: base.profile,
        node_t,
        g: ws.g,
    }
}

/// The result of one QP on a fresh solver.
#[derive(Debug, Clone, PartialEq)]
struct QpStep {
    z: DVector<f64>,
    slack: Vec<f64>,
    iterations: u32,
    status: String,
    active_bounds: usize,
}

/// `p` on a fresh workspace (a new Clarabel solver).
fn solve_qp(p: &QpProblem) -> Result<QpStep, GuidanceError> {
    let mut ws = QpWorkspace::new();
    let out = ws.solve(p)?;
    Ok(QpStep {
        z: ws.z,
        slack: ws.slack,
        iterations: out.iterations,
        status: format!("{:?}", out.status),
        active_bounds: out.active_bounds,
    })
}

/// The problem on the setup's profile, node times and time scale, without end rows.
fn problem<'a>(
    s: &'a Setup,
    spec: &'a CorrectionSpec,
    g_all: &'a DMatrix<f64>,
    w: &'a DVector<f64>,
    z0: &'a DVector<f64>,
    dpsi: &'a [f64; NC],
    bounds: &'a QpBounds,
) -> QpProblem<'a> {
    QpProblem {
        spec,
        g_all,
        w,
        z0,
        dpsi,
        u: &s.profile.u,
        node_t_s: &s.node_t,
        t_ref_s: s.t_ref,
        bounds,
        ends: None,
    }
}

/// The horizon-end rows of the setup's profile.
fn ends_of(s: &Setup) -> QpEnds {
    QpEnds::of(&s.grid, s.profile.t0_s, s.profile.tf_s)
}

fn total_effort_all_six() -> CorrectionSpec {
    CorrectionSpec {
        primary: vec![0, 1, 2, 3, 4, 5],
        secondary: vec![],
        secondary_weight: 0.0,
        effort_e: 1.0,
        free_tf: true,
        dtf_weight: 0.01,
    }
}

fn primary_secondary() -> CorrectionSpec {
    CorrectionSpec {
        primary: vec![0, 2, 3, 4, 5],
        secondary: vec![1],
        secondary_weight: 100.0,
        effort_e: 1.0,
        free_tf: true,
        dtf_weight: 0.01,
    }
}

/// Both steps of one problem: the linear solve and the QP.
fn both(
    s: &Setup,
    spec: &CorrectionSpec,
    dpsi: &[f64; NC],
    bounds: &QpBounds,
) -> (DVector<f64>, Result<QpStep, GuidanceError>) {
    let (w, z0) = spec.weights(&s.grid, &s.profile.u, s.t_ref);
    let zc = solve_condensed(spec, &s.g, &w, &z0, dpsi).unwrap();
    let qp = solve_qp(&problem(s, spec, &s.g, &w, &z0, dpsi, bounds));
    (zc, qp)
}

/// Peak |U + dU| per axis, peak rate per axis (rad/s) and |dtf| (s) of a step.
fn extent(s: &Setup, z: &DVector<f64>) -> ([f64; 2], [f64; 2], f64) {
    let new = |k: usize, c: usize| s.profile.u[k][c] + z[NU * k + c];
    let mut peak = [0.0_f64; 2];
    let mut rate = [0.0_f64; 2];
    for c in 0..NU {
        for k in 0..N {
            peak[c] = peak[c].max(new(k, c).abs());
        }
        for k in 0..N - 1 {
            let r = (new(k + 1, c) - new(k, c)).abs() / (s.node_t[k + 1] - s.node_t[k]);
            rate[c] = rate[c].max(r);
        }
    }
    (peak, rate, (z[NU * N] * s.t_ref).abs())
}

/// From a profile inside its bounds, an active bound is never crossed: every node value
/// of U + dU stays inside, while the unbounded linear step of the same problem crosses it.
#[test]
fn from_a_profile_inside_the_bounds_the_qp_never_commands_beyond_them() {
    let s = setup();
    let (start, _, _) = extent(&s, &DVector::zeros(NU * N + 1));
    let bounds = QpBounds {
        u_min: [-20.0 * DEG, -20.0 * DEG],
        u_max: [20.0 * DEG, 20.0 * DEG],
        rate_max_rps: 20.0 * DEG,
        dtf_max_s: 10.0,
        ..QpBounds::default()
    };
    assert!(
        start[0] < bounds.u_max[0] && start[1] < bounds.u_max[1],
        "{start:?}"
    );
    let big = DPSI.map(|v| 20.0 * v);
    for spec in [total_effort_all_six(), primary_secondary()] {
        let (zc, qp) = both(&s, &spec, &big, &bounds);
        let (peak_lin, _, _) = extent(&s, &zc);
        assert!(
            peak_lin[0] > bounds.u_max[0],
            "the linear step must cross: {peak_lin:?}"
        );
        let qp = qp.unwrap();
        assert!(qp.active_bounds > 0);
        for k in 0..N {
            for c in 0..NU {
                let v = s.profile.u[k][c] + qp.z[NU * k + c];
                assert!(
                    v >= bounds.u_min[c] - 1e-8 && v <= bounds.u_max[c] + 1e-8,
                    "node {k} axis {c}: {} deg",
                    v / DEG
                );
            }
        }
    }
}

#[test]
fn with_no_bound_active_the_qp_reproduces_the_linear_solve() {
    let s = setup();
    for spec in [total_effort_all_six(), primary_secondary()] {
        // The scenario's bounds (+-30 deg, 20 deg/s, 10 s) and the default slack weight.
        let bounds = QpBounds {
            time_limit_s: f64::INFINITY,
            ..QpBounds::default()
        };
        let (zc, qp) = both(&s, &spec, &DPSI, &bounds);
        let qp = qp.unwrap();
        let (peak, rate, dtf) = extent(&s, &zc);
        // A real step, inside the bounds.
        assert!(
            peak[0] > 20.0 * DEG && peak[0] < 28.0 * DEG,
            "peak alpha {}",
            peak[0] / DEG
        );
        assert!(
            rate[0].max(rate[1]) < 10.0 * DEG && dtf < 1.0,
            "{rate:?} {dtf}"
        );
        assert_eq!(qp.active_bounds, 0);
        assert_eq!(qp.status, "Solved");
        let rel = (&zc - &qp.z).norm() / zc.norm();
        eprintln!(
            "primary {:?}: |z| {:.3}, QP vs linear {rel:.2e}, max |slack| {:.2e}, {} iterations",
            spec.primary,
            zc.norm(),
            qp.slack.iter().fold(0.0_f64, |m, v| m.max(v.abs())),
            qp.iterations
        );
        assert!(rel < 1e-6, "relative difference {rel:e}");
        assert_eq!(qp.slack.len(), spec.primary.len());
        assert!(qp.slack.iter().all(|v| v.abs() < 1e-7), "{:?}", qp.slack);
        assert!(qp.iterations > 0 && qp.iterations <= bounds.max_iter);
    }
}

/// The linear step is taken as the QP's answer exactly when it meets every row: with the
/// scenario's bounds it does (no Clarabel iteration, the Clarabel answer to 1e-6), with
/// tight bounds it does not, and the answer is then Clarabel's, as without it.
#[test]
fn the_linear_step_is_the_answer_only_when_it_meets_every_row() {
    let s = setup();
    let tight = QpBounds {
        time_limit_s: f64::INFINITY,
        ..tight_bounds()
    };
    let loose = QpBounds {
        time_limit_s: f64::INFINITY,
        ..QpBounds::default()
    };
    for spec in [total_effort_all_six(), primary_secondary()] {
        let (w, z0) = spec.weights(&s.grid, &s.profile.u, s.t_ref);
        let zc = solve_condensed(&spec, &s.g, &w, &z0, &DPSI).unwrap();
        for (b, takes_linear) in [(&loose, true), (&tight, false)] {
            let p = problem(&s, &spec, &s.g, &w, &z0, &DPSI, b);
            let fresh = solve_qp(&p).unwrap();
            let mut ws = QpWorkspace::new();
            let out = ws.solve_from(&p, Some(&zc)).unwrap();
            assert_eq!(out.linear, takes_linear, "{:?}", spec.primary);
            let rel = (ws.z() - &fresh.z).norm() / fresh.z.norm();
            assert!(rel < 1e-6, "{:?}: {rel:e}", spec.primary);
            if takes_linear {
                assert_eq!((out.iterations, out.active_bounds), (0, 0));
                assert!(
                    ws.slack().iter().all(|v| v.abs() < 1e-9),
                    "{:?}",
                    ws.slack()
                );
                assert_eq!(ws.builds(), 0);
            } else {
                assert!(out.iterations > 0 && out.active_bounds > 0);
                assert_eq!(out.active_bounds, fresh.active_bounds);
            }
        }
    }
}

/// The secondary term as slacked rows (sparse `P`) and as `sigma G_s'G_s` in `P` (dense) is
/// the same problem: the same step to 1e-6, with bounds active or not.
#[test]
fn the_sparse_and_the_dense_secondary_term_give_the_same_step() {
    let s = setup();
    let spec = primary_secondary();
    let (w, z0) = spec.weights(&s.grid, &s.profile.u, s.t_ref);
    let dense = QpSolverSettings {
        sparse_secondary: false,
        ..QpSolverSettings::default()
    };
    for umax in [30.0 * DEG, 8.0 * DEG] {
        let b = QpBounds {
            u_min: [-umax, -umax],
            u_max: [umax, umax],
            time_limit_s: f64::INFINITY,
            ..QpBounds::default()
        };
        let p = problem(&s, &spec, &s.g, &w, &z0, &DPSI, &b);
        let mut sparse_ws = QpWorkspace::new();
        let a = sparse_ws.solve(&p).unwrap();
        let mut dense_ws = QpWorkspace::new();
        dense_ws.set_solver_settings(dense);
        let d = dense_ws.solve(&p).unwrap();
        let rel = (sparse_ws.z() - dense_ws.z()).norm() / dense_ws.z().norm();
        eprintln!(
            "umax {} deg: sparse {} / dense {} iterations, {rel:.1e}",
            umax / DEG,
            a.iterations,
            d.iterations
        );
        assert!(rel < 1e-6, "umax {}: {rel:e}", umax / DEG);
        assert_eq!(a.active_bounds, d.active_bounds);
        assert_eq!(sparse_ws.slack().len(), spec.primary.len());
    }
}

/// The horizon-end values as auxiliary unknowns and the dense end rows are the same
/// problem: the same step to 1e-6 and the same active rows, whether the linear step is
/// taken or end rows bind; every extrapolated end of the new profile is inside its bound
/// (or no worse than now), and some end bound does bind.
#[test]
fn end_unknowns_and_dense_end_rows_give_the_same_step() {
    let s = setup();
    let ends = ends_of(&s);
    let dense = QpSolverSettings {
        end_unknowns: false,
        ..QpSolverSettings::default()
    };
    let (mut linear_taken, mut ends_on_bound) = (0, 0);
    for spec in [total_effort_all_six(), primary_secondary()] {
        let (w, z0) = spec.weights(&s.grid, &s.profile.u, s.t_ref);
        let zc = solve_condensed(&spec, &s.g, &w, &z0, &DPSI).unwrap();
        for umax in [30.0 * DEG, 12.0 * DEG, 8.0 * DEG] {
            let b = QpBounds {
                u_min: [-umax, -umax],
                u_max: [umax, umax],
                time_limit_s: f64::INFINITY,
                ..QpBounds::default()
            };
            let p = QpProblem {
                ends: Some(&ends),
                ..problem(&s, &spec, &s.g, &w, &z0, &DPSI, &b)
            };
            let mut aux_ws = QpWorkspace::new();
            let a = aux_ws.solve_from(&p, Some(&zc)).unwrap();
            let mut dense_ws = QpWorkspace::new();
            dense_ws.set_solver_settings(dense);
            let d = dense_ws.solve_from(&p, Some(&zc)).unwrap();
            let rel = (aux_ws.z() - dense_ws.z()).norm() / dense_ws.z().norm();
            eprintln!(
                "{:?} umax {} deg: linear {} / {}, {} / {} iterations, active {} / {}, {rel:.1e}",
                spec.primary,
                umax / DEG,
                a.linear,
                d.linear,
                a.iterations,
                d.iterations,
                a.active_bounds,
                d.active_bounds
            );
            assert!(
                rel < 1e-6,
                "{:?} umax {}: {rel:e}",
                spec.primary,
                umax / DEG
            );
            assert_eq!((a.linear, a.active_bounds), (d.linear, d.active_bounds));
            assert_eq!(aux_ws.slack().len(), spec.primary.len());
            linear_taken += usize::from(a.linear);
            for c in 0..NU {
                let at = |wts: &[f64], z: &DVector<f64>| -> f64 {
                    (0..N)
                        .map(|k| wts[k] * (s.profile.u[k][c] + z[NU * k + c]))
                        .sum()
                };
                let zero = DVector::zeros(aux_ws.z().len());
                for wts in [&ends.w_end, &ends.w_start] {
                    let (v, now) = (at(wts, aux_ws.z()), at(wts, &zero));
                    assert!(
                        v.abs() <= umax.max(now.abs()) + 1e-8,
                        "axis {c}: end {} deg, now {} deg",
                        v / DEG,
                        now / DEG
                    );
                    ends_on_bound += usize::from(v.abs() > umax - ACTIVE_TOL);
                }
            }
        }
    }
    assert!(
        linear_taken > 0 && ends_on_bound > 0,
        "{linear_taken} {ends_on_bound}"
    );
    // A reused workspace with end rows: one setup for the pattern, the fresh answers.
    let spec = primary_secondary();
    let (w, z0) = spec.weights(&s.grid, &s.profile.u, s.t_ref);
    let b = QpBounds {
        u_min: [-8.0 * DEG, -8.0 * DEG],
        u_max: [8.0 * DEG, 8.0 * DEG],
        time_limit_s: f64::INFINITY,
        ..QpBounds::default()
    };
    let mut ws = QpWorkspace::new();
    for scale in [1.0, 0.5, 2.0] {
        let d = DPSI.map(|v| v * scale);
        let p = QpProblem {
            ends: Some(&ends),
            ..problem(&s, &spec, &s.g, &w, &z0, &d, &b)
        };
        let out = ws.solve(&p).unwrap();
        let fresh = solve_qp(&p).unwrap();
        let rel = (ws.z() - &fresh.z).norm() / fresh.z.norm();
        assert!(rel < 1e-6, "scale {scale}: {rel:e}");
        assert!(out.active_bounds > 0 && out.active_bounds == fresh.active_bounds);
    }
    assert_eq!(ws.builds(), 1);
}

#[test]
fn the_slack_error_falls_as_one_over_the_slack_weight() {
    let s = setup();
    let spec = total_effort_all_six();
    let rel = |rho: f64| {
        let bounds = QpBounds {
            slack_weight: rho,
            ..QpBounds::default()
        };
        let (zc, qp) = both(&s, &spec, &DPSI, &bounds);
        (&zc - &qp.unwrap().z).norm() / zc.norm()
    };
    let (r6, r8) = (rel(1e6), rel(1e8));
    // The penalty error is ~ (S rho)^-1: 100 times smaller for a 100 times larger weight.
    assert!(r6 > 1e-6 && (r6 / r8 - 100.0).abs() < 5.0, "{r6:e} {r8:e}");
}

#[test]
fn fixed_final_time_without_primary_conditions_matches_the_linear_solve() {
    // No equality rows at all (no ZeroCone), no dtf column: the secondary-only problem.
    let s = setup();
    let spec = CorrectionSpec {
        primary: vec![],
        secondary: vec![0, 2, 3, 4],
        secondary_weight: 50.0,
        effort_e: 0.0,
        free_tf: false,
        dtf_weight: 0.01,
    };
    let (zc, qp) = both(&s, &spec, &DPSI, &QpBounds::default());
    let qp = qp.unwrap();
    assert_eq!(qp.z.len(), NU * N);
    assert!(qp.slack.is_empty());
    assert_eq!(qp.active_bounds, 0);
    let rel = (&zc - &qp.z).norm() / zc.norm();
    assert!(
        zc.norm() > 0.01 && rel < 1e-7,
        "|z| {} rel {rel:e}",
        zc.norm()
    );
}

#[test]
fn tight_bounds_hold_at_every_node_and_between_nodes() {
    let s = setup();
    let bounds = QpBounds {
        dtf_max_s: 0.02,
        ..tight_bounds()
    };
    for spec in [total_effort_all_six(), primary_secondary()] {
        let (zc, qp) = both(&s, &spec, &DPSI, &bounds);
        // The linear step breaks every kind of bound (and the current profile already
        // breaks the node bound: alpha starts at 17 deg).
        let (peak, rate, dtf) = extent(&s, &zc);
        assert!(peak[0] > 20.0 * DEG, "{}", peak[0] / DEG);
        assert!(rate[0] > 4.0 * bounds.rate_max_rps, "{}", rate[0] / DEG);
        assert!(dtf > 2.0 * bounds.dtf_max_s, "{dtf}");
        assert!(s.profile.u[0][0] > 16.0 * DEG);
        let qp = qp.unwrap();
        let z = &qp.z;
        let new = |k: usize, c: usize| s.profile.u[k][c] + z[NU * k + c];
        let (mut at_node, mut at_rate) = (0, 0);
        // A bound the current profile already breaks is held at "no worse than now".
        for c in 0..NU {
            for k in 0..N {
                let v = new(k, c);
                let (lo, hi) = (
                    bounds.u_min[c].min(s.profile.u[k][c]),
                    bounds.u_max[c].max(s.profile.u[k][c]),
                );
                assert!(
                    v >= lo - 1e-8 && v <= hi + 1e-8,
                    "node {k} axis {c}: {} deg",
                    v / DEG
                );
                at_node += usize::from(hi - v < ACTIVE_TOL || v - lo < ACTIVE_TOL);
            }
            for k in 0..N - 1 {
                let now = (s.profile.u[k + 1][c] - s.profile.u[k][c]).abs();
                let lim = (bounds.rate_max_rps * (s.node_t[k + 1] - s.node_t[k])).max(now);
                let d = (new(k + 1, c) - new(k, c)).abs();
                assert!(d <= lim + 1e-8, "pair {k} axis {c}: {d} > {lim}");
                at_rate += usize::from(lim - d < ACTIVE_TOL);
            }
        }
        let dtf_qp = z[NU * N] * s.t_ref;
        assert!(dtf_qp.abs() <= bounds.dtf_max_s + 1e-8, "dtf {dtf_qp}");
        let at_dtf = usize::from(bounds.dtf_max_s - dtf_qp.abs() < ACTIVE_TOL * s.t_ref);
        eprintln!(
            "primary {:?}: active {} (node {at_node}, rate {at_rate}, dtf {at_dtf}), slack {:?}, {} iterations",
            spec.primary, qp.active_bounds, qp.slack, qp.iterations
        );
        assert!(
            at_node > 0 && at_rate > 0,
            "node {at_node} rate {at_rate} dtf {at_dtf}"
        );
        assert_eq!(qp.active_bounds, at_node + at_rate + at_dtf);
        // The conditions cannot all be met inside these bounds: the slack takes the rest.
        assert!(qp.slack.iter().any(|v| v.abs() > 1e-4), "{:?}", qp.slack);
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let s = setup();
    let spec = total_effort_all_six();
    let (w, z0) = spec.weights(&s.grid, &s.profile.u, s.t_ref);
    let ok = QpBounds::default();
    let call = |dpsi: &[f64; NC], u: &[[f64; 2]], t: &[f64], b: &QpBounds, w: &DVector<f64>| {
        solve_qp(&QpProblem {
            u,
            node_t_s: t,
            ..problem(&s, &spec, &s.g, w, &z0, dpsi, b)
        })
    };
    let setup_err = |r: Result<QpStep, GuidanceError>| match r {
        Err(GuidanceError::QpSetup(msg)) => msg,
        other => panic!("expected QpSetup, got {other:?}"),
    };
    assert!(call(&DPSI, &s.profile.u, &s.node_t, &ok, &w).is_ok());
    let mut nan = DPSI;
    nan[3] = f64::NAN;
    assert!(setup_err(call(&nan, &s.profile.u, &s.node_t, &ok, &w)).contains("dpsi"));
    let mut u_bad = s.profile.u.clone();
    u_bad[4][1] = f64::INFINITY;
    assert!(setup_err(call(&DPSI, &u_bad, &s.node_t, &ok, &w)).contains("profile"));
    let crossed = QpBounds {
        u_min: [0.2, -0.1],
        u_max: [0.1, 0.1],
        ..ok
    };
    assert!(setup_err(call(&DPSI, &s.profile.u, &s.node_t, &crossed, &w)).contains("u_min[0]"));
    assert!(
        setup_err(call(&DPSI, &s.profile.u, &s.node_t[..N - 1], &ok, &w)).contains("node times")
    );
    assert!(setup_err(call(&DPSI, &s.profile.u[..N - 1], &s.node_t, &ok, &w)).contains("expected"));
    let short_w = DVector::from_column_slice(&w.as_slice()[..NU * N]);
    assert!(setup_err(call(&DPSI, &s.profile.u, &s.node_t, &ok, &short_w)).contains("weights"));
    let mut reversed = s.node_t.clone();
    reversed.swap(2, 3);
    assert!(setup_err(call(&DPSI, &s.profile.u, &reversed, &ok, &w)).contains("increasing"));
    for bad in [
        QpBounds {
            rate_max_rps: 0.0,
            ..ok
        },
        QpBounds {
            dtf_max_s: -1.0,
            ..ok
        },
        QpBounds {
            slack_weight: f64::NAN,
            ..ok
        },
        QpBounds {
            time_limit_s: 0.0,
            ..ok
        },
        QpBounds { max_iter: 0, ..ok },
    ] {
        setup_err(call(&DPSI, &s.profile.u, &s.node_t, &bad, &w));
    }
    let wrong_index = CorrectionSpec {
        primary: vec![0, 6],
        ..spec.clone()
    };
    let r = solve_qp(&problem(&s, &wrong_index, &s.g, &w, &z0, &DPSI, &ok));
    assert!(setup_err(r).contains("index 6"));
    let g_small = s.g.columns(0, NU * N - 1).into_owned();
    let r = solve_qp(&problem(&s, &spec, &g_small, &w, &z0, &DPSI, &ok));
    assert!(setup_err(r).contains("sensitivity"));
}

#[test]
fn forced_limits_give_the_status_error() {
    let s = setup();
    let spec = total_effort_all_six();
    let one_iter = QpBounds {
        max_iter: 1,
        ..QpBounds::default()
    };
    match both(&s, &spec, &DPSI, &one_iter).1 {
        Err(GuidanceError::QpStatus { status, time_limit }) => {
            assert_eq!(status, "MaxIterations");
            assert!(!time_limit);
        }
        other => panic!("max_iter = 1: {other:?}"),
    }
    // Clarabel's clock includes the setup, so 1 ns has always run out at the first check.
    let no_time = QpBounds {
        time_limit_s: 1e-9,
        ..QpBounds::default()
    };
    match both(&s, &spec, &DPSI, &no_time).1 {
        Err(GuidanceError::QpStatus { status, time_limit }) => {
            assert_eq!(status, "MaxTime");
            assert!(time_limit);
        }
        other => panic!("time_limit_s = 1e-9: {other:?}"),
    }
}

/// Rows that cannot all hold: Clarabel ends `PrimalInfeasible`, which is the typed status
/// error (not a time limit), and the cycle's fallback reason for it is `SolverStatus`.
/// The correction QP itself is always feasible (its slacks meet the equalities and every
/// bound row's room is at least 0), so the infeasible rows are put into the workspace
/// directly: one unknown `x` with the equality row `x = 1` and the bound row `x <= 0`.
#[test]
fn an_infeasible_problem_is_the_status_error_and_a_solver_status_fallback() {
    let mut ws = QpWorkspace::new();
    ws.p = CscMatrix::new(1, 1, vec![0, 1], vec![0], vec![1.0]);
    ws.q = vec![0.0];
    ws.a = CscMatrix::new(2, 1, vec![0, 2], vec![0, 1], vec![1.0, 1.0]);
    ws.b = vec![1.0, 0.0];
    let pattern = QpPattern {
        n: 1,
        np: 1,
        ns: 0,
        secondary: false,
        free_tf: false,
        ends: false,
        end_unknowns: false,
    };
    let limits = QpLimits {
        time_limit_s: f64::INFINITY,
        max_iter: 50,
    };
    let status = ws.solve_filled(pattern, limits, None).unwrap();
    assert_eq!(status, SolverStatus::PrimalInfeasible);
    let err = check_status(status).unwrap_err();
    match &err {
        GuidanceError::QpStatus { status, time_limit } => {
            assert_eq!(status, "PrimalInfeasible");
            assert!(!time_limit);
        }
        other => panic!("expected QpStatus, got {other:?}"),
    }
    assert_eq!(
        crate::pmpc::fallback_reason(&err),
        shared_types::messages::FallbackReason::SolverStatus
    );
    // The same rows made feasible (x <= 2) solve, to x = 1.
    ws.b = vec![1.0, 2.0];
    let status = ws.solve_filled(pattern, limits, None).unwrap();
    assert!(check_status(status).is_ok(), "{status:?}");
    let x = ws.solver.as_ref().unwrap().solution.x[0];
    assert!((x - 1.0).abs() < 1e-6, "{x}");
}

/// A reused workspace solves each new problem as a fresh solver does: a sequence of misses,
/// bounds (none active to tight), limits and exact zeros in the data, with one setup per
/// sparsity pattern.
#[test]
fn a_reused_workspace_matches_fresh_solves_and_sets_up_once_per_pattern() {
    let s = setup();
    let loose = QpBounds::default();
    let tight = QpBounds {
        dtf_max_s: 0.02,
        max_iter: 60,
        ..tight_bounds()
    };
    // A sensitivity with exact zeros where the test problem has none: their slots must
    // stay in the pattern for the in-place update.
    let mut g_zeros = s.g.clone();
    for j in (0..g_zeros.ncols()).step_by(3) {
        g_zeros[(1, j)] = 0.0;
        g_zeros[(4, j)] = 0.0;
    }
    let mut ws = QpWorkspace::new();
    let mut builds = 0;
    for spec in [total_effort_all_six(), primary_secondary()] {
        let (w, z0) = spec.weights(&s.grid, &s.profile.u, s.t_ref);
        let mut w_zero = w.clone();
        w_zero[3] = 0.0;
        let cases: [(&DMatrix<f64>, &DVector<f64>, f64, &QpBounds); 5] = [
            (&s.g, &w, 1.0, &loose),
            (&s.g, &w, -3.0, &tight),
            (&g_zeros, &w, 0.5, &loose),
            (&s.g, &w_zero, 2.0, &tight),
            (&s.g, &w, 1e-3, &loose),
        ];
        for (g, w, scale, b) in cases {
            let d = DPSI.map(|v| v * scale);
            let fresh = solve_qp(&problem(&s, &spec, g, w, &z0, &d, b)).unwrap();
            let out = ws.solve(&problem(&s, &spec, g, w, &z0, &d, b)).unwrap();
            let rel = (ws.z() - &fresh.z).norm() / fresh.z.norm();
            assert!(rel < 1e-6, "{:?} scale {scale}: {rel:e}", spec.primary);
            assert_eq!(ws.slack().len(), fresh.slack.len());
            for (a, f) in ws.slack().iter().zip(&fresh.slack) {
                assert!((a - f).abs() < 1e-6 * (1.0 + f.abs()), "{a} {f}");
            }
            assert_eq!(out.active_bounds, fresh.active_bounds);
        }
        builds += 1;
        assert_eq!(ws.builds(), builds, "one setup for {:?}", spec.primary);
    }
}

/// Solves the test problem for every combination of spec, miss scale (times [`DPSI`], in
/// three sign patterns) and bounds; returns the worst iteration count. With `reuse`, one
/// workspace per spec solves all its problems (the guidance's way: Clarabel keeps the
/// equilibration of the first problem), otherwise each has a fresh solver. With
/// `with_ends`, the problems have the horizon-end rows, in the form of those settings.
fn sweep(
    scales: &[f64],
    slack_weight: f64,
    reuse: bool,
    with_ends: Option<QpSolverSettings>,
) -> u32 {
    let s = setup();
    let ends = ends_of(&s);
    let tuning = with_ends.unwrap_or_default();
    let specs = [
        total_effort_all_six(),
        primary_secondary(),
        CorrectionSpec {
            primary: vec![0, 2, 4, 5],
            secondary: vec![1, 3],
            secondary_weight: 10.0,
            effort_e: 0.0,
            free_tf: false,
            dtf_weight: 0.01,
        },
    ];
    let mut worst = 0;
    for spec in &specs {
        let (w, z0) = spec.weights(&s.grid, &s.profile.u, s.t_ref);
        let mut ws = QpWorkspace::new();
        ws.set_solver_settings(tuning);
        for &scale in scales {
            for flip in 0..3 {
                let mut d = DPSI;
                for (i, v) in d.iter_mut().enumerate() {
                    *v *= if (i + flip) % 3 == 0 { -scale } else { scale };
                }
                for (umax, rate, dtf) in [
                    (3.0, 10.0, 1e3),
                    (30.0 * DEG, 20.0 * DEG, 10.0),
                    (20.0 * DEG, 5.0 * DEG, 2.0),
                    (8.0 * DEG, 2.0 * DEG, 0.5),
                    (0.1, 0.5 * DEG, 0.01),
                ] {
                    let b = QpBounds {
                        u_min: [-umax, -umax],
                        u_max: [umax, umax],
                        rate_max_rps: rate,
                        dtf_max_s: dtf,
                        slack_weight,
                        time_limit_s: f64::INFINITY,
                        max_iter: 500,
                    };
                    let p = QpProblem {
                        ends: with_ends.map(|_| &ends),
                        ..problem(&s, spec, &s.g, &w, &z0, &d, &b)
                    };
                    let r = if reuse {
                        ws.solve(&p).map(|o| o.iterations)
                    } else {
                        let mut fresh = QpWorkspace::new();
                        fresh.set_solver_settings(tuning);
                        fresh.solve(&p).map(|o| o.iterations)
                    };
                    match r {
                        Ok(it) => worst = worst.max(it),
                        Err(e) => panic!(
                            "{:?} scale {scale} flip {flip} umax {umax} rho {slack_weight:e}: {e}",
                            spec.primary
                        ),
                    }
                }
            }
        }
    }
    worst
}

#[test]
fn every_problem_of_a_sweep_of_misses_and_bounds_solves_within_the_iteration_limit() {
    // Regression for the solver settings. With Clarabel's defaults (static regularisation
    // 1e-8, refinement abstol 1e-12) problems here end InsufficientProgress, and the misses
    // near 200x (out of reach inside the tight bounds) took 77 iterations.
    // Without end rows, and with them as the guidance flies them (end unknowns). The end
    // rows make the tightest bounds (0.1 rad, 0.5 deg/s, the profile far outside) harder:
    // 42 iterations here (BENCHMARKS.md "QP speed"), well inside the default limit.
    assert!(QpBounds::default().max_iter >= 100);
    for (ends, limit) in [(None, 35), (Some(QpSolverSettings::default()), 50)] {
        for reuse in [false, true] {
            let worst = sweep(
                &[1e-3, 0.2, 3.0, 200.0, 200.8, 210.8],
                DEFAULT_SLACK_WEIGHT,
                reuse,
                ends,
            );
            eprintln!(
                "ends {}, reuse {reuse}: worst iterations {worst}",
                ends.is_some()
            );
            assert!(
                worst < limit,
                "ends {ends:?}, reuse {reuse}: {worst} iterations"
            );
        }
    }
}

/// The full sweep behind the settings' choice (2700 problems per slack weight; ~1 s per
/// weight in release): `cargo test --release -p guidance --lib qp -- --ignored`. Measured
/// (5400 solves per weight, fresh and reused): with these settings everything
/// up to the default `rho_s = 1e9` solves, in at most 33 iterations; at 1e10 4 end
/// `InsufficientProgress` (none with ten refinement steps, worst 44 iterations), at 1e11
/// 42 (46). With a dense secondary term, ten refinement steps and gap 1e-10, 2 failed at 1e9,
/// 1 at 1e10, 11 at 1e11. A scenario's slack weight above the default is therefore not
/// covered by this test. With the horizon-end rows (the form the guidance flies, which
/// this sweep also covers) everything still solves, but the corner of the
/// tightest bounds takes more iterations: at `rho_s = 1e9` 25 of 2700 problems need 35
/// or more with end unknowns (3 of them 50 or more, worst 66), 6 with dense end rows (2,
/// worst 91). The iteration limits below are those measurements with a margin.
#[test]
#[ignore]
fn full_sweep_solves_everything_for_slack_weights_1e6_to_1e9() {
    let mut scales: Vec<f64> = (0..20)
        .map(|i| 200.0 * (1.0 + 0.002 * f64::from(i)))
        .collect();
    scales.extend((0..40).map(|i| 10f64.powf(-3.0 + 6.0 * f64::from(i) / 39.0)));
    let def = QpSolverSettings::default();
    let dense_ends = QpSolverSettings {
        end_unknowns: false,
        ..def
    };
    let mut over = Vec::new();
    // Measured worst: no end rows 33, end unknowns 67, dense end rows 91;
    // all in the corner of the tightest bounds and misses 50x and more out of reach.
    for rho in [1e6, 1e8, 1e9] {
        for (ends, limit) in [(None, 35), (Some(def), 75), (Some(dense_ends), 100)] {
            for reuse in [false, true] {
                let worst = sweep(&scales, rho, reuse, ends);
                let form = ends.map(|t| if t.end_unknowns { "unknowns" } else { "dense" });
                eprintln!("rho {rho:e}, ends {form:?}, reuse {reuse}: worst iterations {worst}");
                if worst >= limit {
                    over.push(format!(
                        "rho {rho:e}, ends {form:?}, reuse {reuse}: {worst}"
                    ));
                }
            }
        }
    }
    assert!(over.is_empty(), "{over:?}");
}
