//! The pieces of the condensed solve: `G`'s columns, the inverse Hessian, the linear term,
//! the constraint rows and their multipliers.

use super::*;

/// The column of `G` of unknown `j`: node unknowns map to themselves, `dtfs` to the last.
#[derive(Debug, Clone, Copy)]
pub(super) struct GCols {
    pub(super) ncol_u: usize,
    pub(super) last: usize,
}

impl GCols {
    fn of(self, j: usize) -> usize {
        if j < self.ncol_u { j } else { self.last }
    }
}

/// `H^-1` of the condensed cost's Hessian `H = W + sigma G_s' G_s` by Woodbury:
/// `H^-1 v = W^-1 v - (G_s W^-1)' core^-1 (G_s W^-1 v)`, `core = I/sigma + G_s W^-1 G_s'`.
/// On the stack, sized for the largest grid.
pub(super) struct HessianInverse {
    nz: usize,
    ns: usize,
    /// Whether the secondary term is on (otherwise `H = W`).
    pub(super) with_secondary: bool,
    winv: [f64; NZ_MAX],
    gs_w: [[f64; NZ_MAX]; NC],
    /// Column-major `ns x ns`, symmetric.
    core: [f64; NC * NC],
}

impl HessianInverse {
    pub(super) fn new(nz: usize) -> HessianInverse {
        HessianInverse {
            nz,
            ns: 0,
            with_secondary: false,
            winv: [0.0; NZ_MAX],
            gs_w: [[0.0; NZ_MAX]; NC],
            core: [0.0; NC * NC],
        }
    }

    /// `W^-1`, `G_s W^-1` and the Woodbury core of `spec`; every weight must be finite and
    /// positive.
    pub(super) fn factor(
        &mut self,
        spec: &CorrectionSpec,
        g_all: &DMatrix<f64>,
        w: &DVector<f64>,
        gcol: GCols,
    ) -> Result<(), GuidanceError> {
        let nz = self.nz;
        let sigma = spec.secondary_weight;
        self.ns = spec.secondary.len();
        self.with_secondary = self.ns > 0 && sigma > 0.0;
        for j in 0..nz {
            if !(w[j] > 0.0 && w[j].is_finite()) {
                return Err(GuidanceError::Singular {
                    what: "cost weights",
                });
            }
            self.winv[j] = 1.0 / w[j];
        }
        if !self.with_secondary {
            return Ok(());
        }
        let ns = self.ns;
        for (r, &c) in spec.secondary.iter().enumerate() {
            for j in 0..nz {
                self.gs_w[r][j] = g_all[(c, gcol.of(j))] * self.winv[j];
            }
        }
        for (r, &c) in spec.secondary.iter().enumerate() {
            for q in 0..ns {
                let mut v = if r == q { 1.0 / sigma } else { 0.0 };
                for j in 0..nz {
                    v += self.gs_w[q][j] * g_all[(c, gcol.of(j))];
                }
                self.core[q * ns + r] = v;
            }
        }
        Ok(())
    }

    /// `res = H^-1 v`; false when the core is singular.
    pub(super) fn apply(&self, v: &[f64; NZ_MAX], res: &mut [f64; NZ_MAX]) -> bool {
        let (nz, ns) = (self.nz, self.ns);
        for j in 0..nz {
            res[j] = self.winv[j] * v[j];
        }
        if self.with_secondary {
            let mut t = [0.0; NC];
            for (tr, gs) in t.iter_mut().zip(&self.gs_w).take(ns) {
                *tr = (0..nz).map(|j| gs[j] * v[j]).sum();
            }
            let mut a = self.core;
            if !crate::dense::solve_slices(ns, &mut a[..ns * ns], 1, &mut t[..ns]) {
                return false;
            }
            for (j, rj) in res.iter_mut().enumerate().take(nz) {
                let mut corr = 0.0;
                for (tr, gs) in t.iter().zip(&self.gs_w).take(ns) {
                    corr += gs[j] * tr;
                }
                *rj -= corr;
            }
        }
        true
    }
}

/// The cost's linear term `q = W z0 + sigma G_s' dpsi_s` (the secondary part only when it is
/// on).
pub(super) fn linear_term(
    spec: &CorrectionSpec,
    g_all: &DMatrix<f64>,
    w: &DVector<f64>,
    z0: &DVector<f64>,
    dpsi: &[f64; NC],
    gcol: GCols,
    with_secondary: bool,
) -> [f64; NZ_MAX] {
    let sigma = spec.secondary_weight;
    let mut q = [0.0; NZ_MAX];
    for j in 0..w.len() {
        q[j] = w[j] * z0[j];
        if with_secondary {
            for &c in &spec.secondary {
                q[j] += sigma * g_all[(c, gcol.of(j))] * dpsi[c];
            }
        }
    }
    q
}

/// The step's equality rows `A z = b`: the primary conditions (`G_p z = dpsi_p`), then the
/// pins.
pub(super) struct ConstraintRows<'a> {
    pub(super) spec: &'a CorrectionSpec,
    pub(super) g_all: &'a DMatrix<f64>,
    pub(super) dpsi: &'a [f64; NC],
    pub(super) pins: Option<&'a Pins>,
    pub(super) gcol: GCols,
    /// Primary rows.
    pub(super) np: usize,
    /// All rows.
    pub(super) nr: usize,
}

impl ConstraintRows<'_> {
    /// `A[r][j]`.
    pub(super) fn coef(&self, r: usize, j: usize) -> f64 {
        if r < self.np {
            self.g_all[(self.spec.primary[r], self.gcol.of(j))]
        } else {
            self.pins.map_or(0.0, |p| p.coef[r - self.np][j])
        }
    }

    /// `b[r]`.
    fn rhs(&self, r: usize) -> f64 {
        if r < self.np {
            self.dpsi[self.spec.primary[r]]
        } else {
            self.pins.map_or(0.0, |p| p.rhs[r - self.np])
        }
    }
}

/// The multipliers `mu` of `(A H^-1 A') mu = b - A H^-1 q`, from `hq = H^-1 q` and the rows
/// `hgp[r] = H^-1 A[r]'`.
pub(super) fn multipliers<const R: usize>(
    rows: &ConstraintRows,
    nz: usize,
    hq: &[f64; NZ_MAX],
    hgp: &[[f64; NZ_MAX]; R],
) -> Result<[f64; R], GuidanceError> {
    let nr = rows.nr;
    // nr x nr, column-major, packed at the start of an R x R buffer.
    let mut smat_buf = [[0.0; R]; R];
    let smat = smat_buf.as_flattened_mut();
    let mut rhs = [0.0; R];
    for r in 0..nr {
        let gq: f64 = (0..nz).map(|j| rows.coef(r, j) * hq[j]).sum();
        rhs[r] = rows.rhs(r) - gq;
        for q2 in 0..nr {
            let v: f64 = (0..nz).map(|j| rows.coef(r, j) * hgp[q2][j]).sum();
            smat[q2 * nr + r] = v;
        }
    }
    if nr > 0 && !crate::dense::solve_slices(nr, &mut smat[..nr * nr], 1, &mut rhs[..nr]) {
        return Err(GuidanceError::Singular {
            what: "condensed system G W^-1 G'",
        });
    }
    Ok(rhs)
}
