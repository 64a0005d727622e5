use super::forms::{Step, solve_kkt, solve_paper};
use super::*;

/// A correction spec of these conditions and costs, a cut-off change weighing 0.01.
fn spec_of(
    primary: &[usize],
    secondary: &[usize],
    secondary_weight: f64,
    effort_e: f64,
    free_tf: bool,
) -> CorrectionSpec {
    CorrectionSpec {
        primary: primary.to_vec(),
        secondary: secondary.to_vec(),
        secondary_weight,
        effort_e,
        free_tf,
        dtf_weight: 0.01,
    }
}
use crate::linearize::linearize;
use crate::predict::{Prediction, PredictionModel, predict};
use crate::profile::ControlProfile;
use crate::scaling::Scaling;
use shared_types::state::State;
use shared_types::vehicle::Vehicle;

pub(crate) fn table3_initial() -> State {
    shared_types::scenario::NOMINAL_INITIAL.to_state()
}

/// A realistic linear problem: Table 3's initial state, a smooth profile, its prediction
/// and linearisation (shared with the QP tests).
pub(crate) struct Setup {
    pub(crate) grid: LgGrid,
    pub(crate) model: PredictionModel,
    pub(crate) x0: State,
    pub(crate) profile: ControlProfile,
    pub(crate) scaling: Scaling,
    pub(crate) pred: Prediction,
    pub(crate) lin: LinearModel,
}

pub(crate) fn setup(n: usize) -> Setup {
    let grid = LgGrid::new(n).unwrap();
    let model = PredictionModel::unbounded(Vehicle::default().nominal(), [1.0, 1.0], 400);
    let x0 = table3_initial();
    let mut profile = ControlProfile::constant(n, 0.0, 46.0, [0.0, 0.0]);
    // A non-trivial profile, smooth in normalised time, so that every Jacobian term is
    // exercised. (Node values that are not samples of a smooth function, e.g. linear in the
    // node index, make the degree N-1 interpolant rough at the grid's resolution, and the
    // collocated sensitivity then departs from the nonlinear one by ~1e-5 at N = 10.)
    for (k, u) in profile.u.iter_mut().enumerate() {
        let tau = grid.tau[k];
        *u = [0.15 - 0.1 * tau + 0.05 * tau * tau, -0.01 + 0.02 * tau];
    }
    let mut pred = Prediction::with_nodes(n);
    predict(&grid, &model, &x0, &profile, &mut pred).unwrap();
    let scaling = Scaling::at(&pred.xf);
    let mut lin = LinearModel::with_nodes(n);
    linearize(&model, &pred, &scaling, 23.0, &mut lin);
    Setup {
        grid,
        model,
        x0,
        profile,
        scaling,
        pred,
        lin,
    }
}

/// A 2-node correction known in closed form. With `A_k = 0` the costates are
/// `Lambda_k = w_k I` and the sensitivity is `dG/dU_k = h w_k B_k`; the 2-node LG weights
/// are `w = (1, 1)`, so with `h = 1` and `B_1 = diag(1, 1)`, `B_2 = diag(1, 2)` on the first
/// two states, `G_p = [[1, 0, 1, 0], [0, 1, 0, 2]]`. The cost weights are all `w_k / 2`
/// (fixed final time, `e = 0`, `z0 = 0`), so the step is the minimum-norm one,
/// `z = G_p' (G_p G_p')^-1 dpsi = (d0/2, d1/5, d0/2, 2 d1/5)`; pinning `z_1 = 0` moves all
/// of `d0` onto `z_3`.
#[test]
fn a_two_node_correction_is_the_closed_form_minimum_norm_step() {
    let grid = LgGrid::new(2).unwrap();
    assert!(
        grid.w.iter().all(|w| (w - 1.0).abs() < 1e-15),
        "{:?}",
        grid.w
    );
    let mut lin = LinearModel::with_nodes(2);
    lin.h = 1.0;
    lin.b[0][(0, 0)] = 1.0;
    lin.b[0][(1, 1)] = 1.0;
    lin.b[1][(0, 0)] = 1.0;
    lin.b[1][(1, 1)] = 2.0;
    // Rows h, lon, lat, V, gamma, chi; columns alpha_1, beta_1, alpha_2, beta_2.
    let mut g_want = [[0.0; 4]; NC];
    g_want[0] = [1.0, 0.0, 1.0, 0.0];
    g_want[1] = [0.0, 1.0, 0.0, 2.0];
    let mut ws = SensitivityWorkspace::with_nodes(2);
    sensitivity(&grid, &lin, &mut ws).unwrap();
    let mut dense = SensitivityWorkspace::with_nodes(2);
    sensitivity_dense(&grid, &lin, &mut dense).unwrap();
    for (c, row) in g_want.iter().enumerate() {
        for (j, &want) in row.iter().enumerate() {
            assert!(
                (ws.g[(c, j)] - want).abs() < 1e-12,
                "G[{c},{j}] = {}",
                ws.g[(c, j)]
            );
            assert!((dense.g[(c, j)] - want).abs() < 1e-12, "dense G[{c},{j}]");
        }
    }
    let spec = spec_of(&[0, 1], &[], 0.0, 0.0, false);
    let (w, z0) = spec.weights(&grid, &[[0.1, -0.2], [0.3, 0.05]], 1.0);
    assert!(w.iter().all(|w| (w - 0.5).abs() < 1e-15), "{w}");
    assert_eq!(z0.as_slice(), &[0.0; 4]);
    let (d0, d1) = (0.3, -0.5);
    let dpsi = [d0, d1, 0.7, -0.1, 0.2, 0.4];
    let want = [d0 / 2.0, d1 / 5.0, d0 / 2.0, 2.0 * d1 / 5.0];
    let z = solve_condensed(&spec, &ws.g, &w, &z0, &dpsi).unwrap();
    let mut z_into = DVector::zeros(4);
    solve_condensed_into(&spec, &ws.g, &w, &z0, &dpsi, &mut z_into).unwrap();
    for j in 0..4 {
        assert!(
            (z[j] - want[j]).abs() < 1e-12,
            "z[{j}] = {} want {}",
            z[j],
            want[j]
        );
        assert!(
            (z_into[j] - want[j]).abs() < 1e-12,
            "into z[{j}] = {}",
            z_into[j]
        );
    }
    let mut pins = Pins::default();
    assert!(pins.push(&[1.0, 0.0, 0.0, 0.0], 0.0));
    let mut zp = DVector::zeros(4);
    solve_pinned_into(&spec, &ws.g, &w, &z0, &dpsi, &pins, &mut zp).unwrap();
    let want_pinned = [0.0, d1 / 5.0, d0, 2.0 * d1 / 5.0];
    for j in 0..4 {
        assert!(
            (zp[j] - want_pinned[j]).abs() < 1e-12,
            "pinned z[{j}] = {}",
            zp[j]
        );
    }
}

#[test]
fn every_sensitivity_column_matches_finite_differences_of_the_prediction() {
    for n in [10, 16] {
        sens_vs_fd(n);
    }
}

/// [`setup`]`(n)` with its sensitivity to the node values computed.
pub(crate) fn sensitized(n: usize) -> (Setup, SensitivityWorkspace) {
    let s = setup(n);
    let mut ws = SensitivityWorkspace::with_nodes(n);
    sensitivity(&s.grid, &s.lin, &mut ws).unwrap();
    (s, ws)
}

/// Scaled terminal misses with every condition off, of the tests that only need some.
const DPSI: [f64; NC] = [0.8, -0.3, 0.2, 1.5, -0.7, 0.4];

fn sens_vs_fd(n: usize) {
    let (s, ws) = sensitized(n);
    let xf_of = |p: &ControlProfile| {
        let mut out = Prediction::with_nodes(n);
        predict(&s.grid, &s.model, &s.x0, p, &mut out).unwrap();
        out.xf
    };
    let mut worst: f64 = 0.0;
    for col in 0..=NU * n {
        let (mut pp, mut pm) = (s.profile.clone(), s.profile.clone());
        let eps;
        if col < NU * n {
            eps = 1e-4;
            pp.u[col / NU][col % NU] += eps;
            pm.u[col / NU][col % NU] -= eps;
        } else {
            eps = 1e-4; // in units of t_ref
            pp.tf_s += eps * s.scaling.t_ref_s;
            pm.tf_s -= eps * s.scaling.t_ref_s;
        }
        let fd = s.scaling.scale(&(xf_of(&pp) - xf_of(&pm))) / (2.0 * eps);
        let norm = (0..NC).map(|c| fd[c] * fd[c]).sum::<f64>().sqrt();
        for c in 0..NC {
            let err = (fd[c] - ws.g[(c, col)]).abs() / norm;
            worst = worst.max(err);
            assert!(
                err < 1e-6,
                "column {col} row {c}: G {} fd {}",
                ws.g[(c, col)],
                fd[c]
            );
        }
    }
    eprintln!("N={n} worst relative G error {worst:e}");
    let _ = &s.pred;
}

#[test]
fn pinned_rows_are_met_and_the_rest_is_the_minimum_effort_step() {
    let (s, ws) = sensitized(10);
    let dpsi = DPSI;
    let spec = crate::settings::PmpcSettings::from_scenario(
        &shared_types::scenario::Scenario::default(),
        shared_types::scenario::ClockMode::Lockstep,
    )
    .correction;
    let (w, z0) = spec.weights(&s.grid, &s.profile.u, s.lin.t_ref_s);
    let nz = w.len();
    let mut free = DVector::zeros(nz);
    solve_condensed_into(&spec, &ws.g, &w, &z0, &dpsi, &mut free).unwrap();
    // No pins: the same step.
    let mut same = DVector::zeros(nz);
    solve_pinned_into(&spec, &ws.g, &w, &z0, &dpsi, &Pins::default(), &mut same).unwrap();
    assert!((&same - &free).norm() <= 1e-12 * free.norm());
    // Pin node 3's alpha change to half its free value and node 7's beta to zero.
    let mut pins = Pins::default();
    let mut a = vec![0.0; nz];
    a[6] = 1.0;
    assert!(pins.push(&a, 0.5 * free[6]));
    a[6] = 0.0;
    a[15] = 1.0;
    assert!(pins.push(&a, 0.0));
    let mut pinned = DVector::zeros(nz);
    solve_pinned_into(&spec, &ws.g, &w, &z0, &dpsi, &pins, &mut pinned).unwrap();
    assert!(
        (pinned[6] - 0.5 * free[6]).abs() < 1e-12,
        "{} {}",
        pinned[6],
        free[6]
    );
    assert!(pinned[15].abs() < 1e-12);
    // The primary conditions still hold in the linear model.
    for &c in &spec.primary {
        let gz: f64 = (0..nz)
            .map(|j| ws.g[(c, if j < nz - 1 { j } else { ws.g.ncols() - 1 })] * pinned[j])
            .sum();
        assert!(
            (gz - dpsi[c]).abs() < 1e-9,
            "condition {c}: {gz} vs {}",
            dpsi[c]
        );
    }
    // And its objective (effort + weighted secondary miss) is no lower than the free
    // step's, which minimises it without the pins.
    let objective = |z: &DVector<f64>| -> f64 {
        let effort: f64 = (0..nz).map(|j| w[j] * (z[j] - z0[j]).powi(2)).sum();
        let gs: f64 = (0..nz)
            .map(|j| ws.g[(1, if j < nz - 1 { j } else { ws.g.ncols() - 1 })] * z[j])
            .sum();
        0.5 * effort + 0.5 * spec.secondary_weight * (gs - dpsi[1]).powi(2)
    };
    assert!(objective(&pinned) > objective(&free));
}

#[test]
fn allocation_free_condensed_solve_equals_the_nalgebra_one() {
    let (s, ws) = sensitized(10);
    let dpsi = DPSI;
    for (secondary, sigma, free) in [
        (vec![], 0.0, true),
        (vec![1], 1e4, true),
        (vec![1, 5], 3.0, false),
    ] {
        let primary: Vec<usize> = (0..NC).filter(|c| !secondary.contains(c)).collect();
        let spec = spec_of(&primary, &secondary, sigma, 1.0, free);
        let (w, z0) = spec.weights(&s.grid, &s.profile.u, s.lin.t_ref_s);
        let want = solve_condensed(&spec, &ws.g, &w, &z0, &dpsi).unwrap();
        let mut got = DVector::zeros(w.len());
        solve_condensed_into(&spec, &ws.g, &w, &z0, &dpsi, &mut got).unwrap();
        let err = (&got - &want).norm() / want.norm();
        assert!(err < 1e-9, "{err:e}");
    }
}

#[test]
fn structured_sensitivity_equals_the_dense_solve() {
    for n in [2usize, 5, 10, 24] {
        let s = setup(n);
        let mut a = SensitivityWorkspace::with_nodes(n);
        let mut b = SensitivityWorkspace::with_nodes(n);
        sensitivity(&s.grid, &s.lin, &mut a).unwrap();
        sensitivity_dense(&s.grid, &s.lin, &mut b).unwrap();
        let err = (&a.g - &b.g).abs().max() / b.g.abs().max();
        assert!(err < 1e-11, "N={n}: {err:e}");
        assert!(s.lin.a.iter().all(block_triangular));
    }
}

fn forms_agree(spec: &CorrectionSpec) {
    let (s, ws) = sensitized(10);
    let (w, z0) = spec.weights(&s.grid, &s.profile.u, s.lin.t_ref_s);
    let dpsi = DPSI;
    let zc = solve_condensed(spec, &ws.g, &w, &z0, &dpsi).unwrap();
    let step = Step {
        grid: &s.grid,
        lin: &s.lin,
        spec,
        w: &w,
        z0: &z0,
        dpsi: &dpsi,
    };
    let zk = solve_kkt(&step).unwrap();
    let zp = solve_paper(&step).unwrap();
    let nrm = zc.norm();
    assert!(
        (&zc - &zk).norm() / nrm < 1e-10,
        "condensed vs KKT {}",
        (&zc - &zk).norm() / nrm
    );
    assert!(
        (&zc - &zp).norm() / nrm < 1e-10,
        "condensed vs paper {}",
        (&zc - &zp).norm() / nrm
    );
    // The step meets the primary conditions of the linear model.
    let nz = spec.nz(10);
    for &c in &spec.primary {
        let mut v = 0.0;
        for j in 0..NU * 10 {
            v += ws.g[(c, j)] * zc[j];
        }
        if spec.free_tf {
            v += ws.g[(c, NU * 10)] * zc[nz - 1];
        }
        assert!(
            (v - dpsi[c]).abs() < 1e-9,
            "condition {c}: {v} vs {}",
            dpsi[c]
        );
    }
}

#[test]
fn three_forms_agree_free_final_time_total_effort() {
    forms_agree(&spec_of(&[0, 1, 2, 3, 4, 5], &[], 0.0, 1.0, true));
}

#[test]
fn three_forms_agree_fixed_final_time_minimum_correction() {
    forms_agree(&spec_of(&[0, 2, 4, 5], &[], 0.0, 0.0, false));
}

#[test]
fn three_forms_agree_primary_set() {
    forms_agree(&CorrectionSpec {
        dtf_weight: 0.05,
        ..spec_of(&[0, 2, 3, 4, 5], &[], 0.0, 0.0, true)
    });
}

#[test]
fn secondary_weight_trades_secondary_miss_against_effort() {
    let (s, ws) = sensitized(10);
    let dpsi = [0.5, 2.0, 0.1, 0.3, -0.2, 0.1];
    let miss_lon = |sigma: f64| {
        let spec = spec_of(&[0, 2, 3, 4, 5], &[1], sigma, 0.0, true);
        let (w, z0) = spec.weights(&s.grid, &s.profile.u, s.lin.t_ref_s);
        let z = solve_condensed(&spec, &ws.g, &w, &z0, &dpsi).unwrap();
        let v: f64 = (0..z.len()).map(|j| ws.g[(1, j)] * z[j]).sum();
        (v - dpsi[1]).abs()
    };
    let (m0, m1, m2) = (miss_lon(0.0), miss_lon(1.0), miss_lon(1e6));
    assert!(m1 < m0 && m2 < m1, "{m0} {m1} {m2}");
    assert!(
        m2 < 1e-4 * m0,
        "a heavy weight meets the secondary condition: {m2} vs {m0}"
    );
}
