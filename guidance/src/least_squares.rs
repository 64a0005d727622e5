//! The damped least-squares correction: when the terminal conditions cannot all be
//! met (an axis that no longer follows its command leaves one axis and the cut-off to steer
//! with), the step that minimises the miss in the gate's tolerance units instead of one that
//! meets them exactly. Used by the guidance once it has detected an actuator fault, and by the
//! offline best-achievable solve ([`crate::best`]), iterated there to convergence.
//!
//! `min |R (dpsi - G z)|^2 + lambda |z|^2` over the free unknowns only (the others stay 0),
//! with `R` the rows' weights (scale over tolerance for the conditions judged, 0 for the
//! rest) and `lambda = damping * max diag(J' R^2 J)` (Levenberg-Marquardt). The equality
//! step of [`crate::correction`] is the limit of no damping when it exists; without full
//! rank (one axis cannot move gamma and heading together) only the damped step is bounded.

use nalgebra::{DMatrix, DVector};

use crate::correction::NC;
use crate::error::GuidanceError;

/// One damped least-squares problem.
#[derive(Debug, Clone, Copy)]
pub struct LsProblem<'a> {
    /// The sensitivity of the six scaled terminal components to the unknowns, `NC x (2N+1)`.
    pub g: &'a DMatrix<f64>,
    /// The scaled terminal misses.
    pub dpsi: &'a [f64; NC],
    /// The weight of each scaled miss (0: not judged).
    pub row_weight: &'a [f64; NC],
    /// Which unknowns may move (`len` = unknowns of the step; the cut-off is the last column
    /// of `g` when the step has it).
    pub free: &'a [bool],
    /// The Levenberg-Marquardt damping, relative to the largest diagonal entry.
    pub damping: f64,
}

/// The buffers of [`solve_ls`]: the free unknowns, the normal matrix (and its Cholesky
/// factor) and the right-hand side. They keep their size between calls, so that a cycle's
/// repeated solves of the same size do not allocate.
#[derive(Debug, Clone, Default)]
pub struct LsWorkspace {
    idx: Vec<usize>,
    a: DMatrix<f64>,
    b: DVector<f64>,
}

/// Solves `p` into `out` (resized to `p.free.len()`; fixed unknowns are 0), with the buffers
/// of `ws`.
pub fn solve_ls(
    p: &LsProblem,
    ws: &mut LsWorkspace,
    out: &mut DVector<f64>,
) -> Result<(), GuidanceError> {
    let nz = p.free.len();
    // Unknown j is column j of g: the controls first, then the cut-off (a step without a
    // free cut-off has the controls only and never reads g's last column).
    if nz > p.g.ncols() {
        return Err(GuidanceError::Singular {
            what: "least-squares unknowns",
        });
    }
    ws.idx.clear();
    ws.idx.extend((0..nz).filter(|&j| p.free[j]));
    let (idx, nf) = (&ws.idx, ws.idx.len());
    if out.len() != nz {
        *out = DVector::zeros(nz);
    }
    out.fill(0.0);
    if nf == 0 {
        return Ok(());
    }
    // Taken out for the factorisation, which consumes the matrix; put back after it.
    let mut a = std::mem::take(&mut ws.a);
    if a.shape() == (nf, nf) {
        a.fill(0.0);
    } else {
        a = DMatrix::zeros(nf, nf);
    }
    let b = &mut ws.b;
    if b.len() == nf {
        b.fill(0.0);
    } else {
        *b = DVector::zeros(nf);
    }
    for r in 0..NC {
        let w2 = p.row_weight[r] * p.row_weight[r];
        if w2 == 0.0 {
            continue;
        }
        for (i, &ji) in idx.iter().enumerate() {
            let gi = p.g[(r, ji)];
            b[i] += w2 * gi * p.dpsi[r];
            for (k, &jk) in idx.iter().enumerate() {
                a[(i, k)] += w2 * gi * p.g[(r, jk)];
            }
        }
    }
    let dmax = (0..nf).map(|i| a[(i, i)]).fold(0.0, f64::max);
    if !(dmax.is_finite() && dmax > 0.0) {
        return Err(GuidanceError::Singular {
            what: "least-squares normal matrix",
        });
    }
    let lambda = p.damping.max(1e-14) * dmax;
    for i in 0..nf {
        a[(i, i)] += lambda;
    }
    let chol = a.cholesky().ok_or(GuidanceError::Singular {
        what: "least-squares normal matrix",
    })?;
    chol.solve_mut(b);
    ws.a = chol.unpack();
    let x = &ws.b;
    if !x.iter().all(|v| v.is_finite()) {
        return Err(GuidanceError::NonFinite {
            what: "least-squares step",
        });
    }
    for (i, &j) in idx.iter().enumerate() {
        out[j] = x[i];
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Three unknowns, the middle one fixed; two weighted rows. With little damping the step
    /// is the weighted least-squares solution over the free unknowns; the fixed one stays 0.
    #[test]
    fn the_step_is_the_least_squares_solution_over_the_free_unknowns() {
        let mut g = DMatrix::zeros(NC, 3);
        g[(0, 0)] = 1.0;
        g[(0, 1)] = 5.0;
        g[(1, 2)] = 2.0;
        g[(2, 0)] = 1.0;
        let dpsi = [1.0, 4.0, 3.0, 0.0, 0.0, 0.0];
        // Rows 0 and 2 pull unknown 0 toward 1 and 3 with weights 1 and 2: the weighted mean
        // (1 * 1 + 4 * 3) / 5 = 2.6.
        let w = [1.0, 1.0, 2.0, 0.0, 0.0, 0.0];
        let mut z = DVector::zeros(0);
        let p = LsProblem {
            g: &g,
            dpsi: &dpsi,
            row_weight: &w,
            free: &[true, false, true],
            damping: 1e-12,
        };
        solve_ls(&p, &mut LsWorkspace::default(), &mut z).unwrap();
        assert!((z[0] - 2.6).abs() < 1e-9, "{z}");
        assert_eq!(z[1], 0.0);
        assert!((z[2] - 2.0).abs() < 1e-9, "{z}");
        // Heavy damping shrinks the step.
        solve_ls(
            &LsProblem { damping: 1.0, ..p },
            &mut LsWorkspace::default(),
            &mut z,
        )
        .unwrap();
        assert!(z[0] > 0.0 && z[0] < 2.0 && z[2] < 2.0, "{z}");
    }

    /// One workspace through problems of different sizes and a failed solve gives the
    /// fresh workspace's answers bit for bit.
    #[test]
    fn a_reused_workspace_gives_the_fresh_answers() {
        let g = DMatrix::from_fn(NC, 4, |r, c| 1.0 + (r * 4 + c) as f64 * 0.37 % 1.3);
        let dpsi = [0.3, -0.2, 0.5, 0.1, -0.4, 0.2];
        let w = [1.0, 2.0, 0.5, 1.0, 0.0, 3.0];
        let mut ws = LsWorkspace::default();
        let frees: [&[bool]; 4] = [
            &[true, true, true, true],
            &[true, false, true, false],
            &[false, false, false, true],
            &[true, true, true, true],
        ];
        for (i, free) in frees.iter().enumerate() {
            let p = LsProblem {
                g: &g,
                dpsi: &dpsi,
                row_weight: &w,
                free,
                damping: 1e-6,
            };
            let (mut a, mut b) = (DVector::zeros(0), DVector::zeros(0));
            solve_ls(&p, &mut ws, &mut a).unwrap();
            solve_ls(&p, &mut LsWorkspace::default(), &mut b).unwrap();
            assert_eq!(a, b, "problem {i}");
            // A failed solve (nothing judged) leaves the workspace usable.
            let none = LsProblem {
                row_weight: &[0.0; NC],
                ..p
            };
            assert!(solve_ls(&none, &mut ws, &mut a).is_err());
        }
    }

    #[test]
    fn nothing_free_is_no_step_and_nothing_judged_is_singular() {
        let g = DMatrix::from_element(NC, 2, 1.0);
        let mut z = DVector::zeros(0);
        let p = LsProblem {
            g: &g,
            dpsi: &[1.0; NC],
            row_weight: &[1.0; NC],
            free: &[false, false],
            damping: 1e-6,
        };
        solve_ls(&p, &mut LsWorkspace::default(), &mut z).unwrap();
        assert_eq!(z.as_slice(), &[0.0, 0.0]);
        let none = LsProblem {
            row_weight: &[0.0; NC],
            free: &[true, true],
            ..p
        };
        assert!(solve_ls(&none, &mut LsWorkspace::default(), &mut z).is_err());
    }
}
