//! The reference as the fixed point of the minimum-effort step, reached to round-off
//! (docs/math.md §6).
//!
//! The full minimum-total-effort correction (e = 1) maps a profile to the next one. Its fixed
//! point is the profile whose predicted end state meets the conditions exactly and whose
//! effort is least for a free cut-off (the step is zero only there). That point does not
//! depend on where the search started, so a cold solve (from a zero guess) and a warm solve
//! (from a nearby problem's reference) that both reach it to round-off agree. A stop at "inside
//! tolerance, steps below 1e-6 rad", as [`generate_reference`](super::generate_reference)
//! makes, does depend on the start: that stop is some 1e-7 rad from the fixed point.
//!
//! Plain steps contract slowly (by about 0.6 a step on the nominal mission), so the iteration
//! is accelerated by Anderson mixing of the last few steps; a step whose caps shorten it, or
//! that does not shrink, drops the mixing history and the next step is a plain one.

use nalgebra::{DMatrix, DVector};
use shared_types::state::LON;

use crate::correction::{NC, SensitivityWorkspace, miss, sensitivity};
use crate::error::GuidanceError;
use crate::linearize::{LinearModel, linearize};
use crate::predict::{Prediction, predict};
use crate::profile::ControlProfile;

use super::search::Search;
use super::{
    ConvergenceRow, Found, Reference, ReferenceProblem, finish, generate_from, node_change,
};

/// The fixed point is reached when the full step's largest node-angle change is below this,
/// rad ...
pub const STEP_TOL_RAD: f64 = 1e-12;
/// ... and its cut-off change below this, s.
pub const STEP_TOL_TF_S: f64 = 1e-11;
/// Steps the fixed-point iteration may take.
const MAX_STEPS: usize = 80;
/// Steps mixed by the Anderson acceleration.
const DEPTH: usize = 5;

/// The reference of `p` from `p.guess` (cold), converged to the minimum-effort fixed point:
/// [`generate_reference`](super::generate_reference)'s iteration, then fixed-point steps until
/// the full step is below [`STEP_TOL_RAD`] in every node value and [`STEP_TOL_TF_S`] in the
/// cut-off. The plain steps contract, so the node values are then within a few 1e-12 rad of
/// the fixed point and the cut-off within a few 1e-11 s. The convergence rows go on after the
/// generator's with one row per fixed-point step.
pub fn solve_reference(p: &ReferenceProblem) -> Result<Reference, GuidanceError> {
    let search = Search::new(p)?;
    let found = generate_from(&search, p.guess.clone())?;
    let found = fixed_point(&search, found)?;
    Ok(finish(
        found.profile,
        &found.pred,
        found.rows,
        p.values[LON],
    ))
}

/// The reference of `p` warm-started from `nearby`, the reference of a nearby problem (the
/// nominal one for a dispersed flight): fixed-point steps straight from `nearby`'s profile and
/// cut-off. It reaches the same fixed point as [`solve_reference`] from the cold guess, to the
/// same tolerance, so the two agree to ~1e-11 in the node values and the cut-off whenever the
/// problem has one minimum-effort profile near both starts. Should the steps from `nearby` not
/// converge, the generator's Newton iteration starts from it first; a `nearby` with another
/// node count or horizon start is not used, and the solve is the cold one.
pub fn solve_reference_warm(
    p: &ReferenceProblem,
    nearby: &Reference,
) -> Result<Reference, GuidanceError> {
    let guess = &nearby.profile;
    if guess.u.len() != p.guess.u.len() || guess.t0_s != p.guess.t0_s || !guess.is_valid() {
        return solve_reference(p);
    }
    let search = Search::new(p)?;
    let mut pred = Prediction::with_nodes(search.grid.n);
    let start =
        predict(&search.grid, &search.model, &p.initial, guess, &mut pred).map(|()| Found {
            profile: guess.clone(),
            rows: vec![ConvergenceRow {
                error: miss(&p.values, &pred.xf).map(|v| -v),
                tf_s: guess.tf_s,
                step_rad: 0.0,
                profile: guess.clone(),
            }],
            pred,
        });
    let found = match start.and_then(|s| fixed_point(&search, s)) {
        Ok(found) => found,
        Err(_) => fixed_point(&search, generate_from(&search, guess.clone())?)?,
    };
    Ok(finish(
        found.profile,
        &found.pred,
        found.rows,
        p.values[LON],
    ))
}

/// The profile as one vector: the node angles (rad) and the cut-off over the step's time
/// scale, the units of the correction's unknowns.
fn as_vector(profile: &ControlProfile, t_ref_s: f64) -> DVector<f64> {
    let n = profile.u.len();
    DVector::from_fn(2 * n + 1, |i, _| {
        if i < 2 * n {
            profile.u[i / 2][i % 2]
        } else {
            profile.tf_s / t_ref_s
        }
    })
}

/// The profile of a vector of [`as_vector`]'s form, on the horizon start `t0_s`.
fn from_vector(x: &DVector<f64>, t0_s: f64, t_ref_s: f64) -> ControlProfile {
    let n = (x.len() - 1) / 2;
    ControlProfile {
        t0_s,
        tf_s: x[2 * n] * t_ref_s,
        u: (0..n).map(|k| [x[2 * k], x[2 * k + 1]]).collect(),
    }
}

/// Anderson mixing: from the iterate `x` with step `r`, and the differences of the last
/// iterates `dx` and of their steps `dr`, the next iterate `x + r - (dX + dR) g` with `g` the
/// least-squares fit `dR g ~ r`; `None` when the fit is degenerate.
fn mixed(
    x: &DVector<f64>,
    r: &DVector<f64>,
    dx: &[DVector<f64>],
    dr: &[DVector<f64>],
) -> Option<DVector<f64>> {
    let dr_m = DMatrix::from_columns(dr);
    let svd = dr_m.svd(true, true);
    let largest = svd.singular_values.max();
    if !(largest > 0.0 && largest.is_finite()) {
        return None;
    }
    let g = svd.solve(r, 1e-12 * largest).ok()?;
    let mut next = x + r;
    for (j, gj) in g.iter().enumerate() {
        next -= (&dx[j] + &dr[j]) * *gj;
    }
    next.iter().all(|v| v.is_finite()).then_some(next)
}

/// Fixed-point steps from `start` until the full step is below the tolerances and the miss
/// inside tolerance (see [`solve_reference`]).
fn fixed_point(search: &Search<'_>, start: Found) -> Result<Found, GuidanceError> {
    let p = search.p;
    let n = search.grid.n;
    let spec = search.spec(1.0);
    let Found {
        mut profile,
        mut pred,
        mut rows,
    } = start;
    let mut lin = LinearModel::with_nodes(n);
    let mut ws = SensitivityWorkspace::with_nodes(n);
    let mut dx: Vec<DVector<f64>> = Vec::with_capacity(DEPTH);
    let mut dr: Vec<DVector<f64>> = Vec::with_capacity(DEPTH);
    let mut prev: Option<(DVector<f64>, DVector<f64>)> = None;
    let mut prev_size = f64::INFINITY;
    let mut d: [f64; NC] = miss(&p.values, &pred.xf);
    for _ in 0..MAX_STEPS {
        let h = 0.5 * (profile.tf_s - profile.t0_s);
        linearize(&search.model, &pred, &search.scaling, h, &mut lin);
        sensitivity(&search.grid, &lin, &mut ws)?;
        let step = search.step(&spec, &profile, lin.t_ref_s, &ws.g, &d)?;
        let du = (0..2 * n).map(|j| step.z[j].abs()).fold(0.0, f64::max);
        if du < STEP_TOL_RAD && step.dtf.abs() < STEP_TOL_TF_S && search.measure(&d) <= 1.0 {
            return Ok(Found {
                profile,
                pred,
                rows,
            });
        }
        let x = as_vector(&profile, step.t_ref_s);
        let r = &step.z * step.scale;
        let size = r.amax();
        // Mix only full steps that shrink: a capped step or a growing one is far from the
        // linear regime the mixing models.
        if step.scale < 1.0 || size >= prev_size {
            dx.clear();
            dr.clear();
        } else if let Some((xp, rp)) = &prev {
            if dx.len() == DEPTH {
                dx.remove(0);
                dr.remove(0);
            }
            dx.push(&x - xp);
            dr.push(&r - rp);
        }
        let next = if dx.is_empty() {
            None
        } else {
            mixed(&x, &r, &dx, &dr)
        };
        let next = next.unwrap_or_else(|| &x + &r);
        prev = Some((x, r));
        prev_size = size;
        let cand = from_vector(&next, profile.t0_s, step.t_ref_s);
        if !cand.is_valid() {
            return Err(GuidanceError::NonFinite {
                what: "reference fixed-point step",
            });
        }
        predict(&search.grid, &search.model, &p.initial, &cand, &mut pred)?;
        d = miss(&p.values, &pred.xf);
        rows.push(ConvergenceRow {
            error: d.map(|v| -v),
            tf_s: cand.tf_s,
            step_rad: node_change(&cand, &profile),
            profile: cand.clone(),
        });
        profile = cand;
    }
    Err(GuidanceError::NoConvergence {
        iterations: rows.len() - 1,
        miss: search.measure(&d),
    })
}

#[cfg(test)]
mod tests {
    use super::super::generate_reference;
    use super::*;
    use shared_types::scenario::Scenario;

    /// Scenarios whose references differ from the nominal one as a dispersed campaign's do:
    /// initial altitude, speed, flight-path angle, heading and mass offsets, and thrust and
    /// specific-impulse changes of the vehicle.
    fn dispersed() -> Vec<(&'static str, Scenario)> {
        let base = Scenario::default();
        let with = |f: &dyn Fn(&mut Scenario)| {
            let mut s = base.clone();
            f(&mut s);
            s
        };
        vec![
            ("h +400 m", with(&|s| s.initial.h_m += 400.0)),
            ("v -10 m/s", with(&|s| s.initial.v_mps -= 10.0)),
            ("gamma +0.1 deg", with(&|s| s.initial.gamma_deg += 0.1)),
            ("chi -0.04 deg", with(&|s| s.initial.chi_deg -= 0.04)),
            ("m +100 kg", with(&|s| s.initial.m_kg += 100.0)),
            ("thrust -5 %", with(&|s| s.vehicle.thrust_n *= 0.95)),
            ("isp +1 %", with(&|s| s.vehicle.isp_s *= 1.01)),
            (
                "all at once",
                with(&|s| {
                    s.initial.h_m -= 200.0;
                    s.initial.v_mps += 5.0;
                    s.initial.gamma_deg -= 0.05;
                    s.initial.m_kg -= 50.0;
                    s.vehicle.thrust_n *= 1.03;
                }),
            ),
        ]
    }

    /// The largest node-angle difference and the cut-off difference of two references.
    fn gap(a: &Reference, b: &Reference) -> (f64, f64) {
        (
            node_change(&a.profile, &b.profile),
            (a.profile.tf_s - b.profile.tf_s).abs(),
        )
    }

    #[test]
    fn warm_solves_equal_the_cold_ones() {
        let nominal = solve_reference(&ReferenceProblem::from_scenario(&Scenario::default()))
            .expect("the nominal reference");
        for (name, s) in dispersed() {
            let p = ReferenceProblem::from_scenario(&s);
            let cold = solve_reference(&p).expect("cold");
            let warm = solve_reference_warm(&p, &nominal).expect("warm");
            let (du, dtf) = gap(&cold, &warm);
            let (moved, moved_tf) = gap(&cold, &nominal);
            let (stop, stop_tf) = gap(&cold, &generate_reference(&p).expect("generated"));
            eprintln!(
                "{name}: warm - cold {du:.2e} rad, {dtf:.2e} s; from the nominal {moved:.2e} rad, \
                 {moved_tf:.2e} s; from the generator's stop {stop:.2e} rad, {stop_tf:.2e} s; \
                 {} warm steps, {} cold",
                warm.convergence.len() - 1,
                cold.convergence.len() - 1
            );
            assert!(du <= 1e-9 && dtf <= 1e-9, "{name}: {du:e} rad, {dtf:e} s");
            // The case is a real dispersion: its reference is not the nominal one.
            assert!(moved > 1e-5, "{name}: {moved:e}");
            for &c in &p.conditions {
                let e = warm
                    .convergence
                    .last()
                    .map_or(f64::INFINITY, |r| r.error[c]);
                assert!(e.abs() <= p.tolerances[c], "{name}: condition {c}: {e:e}");
            }
        }
    }

    #[test]
    fn the_fixed_point_extends_the_generator_and_is_a_fixed_point() {
        let p = ReferenceProblem::from_scenario(&Scenario::default());
        let generated = generate_reference(&p).expect("generated");
        let solved = solve_reference(&p).expect("solved");
        // The generator's rows come first, unchanged but for the longitude shift.
        let k = generated.convergence.len();
        assert!(solved.convergence.len() > k);
        for (a, b) in generated.convergence.iter().zip(&solved.convergence) {
            assert_eq!(a.profile, b.profile);
        }
        let (du, dtf) = gap(&generated, &solved);
        eprintln!("generator stop to fixed point: {du:.3e} rad, {dtf:.3e} s");
        assert!(du < 1e-5 && dtf < 1e-5, "{du:e} rad, {dtf:e} s");
        // Started at the fixed point, the warm solve stays there.
        let again = solve_reference_warm(&p, &solved).expect("again");
        let (du, dtf) = gap(&again, &solved);
        assert!(du <= 1e-11 && dtf <= 1e-10, "{du:e} rad, {dtf:e} s");
    }
}
