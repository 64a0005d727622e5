//! One PMPC correction (paper Sec. 3.2-3.3, design-math 6.4): the minimum-effort LQ problem
//! with collocated linear dynamics, free final time and prioritised terminal conditions.
//!
//! Unknowns `z = [dU_1 (alpha, beta), .., dU_N, dtfs]` (rad, and `dtf / t_ref`). The cost is
//! `1/2 sum_k (w_k/2) |dU_k + e U_k|^2 + 1/2 rho_t dtfs^2`: the weight `w_k/2` makes a constant
//! 1 rad change cost 1/2 whatever the horizon, and `rho_t = dtf_weight * t_ref^2`.
//! The dynamics are collocated at the LG nodes with `dX_0 = 0`:
//! `sum_i D_ki dX_i = h (A_k dX_k + B_k dU_k) + 1/2 f_k dtf` and the terminal state follows
//! by Gauss quadrature, `dX_f = h sum_k w_k (A_k dX_k + B_k dU_k) + 1/2 sum_k w_k f_k dtf`.
//!
//! Three solutions of the same problem agree to ~1e-10: [`solve_condensed`] (the fast path,
//! through the sensitivity `G`), and, in the tests, `forms::solve_kkt` (the full KKT system)
//! and `forms::solve_paper` (the paper's TPBVP `S dz = K` with states and costates collocated
//! by `D` and `D†`).

use nalgebra::{DMatrix, DVector, SMatrix};
use shared_types::state::{CHI, GAMMA, LAT, LON, MASS, NU, NX, R, V};

use crate::dense::{solve_in_place, solve_slices};
use crate::error::GuidanceError;
use crate::gauss::LgGrid;
use crate::linearize::LinearModel;

#[cfg(test)]
mod forms;

/// Number of terminal conditions (the six position/velocity components, state order).
pub const NC: usize = 6;

/// What one correction solves for.
#[derive(Debug, Clone, PartialEq)]
pub struct CorrectionSpec {
    /// Conditions met exactly (state indices 0..6).
    pub primary: Vec<usize>,
    /// Conditions pursued softly, with weight `secondary_weight` on their scaled misses.
    pub secondary: Vec<usize>,
    /// Weight of the secondary scaled misses.
    pub secondary_weight: f64,
    /// `e` of the cost: 1 = minimum total effort, 0 = minimum correction.
    pub effort_e: f64,
    /// Whether `dtf` is an unknown.
    pub free_tf: bool,
    /// Weight of a 1 s change of the cut-off, per s^2.
    pub dtf_weight: f64,
}

impl CorrectionSpec {
    /// Number of unknowns `2N (+1 with free final time)`.
    pub fn nz(&self, n: usize) -> usize {
        NU * n + usize::from(self.free_tf)
    }

    /// Diagonal of the cost weight `W` and the cost's centre `z0` (`-e U` on the controls).
    pub fn weights(
        &self,
        grid: &LgGrid,
        u: &[[f64; 2]],
        t_ref_s: f64,
    ) -> (DVector<f64>, DVector<f64>) {
        let nz = self.nz(grid.n);
        let mut w = DVector::zeros(nz);
        let mut z0 = DVector::zeros(nz);
        self.weights_into(grid, u, t_ref_s, &mut w, &mut z0);
        (w, z0)
    }

    /// [`CorrectionSpec::weights`] into preallocated vectors (resized only if their length
    /// differs).
    pub fn weights_into(
        &self,
        grid: &LgGrid,
        u: &[[f64; 2]],
        t_ref_s: f64,
        w: &mut DVector<f64>,
        z0: &mut DVector<f64>,
    ) {
        let n = grid.n;
        let nz = self.nz(n);
        if w.len() != nz {
            *w = DVector::zeros(nz);
        }
        if z0.len() != nz {
            *z0 = DVector::zeros(nz);
        }
        for k in 0..n {
            for c in 0..NU {
                w[NU * k + c] = 0.5 * grid.w[k];
                z0[NU * k + c] = -self.effort_e * u[k][c];
            }
        }
        if self.free_tf {
            w[NU * n] = self.dtf_weight * t_ref_s * t_ref_s;
            z0[NU * n] = 0.0;
        }
    }
}

/// Preallocated buffers of the sensitivity computation.
#[derive(Debug, Clone)]
pub struct SensitivityWorkspace {
    m: DMatrix<f64>,
    y: DMatrix<f64>,
    /// Group blocks of the structured solve (see [`sensitivity`]), one buffer per size.
    block: Vec<f64>,
    rhs: Vec<f64>,
    /// The sensitivity `G = d(dXs_f)/dz` of all six conditions, `NC x (2N+1)`; the last
    /// column is `dtfs`.
    pub g: DMatrix<f64>,
}

impl SensitivityWorkspace {
    /// Buffers for `n` nodes.
    pub fn with_nodes(n: usize) -> SensitivityWorkspace {
        SensitivityWorkspace {
            m: DMatrix::zeros(NX * n, NX * n),
            y: DMatrix::zeros(NX * n, NC),
            block: vec![0.0; (3 * n) * (3 * n)],
            rhs: vec![0.0; 3 * n * NC],
            g: DMatrix::zeros(NC, NU * n + 1),
        }
    }
}

/// The state groups of the adjoint solve, in solve order. The equations of motion are block
/// triangular: no derivative depends on longitude; the in-plane states (r, V, gamma) do not
/// depend on latitude or heading; nothing depends on mass's derivative (constant flow).
/// So the adjoint `M^T Y = R` splits into four small solves instead of one `7N x 7N` one.
const GROUPS: [&[usize]; 4] = [&[LON], &[LAT, CHI], &[R, V, GAMMA], &[MASS]];

/// Whether `A` has the structural zeros [`GROUPS`] relies on: `A[i, l] = 0` whenever `l` is in
/// an earlier group than `i`.
fn block_triangular(a: &SMatrix<f64, NX, NX>) -> bool {
    for (gi, later) in GROUPS.iter().enumerate() {
        for earlier in &GROUPS[..gi] {
            for &i in *later {
                for &l in *earlier {
                    if a[(i, l)] != 0.0 {
                        return false;
                    }
                }
            }
        }
    }
    true
}

/// The sensitivity `G` of the six scaled terminal components to `(dU, dtfs)`, by the adjoint of
/// the collocation system `M = D ⊗ I - h blockdiag(A_k)` with six right-hand sides.
///
/// With `Y = M^-T (h w_k A_k^T)_k` and `Lambda_k = Y_k + w_k I` (the discrete costates),
/// `dG/dU_k = h Lambda_k^T B_k` and `dG/dtf = 1/2 sum_k Lambda_k^T f_k`.
///
/// The fast path uses the block-triangular structure of the equations of motion (see
/// [`GROUPS`]): four solves of sizes N, 2N, 3N and N instead of one of 7N, about 9 times fewer
/// operations at N = 10. If a Jacobian lacks that structure it falls back to the dense solve.
pub fn sensitivity(
    grid: &LgGrid,
    lin: &LinearModel,
    ws: &mut SensitivityWorkspace,
) -> Result<(), GuidanceError> {
    if !lin.a.iter().all(block_triangular) {
        return sensitivity_dense(grid, lin, ws);
    }
    start_adjoint(grid, lin, ws);
    let (n, h) = (grid.n, lin.h);
    for (gi, group) in GROUPS.iter().enumerate() {
        let g = group.len();
        let size = g * n;
        // The group's rows of M^T: (j, l) x (k, i) = D[k, j+1] delta_il - h delta_kj A_k[i, l].
        let a = &mut ws.block[..size * size];
        a.fill(0.0);
        for (li, &l) in group.iter().enumerate() {
            for j in 0..n {
                let row = g * j + li;
                for k in 0..n {
                    a[(g * k + li) * size + row] += grid.d[(k, j + 1)];
                }
                for (ii, &i) in group.iter().enumerate() {
                    a[(g * j + ii) * size + row] -= h * lin.a[j][(i, l)];
                }
            }
        }
        // Its right-hand side, less the coupling to the groups solved already:
        // (M^T)_{(k,l),(k,i)} = -h A_k[i, l] for i in an earlier group.
        let rhs = &mut ws.rhs[..size * NC];
        for c in 0..NC {
            for (li, &l) in group.iter().enumerate() {
                for k in 0..n {
                    let mut v = ws.y[(NX * k + l, c)];
                    for earlier in &GROUPS[..gi] {
                        for &i in *earlier {
                            v += h * lin.a[k][(i, l)] * ws.y[(NX * k + i, c)];
                        }
                    }
                    rhs[c * size + g * k + li] = v;
                }
            }
        }
        if !solve_slices(size, a, NC, rhs) {
            return Err(GuidanceError::Singular {
                what: "collocation matrix",
            });
        }
        for c in 0..NC {
            for (li, &l) in group.iter().enumerate() {
                for k in 0..n {
                    ws.y[(NX * k + l, c)] = rhs[c * size + g * k + li];
                }
            }
        }
    }
    assemble_g(grid, lin, ws)
}

/// The same sensitivity by one dense LU of the whole `7N x 7N` collocation matrix: the
/// reference the structured path is tested against, and its fallback.
pub fn sensitivity_dense(
    grid: &LgGrid,
    lin: &LinearModel,
    ws: &mut SensitivityWorkspace,
) -> Result<(), GuidanceError> {
    start_adjoint(grid, lin, ws);
    let (n, h) = (grid.n, lin.h);
    // M^T: (M^T)[(j,l),(k,i)] = M[(k,i),(j,l)] = D[k, j+1] delta_il - h delta_kj A_k[i,l].
    ws.m.fill(0.0);
    for k in 0..n {
        for j in 0..n {
            let d = grid.d[(k, j + 1)];
            for i in 0..NX {
                ws.m[(NX * j + i, NX * k + i)] += d;
            }
        }
        for i in 0..NX {
            for l in 0..NX {
                ws.m[(NX * k + l, NX * k + i)] -= h * lin.a[k][(i, l)];
            }
        }
    }
    if !solve_in_place(&mut ws.m, &mut ws.y) {
        return Err(GuidanceError::Singular {
            what: "collocation matrix",
        });
    }
    assemble_g(grid, lin, ws)
}

/// Sizes the workspace for the grid and sets the adjoint's right-hand side: the quadrature
/// row's state terms, `h w_k A_k^T` (columns = conditions), in `ws.y`.
fn start_adjoint(grid: &LgGrid, lin: &LinearModel, ws: &mut SensitivityWorkspace) {
    let n = grid.n;
    if ws.m.nrows() != NX * n {
        *ws = SensitivityWorkspace::with_nodes(n);
    }
    for k in 0..n {
        for l in 0..NX {
            for c in 0..NC {
                ws.y[(NX * k + l, c)] = lin.h * grid.w[k] * lin.a[k][(c, l)];
            }
        }
    }
}

/// `G` from the adjoint solution `Y` held in the workspace.
fn assemble_g(
    grid: &LgGrid,
    lin: &LinearModel,
    ws: &mut SensitivityWorkspace,
) -> Result<(), GuidanceError> {
    let n = grid.n;
    let h = lin.h;
    ws.g.fill(0.0);
    for k in 0..n {
        for c in 0..NC {
            for q in 0..NU {
                let mut s = 0.0;
                let mut sf = 0.0;
                for i in 0..NX {
                    let lam = ws.y[(NX * k + i, c)] + if i == c { grid.w[k] } else { 0.0 };
                    s += lam * lin.b[k][(i, q)];
                    if q == 0 {
                        sf += lam * lin.f[k][i];
                    }
                }
                ws.g[(c, NU * k + q)] = h * s;
                if q == 0 {
                    ws.g[(c, NU * n)] += 0.5 * lin.t_ref_s * sf;
                }
            }
        }
    }
    if ws.g.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(GuidanceError::NonFinite {
            what: "sensitivity",
        })
    }
}

/// The prioritised minimum-effort step from the sensitivity (design-math 6.4 step 5c):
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
/// secondary step would otherwise push past an actuator bound. Fixed-size, so building and
/// solving with pins does not touch the heap.
#[derive(Debug, Clone)]
pub struct Pins {
    len: usize,
    coef: [[f64; NZ_MAX]; MAX_PINS],
    rhs: [f64; MAX_PINS],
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

/// The column of `G` of unknown `j`: node unknowns map to themselves, `dtfs` to the last.
#[derive(Debug, Clone, Copy)]
struct GCols {
    ncol_u: usize,
    last: usize,
}

impl GCols {
    fn of(self, j: usize) -> usize {
        if j < self.ncol_u { j } else { self.last }
    }
}

/// `H^-1` of the condensed cost's Hessian `H = W + sigma G_s' G_s` by Woodbury:
/// `H^-1 v = W^-1 v - (G_s W^-1)' core^-1 (G_s W^-1 v)`, `core = I/sigma + G_s W^-1 G_s'`.
/// On the stack, sized for the largest grid.
struct HessianInverse {
    nz: usize,
    ns: usize,
    /// Whether the secondary term is on (otherwise `H = W`).
    with_secondary: bool,
    winv: [f64; NZ_MAX],
    gs_w: [[f64; NZ_MAX]; NC],
    /// Column-major `ns x ns`, symmetric.
    core: [f64; NC * NC],
}

impl HessianInverse {
    fn new(nz: usize) -> HessianInverse {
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
    fn factor(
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
    fn apply(&self, v: &[f64; NZ_MAX], res: &mut [f64; NZ_MAX]) -> bool {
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
fn linear_term(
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
struct ConstraintRows<'a> {
    spec: &'a CorrectionSpec,
    g_all: &'a DMatrix<f64>,
    dpsi: &'a [f64; NC],
    pins: Option<&'a Pins>,
    gcol: GCols,
    /// Primary rows.
    np: usize,
    /// All rows.
    nr: usize,
}

impl ConstraintRows<'_> {
    /// `A[r][j]`.
    fn coef(&self, r: usize, j: usize) -> f64 {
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
fn multipliers<const R: usize>(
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

/// `target - predicted` on the six position/velocity components.
pub fn miss(target: &shared_types::state::State, xf: &shared_types::state::State) -> [f64; NC] {
    let mut d = [0.0; NC];
    for (c, v) in d.iter_mut().enumerate() {
        *v = target[c] - xf[c];
    }
    d
}

#[cfg(test)]
pub(crate) mod tests {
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

    fn sens_vs_fd(n: usize) {
        let s = setup(n);
        let mut ws = SensitivityWorkspace::with_nodes(n);
        sensitivity(&s.grid, &s.lin, &mut ws).unwrap();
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
        let s = setup(10);
        let mut ws = SensitivityWorkspace::with_nodes(10);
        sensitivity(&s.grid, &s.lin, &mut ws).unwrap();
        let dpsi = [0.8, -0.3, 0.2, 1.5, -0.7, 0.4];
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
        let s = setup(10);
        let mut ws = SensitivityWorkspace::with_nodes(10);
        sensitivity(&s.grid, &s.lin, &mut ws).unwrap();
        let dpsi = [0.8, -0.3, 0.2, 1.5, -0.7, 0.4];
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
        let s = setup(10);
        let mut ws = SensitivityWorkspace::with_nodes(10);
        sensitivity(&s.grid, &s.lin, &mut ws).unwrap();
        let (w, z0) = spec.weights(&s.grid, &s.profile.u, s.lin.t_ref_s);
        let dpsi = [0.8, -0.3, 0.2, 1.5, -0.7, 0.4];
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
        let s = setup(10);
        let mut ws = SensitivityWorkspace::with_nodes(10);
        sensitivity(&s.grid, &s.lin, &mut ws).unwrap();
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
}
