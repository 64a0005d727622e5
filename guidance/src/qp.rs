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
//!      u_min <= e_end, e_start <= u_max,  |e_end - U_N - dU_N| <= rate_max (tf - t_N),
//!      |U_1 + dU_1 - e_start| <= rate_max (t_1 - t0)         (with QpEnds: end rows)
//! ```
//!
//! where `e_end = w_end . (U + dU)` and `e_start = w_start . (U + dU)` are the new profile's
//! values at the horizon's ends (per axis: the node polynomial extrapolated), bounded as the
//! nodes are. With [`QpSolverSettings::end_unknowns`] their changes `w . dU` are unknowns
//! after the slacks, defined by equality rows after the slacked ones (the current profile's
//! part, `w . U`, goes into `b` as the nodes' `U_k` do).
//!
//! in Clarabel's form `min 1/2 x'Px + q'x  s.t.  Ax + s_c = b, s_c in K`. Every inequality is a
//! bound on the *new* profile `U + dU`, so it holds even where the current profile already
//! violates it; a constant profile inside the bounds meets all of them and the slack meets the
//! equalities, so the QP is always feasible. With no bound active and a large `rho_s` the step
//! is the [`crate::correction::solve_condensed`] step.
//!
//! Three things keep the solve small (issue 15, BENCHMARKS.md "QP speed"). The secondary term
//! is solved as slacked rows `G_s z + t = b_s` with cost `1/2 sigma |t|^2`, the same problem
//! with a diagonal `P` ([`QpSolverSettings::sparse_secondary`]); the profile's values at the
//! horizon's ends are unknowns of their own, so that the end rows are sparse
//! ([`QpSolverSettings::end_unknowns`], [`QpEnds`]); and a linear step that meets every
//! inequality row is the answer without a Clarabel call ([`QpWorkspace::solve_from`]).

use crate::timing::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};
use shared_types::state::NU;

use crate::correction::{CorrectionSpec, NC};
use crate::error::GuidanceError;
use crate::gauss::LgGrid;

/// Default weight `rho_s` of the terminal slack (per scaled miss squared). With no bound
/// active the slack, and the step's departure from the linear solve, are `O(1 / rho_s)`: on the
/// Table 3 test problem `5.5e2 / rho_s` relative, i.e. 5.5e-8 at 1e9 (1e6 would give 5.5e-5).
/// Larger is not free: `1 / rho_s` must stay well above [`STATIC_REG`] (the sweep below solves
/// everything for `rho_s` from 1e6 to 1e11).
pub const DEFAULT_SLACK_WEIGHT: f64 = 1e9;

/// An inequality row counts as active when its slack (in the row's own units: rad for node and
/// rate rows, `t_ref` for the `dtf` rows) is below this.
pub const ACTIVE_TOL: f64 = 1e-7;

// Clarabel settings. Each was chosen on a sweep of 2700 problems of the test setup (three specs,
// misses from 1e-3 to 1e3 times the test's, bounds from none active to +-0.1 rad and 0.5 deg/s
// with the current profile far outside them): with these, all solve, in at most 29 iterations.

/// Clarabel's duality gap tolerances, absolute and relative: Clarabel's default. Issue 15
/// measured 1e-10 (the earlier value) against it: one iteration more per QP (13 vs 12 at
/// N = 10, 16 vs 15 at N = 40), predicted misses after the cycle within 1e-8 relative of
/// each other, and the full sweep solves the same problems (worst 32 iterations at
/// `rho_s = 1e9`). The step is checked against the nonlinear prediction anyway.
pub const TOL_GAP: f64 = 1e-8;

/// Clarabel's feasibility tolerance, left at its default. Clarabel also stops with
/// `InsufficientProgress` when a residual above `100 tol_feas` grows 100-fold in one iteration,
/// so a tighter `tol_feas` turns round-off jumps into failures once bounds are active
/// (sweep at the default slack weight: 1e-10 failed 47 problems, 1e-9 5, 1e-8 none).
pub const TOL_FEAS: f64 = 1e-8;

/// Clarabel's static KKT regularisation (default 1e-8). The slacked equality rows act in the KKT
/// system like `-1 / rho_s` on the diagonal, and the default swamps that at `rho_s = 1e9`: 717 of
/// the sweep's problems failed (`InsufficientProgress`). 1e-10 failed 1 with tails to 70
/// iterations, 1e-12 none (at most 39 iterations), 1e-14 is too small again (~200 failures).
pub const STATIC_REG: f64 = 3e-13;

/// Absolute tolerance of Clarabel's iterative refinement (default 1e-12). When bounds keep the
/// conditions out of reach the multipliers are `~rho_s |s|` (1e9 and more) and the default stops
/// refining too early: a few problems then crawl for 50-80 iterations.
pub const REFINE_ABSTOL: f64 = 1e-16;

/// Most iterative refinement steps per KKT solve (Clarabel's default 10). With
/// [`REFINE_ABSTOL`] so small, refinement goes on while each step still gains 5x, and the
/// extra steps cost more than they give: one step measured 0.61 / 0.52 / 0.29 of the cycle
/// before issue 15 against 0.69 / 0.59 / 0.53 with ten (N = 10 / 20 / 40, same iterations),
/// and the full sweep still solves every problem at `rho_s <= 1e9` (worst 33 iterations).
/// No refinement at all was faster still (0.45 / 0.38 / 0.21) but failed problems of the
/// sweep at the default slack weight (one `MaxIterations`, one needing 65 iterations).
pub const REFINE_MAX_ITER: u32 = 1;

/// How a correction QP is solved: Clarabel's numerical settings and whether the linear step is
/// tried first. [`QpSolverSettings::default`] is what the guidance flies (the constants
/// above); the other values exist so that the cycle benchmark can A/B them in one run
/// (BENCHMARKS.md, "QP speed (issue 15)").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpSolverSettings {
    /// Duality gap tolerances, absolute and relative.
    pub tol_gap: f64,
    /// Feasibility tolerance.
    pub tol_feas: f64,
    /// Static KKT regularisation.
    pub static_reg: f64,
    /// Iterative refinement: absolute tolerance.
    pub refine_abstol: f64,
    /// Iterative refinement: relative tolerance.
    pub refine_reltol: f64,
    /// Iterative refinement: most steps per KKT solve.
    pub refine_max_iter: u32,
    /// Ruiz equilibration of the data at setup.
    pub equilibrate: bool,
    /// The secondary term `1/2 sigma |G_s z - b_s|^2` as slacked equality rows
    /// `G_s z + t = b_s` with cost `1/2 sigma |t|^2` (the primary rows' form), which keeps `P`
    /// diagonal; otherwise `sigma G_s'G_s` fills the whole `z` block of `P`. The same problem.
    pub sparse_secondary: bool,
    /// Take the linear (equality-only) step when it meets every inequality row with room
    /// `>= ACTIVE_TOL`: it is then the QP's answer (see [`QpWorkspace::solve_from`]).
    pub linear_first: bool,
    /// The horizon-end values as auxiliary unknowns: `e = w . dU` per end and axis, defined
    /// by 2 `NU` equality rows, so that the 8 `NU` end rows are sparse (in `e` and the end
    /// node) instead of dense in every node of their axis. The same problem.
    pub end_unknowns: bool,
}

impl Default for QpSolverSettings {
    /// The guidance's settings: [`TOL_GAP`], [`TOL_FEAS`], [`STATIC_REG`], [`REFINE_ABSTOL`],
    /// Clarabel's default relative refinement tolerance (1e-13), [`REFINE_MAX_ITER`] steps,
    /// equilibration on, the secondary term as slacked rows, the linear step first.
    fn default() -> Self {
        QpSolverSettings {
            tol_gap: TOL_GAP,
            tol_feas: TOL_FEAS,
            static_reg: STATIC_REG,
            refine_abstol: REFINE_ABSTOL,
            refine_reltol: 1e-13,
            refine_max_iter: REFINE_MAX_ITER,
            equilibrate: true,
            sparse_secondary: true,
            linear_first: true,
            end_unknowns: true,
        }
    }
}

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
    /// Clarabel time limit, s; may be infinite. It includes Clarabel's setup in a call that
    /// sets up a solver; a reused solver's covers its solve (see [`QpWorkspace::solve`]).
    /// Infinite (Clarabel's default, the lockstep setting) means that no wall clock decides
    /// anything in the solve: only `max_iter` bounds it.
    pub time_limit_s: f64,
    /// Clarabel iteration limit, >= 1.
    pub max_iter: u32,
}

impl Default for QpBounds {
    /// The scenario defaults: +-30 deg, 20 deg/s, 10 s, [`DEFAULT_SLACK_WEIGHT`], 50 ms, 100
    /// iterations (the settings' sweep with end rows needs up to 67, BENCHMARKS.md).
    fn default() -> Self {
        let d = std::f64::consts::PI / 180.0;
        QpBounds {
            u_min: [-30.0 * d, -30.0 * d],
            u_max: [30.0 * d, 30.0 * d],
            rate_max_rps: 20.0 * d,
            dtf_max_s: 10.0,
            slack_weight: DEFAULT_SLACK_WEIGHT,
            time_limit_s: 0.05,
            max_iter: 100,
        }
    }
}

/// One bounded correction problem (design-math 6.5): the problem of
/// [`crate::correction::solve_condensed`] (same `spec`, `G`, `W`, `z0`, `dpsi`) with the primary
/// conditions softened by slacks and the actuator bounds of `bounds` on the new profile
/// `U + dU`.
#[derive(Debug, Clone, Copy)]
pub struct QpProblem<'a> {
    /// The conditions and cost.
    pub spec: &'a CorrectionSpec,
    /// The sensitivity `G` of every condition (`NC` rows, `NU n` or `NU n + 1` columns).
    pub g_all: &'a DMatrix<f64>,
    /// The cost weights `W` (diagonal).
    pub w: &'a DVector<f64>,
    /// The cost centre `z0`.
    pub z0: &'a DVector<f64>,
    /// The scaled misses.
    pub dpsi: &'a [f64; NC],
    /// The current profile's node values, rad.
    pub u: &'a [[f64; 2]],
    /// The current profile's node times, s.
    pub node_t_s: &'a [f64],
    /// The time scale of `dtfs`, s.
    pub t_ref_s: f64,
    /// The bounds and solver limits.
    pub bounds: &'a QpBounds,
    /// The horizon-end rows, if any (ignored unless their weights have one entry per node).
    pub ends: Option<&'a QpEnds>,
}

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

/// Every input of `p` well-formed: sizes, finite values, weights, then the bounds.
fn validate(p: &QpProblem) -> Result<(), GuidanceError> {
    check_shapes(p)?;
    check_values(p)?;
    check_bounds(p.bounds)
}

/// The sizes of the weights, node times and sensitivity agree with the profile, and every
/// condition index is in range.
fn check_shapes(p: &QpProblem) -> Result<(), GuidanceError> {
    let (spec, g_all) = (p.spec, p.g_all);
    let n = p.u.len();
    if n == 0 {
        return Err(setup_err("no nodes"));
    }
    let nz = spec.nz(n);
    if p.w.len() != nz || p.z0.len() != nz {
        return Err(setup_err(format!(
            "weights have {} and centre {} entries, expected {nz} for {n} nodes",
            p.w.len(),
            p.z0.len()
        )));
    }
    if p.node_t_s.len() != n {
        return Err(setup_err(format!(
            "{} node times for {n} nodes",
            p.node_t_s.len()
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
    Ok(())
}

/// The problem's data finite, the weights non-negative, the node times increasing and the
/// time scale positive.
fn check_values(p: &QpProblem) -> Result<(), GuidanceError> {
    check_finite("sensitivity", p.g_all.iter().copied())?;
    check_finite("weights", p.w.iter().copied())?;
    check_finite("cost centre", p.z0.iter().copied())?;
    check_finite("dpsi", p.dpsi.iter().copied())?;
    check_finite("profile", p.u.iter().flatten().copied())?;
    check_finite("node times", p.node_t_s.iter().copied())?;
    if p.w.iter().any(|&v| v < 0.0) {
        return Err(setup_err("negative cost weight"));
    }
    let sw = p.spec.secondary_weight;
    if !(sw.is_finite() && sw >= 0.0) {
        return Err(setup_err(format!(
            "secondary weight {sw} must be finite and >= 0"
        )));
    }
    if p.node_t_s.windows(2).any(|t| t[1] <= t[0]) {
        return Err(setup_err("node times not strictly increasing"));
    }
    if !(p.t_ref_s.is_finite() && p.t_ref_s > 0.0) {
        return Err(setup_err(format!(
            "t_ref {} s must be finite and > 0",
            p.t_ref_s
        )));
    }
    Ok(())
}

/// The bounds ordered and finite, the limits positive.
fn check_bounds(bounds: &QpBounds) -> Result<(), GuidanceError> {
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
    if bounds.time_limit_s.is_nan() || bounds.time_limit_s <= 0.0 {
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

/// A Clarabel status as this module's result: `Solved` and `AlmostSolved` pass, any other
/// (`MaxIterations`, `MaxTime`, `PrimalInfeasible`, `InsufficientProgress`, ..) is
/// [`GuidanceError::QpStatus`], with `time_limit` set for `MaxTime`.
fn check_status(status: SolverStatus) -> Result<(), GuidanceError> {
    match status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(()),
        st => Err(GuidanceError::QpStatus {
            status: format!("{st:?}"),
            time_limit: st == SolverStatus::MaxTime,
        }),
    }
}

/// The profile's values at the horizon's ends are extrapolations of the node polynomial:
/// `u(t0) = sum_k w_start[k] U_k`, `u(tf) = sum_k w_end[k] U_k`. With them the QP also bounds
/// the angles there and the rate between each end and its nearest node, where the node-pair
/// rate rows do not reach (a steep extrapolated end is what the plant's rate limit cannot fly).
#[derive(Debug, Clone, PartialEq)]
pub struct QpEnds {
    /// Lagrange weights of the node values at the horizon start.
    pub w_start: Vec<f64>,
    /// Lagrange weights at the horizon end.
    pub w_end: Vec<f64>,
    /// Horizon start, s.
    pub t0_s: f64,
    /// Horizon end, s.
    pub tf_s: f64,
}

impl QpEnds {
    /// The end rows of `grid`'s node polynomial over the horizon `[t0_s, tf_s]`.
    pub fn of(grid: &LgGrid, t0_s: f64, tf_s: f64) -> QpEnds {
        let mut ends = QpEnds {
            w_start: vec![0.0; grid.n],
            w_end: vec![0.0; grid.n],
            t0_s,
            tf_s,
        };
        grid.lagrange_weights_at(-1.0, &mut ends.w_start);
        grid.lagrange_weights_at(1.0, &mut ends.w_end);
        ends
    }
}

/// What fixes the sparsity pattern of `P` and `A` and the cones: two calls with the same
/// pattern differ only in values, so the second can update the first's solver in place.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct QpPattern {
    /// Nodes.
    n: usize,
    /// Primary conditions (equality rows and slack columns).
    np: usize,
    /// Secondary conditions as slacked equality rows (after the primary ones), 0 unless
    /// `sparse_secondary`.
    ns: usize,
    /// Whether the secondary term makes the `z` block of `P` dense.
    secondary: bool,
    /// Whether there is a `dtfs` column (and its two rows).
    free_tf: bool,
    /// Whether the horizon-end rows are present.
    ends: bool,
    /// Whether the end values are auxiliary unknowns (with `ends` only).
    end_unknowns: bool,
}

impl QpPattern {
    /// Equality rows (and slack columns): primary, then secondary.
    fn eq_rows(&self) -> usize {
        self.np + self.ns
    }

    /// Auxiliary end unknowns (after the slacks), one per end and axis, and as many
    /// defining equality rows (after the slacked ones).
    fn aux(&self) -> usize {
        if self.ends && self.end_unknowns {
            2 * NU
        } else {
            0
        }
    }

    /// Unknowns: the step, the slacks, the end unknowns.
    fn columns(&self, nz: usize) -> usize {
        nz + self.eq_rows() + self.aux()
    }
}

/// The first row of each block of `A` (and `b`): slacked equalities (primary, secondary),
/// end-unknown definitions, node bounds (upper, lower per unknown; the first inequality
/// row), rate bounds (upper, lower per adjacent pair and axis), dtf bounds, end rows; `m`
/// rows in all.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct RowLayout {
    aux: usize,
    node: usize,
    rate: usize,
    dtf: usize,
    end: usize,
    m: usize,
}

impl RowLayout {
    fn of(pattern: &QpPattern) -> RowLayout {
        let n = pattern.n;
        let aux = pattern.eq_rows();
        let node = aux + pattern.aux();
        let rate = node + 2 * NU * n;
        let dtf = rate + 2 * NU * (n - 1);
        let end = dtf + if pattern.free_tf { 2 } else { 0 };
        let m = end + if pattern.ends { 8 * NU } else { 0 };
        RowLayout {
            aux,
            node,
            rate,
            dtf,
            end,
            m,
        }
    }
}

/// The solver limits, the only settings that change with the inputs (the rest are constants).
#[derive(Debug, Clone, Copy, PartialEq)]
struct QpLimits {
    time_limit_s: f64,
    max_iter: u32,
}

/// How one [`QpWorkspace::solve`] ended (the step itself stays in the workspace:
/// [`QpWorkspace::z`], [`QpWorkspace::slack`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QpOutcome {
    /// Clarabel iterations.
    pub iterations: u32,
    /// Clarabel's status (`Solved` or `AlmostSolved`).
    pub status: SolverStatus,
    /// Inequality rows with slack below [`ACTIVE_TOL`].
    pub active_bounds: usize,
    /// The linear step met every inequality row and was taken without a Clarabel solve
    /// (then `iterations` is 0 and `status` is `Solved`).
    pub linear: bool,
}

/// A persistent QP solver: the Clarabel solver of the last sparsity pattern solved, the CSC
/// matrices and vectors it was filled from, and the step's output buffers.
///
/// Setting up Clarabel (KKT assembly, symbolic factorisation) is most of a small QP's cost and
/// about a hundred allocations; a guidance cycle solves the same pattern again and again with
/// new values. [`QpWorkspace::solve`] therefore rebuilds the solver only when the pattern (or
/// an immutable setting) changes, and otherwise overwrites `P`, `q`, `A`, `b` in place
/// through Clarabel's data-update functions. Once every buffer has reached its size, a repeat
/// solve of the same pattern does not allocate.
///
/// Clarabel keeps the Ruiz equilibration computed when the solver was set up and applies it to
/// the new data, so a reused solve differs from a fresh one by round-off and solver
/// tolerance, not in the problem solved.
///
/// Cloning gives an empty workspace (Clarabel's solver is not `Clone`); the clone sets up its
/// own solver on its first solve.
pub struct QpWorkspace {
    /// The pattern `solver` was set up for; `None` until the first successful setup.
    pattern: Option<QpPattern>,
    /// The limits in `solver`'s settings.
    limits: Option<QpLimits>,
    solver: Option<DefaultSolver<f64>>,
    /// Solver setups so far (a reuse does not count).
    builds: u64,
    /// The Clarabel settings and shortcuts of every solve.
    tuning: QpSolverSettings,
    /// `A x` of a linear step checked against the rows (see [`QpWorkspace::solve_from`]).
    ax: Vec<f64>,
    p: CscMatrix<f64>,
    a: CscMatrix<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    z: DVector<f64>,
    slack: Vec<f64>,
}

impl Default for QpWorkspace {
    fn default() -> Self {
        Self::new()
    }
}

impl Clone for QpWorkspace {
    /// An empty workspace with the same solver settings: see the type's documentation.
    fn clone(&self) -> Self {
        let mut ws = Self::new();
        ws.tuning = self.tuning;
        ws
    }
}

impl std::fmt::Debug for QpWorkspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("QpWorkspace")
            .field("pattern", &self.pattern)
            .field("limits", &self.limits)
            .field("builds", &self.builds)
            .finish_non_exhaustive()
    }
}

/// Resets a CSC matrix to `m x n` with no entries, keeping (and growing once to `nnz`) its
/// buffers.
fn clear_csc(mat: &mut CscMatrix<f64>, m: usize, n: usize, nnz: usize) {
    mat.m = m;
    mat.n = n;
    mat.colptr.clear();
    mat.rowval.clear();
    mat.nzval.clear();
    // Exact sizes, so that a first fill allocates each buffer once instead of growing it.
    mat.colptr.reserve(n + 1);
    mat.rowval.reserve(nnz);
    mat.nzval.reserve(nnz);
    mat.colptr.push(0);
}

impl QpWorkspace {
    /// An empty workspace; the first [`QpWorkspace::solve`] sets up the solver.
    pub fn new() -> Self {
        QpWorkspace {
            pattern: None,
            limits: None,
            solver: None,
            builds: 0,
            tuning: QpSolverSettings::default(),
            ax: Vec::new(),
            p: CscMatrix::zeros((0, 0)),
            a: CscMatrix::zeros((0, 0)),
            q: Vec::new(),
            b: Vec::new(),
            z: DVector::zeros(0),
            slack: Vec::new(),
        }
    }

    /// The last solve's step `z = [dU_1, .., dU_N, (dtfs)]`.
    pub fn z(&self) -> &DVector<f64> {
        &self.z
    }

    /// The last solve's slack per primary condition (the scaled miss the step leaves), in
    /// `spec.primary` order.
    pub fn slack(&self) -> &[f64] {
        &self.slack
    }

    /// How many times a Clarabel solver has been set up (each pattern change, or a failed
    /// in-place update, sets up a new one).
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// The bounded correction step of `p` (design-math 6.5), with the step in
    /// [`QpWorkspace::z`] and [`QpWorkspace::slack`]. The solver of the previous call is
    /// reused when the pattern (nodes, number of primary conditions, whether the secondary
    /// term is on, free final time, end rows) is the same; a fresh workspace sets one up.
    ///
    /// `bounds.time_limit_s` counts Clarabel's setup only in a call that sets up the solver;
    /// a reused solver's limit covers its solve. An infinite limit reads no clock here (and
    /// Clarabel's own check, `solve_time > time_limit`, never holds), so the result does not
    /// depend on how fast the machine runs.
    ///
    /// Bad inputs give [`GuidanceError::QpSetup`]; a Clarabel status other than `Solved` or
    /// `AlmostSolved` gives [`GuidanceError::QpStatus`] (`time_limit` set for `MaxTime`).
    pub fn solve(&mut self, p: &QpProblem) -> Result<QpOutcome, GuidanceError> {
        self.solve_from(p, None)
    }

    /// The solver settings of every later solve.
    pub fn solver_settings(&self) -> QpSolverSettings {
        self.tuning
    }

    /// Replaces the solver settings; the next solve sets up a new Clarabel solver.
    pub fn set_solver_settings(&mut self, tuning: QpSolverSettings) {
        if tuning != self.tuning {
            self.tuning = tuning;
            self.solver = None;
            self.pattern = None;
            self.limits = None;
        }
    }

    /// [`QpWorkspace::solve`], given the linear step `z_lin` of the same problem (the
    /// [`crate::correction::solve_condensed`] step: the QP without its inequality rows and with
    /// the primary conditions as hard equalities). When `linear_first` is set and `z_lin`
    /// meets every inequality row with room `>= ACTIVE_TOL`, it is the answer and Clarabel is
    /// not called: the QP is convex, so the minimiser of the problem without the inequality
    /// rows is its minimiser when it meets them, and the slack weight moves that minimiser
    /// from `z_lin` only by `O(1 / rho_s)` (5.5e-8 relative at the default), far below the
    /// room asked for. The outcome then says `linear`, with 0 iterations and no active row.
    pub fn solve_from(
        &mut self,
        p: &QpProblem,
        z_lin: Option<&DVector<f64>>,
    ) -> Result<QpOutcome, GuidanceError> {
        // The clock is read only for a finite limit: with an infinite one (lockstep) the
        // retry below must not depend on the time the first attempt took.
        let started = p.bounds.time_limit_s.is_finite().then(Instant::now);
        validate(p)?;
        let n = p.u.len();
        let ends = p
            .ends
            .filter(|e| e.w_start.len() == n && e.w_end.len() == n);
        let p = QpProblem { ends, ..*p };
        let secondary = !p.spec.secondary.is_empty() && p.spec.secondary_weight > 0.0;
        let sparse = secondary && self.tuning.sparse_secondary;
        let pattern = QpPattern {
            n,
            np: p.spec.primary.len(),
            ns: if sparse { p.spec.secondary.len() } else { 0 },
            secondary: secondary && !sparse,
            free_tf: p.spec.free_tf,
            ends: ends.is_some(),
            end_unknowns: self.tuning.end_unknowns,
        };
        let kappa = self.fill(&p, &pattern);
        if let Some(z) = z_lin.filter(|_| self.tuning.linear_first)
            && self.linear_meets_rows(z, &pattern, kappa)
        {
            return Ok(self.take_linear(z, pattern.np, kappa));
        }
        let limits = QpLimits {
            time_limit_s: p.bounds.time_limit_s,
            max_iter: p.bounds.max_iter,
        };
        let status = self.solve_filled(pattern, limits, started)?;
        check_status(status)?;
        self.read_solution(p.spec.nz(n), &pattern, kappa)
    }

    /// Solves the filled data: on the previous solver updated in place when `pattern` is its
    /// pattern, else (or when that fails) on a fresh setup. Returns Clarabel's status.
    fn solve_filled(
        &mut self,
        pattern: QpPattern,
        limits: QpLimits,
        started: Option<Instant>,
    ) -> Result<SolverStatus, GuidanceError> {
        let reused = self.pattern == Some(pattern) && self.update(limits).is_ok();
        if !reused {
            self.build(pattern, limits)?;
        }
        let status = self.run(reused)?;
        let solved = matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved);
        if !reused || solved || status == SolverStatus::MaxTime {
            return Ok(status);
        }
        // The reused solver scales the new data with the equilibration of the problem it
        // was set up on, and on a problem far from that one (the settings' sweep: misses
        // 1e5 times smaller at rho_s = 1e8) that can end InsufficientProgress where a
        // fresh setup solves. So a failed reuse is retried once on a fresh setup, inside
        // what is left of the time limit.
        let left = match started {
            Some(t) => limits.time_limit_s - t.elapsed().as_secs_f64(),
            None => f64::INFINITY,
        };
        if left <= 0.0 {
            return Ok(status);
        }
        let retry = QpLimits {
            time_limit_s: left,
            ..limits
        };
        self.build(pattern, retry)?;
        self.run(false)
    }

    /// Whether the step `z` (unscaled, `nz` entries) meets every inequality row of the
    /// filled data with room `>= ACTIVE_TOL`; leaves `A [z; 0; e] / kappa` in `ax`, with the
    /// end unknowns `e` their defining rows' values for `z` (so those rows read 0).
    fn linear_meets_rows(&mut self, z: &DVector<f64>, pattern: &QpPattern, kappa: f64) -> bool {
        let a = &self.a;
        let (nz, rows) = (z.len(), RowLayout::of(pattern));
        if pattern.columns(nz) != a.n || !z.iter().all(|v| v.is_finite()) {
            return false;
        }
        self.ax.clear();
        self.ax.resize(a.m, 0.0);
        let add_column = |ax: &mut [f64], j: usize, x: f64| {
            for k in a.colptr[j]..a.colptr[j + 1] {
                ax[a.rowval[k]] += a.nzval[k] * x;
            }
        };
        for (j, &zj) in z.iter().enumerate() {
            add_column(&mut self.ax, j, zj / kappa);
        }
        // End unknown i's row holds `w . z` until its own `-1` entry is added.
        let e0 = nz + pattern.eq_rows();
        for i in 0..pattern.aux() {
            let e = self.ax[rows.aux + i];
            add_column(&mut self.ax, e0 + i, e);
        }
        self.b[rows.node..]
            .iter()
            .zip(&self.ax[rows.node..])
            .all(|(b, ax)| (b - ax) * kappa >= ACTIVE_TOL)
    }

    /// Takes the linear step `z` as the answer: the step, and the slack it leaves on each
    /// primary row (`b_p - G_p z`, round-off for a step that meets them), from `ax`.
    fn take_linear(&mut self, z: &DVector<f64>, np: usize, kappa: f64) -> QpOutcome {
        if self.z.len() != z.len() {
            self.z = DVector::zeros(z.len());
        }
        self.z.copy_from(z);
        self.slack.clear();
        self.slack
            .extend((0..np).map(|r| (self.b[r] - self.ax[r]) * kappa));
        QpOutcome {
            iterations: 0,
            status: SolverStatus::Solved,
            active_bounds: 0,
            linear: true,
        }
    }

    /// Copies the solved step (`nz` entries) and primary slacks (in units of `kappa`) out
    /// of the solver into [`QpWorkspace::z`] and [`QpWorkspace::slack`].
    fn read_solution(
        &mut self,
        nz: usize,
        pattern: &QpPattern,
        kappa: f64,
    ) -> Result<QpOutcome, GuidanceError> {
        let np = pattern.np;
        let first_ineq = RowLayout::of(pattern).node;
        let Some(solver) = self.solver.as_ref() else {
            return Err(setup_err("no Clarabel solver after setup"));
        };
        let sol = &solver.solution;
        if sol.x.len() != pattern.columns(nz) || sol.s.len() < first_ineq {
            return Err(setup_err("Clarabel solution has the wrong size"));
        }
        if !sol.x.iter().all(|v| v.is_finite()) {
            return Err(GuidanceError::NonFinite { what: "QP step" });
        }
        if self.z.len() != nz {
            self.z = DVector::zeros(nz);
        }
        for (o, v) in self.z.iter_mut().zip(&sol.x[..nz]) {
            *o = v * kappa;
        }
        self.slack.clear();
        self.slack
            .extend(sol.x[nz..nz + np].iter().map(|v| v * kappa));
        Ok(QpOutcome {
            iterations: sol.iterations,
            status: sol.status,
            active_bounds: sol.s[first_ineq..]
                .iter()
                .filter(|&&s| s * kappa < ACTIVE_TOL)
                .count(),
            linear: false,
        })
    }

    /// Runs the solver set up or updated last and returns its status.
    fn run(&mut self, reused: bool) -> Result<SolverStatus, GuidanceError> {
        let Some(solver) = self.solver.as_mut() else {
            return Err(setup_err("no Clarabel solver after setup"));
        };
        if reused {
            // Clarabel's clock is the sum of its setup and solve timers, and only the solve
            // timer restarts per solve: without this, the setup of the first call would be
            // charged against the time limit of every later one.
            if let Some(t) = solver.timers.as_mut() {
                t.reset_timer("setup");
            }
        }
        solver.solve();
        Ok(solver.solution.status)
    }

    /// Overwrites the reused solver's data with the filled `P`, `q`, `A`, `b` (and its limits
    /// when they changed). An error leaves the solver unusable: the caller sets up a new one.
    fn update(&mut self, limits: QpLimits) -> Result<(), GuidanceError> {
        let Some(solver) = self.solver.as_mut() else {
            return Err(setup_err("no solver to update"));
        };
        if self.limits != Some(limits) {
            solver
                .update_settings(settings(limits, &self.tuning)?)
                .map_err(|e| setup_err(format!("Clarabel settings update: {e}")))?;
            self.limits = Some(limits);
        }
        solver
            .update_data(&self.p.nzval, &self.q, &self.a.nzval, &self.b)
            .map_err(|e| setup_err(format!("Clarabel data update: {e}")))
    }

    /// Sets up a new solver on the filled data.
    fn build(&mut self, pattern: QpPattern, limits: QpLimits) -> Result<(), GuidanceError> {
        // Dropped first: if the setup fails, no stale solver is left to be updated.
        self.solver = None;
        self.pattern = None;
        self.limits = None;
        // The slacked equalities and the end-unknown definitions.
        let ne = pattern.eq_rows() + pattern.aux();
        let m = self.b.len();
        let mut cones = Vec::with_capacity(2);
        if ne > 0 {
            cones.push(SupportedConeT::ZeroConeT(ne));
        }
        cones.push(SupportedConeT::NonnegativeConeT(m - ne));
        let solver = DefaultSolver::new(
            &self.p,
            &self.q,
            &self.a,
            &self.b,
            &cones,
            settings(limits, &self.tuning)?,
        )
        .map_err(|e| setup_err(format!("Clarabel: {e}")))?;
        self.builds += 1;
        // Only a solver that accepts in-place updates is kept for the next call.
        if solver.is_data_update_allowed() {
            self.pattern = Some(pattern);
            self.limits = Some(limits);
        }
        self.solver = Some(solver);
        Ok(())
    }

    /// Fills `P` (upper triangle), `q`, `A`, `b` in Clarabel's form, scaled by `1 / kappa`, and
    /// returns `kappa`. Every entry of the pattern is stored whatever its value (a weight, a
    /// sensitivity or an end weight may be exactly 0), so the same pattern gives the same
    /// `colptr` and `rowval` on every call, which the in-place update requires. The buffers
    /// are cleared and refilled, so they allocate only while they grow.
    fn fill(&mut self, p: &QpProblem, pattern: &QpPattern) -> f64 {
        let rows = RowLayout::of(pattern);
        self.fill_cost(p, pattern);
        self.fill_constraints(p, pattern, &rows);
        self.fill_rhs(p, &rows);
        self.rescale(p)
    }

    /// `P` (upper triangle) and `q`: the weighted step and the secondary term on `z`, then
    /// the slack weight on `s`.
    fn fill_cost(&mut self, p: &QpProblem, pattern: &QpPattern) {
        let (spec, g_all, w, z0, dpsi) = (p.spec, p.g_all, p.w, p.z0, p.dpsi);
        let ncol_u = NU * pattern.n;
        let nz = spec.nz(pattern.n);
        let (np, ne) = (pattern.np, pattern.eq_rows());
        let nx = pattern.columns(nz);
        // Column of G for unknown j.
        let gcol = |j: usize| if j < ncol_u { j } else { g_all.ncols() - 1 };
        let sigma = spec.secondary_weight;
        let secondary = pattern.secondary;
        let pm = &mut self.p;
        let p_nnz = if secondary { nz * (nz + 1) / 2 } else { nz } + ne;
        clear_csc(pm, nx, nx, p_nnz);
        let q = &mut self.q;
        q.clear();
        q.resize(nx, 0.0);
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
                    pm.rowval.push(i);
                    pm.nzval.push(v);
                }
                q[j] = -w[j] * z0[j]
                    - sigma
                        * spec
                            .secondary
                            .iter()
                            .map(|&c| g_all[(c, gj)] * dpsi[c])
                            .sum::<f64>();
            } else {
                pm.rowval.push(j);
                pm.nzval.push(w[j]);
                q[j] = -w[j] * z0[j];
            }
            pm.colptr.push(pm.rowval.len());
        }
        // The slacks: the primary rows' at rho_s, the sparse secondary rows' at sigma.
        for r in 0..ne {
            pm.rowval.push(nz + r);
            pm.nzval
                .push(if r < np { p.bounds.slack_weight } else { sigma });
            pm.colptr.push(pm.rowval.len());
        }
        // The end unknowns cost nothing (their pivots get Clarabel's static regularisation).
        for _ in 0..pattern.aux() {
            pm.colptr.push(pm.rowval.len());
        }
    }

    /// `A`, column by column: each step unknown's entries in the equality, end-unknown
    /// definition, node, rate, dtf and end rows, then each slack's in its equality row, then
    /// (with end unknowns) each end unknown's in its definition row and the end rows.
    fn fill_constraints(&mut self, p: &QpProblem, pattern: &QpPattern, rows: &RowLayout) {
        let (spec, g_all) = (p.spec, p.g_all);
        let n = pattern.n;
        let ncol_u = NU * n;
        let nz = spec.nz(n);
        let ne = pattern.eq_rows();
        let gcol = |j: usize| if j < ncol_u { j } else { g_all.ncols() - 1 };
        // The equality rows' conditions: primary, then the sparse secondary ones.
        let eq = || spec.primary.iter().chain(&spec.secondary[..pattern.ns]);
        let a = &mut self.a;
        let aux = pattern.aux() > 0;
        // Equality rows, node rows, rate rows (two nodes per pair), dtf rows, end rows (dense
        // in the nodes, or the end unknowns' definitions, the end nodes' entries and the end
        // unknowns' columns), slacks.
        let end_nnz = match p.ends {
            Some(_) if aux => 2 * ncol_u + 4 * NU + 5 * pattern.aux(),
            Some(_) => 8 * ncol_u,
            None => 0,
        };
        let a_nnz = ne * nz
            + 2 * ncol_u
            + 4 * NU * (n - 1)
            + if spec.free_tf { 2 } else { 0 }
            + end_nnz
            + ne;
        clear_csc(a, rows.m, pattern.columns(nz), a_nnz);
        for j in 0..nz {
            let gj = gcol(j);
            for (r, &c) in eq().enumerate() {
                a.rowval.push(r);
                a.nzval.push(g_all[(c, gj)]);
            }
            if j < ncol_u {
                push_node_column(a, j, n, rows, p.ends, aux);
            } else {
                a.rowval.extend([rows.dtf, rows.dtf + 1]);
                a.nzval.extend([1.0, -1.0]);
            }
            a.colptr.push(a.rowval.len());
        }
        for r in 0..ne {
            a.rowval.push(r);
            a.nzval.push(1.0);
            a.colptr.push(a.rowval.len());
        }
        if aux {
            push_end_columns(a, rows);
        }
    }

    /// `b`: the scaled misses on the primary rows, and each bound's room from the current
    /// profile (never below 0).
    fn fill_rhs(&mut self, p: &QpProblem, rows: &RowLayout) {
        let (u, node_t_s, bounds) = (p.u, p.node_t_s, p.bounds);
        let n = u.len();
        let b = &mut self.b;
        b.clear();
        b.resize(rows.m, 0.0);
        // The slacked equality rows: primary, sparse secondary (then the end-unknown
        // definitions, whose right-hand side is 0, then the node rows).
        let ns = rows.aux - p.spec.primary.len();
        for (r, &c) in p
            .spec
            .primary
            .iter()
            .chain(&p.spec.secondary[..ns])
            .enumerate()
        {
            b[r] = p.dpsi[c];
        }
        for (k, uk) in u.iter().enumerate() {
            for (c, &v) in uk.iter().enumerate() {
                let j = NU * k + c;
                b[rows.node + 2 * j] = bounds.u_max[c] - v;
                b[rows.node + 2 * j + 1] = v - bounds.u_min[c];
            }
        }
        for (k, (pair, tp)) in u.windows(2).zip(node_t_s.windows(2)).enumerate() {
            let lim = bounds.rate_max_rps * (tp[1] - tp[0]);
            for (c, (u0, u1)) in pair[0].iter().zip(&pair[1]).enumerate() {
                let du = u1 - u0;
                let r = rows.rate + 2 * (NU * k + c);
                b[r] = lim - du;
                b[r + 1] = lim + du;
            }
        }
        if p.spec.free_tf {
            let lim = bounds.dtf_max_s / p.t_ref_s;
            b[rows.dtf] = lim;
            b[rows.dtf + 1] = lim;
        }
        if let Some(e) = p.ends {
            for c in 0..NU {
                let ue: f64 = e.w_end.iter().zip(u).map(|(w, v)| w * v[c]).sum();
                let us: f64 = e.w_start.iter().zip(u).map(|(w, v)| w * v[c]).sum();
                let lim_e = bounds.rate_max_rps * (e.tf_s - node_t_s[n - 1]).max(0.0);
                let lim_s = bounds.rate_max_rps * (node_t_s[0] - e.t0_s).max(0.0);
                let r = rows.end + 8 * c;
                b[r] = bounds.u_max[c] - ue;
                b[r + 1] = ue - bounds.u_min[c];
                b[r + 2] = bounds.u_max[c] - us;
                b[r + 3] = us - bounds.u_min[c];
                b[r + 4] = lim_e - (ue - u[n - 1][c]);
                b[r + 5] = lim_e + (ue - u[n - 1][c]);
                b[r + 6] = lim_s - (u[0][c] - us);
                b[r + 7] = lim_s + (u[0][c] - us);
            }
        }
        // A bound the current profile already violates (the horizon's re-sampling can push a
        // node difference past the rate bound) becomes "no worse than now": forcing it back
        // would make a step of that size whatever the miss, and the plant's actuator limits
        // the angle anyway.
        for v in &mut b[rows.node..] {
            *v = v.max(0.0);
        }
    }

    /// Divides `q` and `b` by the step's size `kappa` and returns it.
    ///
    /// Solve in units of the step's size: with z = kappa * zhat the QP becomes the same P
    /// with q / kappa and b / kappa, so a converged flight's tiny misses (1e-4 scaled units)
    /// give an order-one problem instead of one whose whole objective is below Clarabel's
    /// absolute gap tolerance. Bounds far away stay far away; an active one is just as
    /// active.
    fn rescale(&mut self, p: &QpProblem) -> f64 {
        let dmax = p
            .spec
            .primary
            .iter()
            .chain(&p.spec.secondary)
            .map(|&c| p.dpsi[c].abs())
            .fold(0.0_f64, f64::max);
        let kappa = dmax.clamp(1e-8, 1.0);
        for v in self.q.iter_mut().chain(self.b.iter_mut()) {
            *v /= kappa;
        }
        kappa
    }
}

/// The node unknown `j` (node `j / NU`, axis `j % NU`) of `A`'s column: the end unknowns'
/// definitions of its axis (with `aux`), its two node rows, the rate rows of the pairs it is
/// in, and the end rows of its axis (with `aux` only the rate rows of an end node).
fn push_node_column(
    a: &mut CscMatrix<f64>,
    j: usize,
    n: usize,
    rows: &RowLayout,
    ends: Option<&QpEnds>,
    aux: bool,
) {
    let (k, c) = (j / NU, j % NU);
    if let Some(e) = ends.filter(|_| aux) {
        // e_end_c = w_end . dU_c and e_start_c = w_start . dU_c, as `w . dU - e = 0`.
        a.rowval.extend([rows.aux + 2 * c, rows.aux + 2 * c + 1]);
        a.nzval.extend([e.w_end[k], e.w_start[k]]);
    }
    a.rowval.extend([rows.node + 2 * j, rows.node + 2 * j + 1]);
    a.nzval.extend([1.0, -1.0]);
    if k >= 1 {
        // This node is the later one of pair k-1.
        let r = rows.rate + 2 * (NU * (k - 1) + c);
        a.rowval.extend([r, r + 1]);
        a.nzval.extend([1.0, -1.0]);
    }
    if k + 1 < n {
        // This node is the earlier one of pair k.
        let r = rows.rate + 2 * (NU * k + c);
        a.rowval.extend([r, r + 1]);
        a.nzval.extend([-1.0, 1.0]);
    }
    if ends.is_some() && aux {
        // The end rows that hold an end node: +-(e_end - dU_N) and +-(dU_1 - e_start).
        let r = rows.end + 8 * c;
        if k + 1 == n {
            a.rowval.extend([r + 4, r + 5]);
            a.nzval.extend([-1.0, 1.0]);
        }
        if k == 0 {
            a.rowval.extend([r + 6, r + 7]);
            a.nzval.extend([1.0, -1.0]);
        }
    } else if let Some(e) = ends {
        // End rows of axis c: u(tf) <= max, -u(tf) <= -min, u(t0) <= max,
        // -u(t0) <= -min, +-(u(tf) - U_N) <= rate (tf - t_N),
        // +-(U_1 - u(t0)) <= rate (t_1 - t0).
        let r = rows.end + 8 * c;
        let last = f64::from(u8::from(k + 1 == n));
        let first = f64::from(u8::from(k == 0));
        a.rowval.extend(r..r + 8);
        a.nzval.extend([
            e.w_end[k],
            -e.w_end[k],
            e.w_start[k],
            -e.w_start[k],
            e.w_end[k] - last,
            last - e.w_end[k],
            first - e.w_start[k],
            e.w_start[k] - first,
        ]);
    }
}

/// The end unknowns' columns of `A` (after the slacks): per axis `c`, `e_end_c` then
/// `e_start_c`, each in its definition row (`-1`) and the end rows of [`push_node_column`]'s
/// dense form with the node polynomial replaced by the unknown: `+-e_end`, `+-e_start`,
/// `+-(e_end - dU_N)`, `+-(dU_1 - e_start)`.
fn push_end_columns(a: &mut CscMatrix<f64>, rows: &RowLayout) {
    for c in 0..NU {
        let r = rows.end + 8 * c;
        a.rowval.extend([rows.aux + 2 * c, r, r + 1, r + 4, r + 5]);
        a.nzval.extend([-1.0, 1.0, -1.0, 1.0, -1.0]);
        a.colptr.push(a.rowval.len());
        a.rowval
            .extend([rows.aux + 2 * c + 1, r + 2, r + 3, r + 6, r + 7]);
        a.nzval.extend([-1.0, 1.0, -1.0, -1.0, 1.0]);
        a.colptr.push(a.rowval.len());
    }
}

/// Clarabel's settings for `limits` and `tuning`.
fn settings(
    limits: QpLimits,
    tuning: &QpSolverSettings,
) -> Result<DefaultSettings<f64>, GuidanceError> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .time_limit(limits.time_limit_s)
        .max_iter(limits.max_iter)
        .tol_gap_abs(tuning.tol_gap)
        .tol_gap_rel(tuning.tol_gap)
        .tol_feas(tuning.tol_feas)
        .static_regularization_constant(tuning.static_reg)
        // No steps asked for: no refinement at all (not even the residual it starts from).
        .iterative_refinement_enable(tuning.refine_max_iter > 0)
        .iterative_refinement_abstol(tuning.refine_abstol)
        .iterative_refinement_reltol(tuning.refine_reltol)
        .iterative_refinement_max_iter(tuning.refine_max_iter)
        .equilibrate_enable(tuning.equilibrate)
        // Every bound is finite, so presolve (which drops infinite rows) has nothing to do;
        // and with it, or with zeros dropped, Clarabel refuses in-place data updates.
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .build()
        .map_err(|e| setup_err(format!("Clarabel settings: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::correction::{SensitivityWorkspace, sensitivity, solve_condensed};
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

    fn setup() -> Setup {
        let base = crate::correction::tests::setup(N);
        let mut ws = SensitivityWorkspace::with_nodes(N);
        sensitivity(&base.grid, &base.lin, &mut ws).unwrap();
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
            u_min: [-8.0 * DEG, -8.0 * DEG],
            u_max: [8.0 * DEG, 8.0 * DEG],
            rate_max_rps: DEG,
            time_limit_s: f64::INFINITY,
            ..QpBounds::default()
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
            u_min: [-8.0 * DEG, -8.0 * DEG],
            u_max: [8.0 * DEG, 8.0 * DEG],
            rate_max_rps: DEG,
            dtf_max_s: 0.02,
            ..QpBounds::default()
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
            setup_err(call(&DPSI, &s.profile.u, &s.node_t[..N - 1], &ok, &w))
                .contains("node times")
        );
        assert!(
            setup_err(call(&DPSI, &s.profile.u[..N - 1], &s.node_t, &ok, &w)).contains("expected")
        );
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
            u_min: [-8.0 * DEG, -8.0 * DEG],
            u_max: [8.0 * DEG, 8.0 * DEG],
            rate_max_rps: DEG,
            dtf_max_s: 0.02,
            max_iter: 60,
            ..QpBounds::default()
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
    /// (issue 15, 5400 solves per weight, fresh and reused): with these settings everything
    /// up to the default `rho_s = 1e9` solves, in at most 33 iterations; at 1e10 4 end
    /// `InsufficientProgress` (none with ten refinement steps, worst 44 iterations), at 1e11
    /// 42 (46). Before issue 15 (dense secondary term, ten steps, gap 1e-10) 2 failed at 1e9,
    /// 1 at 1e10, 11 at 1e11. A scenario's slack weight above the default is therefore not
    /// covered by this test. With the horizon-end rows (the form the guidance flies, which
    /// this sweep left out until session 9) everything still solves, but the corner of the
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
        // Measured worst (session 9): no end rows 33, end unknowns 67, dense end rows 91;
        // all in the corner of the tightest bounds and misses 50x and more out of reach.
        for rho in [1e6, 1e8, 1e9] {
            for (ends, limit) in [(None, 35), (Some(def), 75), (Some(dense_ends), 100)] {
                for reuse in [false, true] {
                    let worst = sweep(&scales, rho, reuse, ends);
                    let form = ends.map(|t| if t.end_unknowns { "unknowns" } else { "dense" });
                    eprintln!(
                        "rho {rho:e}, ends {form:?}, reuse {reuse}: worst iterations {worst}"
                    );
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
}
