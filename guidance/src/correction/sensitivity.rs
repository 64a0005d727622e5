//! The sensitivity `G` of the terminal state to the node controls and the cut-off time: the
//! adjoint of the collocated dynamics.

use super::*;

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
pub(super) fn block_triangular(a: &SMatrix<f64, NX, NX>) -> bool {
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
