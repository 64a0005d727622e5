//! Two more forms of the correction step, kept to check [`super::solve_condensed`] against
//! (test-only: the guidance uses the condensed solve): [`solve_kkt`] (the full KKT system)
//! and [`solve_paper`] (the paper's TPBVP `S dz = K` with states and costates collocated by
//! `D` and `D†`). All three agree to ~1e-10 (`correction::tests`).
#![cfg(test)]

use nalgebra::{DMatrix, DVector};
use shared_types::state::{NU, NX};

use super::{CorrectionSpec, NC};
use crate::error::GuidanceError;
use crate::gauss::LgGrid;
use crate::linearize::LinearModel;

/// One correction step's inputs, as both forms take them.
#[derive(Clone, Copy)]
pub struct Step<'a> {
    /// The LG grid.
    pub grid: &'a LgGrid,
    /// The linearisation about the current prediction.
    pub lin: &'a LinearModel,
    /// Which conditions and costs.
    pub spec: &'a CorrectionSpec,
    /// Cost weights of `z`.
    pub w: &'a DVector<f64>,
    /// The cost's centre.
    pub z0: &'a DVector<f64>,
    /// Scaled misses to remove.
    pub dpsi: &'a [f64; NC],
}

/// The same equality-constrained step (primary conditions only) from the full KKT system over
/// `(dX_1..N, dU, dtf, dX_f)` and the multipliers of collocation, quadrature and terminal rows.
pub fn solve_kkt(p: &Step<'_>) -> Result<DVector<f64>, GuidanceError> {
    let (grid, lin, spec) = (p.grid, p.lin, p.spec);
    let (w, z0, dpsi) = (p.w, p.z0, p.dpsi);
    let n = grid.n;
    let h = lin.h;
    let nz = spec.nz(n);
    let nxv = NX * n;
    let (ix_z, ix_f) = (nxv, nxv + nz);
    let nv = nxv + nz + NX;
    let nc = spec.primary.len();
    let ne = nxv + NX + nc;
    let mut k = DMatrix::<f64>::zeros(nv + ne, nv + ne);
    let mut r = DVector::<f64>::zeros(nv + ne);
    for j in 0..nz {
        k[(ix_z + j, ix_z + j)] = w[j];
        r[ix_z + j] = w[j] * z0[j];
    }
    let put = |row: usize, col: usize, v: f64, k: &mut DMatrix<f64>| {
        k[(nv + row, col)] += v;
        k[(col, nv + row)] += v;
    };
    for kk in 0..n {
        for i in 0..NX {
            let row = NX * kk + i;
            for j in 0..n {
                put(row, NX * j + i, grid.d[(kk, j + 1)], &mut k);
            }
            for l in 0..NX {
                put(row, NX * kk + l, -h * lin.a[kk][(i, l)], &mut k);
                // quadrature row i: dX_f - h sum w_k A_k dX_k - ...
                put(
                    nxv + i,
                    NX * kk + l,
                    -h * grid.w[kk] * lin.a[kk][(i, l)],
                    &mut k,
                );
            }
            for q in 0..NU {
                put(row, ix_z + NU * kk + q, -h * lin.b[kk][(i, q)], &mut k);
                put(
                    nxv + i,
                    ix_z + NU * kk + q,
                    -h * grid.w[kk] * lin.b[kk][(i, q)],
                    &mut k,
                );
            }
            if spec.free_tf {
                put(
                    row,
                    ix_z + NU * n,
                    -0.5 * lin.t_ref_s * lin.f[kk][i],
                    &mut k,
                );
                put(
                    nxv + i,
                    ix_z + NU * n,
                    -0.5 * lin.t_ref_s * grid.w[kk] * lin.f[kk][i],
                    &mut k,
                );
            }
        }
    }
    for i in 0..NX {
        put(nxv + i, ix_f + i, 1.0, &mut k);
    }
    for (rr, &c) in spec.primary.iter().enumerate() {
        put(nxv + NX + rr, ix_f + c, 1.0, &mut k);
        r[nv + nxv + NX + rr] = dpsi[c];
    }
    let sol = k
        .lu()
        .solve(&r)
        .ok_or(GuidanceError::Singular { what: "KKT matrix" })?;
    Ok(sol.rows(ix_z, nz).into_owned())
}

/// The same step from the paper's TPBVP (eq. 12-17) as one linear system `S dz = K` over the
/// collocated state deviations `dX_1..N`, costates `lambda_1..N` (collocated with `D†`, whose
/// last column carries `lambda_f`), the terminal multipliers `nu` and `dtf`, with the optimal
/// control eliminated: `dU_k = z0_k + (h / rho_u) B_k' lambda_k` (`rho_u = 1/2`; the paper's
/// `-R^-1 B' lambda` with the opposite sign convention for `lambda`).
pub fn solve_paper(p: &Step<'_>) -> Result<DVector<f64>, GuidanceError> {
    let (grid, lin, spec) = (p.grid, p.lin, p.spec);
    let (w, z0, dpsi) = (p.w, p.z0, p.dpsi);
    let n = grid.n;
    let h = lin.h;
    let nxv = NX * n;
    let nc = spec.primary.len();
    let (il, inu, it) = (nxv, 2 * nxv, 2 * nxv + nc);
    let nsz = 2 * nxv + nc + usize::from(spec.free_tf);
    let mut s = DMatrix::<f64>::zeros(nsz, nsz);
    let mut kv = DVector::<f64>::zeros(nsz);
    let tr = lin.t_ref_s;
    let rho_t = if spec.free_tf { w[NU * n] } else { 1.0 };
    // dU_k = z0_k + (1/rho_u) h B_k' lambda_k, where rho_u = W_k / w_k = 1/2.
    let rho_u = 0.5;
    for k in 0..n {
        let bbt = lin.b[k] * lin.b[k].transpose();
        let bz0 = lin.b[k] * nalgebra::Vector2::new(z0[NU * k], z0[NU * k + 1]);
        for i in 0..NX {
            let row = NX * k + i;
            // Collocation: sum_i D_ki dX_i - h A_k dX_k - (h^2/rho_u) B_k B_k' lambda_k
            //              - 1/2 t_ref f_k dtfs = h B_k z0_k.
            for j in 0..n {
                s[(row, NX * j + i)] += grid.d[(k, j + 1)];
            }
            for l in 0..NX {
                s[(row, NX * k + l)] -= h * lin.a[k][(i, l)];
                s[(row, il + NX * k + l)] -= h * h / rho_u * bbt[(i, l)];
            }
            if spec.free_tf {
                s[(row, it)] -= 0.5 * tr * lin.f[k][i];
            }
            kv[row] = h * bz0[i];
            // Costate: sum_j D†_kj lambda_j + D†_k,N+1 lambda_f + h A_k' lambda_k = 0 with
            // lambda_f = -E' nu (transversality, eq. 14).
            let crow = il + NX * k + i;
            for j in 0..n {
                s[(crow, il + NX * j + i)] += grid.d_dagger[(k, j)];
            }
            for (r, &c) in spec.primary.iter().enumerate() {
                if c == i {
                    s[(crow, inu + r)] -= grid.d_dagger[(k, n)];
                }
            }
            for l in 0..NX {
                s[(crow, il + NX * k + l)] += h * lin.a[k][(l, i)];
            }
        }
    }
    // Terminal rows: E [h sum w_k (A_k dX_k + B_k dU_k) + 1/2 t_ref sum w_k f_k dtfs] = b.
    for (r, &c) in spec.primary.iter().enumerate() {
        let row = inu + r;
        let mut rhs = dpsi[c];
        for k in 0..n {
            for l in 0..NX {
                s[(row, NX * k + l)] += h * grid.w[k] * lin.a[k][(c, l)];
                let mut bb = 0.0;
                for q in 0..NU {
                    bb += lin.b[k][(c, q)] * lin.b[k][(l, q)];
                }
                s[(row, il + NX * k + l)] += h * grid.w[k] * h / rho_u * bb;
            }
            for q in 0..NU {
                rhs -= h * grid.w[k] * lin.b[k][(c, q)] * z0[NU * k + q];
            }
            if spec.free_tf {
                s[(row, it)] += 0.5 * tr * grid.w[k] * lin.f[k][c];
            }
        }
        kv[row] = rhs;
    }
    // Free final time: rho_t dtfs - 1/2 t_ref sum w_k f_k' lambda_k = 0.
    if spec.free_tf {
        s[(it, it)] = rho_t;
        for k in 0..n {
            for l in 0..NX {
                s[(it, il + NX * k + l)] -= 0.5 * tr * grid.w[k] * lin.f[k][l];
            }
        }
    }
    let sol = s.lu().solve(&kv).ok_or(GuidanceError::Singular {
        what: "paper S matrix",
    })?;
    let nz = spec.nz(n);
    let mut z = DVector::zeros(nz);
    for k in 0..n {
        for q in 0..NU {
            let mut v = 0.0;
            for l in 0..NX {
                v += lin.b[k][(l, q)] * sol[il + NX * k + l];
            }
            z[NU * k + q] = z0[NU * k + q] + h / rho_u * v;
        }
    }
    if spec.free_tf {
        z[NU * n] = sol[it];
    }
    Ok(z)
}
