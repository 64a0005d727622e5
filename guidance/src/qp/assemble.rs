//! Filling the QP's matrices and vectors in place, and Clarabel's settings.

use super::*;

impl QpWorkspace {
    /// Fills `P` (upper triangle), `q`, `A`, `b` in Clarabel's form, scaled by `1 / kappa`, and
    /// returns `kappa`. Every entry of the pattern is stored whatever its value (a weight, a
    /// sensitivity or an end weight may be exactly 0), so the same pattern gives the same
    /// `colptr` and `rowval` on every call, which the in-place update requires. The buffers
    /// are cleared and refilled, so they allocate only while they grow.
    pub(super) fn fill(&mut self, p: &QpProblem, pattern: &QpPattern) -> f64 {
        let rows = RowLayout::of(pattern);
        self.fill_cost(p, pattern);
        self.fill_constraints(p, pattern, &rows);
        self.fill_rhs(p, &rows);
        self.rescale(p)
    }

    /// `P` (upper triangle) and `q`: the weighted step and the secondary term on `z`, then
    /// the slack weight on `s`.
    fn fill_cost(&mut self, p: &QpProblem, pattern: &QpPattern) {
        let (spec, g_all, w, z0, dpsi) = (p.spec, p.g_all, p.w, p.z0, p.dpsi);
        let ncol_u = NU * pattern.n;
        let nz = spec.nz(pattern.n);
        let (np, ne) = (pattern.np, pattern.eq_rows());
        let nx = pattern.columns(nz);
        // Column of G for unknown j.
        let gcol = |j: usize| if j < ncol_u { j } else { g_all.ncols() - 1 };
        let sigma = spec.secondary_weight;
        let secondary = pattern.secondary;
        let pm = &mut self.p;
        let p_nnz = if secondary { nz * (nz + 1) / 2 } else { nz } + ne;
        clear_csc(pm, nx, nx, p_nnz);
        let q = &mut self.q;
        q.clear();
        q.resize(nx, 0.0);
        for j in 0..nz {
            let gj = gcol(j);
            if secondary {
                for i in 0..=j {
                    let gi = gcol(i);
                    let mut v: f64 = spec
                        .secondary
                        .iter()
                        .map(|&c| g_all[(c, gi)] * g_all[(c, gj)])
                        .sum();
                    v *= sigma;
                    if i == j {
                        v += w[j];
                    }
                    pm.rowval.push(i);
                    pm.nzval.push(v);
                }
                q[j] = -w[j] * z0[j]
                    - sigma
                        * spec
                            .secondary
                            .iter()
                            .map(|&c| g_all[(c, gj)] * dpsi[c])
                            .sum::<f64>();
            } else {
                pm.rowval.push(j);
                pm.nzval.push(w[j]);
                q[j] = -w[j] * z0[j];
            }
            pm.colptr.push(pm.rowval.len());
        }
        // The slacks: the primary rows' at rho_s, the sparse secondary rows' at sigma.
        for r in 0..ne {
            pm.rowval.push(nz + r);
            pm.nzval
                .push(if r < np { p.bounds.slack_weight } else { sigma });
            pm.colptr.push(pm.rowval.len());
        }
        // The end unknowns cost nothing (their pivots get Clarabel's static regularisation).
        for _ in 0..pattern.aux() {
            pm.colptr.push(pm.rowval.len());
        }
    }

    /// `A`, column by column: each step unknown's entries in the equality, end-unknown
    /// definition, node, rate, dtf and end rows, then each slack's in its equality row, then
    /// (with end unknowns) each end unknown's in its definition row and the end rows.
    fn fill_constraints(&mut self, p: &QpProblem, pattern: &QpPattern, rows: &RowLayout) {
        let (spec, g_all) = (p.spec, p.g_all);
        let n = pattern.n;
        let ncol_u = NU * n;
        let nz = spec.nz(n);
        let ne = pattern.eq_rows();
        let gcol = |j: usize| if j < ncol_u { j } else { g_all.ncols() - 1 };
        // The equality rows' conditions: primary, then the sparse secondary ones.
        let eq = || spec.primary.iter().chain(&spec.secondary[..pattern.ns]);
        let a = &mut self.a;
        let aux = pattern.aux() > 0;
        // Equality rows, node rows, rate rows (two nodes per pair), dtf rows, end rows (dense
        // in the nodes, or the end unknowns' definitions, the end nodes' entries and the end
        // unknowns' columns), slacks.
        let end_nnz = match p.ends {
            Some(_) if aux => 2 * ncol_u + 4 * NU + 5 * pattern.aux(),
            Some(_) => 8 * ncol_u,
            None => 0,
        };
        let a_nnz = ne * nz
            + 2 * ncol_u
            + 4 * NU * (n - 1)
            + if spec.free_tf { 2 } else { 0 }
            + end_nnz
            + ne;
        clear_csc(a, rows.m, pattern.columns(nz), a_nnz);
        for j in 0..nz {
            let gj = gcol(j);
            for (r, &c) in eq().enumerate() {
                a.rowval.push(r);
                a.nzval.push(g_all[(c, gj)]);
            }
            if j < ncol_u {
                push_node_column(a, j, n, rows, p.ends, aux);
            } else {
                a.rowval.extend([rows.dtf, rows.dtf + 1]);
                a.nzval.extend([1.0, -1.0]);
            }
            a.colptr.push(a.rowval.len());
        }
        for r in 0..ne {
            a.rowval.push(r);
            a.nzval.push(1.0);
            a.colptr.push(a.rowval.len());
        }
        if aux {
            push_end_columns(a, rows);
        }
    }

    /// `b`: the scaled misses on the primary rows, and each bound's room from the current
    /// profile (never below 0).
    fn fill_rhs(&mut self, p: &QpProblem, rows: &RowLayout) {
        let (u, node_t_s, bounds) = (p.u, p.node_t_s, p.bounds);
        let n = u.len();
        let b = &mut self.b;
        b.clear();
        b.resize(rows.m, 0.0);
        // The slacked equality rows: primary, sparse secondary (then the end-unknown
        // definitions, whose right-hand side is 0, then the node rows).
        let ns = rows.aux - p.spec.primary.len();
        for (r, &c) in p
            .spec
            .primary
            .iter()
            .chain(&p.spec.secondary[..ns])
            .enumerate()
        {
            b[r] = p.dpsi[c];
        }
        for (k, uk) in u.iter().enumerate() {
            for (c, &v) in uk.iter().enumerate() {
                let j = NU * k + c;
                b[rows.node + 2 * j] = bounds.u_max[c] - v;
                b[rows.node + 2 * j + 1] = v - bounds.u_min[c];
            }
        }
        for (k, (pair, tp)) in u.windows(2).zip(node_t_s.windows(2)).enumerate() {
            let lim = bounds.rate_max_rps * (tp[1] - tp[0]);
            for (c, (u0, u1)) in pair[0].iter().zip(&pair[1]).enumerate() {
                let du = u1 - u0;
                let r = rows.rate + 2 * (NU * k + c);
                b[r] = lim - du;
                b[r + 1] = lim + du;
            }
        }
        if p.spec.free_tf {
            let lim = bounds.dtf_max_s / p.t_ref_s;
            b[rows.dtf] = lim;
            b[rows.dtf + 1] = lim;
        }
        if let Some(e) = p.ends {
            for c in 0..NU {
                let ue: f64 = e.w_end.iter().zip(u).map(|(w, v)| w * v[c]).sum();
                let us: f64 = e.w_start.iter().zip(u).map(|(w, v)| w * v[c]).sum();
                let lim_e = bounds.rate_max_rps * (e.tf_s - node_t_s[n - 1]).max(0.0);
                let lim_s = bounds.rate_max_rps * (node_t_s[0] - e.t0_s).max(0.0);
                let r = rows.end + 8 * c;
                b[r] = bounds.u_max[c] - ue;
                b[r + 1] = ue - bounds.u_min[c];
                b[r + 2] = bounds.u_max[c] - us;
                b[r + 3] = us - bounds.u_min[c];
                b[r + 4] = lim_e - (ue - u[n - 1][c]);
                b[r + 5] = lim_e + (ue - u[n - 1][c]);
                b[r + 6] = lim_s - (u[0][c] - us);
                b[r + 7] = lim_s + (u[0][c] - us);
            }
        }
        // A bound the current profile already violates (the horizon's re-sampling can push a
        // node difference past the rate bound) becomes "no worse than now": forcing it back
        // would make a step of that size whatever the miss, and the plant's actuator limits
        // the angle anyway.
        for v in &mut b[rows.node..] {
            *v = v.max(0.0);
        }
    }

    /// Divides `q` and `b` by the step's size `kappa` and returns it.
    ///
    /// Solve in units of the step's size: with z = kappa * zhat the QP becomes the same P
    /// with q / kappa and b / kappa, so a converged flight's tiny misses (1e-4 scaled units)
    /// give an order-one problem instead of one whose whole objective is below Clarabel's
    /// absolute gap tolerance. Bounds far away stay far away; an active one is just as
    /// active.
    fn rescale(&mut self, p: &QpProblem) -> f64 {
        let dmax = p
            .spec
            .primary
            .iter()
            .chain(&p.spec.secondary)
            .map(|&c| p.dpsi[c].abs())
            .fold(0.0_f64, f64::max);
        let kappa = dmax.clamp(1e-8, 1.0);
        for v in self.q.iter_mut().chain(self.b.iter_mut()) {
            *v /= kappa;
        }
        kappa
    }
}

/// The node unknown `j` (node `j / NU`, axis `j % NU`) of `A`'s column: the end unknowns'
/// definitions of its axis (with `aux`), its two node rows, the rate rows of the pairs it is
/// in, and the end rows of its axis (with `aux` only the rate rows of an end node).
fn push_node_column(
    a: &mut CscMatrix<f64>,
    j: usize,
    n: usize,
    rows: &RowLayout,
    ends: Option<&QpEnds>,
    aux: bool,
) {
    let (k, c) = (j / NU, j % NU);
    if let Some(e) = ends.filter(|_| aux) {
        // e_end_c = w_end . dU_c and e_start_c = w_start . dU_c, as `w . dU - e = 0`.
        a.rowval.extend([rows.aux + 2 * c, rows.aux + 2 * c + 1]);
        a.nzval.extend([e.w_end[k], e.w_start[k]]);
    }
    a.rowval.extend([rows.node + 2 * j, rows.node + 2 * j + 1]);
    a.nzval.extend([1.0, -1.0]);
    if k >= 1 {
        // This node is the later one of pair k-1.
        let r = rows.rate + 2 * (NU * (k - 1) + c);
        a.rowval.extend([r, r + 1]);
        a.nzval.extend([1.0, -1.0]);
    }
    if k + 1 < n {
        // This node is the earlier one of pair k.
        let r = rows.rate + 2 * (NU * k + c);
        a.rowval.extend([r, r + 1]);
        a.nzval.extend([-1.0, 1.0]);
    }
    if ends.is_some() && aux {
        // The end rows that hold an end node: +-(e_end - dU_N) and +-(dU_1 - e_start).
        let r = rows.end + 8 * c;
        if k + 1 == n {
            a.rowval.extend([r + 4, r + 5]);
            a.nzval.extend([-1.0, 1.0]);
        }
        if k == 0 {
            a.rowval.extend([r + 6, r + 7]);
            a.nzval.extend([1.0, -1.0]);
        }
    } else if let Some(e) = ends {
        // End rows of axis c: u(tf) <= max, -u(tf) <= -min, u(t0) <= max,
        // -u(t0) <= -min, +-(u(tf) - U_N) <= rate (tf - t_N),
        // +-(U_1 - u(t0)) <= rate (t_1 - t0).
        let r = rows.end + 8 * c;
        let last = f64::from(u8::from(k + 1 == n));
        let first = f64::from(u8::from(k == 0));
        a.rowval.extend(r..r + 8);
        a.nzval.extend([
            e.w_end[k],
            -e.w_end[k],
            e.w_start[k],
            -e.w_start[k],
            e.w_end[k] - last,
            last - e.w_end[k],
            first - e.w_start[k],
            e.w_start[k] - first,
        ]);
    }
}

/// The end unknowns' columns of `A` (after the slacks): per axis `c`, `e_end_c` then
/// `e_start_c`, each in its definition row (`-1`) and the end rows of [`push_node_column`]'s
/// dense form with the node polynomial replaced by the unknown: `+-e_end`, `+-e_start`,
/// `+-(e_end - dU_N)`, `+-(dU_1 - e_start)`.
fn push_end_columns(a: &mut CscMatrix<f64>, rows: &RowLayout) {
    for c in 0..NU {
        let r = rows.end + 8 * c;
        a.rowval.extend([rows.aux + 2 * c, r, r + 1, r + 4, r + 5]);
        a.nzval.extend([-1.0, 1.0, -1.0, 1.0, -1.0]);
        a.colptr.push(a.rowval.len());
        a.rowval
            .extend([rows.aux + 2 * c + 1, r + 2, r + 3, r + 6, r + 7]);
        a.nzval.extend([-1.0, 1.0, -1.0, -1.0, 1.0]);
        a.colptr.push(a.rowval.len());
    }
}

/// Clarabel's settings for `limits` and `tuning`.
pub(super) fn settings(
    limits: QpLimits,
    tuning: &QpSolverSettings,
) -> Result<DefaultSettings<f64>, GuidanceError> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .time_limit(limits.time_limit_s)
        .max_iter(limits.max_iter)
        .tol_gap_abs(tuning.tol_gap)
        .tol_gap_rel(tuning.tol_gap)
        .tol_feas(tuning.tol_feas)
        .static_regularization_constant(tuning.static_reg)
        // No steps asked for: no refinement at all (not even the residual it starts from).
        .iterative_refinement_enable(tuning.refine_max_iter > 0)
        .iterative_refinement_abstol(tuning.refine_abstol)
        .iterative_refinement_reltol(tuning.refine_reltol)
        .iterative_refinement_max_iter(tuning.refine_max_iter)
        .equilibrate_enable(tuning.equilibrate)
        // Every bound is finite, so presolve (which drops infinite rows) has nothing to do;
        // and with it, or with zeros dropped, Clarabel refuses in-place data updates.
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .build()
        .map_err(|e| setup_err(format!("Clarabel settings: {e}")))
}
