//! Known-answer QPs: problems small enough to solve by hand, posed through the guidance's
//! public QP path (`QpProblem` assembled and solved by `QpWorkspace` with the guidance's
//! Clarabel settings, `QpSolverSettings::default`, and the built-in scenario's slack weight
//! and iteration limit, as lockstep flies them), each checked against its closed-form
//! minimiser. The QP's comparisons with the linear correction elsewhere test that two solves
//! agree; these test that the solve is right.
//!
//! Every problem has one node (unknowns `z = (d_alpha, d_beta)`), a fixed cut-off and one
//! primary condition (the altitude row of `G`, `g' z + s = d`) with cost
//! `1/2 |z|^2 + 1/2 rho s^2` and node bounds `-bound <= U + z <= bound`. Without an active
//! bound the minimiser is `z = g d / (|g|^2 + 1/rho)`, `s = d / (rho |g|^2 + 1)`; an active
//! bound fixes its unknown at the bound and leaves the other to meet the condition.

use guidance::correction::{CorrectionSpec, NC};
use guidance::qp::{QpBounds, QpProblem, QpSolverSettings, QpWorkspace};
use guidance::settings::PmpcSettings;
use nalgebra::{DMatrix, DVector};
use shared_types::scenario::{ClockMode, Scenario};

/// The altitude condition's index (the primary row of every problem here).
const H: usize = 0;

/// Tolerance on a step or slack of the solve: Clarabel's gap and feasibility tolerances
/// (1e-8) with the problem's data of order 1, and the slack weight's `O(1 / rho)` offsets
/// (1e-9) well inside it.
const TOL: f64 = 1e-6;

/// The solve's step, slack and active inequality rows.
struct Solved {
    z: [f64; 2],
    slack: f64,
    active: usize,
    rho: f64,
}

impl Solved {
    /// Checks the step `z`, the slack and the active rows against the hand solution (`why`:
    /// which rows are active).
    fn is(&self, z: [f64; 2], slack: f64, active: usize, why: &str) {
        close("d_alpha", self.z[0], z[0]);
        close("d_beta", self.z[1], z[1]);
        close("slack", self.slack, slack);
        assert_eq!(self.active, active, "{why}");
    }
}

/// Poses the hand-solvable problem as the guidance does and solves it with its settings: the
/// altitude row `g` of `G`, the scaled miss `d`, and node bounds `-bound <= U + z <= bound`
/// (rad, per axis) around a current profile at 0.
fn solve(g: [f64; 2], d: f64, bound: [f64; 2]) -> Solved {
    let settings = PmpcSettings::from_scenario(&Scenario::default(), ClockMode::Lockstep);
    let spec = CorrectionSpec {
        primary: vec![H],
        secondary: Vec::new(),
        secondary_weight: 0.0,
        effort_e: 0.0,
        free_tf: false,
        dtf_weight: 1.0,
    };
    let mut g_all = DMatrix::zeros(NC, 2);
    g_all[(H, 0)] = g[0];
    g_all[(H, 1)] = g[1];
    let w = DVector::from_element(2, 1.0);
    let z0 = DVector::zeros(2);
    let mut dpsi = [0.0; NC];
    dpsi[H] = d;
    let bounds = QpBounds {
        u_min: [-bound[0], -bound[1]],
        u_max: bound,
        rate_max_rps: 1.0,
        dtf_max_s: 1.0,
        slack_weight: settings.qp_slack_weight,
        // Lockstep: no wall clock, the iteration limit only.
        time_limit_s: settings.qp_time_limit_s.unwrap_or(f64::INFINITY),
        max_iter: settings.qp_max_iter,
    };
    let u = [[0.0, 0.0]];
    let mut ws = QpWorkspace::new();
    assert_eq!(ws.solver_settings(), QpSolverSettings::default());
    let out = ws
        .solve(&QpProblem {
            spec: &spec,
            g_all: &g_all,
            w: &w,
            z0: &z0,
            dpsi: &dpsi,
            u: &u,
            node_t_s: &[1.0],
            t_ref_s: 1.0,
            bounds: &bounds,
            ends: None,
        })
        .expect("a well-posed QP solves");
    assert!(
        !out.linear,
        "no linear step was offered: Clarabel must solve it"
    );
    let z = ws.z();
    assert_eq!(z.len(), 2);
    assert_eq!(ws.slack().len(), 1);
    Solved {
        z: [z[0], z[1]],
        slack: ws.slack()[0],
        active: out.active_bounds,
        rho: bounds.slack_weight,
    }
}

fn close(what: &str, got: f64, want: f64) {
    assert!(
        (got - want).abs() <= TOL,
        "{what}: {got:.12} vs {want:.12} by hand (off {:.3e})",
        got - want
    );
}

/// No bound active: the weighted minimum-norm step along `g`. `g = (1, 2)`, `d = 0.3`:
/// `z = g d / (5 + 1/rho) = (0.06, 0.12)`, slack `d / (5 rho + 1)` (6e-11 at rho = 1e9).
#[test]
fn no_bound_active_gives_the_minimum_norm_step() {
    let s = solve([1.0, 2.0], 0.3, [1.0, 1.0]);
    let den = 5.0 + 1.0 / s.rho;
    let slack = 0.3 / (5.0 * s.rho + 1.0);
    s.is(
        [0.3 / den, 0.6 / den],
        slack,
        0,
        "no row is active at the minimum-norm step",
    );
    // The hand values themselves, so that a slack weight far from the scenario's shows.
    close("d_alpha", s.z[0], 0.06);
    close("d_beta", s.z[1], 0.12);
}

/// One bound active: `g = (1, 1)`, `d = 0.2` would take `(0.1, 0.1)`, but alpha may move
/// only 0.05. Then alpha sits on its bound and beta meets the condition: `(0.05, 0.15)`, the
/// multiplier of alpha's bound `0.15 - 0.05 = 0.1 > 0` (so the bound is rightly active).
#[test]
fn one_bound_active_moves_the_other_axis() {
    let s = solve([1.0, 1.0], 0.2, [0.05, 1.0]);
    // beta + s = 0.15 with 1/2 beta^2 + 1/2 rho s^2 least: beta = 0.15 rho / (rho + 1).
    let beta = 0.15 * s.rho / (s.rho + 1.0);
    let slack = 0.15 / (s.rho + 1.0);
    s.is(
        [0.05, beta],
        slack,
        1,
        "alpha's upper bound alone is active",
    );
}

/// Infeasible without its slack: `g = (1, 1)`, `d = 2`, both axes within +-0.5, so
/// `g' z <= 1 < 2`. The QP still solves (the slack makes it feasible): both axes at their
/// upper bounds and the slack the miss that is out of reach, `2 - 1 = 1`.
#[test]
fn an_unreachable_condition_is_met_as_far_as_the_bounds_allow() {
    let s = solve([1.0, 1.0], 2.0, [0.5, 0.5]);
    // The slack's own cost moves the bounds' multipliers, not the point: the bounds hold.
    s.is([0.5, 0.5], 1.0, 2, "both upper bounds are active");
}
