//! The QP's solver settings and actuator bounds, with the defaults and why they were chosen.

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

/// Clarabel's duality gap tolerances, absolute and relative: Clarabel's default. It was
/// measured against 1e-10 (the earlier value): one iteration more per QP (13 vs 12 at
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
/// with a dense secondary term against 0.69 / 0.59 / 0.53 with ten (N = 10 / 20 / 40, same iterations),
/// and the full sweep still solves every problem at `rho_s <= 1e9` (worst 33 iterations).
/// No refinement at all was faster still (0.45 / 0.38 / 0.21) but failed problems of the
/// sweep at the default slack weight (one `MaxIterations`, one needing 65 iterations).
pub const REFINE_MAX_ITER: u32 = 1;

/// How a correction QP is solved: Clarabel's numerical settings and whether the linear step is
/// tried first. [`QpSolverSettings::default`] is what the guidance flies (the constants
/// above); the other values exist so that the cycle benchmark can A/B them in one run
/// (BENCHMARKS.md, "QP speed").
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
