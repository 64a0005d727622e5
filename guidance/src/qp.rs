//! The PMPC correction as a QP with actuator bounds, solved by Clarabel (design-math 6.5).
//!
//! Unknowns `x = (z, s)`: `z = [dU_1 (alpha, beta), .., dU_N, dtfs]` exactly as in
//! [`crate::correction`] (`dtfs = dtf / t_ref`, present only with free final time) and one slack
//! `s_r` per primary condition. The problem is
//!
//! ```text
//! min  1/2 (z - z0)' W (z - z0) + 1/2 sigma |G_s z - b_s|^2 + 1/2 rho_s |s|^2
//! s.t. G_p z + s = b_p                                      (ZeroCone rows, first)
//!      u_min <= U_k + dU_k <= u_max                          (two rows per node and axis)
//!      |U_{k+1} + dU_{k+1} - U_k - dU_k| <= rate_max (t_{k+1} - t_k)
//!      |dtfs| <= dtf_max / t_ref                             (free final time only)
//! ```
//!
//! in Clarabel's form `min 1/2 x'Px + q'x  s.t.  Ax + s_c = b, s_c in K`. Every inequality is a
//! bound on the *new* profile `U + dU`, so it holds even where the current profile already
//! violates it; a constant profile inside the bounds meets all of them and the slack meets the
//! equalities, so the QP is always feasible. With no bound active and a large `rho_s` the step
//! is the [`crate::correction::solve_condensed`] step.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};
use shared_types::state::NU;

use crate::correction::{CorrectionSpec, NC};
use crate::error::GuidanceError;

/// Default weight `rho_s` of the terminal slack (per scaled miss squared): large enough that
/// with no bound active the QP step equals the linear solve to ~1e-8 relative (a test), small
/// enough to keep Clarabel's KKT system well conditioned after equilibration.
pub const DEFAULT_SLACK_WEIGHT: f64 = 1e8;

/// An inequality row counts as active when its slack (in the row's own units: rad for node and
/// rate rows, `t_ref` for the `dtf` rows) is below this.
pub const ACTIVE_TOL: f64 = 1e-7;

/// Clarabel's gap and feasibility tolerances (default 1e-8).
const TOL: f64 = 1e-10;

/// The bounds and solver limits of one QP correction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpBounds {
    /// Lower bounds of `[alpha, beta]` at the nodes, rad.
    pub u_min: [f64; 2],
    /// Upper bounds of `[alpha, beta]` at the nodes, rad.
    pub u_max: [f64; 2],
    /// Rate bound of either angle between adjacent nodes, rad/s.
    pub rate_max_rps: f64,
    /// Bound on `|dtf|` in one correction, s.
    pub dtf_max_s: f64,
    /// Weight `rho_s` of the terminal slack, per scaled miss squared.
    pub slack_weight: f64,
    /// Clarabel time limit (setup included), s; may be infinite.
    pub time_limit_s: f64,
    /// Clarabel iteration limit, >= 1.
    pub max_iter: u32,
}

impl Default for QpBounds {
    /// The scenario defaults: +-30 deg, 20 deg/s, 10 s, [`DEFAULT_SLACK_WEIGHT`], 50 ms, 50
    /// iterations.
    fn default() -> Self {
        let d = std::f64::consts::PI / 180.0;
        QpBounds {
            u_min: [-30.0 * d, -30.0 * d],
            u_max: [30.0 * d, 30.0 * d],
            rate_max_rps: 20.0 * d,
            dtf_max_s: 10.0,
            slack_weight: DEFAULT_SLACK_WEIGHT,
            time_limit_s: 0.05,
            max_iter: 50,
        }
    }
}

/// The result of one QP correction.
#[derive(Debug, Clone, PartialEq)]
pub struct QpStep {
    /// The step `z = [dU_1, .., dU_N, (dtfs)]`, as [`crate::correction::solve_condensed`].
    pub z: DVector<f64>,
    /// The slack of each primary condition (scaled miss the step leaves), in `spec.primary`
    /// order.
    pub slack: Vec<f64>,
    /// Clarabel iterations.
    pub iterations: u32,
    /// Clarabel's status (`Solved` or `AlmostSolved`).
    pub status: String,
    /// Inequality rows with slack below [`ACTIVE_TOL`].
    pub active_bounds: usize,
}

fn envf(k: &str, d: f64) -> f64 { std::env::var(k).ok().and_then(|v| v.parse().ok()).unwrap_or(d) }

fn setup_err(msg: impl Into<String>) -> GuidanceError {
    GuidanceError::QpSetup(msg.into())
}

fn check_finite(what: &str, mut it: impl Iterator<Item = f64>) -> Result<(), GuidanceError> {
    if it.all(f64::is_finite) {
        Ok(())
    } else {
        Err(setup_err(format!("non-finite value in {what}")))
    }
}

#[allow(clippy::too_many_arguments)]
fn validate(
    spec: &CorrectionSpec,
    g_all: &DMatrix<f64>,
    w: &DVector<f64>,
    z0: &DVector<f64>,
    dpsi: &[f64; NC],
    u: &[[f64; 2]],
    node_t_s: &[f64],
    t_ref_s: f64,
    bounds: &QpBounds,
) -> Result<(), GuidanceError> {
    let n = u.len();
    if n == 0 {
        return Err(setup_err("no nodes"));
    }
    let nz = spec.nz(n);
    if w.len() != nz || z0.len() != nz {
        return Err(setup_err(format!(
            "weights have {} and centre {} entries, expected {nz} for {n} nodes",
            w.len(),
            z0.len()
        )));
    }
    if node_t_s.len() != n {
        return Err(setup_err(format!(
            "{} node times for {n} nodes",
            node_t_s.len()
        )));
    }
    let g_ok = g_all.nrows() == NC
        && (g_all.ncols() == NU * n + 1 || (!spec.free_tf && g_all.ncols() == NU * n));
    if !g_ok {
        return Err(setup_err(format!(
            "sensitivity is {}x{}, expected {NC}x{}",
            g_all.nrows(),
            g_all.ncols(),
            NU * n + 1
        )));
    }
    if let Some(&c) = spec
        .primary
        .iter()
        .chain(&spec.secondary)
        .find(|&&c| c >= NC)
    {
        return Err(setup_err(format!(
            "condition index {c} out of range 0..{NC}"
        )));
    }
    check_finite("sensitivity", g_all.iter().copied())?;
    check_finite("weights", w.iter().copied())?;
    check_finite("cost centre", z0.iter().copied())?;
    check_finite("dpsi", dpsi.iter().copied())?;
    check_finite("profile", u.iter().flatten().copied())?;
    check_finite("node times", node_t_s.iter().copied())?;
    if w.iter().any(|&v| v < 0.0) {
        return Err(setup_err("negative cost weight"));
    }
    if !(spec.secondary_weight.is_finite() && spec.secondary_weight >= 0.0) {
        return Err(setup_err(format!(
            "secondary weight {} must be finite and >= 0",
            spec.secondary_weight
        )));
    }
    if node_t_s.windows(2).any(|p| p[1] <= p[0]) {
        return Err(setup_err("node times not strictly increasing"));
    }
    if !(t_ref_s.is_finite() && t_ref_s > 0.0) {
        return Err(setup_err(format!(
            "t_ref {t_ref_s} s must be finite and > 0"
        )));
    }
    check_finite(
        "actuator bounds",
        bounds.u_min.iter().chain(&bounds.u_max).copied(),
    )?;
    for c in 0..NU {
        if bounds.u_min[c] >= bounds.u_max[c] {
            return Err(setup_err(format!(
                "u_min[{c}] = {} not below u_max[{c}] = {}",
                bounds.u_min[c], bounds.u_max[c]
            )));
        }
    }
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(setup_err(format!("{name} = {v} must be finite and > 0")))
        }
    };
    positive("rate_max_rps", bounds.rate_max_rps)?;
    positive("dtf_max_s", bounds.dtf_max_s)?;
    positive("slack_weight", bounds.slack_weight)?;
    // The time limit may be infinite (Clarabel's default), but not NaN or <= 0.
    if !(bounds.time_limit_s > 0.0) {
        return Err(setup_err(format!(
            "time_limit_s = {} must be > 0",
            bounds.time_limit_s
        )));
    }
    if bounds.max_iter == 0 {
        return Err(setup_err("max_iter must be >= 1"));
    }
    Ok(())
}

/// The bounded correction step (design-math 6.5): the problem of
/// [`crate::correction::solve_condensed`] (same `spec`, `G`, `W`, `z0`, `dpsi`) with the primary
/// conditions softened by slacks and the actuator bounds of `bounds` on the new profile
/// `U + dU`. `u` is the current profile's node values, `node_t_s` its node times (s),
/// `t_ref_s` the time scale of `dtfs`.
///
/// Bad inputs give [`GuidanceError::QpSetup`]; a Clarabel status other than `Solved` or
/// `AlmostSolved` gives [`GuidanceError::QpStatus`] (`time_limit` set for `MaxTime`).
#[allow(clippy::too_many_arguments)]
pub fn solve_qp(
    spec: &CorrectionSpec,
    g_all: &DMatrix<f64>,
    w: &DVector<f64>,
    z0: &DVector<f64>,
    dpsi: &[f64; NC],
    u: &[[f64; 2]],
    node_t_s: &[f64],
    t_ref_s: f64,
    bounds: &QpBounds,
) -> Result<QpStep, GuidanceError> {
    validate(spec, g_all, w, z0, dpsi, u, node_t_s, t_ref_s, bounds)?;
    let n = u.len();
    let nz = spec.nz(n);
    let ncol_u = NU * n;
    let np = spec.primary.len();
    let nx = nz + np;
    // Column of G for unknown j.
    let gcol = |j: usize| if j < ncol_u { j } else { g_all.ncols() - 1 };
    let sigma = spec.secondary_weight;
    let secondary = !spec.secondary.is_empty() && sigma > 0.0;

    // P (upper triangle) and q.
    let p_nnz = if secondary { nz * (nz + 1) / 2 } else { nz } + np;
    let mut p_colptr = Vec::with_capacity(nx + 1);
    let mut p_row = Vec::with_capacity(p_nnz);
    let mut p_val = Vec::with_capacity(p_nnz);
    let mut q = vec![0.0; nx];
    p_colptr.push(0);
    for j in 0..nz {
        let gj = gcol(j);
        if secondary {
            for i in 0..=j {
                let gi = gcol(i);
                let mut v: f64 = spec
                    .secondary
                    .iter()
                    .map(|&c| g_all[(c, gi)] * g_all[(c, gj)])
                    .sum();
                v *= sigma;
                if i == j {
                    v += w[j];
                }
                p_row.push(i);
                p_val.push(v);
            }
            q[j] = -w[j] * z0[j]
                - sigma
                    * spec
                        .secondary
                        .iter()
                        .map(|&c| g_all[(c, gj)] * dpsi[c])
                        .sum::<f64>();
        } else {
            p_row.push(j);
            p_val.push(w[j]);
            q[j] = -w[j] * z0[j];
        }
        p_colptr.push(p_row.len());
    }
    for r in 0..np {
        p_row.push(nz + r);
        p_val.push(if std::env::var("QP_TS").is_ok() { 1.0 } else { bounds.slack_weight });
        p_colptr.push(p_row.len());
    }
    let p = CscMatrix::new(nx, nx, p_colptr, p_row, p_val);

    // Rows: primary equalities, node bounds (upper, lower per unknown), rate bounds (upper,
    // lower per adjacent pair and axis), dtf bounds.
    let base_node = np;
    let base_rate = base_node + 2 * ncol_u;
    let base_dtf = base_rate + 2 * NU * (n - 1);
    let m = base_dtf + if spec.free_tf { 2 } else { 0 };
    let a_nnz = np * nz + 6 * ncol_u + 2 + np;
    let mut a_colptr = Vec::with_capacity(nx + 1);
    let mut a_row = Vec::with_capacity(a_nnz);
    let mut a_val = Vec::with_capacity(a_nnz);
    a_colptr.push(0);
    for j in 0..nz {
        let gj = gcol(j);
        for (r, &c) in spec.primary.iter().enumerate() {
            a_row.push(r);
            a_val.push(g_all[(c, gj)]);
        }
        if j < ncol_u {
            let (k, c) = (j / NU, j % NU);
            a_row.extend([base_node + 2 * j, base_node + 2 * j + 1]);
            a_val.extend([1.0, -1.0]);
            if k >= 1 {
                // This node is the later one of pair k-1.
                let r = base_rate + 2 * (NU * (k - 1) + c);
                a_row.extend([r, r + 1]);
                a_val.extend([1.0, -1.0]);
            }
            if k + 1 < n {
                // This node is the earlier one of pair k.
                let r = base_rate + 2 * (NU * k + c);
                a_row.extend([r, r + 1]);
                a_val.extend([-1.0, 1.0]);
            }
        } else {
            a_row.extend([base_dtf, base_dtf + 1]);
            a_val.extend([1.0, -1.0]);
        }
        a_colptr.push(a_row.len());
    }
    for r in 0..np {
        a_row.push(r);
        a_val.push(if std::env::var("QP_TS").is_ok() { 1.0 / bounds.slack_weight.sqrt() } else { 1.0 });
        a_colptr.push(a_row.len());
    }
    let a = CscMatrix::new(m, nx, a_colptr, a_row, a_val);

    let mut b = vec![0.0; m];
    for (r, &c) in spec.primary.iter().enumerate() {
        b[r] = dpsi[c];
    }
    for (k, uk) in u.iter().enumerate() {
        for c in 0..NU {
            let j = NU * k + c;
            b[base_node + 2 * j] = bounds.u_max[c] - uk[c];
            b[base_node + 2 * j + 1] = uk[c] - bounds.u_min[c];
        }
    }
    for k in 0..n - 1 {
        let lim = bounds.rate_max_rps * (node_t_s[k + 1] - node_t_s[k]);
        for c in 0..NU {
            let du = u[k + 1][c] - u[k][c];
            let r = base_rate + 2 * (NU * k + c);
            b[r] = lim - du;
            b[r + 1] = lim + du;
        }
    }
    if spec.free_tf {
        let lim = bounds.dtf_max_s / t_ref_s;
        b[base_dtf] = lim;
        b[base_dtf + 1] = lim;
    }

    let mut cones = Vec::with_capacity(2);
    if np > 0 {
        cones.push(SupportedConeT::ZeroConeT(np));
    }
    cones.push(SupportedConeT::NonnegativeConeT(m - np));

    let settings = DefaultSettingsBuilder::default()
        .verbose(std::env::var("QP_VERBOSE").is_ok())
        .time_limit(bounds.time_limit_s)
        .max_iter(bounds.max_iter)
        .tol_gap_abs(envf("QP_GAP", TOL))
        .tol_gap_rel(envf("QP_GAP", TOL))
        .tol_feas(envf("QP_FEAS", TOL))
        .static_regularization_constant(envf("QP_REG", 1e-8))
        .equilibrate_enable(std::env::var("QP_NOEQ").is_err())
        .iterative_refinement_max_iter(envf("QP_IRMAX", 10.0) as u32)
        .iterative_refinement_reltol(envf("QP_IRREL", 1e-13))
        .iterative_refinement_abstol(envf("QP_IRABS", 1e-12))
        .static_regularization_proportional(envf("QP_REGP", f64::EPSILON * f64::EPSILON))
        .equilibrate_max_scaling(envf("QP_EQMAX", 1e4))
        .equilibrate_min_scaling(1.0 / envf("QP_EQMAX", 1e4))
        // Every bound is finite, so presolve (which drops infinite rows) has nothing to do.
        .presolve_enable(false)
        .build()
        .map_err(|e| setup_err(format!("Clarabel settings: {e}")))?;
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
        .map_err(|e| setup_err(format!("Clarabel: {e}")))?;
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        st => {
            return Err(GuidanceError::QpStatus {
                status: format!("{st:?}"),
                time_limit: st == SolverStatus::MaxTime,
            });
        }
    }
    if !sol.x.iter().all(|v| v.is_finite()) {
        return Err(GuidanceError::NonFinite { what: "QP step" });
    }
    Ok(QpStep {
        z: DVector::from_column_slice(&sol.x[..nz]),
        slack: sol.x[nz..].iter().map(|v| if std::env::var("QP_TS").is_ok() { v / bounds.slack_weight.sqrt() } else { *v }).collect(),
        iterations: sol.iterations,
        status: format!("{:?}", sol.status),
        active_bounds: sol.s[np..].iter().filter(|&&s| s < ACTIVE_TOL).count(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::correction::{SensitivityWorkspace, sensitivity, solve_condensed};
    use crate::gauss::LgGrid;
    use crate::linearize::{LinearModel, linearize};
    use crate::predict::{Prediction, PredictionModel, predict};
    use crate::profile::ControlProfile;
    use crate::scaling::Scaling;
    use shared_types::state::{State, StateDeg};
    use shared_types::vehicle::Vehicle;

    const N: usize = 10;
    const DEG: f64 = std::f64::consts::PI / 180.0;
    const DPSI: [f64; NC] = [0.016, -0.006, 0.004, 0.03, -0.014, 0.008];

    fn table3_initial() -> State {
        StateDeg {
            h_m: 118_640.0,
            lon_deg: -0.00043,
            lat_deg: 2.044,
            v_mps: 5418.45,
            gamma_deg: 9.4767,
            chi_deg: -0.036473,
            m_kg: 17_428.82,
        }
        .to_state()
    }

    /// The realistic problem of the correction tests: Table 3 initial state, a smooth profile,
    /// predicted, linearised, and its sensitivity.
    struct Setup {
        grid: LgGrid,
        profile: ControlProfile,
        node_t: Vec<f64>,
        t_ref: f64,
        g: DMatrix<f64>,
    }

    fn setup() -> Setup {
        let grid = LgGrid::new(N).unwrap();
        let model = PredictionModel::unbounded(Vehicle::default().nominal(), [1.0, 1.0], 400);
        let x0 = table3_initial();
        let mut profile = ControlProfile::constant(N, 0.0, 46.0, [0.0, 0.0]);
        for (k, u) in profile.u.iter_mut().enumerate() {
            let tau = grid.tau[k];
            *u = [0.15 - 0.1 * tau + 0.05 * tau * tau, -0.01 + 0.02 * tau];
        }
        let mut pred = Prediction::with_nodes(N);
        predict(&grid, &model, &x0, &profile, &mut pred).unwrap();
        let scaling = Scaling::at(&pred.xf);
        let mut lin = LinearModel::with_nodes(N);
        linearize(&model, &pred, &scaling, 23.0, &mut lin);
        let mut ws = SensitivityWorkspace::with_nodes(N);
        sensitivity(&grid, &lin, &mut ws).unwrap();
        let node_t = profile.node_times(&grid);
        Setup {
            grid,
            profile,
            node_t,
            t_ref: scaling.t_ref_s,
            g: ws.g,
        }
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

    fn wide() -> QpBounds {
        QpBounds {
            u_min: [-3.0, -3.0],
            u_max: [3.0, 3.0],
            rate_max_rps: 10.0,
            dtf_max_s: 1e3,
            time_limit_s: f64::INFINITY,
            max_iter: 200,
            ..QpBounds::default()
        }
    }

    fn run(
        s: &Setup,
        spec: &CorrectionSpec,
        bounds: &QpBounds,
    ) -> (DVector<f64>, Result<QpStep, GuidanceError>) {
        let (w, z0) = spec.weights(&s.grid, &s.profile.u, s.t_ref);
        let zc = solve_condensed(spec, &s.g, &w, &z0, &DPSI).unwrap();
        let qp = solve_qp(
            spec,
            &s.g,
            &w,
            &z0,
            &DPSI,
            &s.profile.u,
            &s.node_t,
            s.t_ref,
            bounds,
        );
        (zc, qp)
    }

    #[test]
    fn sweep() {
        let s = setup();
        let rho: f64 = std::env::var("RHO").ok().and_then(|v| v.parse().ok()).unwrap_or(1e9);
        let specs = [total_effort_all_six(), primary_secondary(), CorrectionSpec { primary: vec![0, 2, 4, 5], secondary: vec![1, 3], secondary_weight: 10.0, effort_e: 0.0, free_tf: false, dtf_weight: 0.01 }];
        let mut fails = 0;
        let mut its = vec![];
        let mut count = 0;
        for spec0 in &specs {
          for dw in [0.01, 1.0] {
            let spec = &CorrectionSpec { dtf_weight: dw, ..spec0.clone() };
            let (w, z0) = spec.weights(&s.grid, &s.profile.u, s.t_ref);
            for scale in [1e-4, 1e-3, 1e-2, 0.05, 0.2, 1.0, 3.0, 10.0] {
                for sign in 0..4 {
                    let mut d = DPSI;
                    for (i, v) in d.iter_mut().enumerate() { *v *= scale * 50.0 * if (i + sign) % 3 == 0 { -1.0 } else { 1.0 }; }
                    for (umax, rate, dtf) in [(3.0, 10.0, 1e3), (30.0 * DEG, 20.0 * DEG, 10.0), (20.0 * DEG, 5.0 * DEG, 2.0), (8.0 * DEG, 2.0 * DEG, 0.5), (8.0 * DEG, 20.0 * DEG, 10.0), (0.1, 0.5 * DEG, 0.01)] {
                        let b = QpBounds { u_min: [-umax, -umax], u_max: [umax, umax], rate_max_rps: rate, dtf_max_s: dtf, slack_weight: rho, time_limit_s: f64::INFINITY, max_iter: 200 };
                        count += 1;
                        match solve_qp(spec, &s.g, &w, &z0, &d, &s.profile.u, &s.node_t, s.t_ref, &b) {
                            Ok(q) => its.push(q.iterations),
                            Err(e) => { fails += 1; eprintln!("fail scale {scale} sign {sign} umax {umax} {e:?}"); }
                        }
                    }
                }
            }
          }
        }
        its.sort();
        eprintln!("fails {fails}/{count}, iterations median {} max {}", its[its.len()/2], its[its.len()-1]);
    }

    #[test]
    fn explore_one() {
        let s = setup();
        let b = QpBounds { u_min: [-8.0 * DEG; 2], u_max: [8.0 * DEG; 2], rate_max_rps: 2.0 * DEG, dtf_max_s: 0.5, slack_weight: 1e9, ..wide() };
        let r = run(&s, &total_effort_all_six(), &b).1;
        eprintln!("{:?}", r.map(|q| q.status));
    }

    #[test]
    fn explore() {
        let s = setup();
        for spec in [total_effort_all_six(), primary_secondary()] {
            for rho in [1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 3e9, 1e10, 1e11, 1e12, 1e14] {
                let b = QpBounds {
                    slack_weight: rho,
                    ..wide()
                };
                let (zc, qp) = run(&s, &spec, &b);
                let qp = match qp { Ok(q) => q, Err(e) => { eprintln!("rho {rho:e}: {e:?}"); continue; } };
                let rel = (&zc - &qp.z).norm() / zc.norm();
                eprintln!(
                    "rho {rho:e}: rel {rel:e} it {} {} active {} slack {:?}",
                    qp.iterations, qp.status, qp.active_bounds, qp.slack
                );
            }
            let (zc, _) = run(&s, &spec, &wide());
            let t = std::time::Instant::now();
            for _ in 0..100 {
                let _ = run(&s, &spec, &QpBounds::default());
            }
            eprintln!("time per (condensed+qp) {:?}", t.elapsed() / 100);
            let mx = (0..N)
                .map(|k| {
                    ((s.profile.u[k][0] + zc[2 * k])
                        .abs()
                        .max((s.profile.u[k][1] + zc[2 * k + 1]).abs()))
                })
                .fold(0.0, f64::max);
            let rate = (0..N - 1)
                .map(|k| {
                    (0..2)
                        .map(|c| {
                            ((s.profile.u[k + 1][c] + zc[2 * (k + 1) + c])
                                - (s.profile.u[k][c] + zc[2 * k + c]))
                                .abs()
                                / (s.node_t[k + 1] - s.node_t[k])
                        })
                        .fold(0.0, f64::max)
                })
                .fold(0.0, f64::max);
            eprintln!(
                "unconstrained max |U+dU| {} deg, max rate {} deg/s, dtf {} s, z {:?}",
                mx / DEG,
                rate / DEG,
                zc[2 * N] * s.t_ref,
                zc.as_slice()
            );
            eprintln!("U {:?}", s.profile.u);
        }
    }
}
