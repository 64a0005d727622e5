//! The condensed solve of one correction through `G`, free or with pinned node values.

use super::*;

/// The prioritised minimum-effort step from the sensitivity (docs/math.md §4 step 5c):
/// `min 1/2 |z - z0|_W^2 + 1/2 sigma |G_s z - b_s|^2  s.t.  G_p z = b_p`,
/// i.e. `z = H^-1 (q + G_p' mu)` with `H = W + sigma G_s'G_s`, `q = W z0 + sigma G_s' b_s`.
/// `dpsi` holds the six scaled terminal misses `(target - predicted) / Sx`.
pub fn solve_condensed(
    spec: &CorrectionSpec,
    g_all: &DMatrix<f64>,
    w: &DVector<f64>,
    z0: &DVector<f64>,
    dpsi: &[f64; NC],
) -> Result<DVector<f64>, GuidanceError> {
    let nz = w.len();
    let ncol_u = nz - usize::from(spec.free_tf);
    let take = |rows: &[usize]| {
        let mut g = DMatrix::zeros(rows.len(), nz);
        let mut b = DVector::zeros(rows.len());
        for (r, &c) in rows.iter().enumerate() {
            for j in 0..ncol_u {
                g[(r, j)] = g_all[(c, j)];
            }
            if spec.free_tf {
                g[(r, nz - 1)] = g_all[(c, g_all.ncols() - 1)];
            }
            b[r] = dpsi[c];
        }
        (g, b)
    };
    let (gp, bp) = take(&spec.primary);
    let (gs, bs) = take(&spec.secondary);
    let sigma = spec.secondary_weight;
    // H = W + sigma G_s'G_s is a diagonal plus a rank-|s| term: apply its inverse by the
    // Woodbury identity, H^-1 v = W^-1 v - W^-1 G_s' (I/sigma + G_s W^-1 G_s')^-1 G_s W^-1 v,
    // which needs only an |s| x |s| solve.
    if w.iter().any(|&v| !(v > 0.0 && v.is_finite())) {
        return Err(GuidanceError::Singular {
            what: "cost weights",
        });
    }
    let winv = w.map(|v| 1.0 / v);
    let with_secondary = !spec.secondary.is_empty() && sigma > 0.0;
    let mut q = w.component_mul(z0);
    let (gs_w, ss_lu) = if with_secondary {
        q += gs.transpose() * &bs * sigma;
        let mut gs_w = gs.clone();
        for j in 0..nz {
            gs_w.column_mut(j).scale_mut(winv[j]);
        }
        let mut ss = &gs_w * gs.transpose();
        for i in 0..ss.nrows() {
            ss[(i, i)] += 1.0 / sigma;
        }
        (Some(gs_w), Some(ss.lu()))
    } else {
        (None, None)
    };
    let apply_hinv = |v: &DVector<f64>| -> Option<DVector<f64>> {
        let mut out = v.component_mul(&winv);
        if let (Some(gs_w), Some(lu)) = (&gs_w, &ss_lu) {
            let t = lu.solve(&(gs_w * v))?;
            out -= gs_w.transpose() * t;
        }
        Some(out)
    };
    let singular = GuidanceError::Singular {
        what: "cost Hessian",
    };
    let hq = apply_hinv(&q).ok_or(singular.clone())?;
    if spec.primary.is_empty() {
        return Ok(hq);
    }
    let mut hgp = DMatrix::zeros(nz, gp.nrows());
    for r in 0..gp.nrows() {
        let col = apply_hinv(&gp.row(r).transpose()).ok_or(singular.clone())?;
        hgp.set_column(r, &col);
    }
    let s = &gp * &hgp;
    let rhs = &bp - &gp * &hq;
    let mu = s.lu().solve(&rhs).ok_or(GuidanceError::Singular {
        what: "condensed system G W^-1 G'",
    })?;
    let z = hq + hgp * mu;
    if z.iter().all(|v| v.is_finite()) {
        Ok(z)
    } else {
        Err(GuidanceError::NonFinite { what: "step" })
    }
}

/// Largest number of unknowns `2N + 1`.
pub const NZ_MAX: usize = 2 * crate::gauss::MAX_NODES + 1;

/// Most pinned rows one step can carry.
pub const MAX_PINS: usize = 24;

/// Extra equality rows `a_i . z = r_i` of a step, beside the primary conditions: the linear
/// mode pins a command value (a node, or the profile's value at a horizon end) that its
/// secondary step would otherwise push past an actuator bound, and the change between
/// adjacent check points that it would push past the rate limit. Fixed-size, so building and
/// solving with pins does not touch the heap.
#[derive(Debug, Clone)]
pub struct Pins {
    len: usize,
    pub(super) coef: [[f64; NZ_MAX]; MAX_PINS],
    pub(super) rhs: [f64; MAX_PINS],
}

impl Default for Pins {
    fn default() -> Self {
        Pins {
            len: 0,
            coef: [[0.0; NZ_MAX]; MAX_PINS],
            rhs: [0.0; MAX_PINS],
        }
    }
}

impl Pins {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Removes every row.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Adds the row `sum_j coef[j] z_j = rhs` (`coef` no longer than `NZ_MAX`); false when full.
    pub fn push(&mut self, coef: &[f64], rhs: f64) -> bool {
        if self.len == MAX_PINS || coef.len() > NZ_MAX {
            return false;
        }
        let row = &mut self.coef[self.len];
        row.fill(0.0);
        row[..coef.len()].copy_from_slice(coef);
        self.rhs[self.len] = rhs;
        self.len += 1;
        true
    }
}

/// [`solve_condensed`] into `out` without touching the heap: the same formulas on stack
/// buffers sized for the largest grid (the guidance cycle's path).
pub fn solve_condensed_into(
    spec: &CorrectionSpec,
    g_all: &DMatrix<f64>,
    w: &DVector<f64>,
    z0: &DVector<f64>,
    dpsi: &[f64; NC],
    out: &mut DVector<f64>,
) -> Result<(), GuidanceError> {
    // Sized for the primary rows only: the buffers are on the stack and zeroed per call, and
    // the pinned path's (24 more rows) cost ~15 us to zero.
    solve_rows::<NC>(spec, g_all, w, z0, dpsi, None, out)
}

/// [`solve_condensed_into`] with the rows of `pins` as further equality constraints (the
/// same minimum-effort step, now also meeting `a_i . z = r_i`).
pub fn solve_pinned_into(
    spec: &CorrectionSpec,
    g_all: &DMatrix<f64>,
    w: &DVector<f64>,
    z0: &DVector<f64>,
    dpsi: &[f64; NC],
    pins: &Pins,
    out: &mut DVector<f64>,
) -> Result<(), GuidanceError> {
    solve_rows::<{ NC + MAX_PINS }>(spec, g_all, w, z0, dpsi, Some(pins), out)
}

/// The condensed solve with at most `R` constraint rows (the primary conditions, then the
/// pins): `z = H^-1 q + H^-1 A' mu` with `mu` from the `nr x nr` system
/// `(A H^-1 A') mu = b - A H^-1 q`.
fn solve_rows<const R: usize>(
    spec: &CorrectionSpec,
    g_all: &DMatrix<f64>,
    w: &DVector<f64>,
    z0: &DVector<f64>,
    dpsi: &[f64; NC],
    pins: Option<&Pins>,
    out: &mut DVector<f64>,
) -> Result<(), GuidanceError> {
    let nz = w.len();
    if nz > NZ_MAX || z0.len() != nz || out.len() != nz || g_all.nrows() != NC {
        return Err(GuidanceError::Singular {
            what: "condensed system dimensions",
        });
    }
    let (np, ns) = (spec.primary.len(), spec.secondary.len());
    if np > NC || ns > NC {
        return Err(GuidanceError::Singular {
            what: "condition sets",
        });
    }
    let gcol = GCols {
        ncol_u: nz - usize::from(spec.free_tf),
        last: g_all.ncols().saturating_sub(1),
    };
    let mut hinv = HessianInverse::new(nz);
    hinv.factor(spec, g_all, w, gcol)?;
    let singular = GuidanceError::Singular {
        what: "cost Hessian",
    };
    let q = linear_term(spec, g_all, w, z0, dpsi, gcol, hinv.with_secondary);
    let mut hq = [0.0; NZ_MAX];
    if !hinv.apply(&q, &mut hq) {
        return Err(singular);
    }
    let rows = ConstraintRows {
        spec,
        g_all,
        dpsi,
        pins,
        gcol,
        np,
        nr: np + pins.map_or(0, Pins::len),
    };
    if rows.nr > R {
        return Err(GuidanceError::Singular {
            what: "too many constraint rows",
        });
    }
    let mut hgp = [[0.0; NZ_MAX]; R];
    let mut tmp = [0.0; NZ_MAX];
    for (r, h) in hgp.iter_mut().enumerate().take(rows.nr) {
        for (j, t) in tmp.iter_mut().enumerate().take(nz) {
            *t = rows.coef(r, j);
        }
        if !hinv.apply(&tmp, h) {
            return Err(singular);
        }
    }
    let mu = multipliers::<R>(&rows, nz, &hq, &hgp)?;
    for j in 0..nz {
        let mut v = hq[j];
        for r in 0..rows.nr {
            v += hgp[r][j] * mu[r];
        }
        out[j] = v;
    }
    if out.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(GuidanceError::NonFinite { what: "step" })
    }
}
