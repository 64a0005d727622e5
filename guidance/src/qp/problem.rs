//! One QP problem as the correction states it, and the checks of its shapes and values.

use super::*;

/// One bounded correction problem (docs/math.md §5): the problem of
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

pub(super) fn setup_err(msg: impl Into<String>) -> GuidanceError {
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
pub(super) fn validate(p: &QpProblem) -> Result<(), GuidanceError> {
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
pub(super) fn check_status(status: SolverStatus) -> Result<(), GuidanceError> {
    match status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(()),
        st => Err(GuidanceError::QpStatus {
            status: format!("{st:?}"),
            time_limit: st == SolverStatus::MaxTime,
        }),
    }
}
