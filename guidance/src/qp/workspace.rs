//! The reusable QP workspace: the solve, the linear shortcut, and the reuse of a Clarabel setup.

use super::*;

/// How one [`QpWorkspace::solve`] ended (the step itself stays in the workspace:
/// [`QpWorkspace::z`], [`QpWorkspace::slack`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QpOutcome {
    /// Clarabel iterations.
    pub iterations: u32,
    /// Clarabel's status (`Solved` or `AlmostSolved`).
    pub status: SolverStatus,
    /// Inequality rows with slack below [`ACTIVE_TOL`].
    pub active_bounds: usize,
    /// The linear step met every inequality row and was taken without a Clarabel solve
    /// (then `iterations` is 0 and `status` is `Solved`).
    pub linear: bool,
}

/// A persistent QP solver: the Clarabel solver of the last sparsity pattern solved, the CSC
/// matrices and vectors it was filled from, and the step's output buffers.
///
/// Setting up Clarabel (KKT assembly, symbolic factorisation) is most of a small QP's cost and
/// about a hundred allocations; a guidance cycle solves the same pattern again and again with
/// new values. [`QpWorkspace::solve`] therefore rebuilds the solver only when the pattern (or
/// an immutable setting) changes, and otherwise overwrites `P`, `q`, `A`, `b` in place
/// through Clarabel's data-update functions. Once every buffer has reached its size, a repeat
/// solve of the same pattern does not allocate.
///
/// Clarabel keeps the Ruiz equilibration computed when the solver was set up and applies it to
/// the new data, so a reused solve differs from a fresh one by round-off and solver
/// tolerance, not in the problem solved.
///
/// Cloning gives an empty workspace (Clarabel's solver is not `Clone`); the clone sets up its
/// own solver on its first solve.
pub struct QpWorkspace {
    /// The pattern `solver` was set up for; `None` until the first successful setup.
    pattern: Option<QpPattern>,
    /// The limits in `solver`'s settings.
    limits: Option<QpLimits>,
    pub(super) solver: Option<DefaultSolver<f64>>,
    /// Solver setups so far (a reuse does not count).
    builds: u64,
    /// The Clarabel settings and shortcuts of every solve.
    tuning: QpSolverSettings,
    /// `A x` of a linear step checked against the rows (see [`QpWorkspace::solve_from`]).
    ax: Vec<f64>,
    pub(super) p: CscMatrix<f64>,
    pub(super) a: CscMatrix<f64>,
    pub(super) q: Vec<f64>,
    pub(super) b: Vec<f64>,
    pub(super) z: DVector<f64>,
    pub(super) slack: Vec<f64>,
}

impl Default for QpWorkspace {
    fn default() -> Self {
        Self::new()
    }
}

impl Clone for QpWorkspace {
    /// An empty workspace with the same solver settings: see the type's documentation.
    fn clone(&self) -> Self {
        let mut ws = Self::new();
        ws.tuning = self.tuning;
        ws
    }
}

impl std::fmt::Debug for QpWorkspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("QpWorkspace")
            .field("pattern", &self.pattern)
            .field("limits", &self.limits)
            .field("builds", &self.builds)
            .finish_non_exhaustive()
    }
}

/// Resets a CSC matrix to `m x n` with no entries, keeping (and growing once to `nnz`) its
/// buffers.
pub(super) fn clear_csc(mat: &mut CscMatrix<f64>, m: usize, n: usize, nnz: usize) {
    mat.m = m;
    mat.n = n;
    mat.colptr.clear();
    mat.rowval.clear();
    mat.nzval.clear();
    // Exact sizes, so that a first fill allocates each buffer once instead of growing it.
    mat.colptr.reserve(n + 1);
    mat.rowval.reserve(nnz);
    mat.nzval.reserve(nnz);
    mat.colptr.push(0);
}

impl QpWorkspace {
    /// An empty workspace; the first [`QpWorkspace::solve`] sets up the solver.
    pub fn new() -> Self {
        QpWorkspace {
            pattern: None,
            limits: None,
            solver: None,
            builds: 0,
            tuning: QpSolverSettings::default(),
            ax: Vec::new(),
            p: CscMatrix::zeros((0, 0)),
            a: CscMatrix::zeros((0, 0)),
            q: Vec::new(),
            b: Vec::new(),
            z: DVector::zeros(0),
            slack: Vec::new(),
        }
    }

    /// The last solve's step `z = [dU_1, .., dU_N, (dtfs)]`.
    pub fn z(&self) -> &DVector<f64> {
        &self.z
    }

    /// The last solve's slack per primary condition (the scaled miss the step leaves), in
    /// `spec.primary` order.
    pub fn slack(&self) -> &[f64] {
        &self.slack
    }

    /// How many times a Clarabel solver has been set up (each pattern change, or a failed
    /// in-place update, sets up a new one).
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// The bounded correction step of `p` (docs/math.md §5), with the step in
    /// [`QpWorkspace::z`] and [`QpWorkspace::slack`]. The solver of the previous call is
    /// reused when the pattern (nodes, number of primary conditions, whether the secondary
    /// term is on, free final time, end rows) is the same; a fresh workspace sets one up.
    ///
    /// `bounds.time_limit_s` counts Clarabel's setup only in a call that sets up the solver;
    /// a reused solver's limit covers its solve. An infinite limit reads no clock here (and
    /// Clarabel's own check, `solve_time > time_limit`, never holds), so the result does not
    /// depend on how fast the machine runs.
    ///
    /// Bad inputs give [`GuidanceError::QpSetup`]; a Clarabel status other than `Solved` or
    /// `AlmostSolved` gives [`GuidanceError::QpStatus`] (`time_limit` set for `MaxTime`).
    pub fn solve(&mut self, p: &QpProblem) -> Result<QpOutcome, GuidanceError> {
        self.solve_from(p, None)
    }

    /// The solver settings of every later solve.
    pub fn solver_settings(&self) -> QpSolverSettings {
        self.tuning
    }

    /// Replaces the solver settings; the next solve sets up a new Clarabel solver.
    pub fn set_solver_settings(&mut self, tuning: QpSolverSettings) {
        if tuning != self.tuning {
            self.tuning = tuning;
            self.solver = None;
            self.pattern = None;
            self.limits = None;
        }
    }

    /// [`QpWorkspace::solve`], given the linear step `z_lin` of the same problem (the
    /// [`crate::correction::solve_condensed`] step: the QP without its inequality rows and with
    /// the primary conditions as hard equalities). When `linear_first` is set and `z_lin`
    /// meets every inequality row with room `>= ACTIVE_TOL`, it is the answer and Clarabel is
    /// not called: the QP is convex, so the minimiser of the problem without the inequality
    /// rows is its minimiser when it meets them, and the slack weight moves that minimiser
    /// from `z_lin` only by `O(1 / rho_s)` (5.5e-8 relative at the default), far below the
    /// room asked for. The outcome then says `linear`, with 0 iterations and no active row.
    pub fn solve_from(
        &mut self,
        p: &QpProblem,
        z_lin: Option<&DVector<f64>>,
    ) -> Result<QpOutcome, GuidanceError> {
        // The clock is read only for a finite limit: with an infinite one (lockstep) the
        // retry below must not depend on the time the first attempt took.
        let started = p.bounds.time_limit_s.is_finite().then(Instant::now);
        validate(p)?;
        let n = p.u.len();
        let ends = p
            .ends
            .filter(|e| e.w_start.len() == n && e.w_end.len() == n);
        let p = QpProblem { ends, ..*p };
        let secondary = !p.spec.secondary.is_empty() && p.spec.secondary_weight > 0.0;
        let sparse = secondary && self.tuning.sparse_secondary;
        let pattern = QpPattern {
            n,
            np: p.spec.primary.len(),
            ns: if sparse { p.spec.secondary.len() } else { 0 },
            secondary: secondary && !sparse,
            free_tf: p.spec.free_tf,
            ends: ends.is_some(),
            end_unknowns: self.tuning.end_unknowns,
        };
        let kappa = self.fill(&p, &pattern);
        if let Some(z) = z_lin.filter(|_| self.tuning.linear_first)
            && self.linear_meets_rows(z, &pattern, kappa)
        {
            return Ok(self.take_linear(z, pattern.np, kappa));
        }
        let limits = QpLimits {
            time_limit_s: p.bounds.time_limit_s,
            max_iter: p.bounds.max_iter,
        };
        let status = self.solve_filled(pattern, limits, started)?;
        check_status(status)?;
        self.read_solution(p.spec.nz(n), &pattern, kappa)
    }

    /// Solves the filled data: on the previous solver updated in place when `pattern` is its
    /// pattern, else (or when that fails) on a fresh setup. Returns Clarabel's status.
    pub(super) fn solve_filled(
        &mut self,
        pattern: QpPattern,
        limits: QpLimits,
        started: Option<Instant>,
    ) -> Result<SolverStatus, GuidanceError> {
        let reused = self.pattern == Some(pattern) && self.update(limits).is_ok();
        if !reused {
            self.build(pattern, limits)?;
        }
        let status = self.run(reused)?;
        let solved = matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved);
        if !reused || solved || status == SolverStatus::MaxTime {
            return Ok(status);
        }
        // The reused solver scales the new data with the equilibration of the problem it
        // was set up on, and on a problem far from that one (the settings' sweep: misses
        // 1e5 times smaller at rho_s = 1e8) that can end InsufficientProgress where a
        // fresh setup solves. So a failed reuse is retried once on a fresh setup, inside
        // what is left of the time limit.
        let left = match started {
            Some(t) => limits.time_limit_s - t.elapsed().as_secs_f64(),
            None => f64::INFINITY,
        };
        if left <= 0.0 {
            return Ok(status);
        }
        let retry = QpLimits {
            time_limit_s: left,
            ..limits
        };
        self.build(pattern, retry)?;
        self.run(false)
    }

    /// Whether the step `z` (unscaled, `nz` entries) meets every inequality row of the
    /// filled data with room `>= ACTIVE_TOL`; leaves `A [z; 0; e] / kappa` in `ax`, with the
    /// end unknowns `e` their defining rows' values for `z` (so those rows read 0).
    fn linear_meets_rows(&mut self, z: &DVector<f64>, pattern: &QpPattern, kappa: f64) -> bool {
        let a = &self.a;
        let (nz, rows) = (z.len(), RowLayout::of(pattern));
        if pattern.columns(nz) != a.n || !z.iter().all(|v| v.is_finite()) {
            return false;
        }
        self.ax.clear();
        self.ax.resize(a.m, 0.0);
        let add_column = |ax: &mut [f64], j: usize, x: f64| {
            for k in a.colptr[j]..a.colptr[j + 1] {
                ax[a.rowval[k]] += a.nzval[k] * x;
            }
        };
        for (j, &zj) in z.iter().enumerate() {
            add_column(&mut self.ax, j, zj / kappa);
        }
        // End unknown i's row holds `w . z` until its own `-1` entry is added.
        let e0 = nz + pattern.eq_rows();
        for i in 0..pattern.aux() {
            let e = self.ax[rows.aux + i];
            add_column(&mut self.ax, e0 + i, e);
        }
        self.b[rows.node..]
            .iter()
            .zip(&self.ax[rows.node..])
            .all(|(b, ax)| (b - ax) * kappa >= ACTIVE_TOL)
    }

    /// Takes the linear step `z` as the answer: the step, and the slack it leaves on each
    /// primary row (`b_p - G_p z`, round-off for a step that meets them), from `ax`.
    fn take_linear(&mut self, z: &DVector<f64>, np: usize, kappa: f64) -> QpOutcome {
        if self.z.len() != z.len() {
            self.z = DVector::zeros(z.len());
        }
        self.z.copy_from(z);
        self.slack.clear();
        self.slack
            .extend((0..np).map(|r| (self.b[r] - self.ax[r]) * kappa));
        QpOutcome {
            iterations: 0,
            status: SolverStatus::Solved,
            active_bounds: 0,
            linear: true,
        }
    }

    /// Copies the solved step (`nz` entries) and primary slacks (in units of `kappa`) out
    /// of the solver into [`QpWorkspace::z`] and [`QpWorkspace::slack`].
    fn read_solution(
        &mut self,
        nz: usize,
        pattern: &QpPattern,
        kappa: f64,
    ) -> Result<QpOutcome, GuidanceError> {
        let np = pattern.np;
        let first_ineq = RowLayout::of(pattern).node;
        let Some(solver) = self.solver.as_ref() else {
            return Err(setup_err("no Clarabel solver after setup"));
        };
        let sol = &solver.solution;
        if sol.x.len() != pattern.columns(nz) || sol.s.len() < first_ineq {
            return Err(setup_err("Clarabel solution has the wrong size"));
        }
        if !sol.x.iter().all(|v| v.is_finite()) {
            return Err(GuidanceError::NonFinite { what: "QP step" });
        }
        if self.z.len() != nz {
            self.z = DVector::zeros(nz);
        }
        for (o, v) in self.z.iter_mut().zip(&sol.x[..nz]) {
            *o = v * kappa;
        }
        self.slack.clear();
        self.slack
            .extend(sol.x[nz..nz + np].iter().map(|v| v * kappa));
        Ok(QpOutcome {
            iterations: sol.iterations,
            status: sol.status,
            active_bounds: sol.s[first_ineq..]
                .iter()
                .filter(|&&s| s * kappa < ACTIVE_TOL)
                .count(),
            linear: false,
        })
    }

    /// Runs the solver set up or updated last and returns its status.
    fn run(&mut self, reused: bool) -> Result<SolverStatus, GuidanceError> {
        let Some(solver) = self.solver.as_mut() else {
            return Err(setup_err("no Clarabel solver after setup"));
        };
        if reused {
            // Clarabel's clock is the sum of its setup and solve timers, and only the solve
            // timer restarts per solve: without this, the setup of the first call would be
            // charged against the time limit of every later one.
            if let Some(t) = solver.timers.as_mut() {
                t.reset_timer("setup");
            }
        }
        solver.solve();
        Ok(solver.solution.status)
    }

    /// Overwrites the reused solver's data with the filled `P`, `q`, `A`, `b` (and its limits
    /// when they changed). An error leaves the solver unusable: the caller sets up a new one.
    fn update(&mut self, limits: QpLimits) -> Result<(), GuidanceError> {
        let Some(solver) = self.solver.as_mut() else {
            return Err(setup_err("no solver to update"));
        };
        if self.limits != Some(limits) {
            solver
                .update_settings(settings(limits, &self.tuning)?)
                .map_err(|e| setup_err(format!("Clarabel settings update: {e}")))?;
            self.limits = Some(limits);
        }
        solver
            .update_data(&self.p.nzval, &self.q, &self.a.nzval, &self.b)
            .map_err(|e| setup_err(format!("Clarabel data update: {e}")))
    }

    /// Sets up a new solver on the filled data.
    fn build(&mut self, pattern: QpPattern, limits: QpLimits) -> Result<(), GuidanceError> {
        // Dropped first: if the setup fails, no stale solver is left to be updated.
        self.solver = None;
        self.pattern = None;
        self.limits = None;
        // The slacked equalities and the end-unknown definitions.
        let ne = pattern.eq_rows() + pattern.aux();
        let m = self.b.len();
        let mut cones = Vec::with_capacity(2);
        if ne > 0 {
            cones.push(SupportedConeT::ZeroConeT(ne));
        }
        cones.push(SupportedConeT::NonnegativeConeT(m - ne));
        let solver = DefaultSolver::new(
            &self.p,
            &self.q,
            &self.a,
            &self.b,
            &cones,
            settings(limits, &self.tuning)?,
        )
        .map_err(|e| setup_err(format!("Clarabel: {e}")))?;
        self.builds += 1;
        // Only a solver that accepts in-place updates is kept for the next call.
        if solver.is_data_update_allowed() {
            self.pattern = Some(pattern);
            self.limits = Some(limits);
        }
        self.solver = Some(solver);
        Ok(())
    }
}
