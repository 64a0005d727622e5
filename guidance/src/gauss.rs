//! Legendre-Gauss (LG) pseudospectral machinery for the PMPC guidance law.
//!
//! The Gauss pseudospectral method collocates the dynamics at the `N` roots
//! `tau_1 < ... < tau_N` of the Legendre polynomial `P_N` on `(-1, 1)`. The
//! state is approximated by a degree-`N` Lagrange polynomial on the `N + 1`
//! support points `{tau_0 = -1, tau_1, ..., tau_N}` (the initial point is a
//! support point but not a collocation point), and the control by the
//! degree-`N - 1` Lagrange polynomial through its values at the `N` nodes.
//!
//! Everything here is a pure function of `N` (plus the caller's data); a grid
//! is built once per horizon size and then reused without allocation.

use nalgebra::DMatrix;
use thiserror::Error;

/// Smallest supported number of LG nodes (one node cannot represent a
/// non-constant control, and the differentiation matrices degenerate).
pub const MIN_NODES: usize = 2;

/// Largest supported number of LG nodes. Beyond this the `O(N^3)` NLP cost
/// is far outside the guidance budget, and the directly-computed barycentric
/// products would start to approach the `f64` exponent range.
pub const MAX_NODES: usize = 64;

/// Errors from building a Gauss pseudospectral grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum GaussError {
    /// The requested number of nodes is outside `MIN_NODES..=MAX_NODES`.
    #[error("number of LG nodes {got} is out of range: nodes must be in {min}..={max}")]
    NodesOutOfRange {
        /// The requested node count.
        got: usize,
        /// Smallest allowed node count ([`MIN_NODES`]).
        min: usize,
        /// Largest allowed node count ([`MAX_NODES`]).
        max: usize,
    },
}

/// A Legendre-Gauss grid of `n` nodes with its quadrature weights and
/// differentiation matrices.
///
/// Index conventions (all 0-based in memory):
/// * node `k` (0..n) is `tau[k]`, the paper's `tau_{k+1}`;
/// * state support point `j` (0..=n) is `-1` for `j = 0` and `tau[j - 1]`
///   otherwise;
/// * costate support point `j` (0..=n) is `tau[j]` for `j < n` and `+1` for
///   `j = n`.
#[derive(Debug, Clone, PartialEq)]
pub struct LgGrid {
    /// Number of LG nodes `N`.
    pub n: usize,
    /// The `N` roots of `P_N` in `(-1, 1)`, strictly ascending and exactly
    /// antisymmetric (`tau[k] == -tau[n - 1 - k]`).
    pub tau: Vec<f64>,
    /// Gauss quadrature weights (positive, symmetric, summing to 2).
    pub w: Vec<f64>,
    /// State differentiation matrix, `N x (N + 1)`:
    /// `d[(k, j)] = L_j'(tau[k])` where `L_j` are the degree-`N` Lagrange
    /// polynomials on the state support points `{-1, tau[0], ..., tau[n-1]}`.
    /// Exact for polynomials of degree `<= N`.
    pub d: DMatrix<f64>,
    /// Costate differentiation matrix (paper eq. 5), `N x (N + 1)` on the
    /// support `{tau[0], ..., tau[n-1], +1}`:
    /// `d_dagger[(k, i)] = -(w[i] / w[k]) * d[(i, k + 1)]` for `i, k < n`, and
    /// the last column is minus the row sum of the first `n` columns.
    /// Exact for polynomials of degree `<= N` sampled on that support.
    pub d_dagger: DMatrix<f64>,
    /// Barycentric weights `lambda_k = 1 / prod_{j != k} (tau[k] - tau[j])`
    /// of the `N` LG nodes alone (the control basis). Stored unnormalised
    /// because the first-kind barycentric formula needs the true values.
    pub bary_ctrl: Vec<f64>,
}

/// How a Lagrange evaluation at a given `tau` should proceed.
enum BaryEval {
    /// `tau` coincides with (or is numerically indistinguishable from) node
    /// `k`: the basis is the Kronecker delta.
    Node(usize),
    /// Second-kind formula: `L_k = (lambda_k / (tau - x_k)) / denom`.
    Second { denom: f64 },
    /// First-kind formula: `L_k = ell * lambda_k / (tau - x_k)` with
    /// `ell = prod_j (tau - x_j)`.
    First { ell: f64 },
}

/// Evaluates `P_n(x)` and `P_{n-1}(x)` by the three-term recurrence
/// `(m + 1) P_{m+1} = (2m + 1) x P_m - m P_{m-1}`, which is stable for
/// `|x| <= 1`. Requires `n >= 1`.
fn legendre_pair(n: usize, x: f64) -> (f64, f64) {
    let mut p_prev = 1.0; // P_0
    let mut p = x; // P_1
    for m in 1..n {
        let mf = m as f64;
        let p_next = ((2.0 * mf + 1.0) * x * p - mf * p_prev) / (mf + 1.0);
        p_prev = p;
        p = p_next;
    }
    (p, p_prev)
}

/// `P_n(x)` and `P_n'(x)` for `|x| < 1`, using
/// `P_n' = n (x P_n - P_{n-1}) / (x^2 - 1)`.
fn legendre_with_derivative(n: usize, x: f64) -> (f64, f64) {
    let (p, p_prev) = legendre_pair(n, x);
    let dp = n as f64 * (x * p - p_prev) / (x * x - 1.0);
    (p, dp)
}

/// Roots of `P_n` (ascending) and the matching Gauss weights.
///
/// Only the non-negative half is computed by Newton iteration; the other half
/// is mirrored so the grid is exactly symmetric (odd-degree integrands then
/// integrate to exactly zero, and the odd-`n` middle node is exactly 0).
fn legendre_gauss(n: usize) -> (Vec<f64>, Vec<f64>) {
    let nf = n as f64;
    let mut tau = vec![0.0; n];
    let mut w = vec![0.0; n];
    let half = n.div_ceil(2);
    for k in 1..=half {
        // Tricomi-style initial guess for the k-th largest root; it is close
        // enough that Newton converges quadratically from the first step
        // and never jumps to a neighbouring root.
        let mut x = (std::f64::consts::PI * (k as f64 - 0.25) / (nf + 0.5)).cos();
        if 2 * k - 1 == n {
            // Middle root of an odd-degree Legendre polynomial is exactly 0.
            x = 0.0;
        } else {
            // Iterate until the Newton step is at the rounding level; the
            // iteration cap only guards against a pathological stall (it is
            // never reached for n <= MAX_NODES: ~5 steps suffice).
            for _ in 0..100 {
                let (p, dp) = legendre_with_derivative(n, x);
                let dx = p / dp;
                x -= dx;
                if dx.abs() <= 2.0 * f64::EPSILON * x.abs() {
                    break;
                }
            }
            // One polishing step: after convergence it moves x by at most
            // an ulp, but it removes any dependence on where the loop stopped.
            let (p, dp) = legendre_with_derivative(n, x);
            x -= p / dp;
        }
        let (_, dp) = legendre_with_derivative(n, x);
        let wk = 2.0 / ((1.0 - x * x) * dp * dp);
        // Root k (1-based, descending) goes to ascending slots n-k and k-1.
        tau[n - k] = x;
        tau[k - 1] = -x;
        w[n - k] = wk;
        w[k - 1] = wk;
    }
    (tau, w)
}

/// Barycentric weights `1 / prod_{j != k} (x_k - x_j)` of distinct points.
fn barycentric_weights(x: &[f64]) -> Vec<f64> {
    x.iter()
        .enumerate()
        .map(|(k, &xk)| {
            let prod: f64 = x
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != k)
                .map(|(_, &xj)| xk - xj)
                .product();
            1.0 / prod
        })
        .collect()
}

impl LgGrid {
    /// Builds the LG grid with `n` nodes.
    ///
    /// # Errors
    /// [`GaussError::NodesOutOfRange`] unless `MIN_NODES <= n <= MAX_NODES`.
    pub fn new(n: usize) -> Result<Self, GaussError> {
        if !(MIN_NODES..=MAX_NODES).contains(&n) {
            return Err(GaussError::NodesOutOfRange {
                got: n,
                min: MIN_NODES,
                max: MAX_NODES,
            });
        }
        let (tau, w) = legendre_gauss(n);

        // State support points {-1, tau_1..tau_N}.
        let mut support = Vec::with_capacity(n + 1);
        support.push(-1.0);
        support.extend_from_slice(&tau);
        let b = barycentric_weights(&support);

        // Barycentric differentiation matrix (Berrut & Trefethen 2004):
        // L_j'(s_i) = (b_j / b_i) / (s_i - s_j) for i != j. The diagonal is
        // set by the "negative sum trick" so each row annihilates constants
        // to rounding, which is markedly more accurate than the analytic
        // diagonal formula. This also makes column 0 (tau_0 = -1) equal to
        // minus the sum of the node columns, as it must mathematically.
        let mut d = DMatrix::<f64>::zeros(n, n + 1);
        for k in 0..n {
            let i = k + 1; // support index of node k
            let mut diag = 0.0;
            for j in 0..=n {
                if j != i {
                    let v = (b[j] / b[i]) / (support[i] - support[j]);
                    d[(k, j)] = v;
                    diag -= v;
                }
            }
            d[(k, i)] = diag;
        }

        // Costate matrix, paper eq. 5: D†_ki = -(w_i / w_k) D_ik, where D_ik
        // is the derivative at node i of the Lagrange basis of node k, i.e.
        // column k + 1 of `d` (column 0 is tau_0 = -1). The +1 column makes
        // every row annihilate constants, which is what turns it into a
        // differentiation matrix on {tau_1..tau_N, +1}.
        let mut d_dagger = DMatrix::<f64>::zeros(n, n + 1);
        for k in 0..n {
            let mut row_sum = 0.0;
            for i in 0..n {
                let v = -(w[i] / w[k]) * d[(i, k + 1)];
                d_dagger[(k, i)] = v;
                row_sum += v;
            }
            d_dagger[(k, n)] = -row_sum;
        }

        let bary_ctrl = barycentric_weights(&tau);
        Ok(Self {
            n,
            tau,
            w,
            d,
            d_dagger,
            bary_ctrl,
        })
    }

    /// Decides which barycentric formula to use at `tau` and precomputes its
    /// normalisation, in one pass over the nodes.
    fn bary_eval(&self, tau: f64) -> BaryEval {
        // Exact hit on a node: the barycentric terms would divide by zero.
        if let Some(k) = self.tau.iter().position(|&x| x == tau) {
            return BaryEval::Node(k);
        }
        if tau.abs() <= 1.0 {
            // Inside the interval the second-kind formula is forward stable
            // for LG nodes (small Lebesgue constant) and needs no products.
            let mut denom = 0.0;
            let mut nearest = 0;
            let mut nearest_dist = f64::INFINITY;
            for (k, (&x, &lam)) in self.tau.iter().zip(&self.bary_ctrl).enumerate() {
                let diff = tau - x;
                if diff.abs() < nearest_dist {
                    nearest_dist = diff.abs();
                    nearest = k;
                }
                denom += lam / diff;
            }
            if denom.is_finite() {
                BaryEval::Second { denom }
            } else {
                // Only possible when tau is within ~1e-290 of a node (e.g.
                // a subnormal tau next to the odd-N node at 0): the term
                // overflowed, and the interpolant equals that node's value
                // to far below machine precision.
                BaryEval::Node(nearest)
            }
        } else {
            // Outside [-1, 1] (extrapolation) the second-kind formula loses
            // its stability guarantee, while the first-kind ("modified
            // Lagrange") formula is backward stable for any tau (Higham
            // 2004). NaN tau also lands here and propagates as NaN.
            let ell: f64 = self.tau.iter().map(|&x| tau - x).product();
            BaryEval::First { ell }
        }
    }

    /// Coefficient of node `k` given the precomputed evaluation mode.
    #[inline]
    fn basis_value(mode: &BaryEval, k: usize, lam: f64, diff: f64) -> f64 {
        match *mode {
            BaryEval::Node(m) => {
                if m == k {
                    1.0
                } else {
                    0.0
                }
            }
            BaryEval::Second { denom } => (lam / diff) / denom,
            BaryEval::First { ell } => ell * (lam / diff),
        }
    }

    /// Fills `out[k]` with `L_k(tau)`, the degree-`N - 1` Lagrange basis on
    /// the LG nodes (the control basis), for any `tau`: inside `[-1, 1]`,
    /// outside it (polynomial extrapolation), and exactly at a node (where the
    /// result is the Kronecker delta). Does not allocate.
    ///
    /// Only `min(out.len(), N)` entries are written; a longer `out` keeps its
    /// trailing entries. Non-finite `tau` yields non-finite weights.
    pub fn lagrange_weights_at(&self, tau: f64, out: &mut [f64]) {
        let mode = self.bary_eval(tau);
        for (k, ((o, &x), &lam)) in out
            .iter_mut()
            .zip(&self.tau)
            .zip(&self.bary_ctrl)
            .enumerate()
        {
            *o = Self::basis_value(&mode, k, lam, tau - x);
        }
    }

    /// Evaluates the interpolated 2-vector control at `tau` from its values
    /// `values[k]` at the LG nodes, i.e. `sum_k L_k(tau) values[k]`, without
    /// allocating. At a node it returns that node's value exactly.
    ///
    /// `values` should have length `N`; missing trailing entries are treated
    /// as zero and extra entries are ignored (never a panic).
    pub fn eval_control(&self, tau: f64, values: &[[f64; 2]]) -> [f64; 2] {
        let mode = self.bary_eval(tau);
        if let BaryEval::Node(k) = mode {
            // Return the stored value bit-for-bit rather than 1.0 * v + 0.0 * ...
            return values.get(k).copied().unwrap_or([0.0, 0.0]);
        }
        let mut acc = [0.0, 0.0];
        for (k, ((v, &x), &lam)) in values
            .iter()
            .zip(&self.tau)
            .zip(&self.bary_ctrl)
            .enumerate()
        {
            let l = Self::basis_value(&mode, k, lam, tau - x);
            acc[0] += l * v[0];
            acc[1] += l * v[1];
        }
        acc
    }

    /// Maps the nodes to physical time on `[t0, tf]`:
    /// `out[k] = t0 + (tau[k] + 1) (tf - t0) / 2`.
    ///
    /// Only `min(out.len(), N)` entries are written.
    pub fn node_times(&self, t0: f64, tf: f64, out: &mut [f64]) {
        let half = 0.5 * (tf - t0);
        for (o, &x) in out.iter_mut().zip(&self.tau) {
            *o = t0 + (x + 1.0) * half;
        }
    }

    /// Maps physical time `t` to `tau = 2 (t - t0) / (tf - t0) - 1`, so
    /// `t0 -> -1` and `tf -> +1`. Times outside `[t0, tf]` map outside
    /// `[-1, 1]`. A degenerate horizon (`tf == t0`) gives a non-finite result.
    pub fn tau_of(t: f64, t0: f64, tf: f64) -> f64 {
        2.0 * (t - t0) / (tf - t0) - 1.0
    }

    /// Gauss quadrature `sum_k w[k] f[k]` of node samples `f` over
    /// `[-1, 1]`; exact for polynomials of degree `<= 2N - 1`. For an
    /// integral over `[t0, tf]` multiply by `(tf - t0) / 2`.
    ///
    /// Only `min(f.len(), N)` samples are used.
    pub fn quadrature(&self, f: &[f64]) -> f64 {
        self.w.iter().zip(f).map(|(w, f)| w * f).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize) -> LgGrid {
        LgGrid::new(n).expect("valid node count")
    }

    /// Tiny deterministic LCG so the tests need no RNG crate; returns values
    /// in [lo, hi).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self, lo: f64, hi: f64) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (self.0 >> 11) as f64 / (1u64 << 53) as f64;
            lo + (hi - lo) * u
        }
    }

    /// `d` (on the `n + 1` points `support`) differentiates `t^p` exactly at the nodes `tau`,
    /// to `tol`, for every degree `p <= n`.
    fn assert_differentiates_monomials(
        d: &nalgebra::DMatrix<f64>,
        support: &[f64],
        tau: &[f64],
        tol: f64,
    ) {
        let n = tau.len();
        for p in 0..=n {
            let f =
                nalgebra::DVector::from_iterator(n + 1, support.iter().map(|&s| s.powi(p as i32)));
            let df = d * f;
            for k in 0..n {
                let exact = if p == 0 {
                    0.0
                } else {
                    p as f64 * tau[k].powi(p as i32 - 1)
                };
                assert!(
                    (df[k] - exact).abs() < tol,
                    "n={n}, p={p}, k={k}: {} vs {exact}",
                    df[k]
                );
            }
        }
    }

    /// Horner evaluation of sum c_j t^j and its derivative.
    fn poly(c: &[f64], t: f64) -> (f64, f64) {
        let mut p = 0.0;
        let mut dp = 0.0;
        for &cj in c.iter().rev() {
            dp = dp * t + p;
            p = p * t + cj;
        }
        (p, dp)
    }

    // The literals are the published 25-digit table values, kept verbatim so
    // they can be checked against the source; f64 rounds them on parsing.
    #[allow(clippy::excessive_precision)]
    #[test]
    fn n10_matches_published_table() {
        let g = grid(10);
        let nodes = [
            0.148_874_338_981_631_210_884_826_0,
            0.433_395_394_129_247_190_799_265_9,
            0.679_409_568_299_024_406_234_327_4,
            0.865_063_366_688_984_510_732_096_7,
            0.973_906_528_517_171_720_077_964_0,
        ];
        let weights = [
            0.295_524_224_714_752_870_173_893_0,
            0.269_266_719_309_996_355_091_226_9,
            0.219_086_362_515_982_043_995_534_9,
            0.149_451_349_150_580_593_145_776_3,
            0.066_671_344_308_688_137_593_568_8,
        ];
        for j in 0..5 {
            // Positive half lives at indices 5..10 (ascending).
            assert!((g.tau[5 + j] - nodes[j]).abs() < 1e-14, "node {j}");
            assert!((g.w[5 + j] - weights[j]).abs() < 1e-14, "weight {j}");
            // Symmetry: exact by construction.
            assert_eq!(g.tau[4 - j], -g.tau[5 + j]);
            assert_eq!(g.w[4 - j], g.w[5 + j]);
        }
        assert!(g.tau.windows(2).all(|p| p[0] < p[1]));
    }

    #[test]
    fn weights_sum_to_two_and_nodes_ascending_for_all_n() {
        for n in MIN_NODES..=MAX_NODES {
            let g = grid(n);
            assert_eq!(g.tau.len(), n);
            assert_eq!(g.w.len(), n);
            let s: f64 = g.w.iter().sum();
            assert!((s - 2.0).abs() < 1e-13, "n={n}: sum={s}");
            assert!(g.w.iter().all(|&w| w > 0.0));
            assert!(g.tau.windows(2).all(|p| p[0] < p[1]), "n={n}");
            assert!(g.tau[0] > -1.0 && g.tau[n - 1] < 1.0);
            // Nodes are genuine roots of P_n.
            for &x in &g.tau {
                let (p, _) = legendre_pair(n, x);
                assert!(p.abs() < 1e-13, "n={n}: P({x})={p}");
            }
        }
    }

    #[test]
    fn quadrature_exact_to_degree_2n_minus_1() {
        for n in [5, 10, 20, 40] {
            let g = grid(n);
            for p in 0..2 * n {
                let f: Vec<f64> = g.tau.iter().map(|&x| x.powi(p as i32)).collect();
                let q = g.quadrature(&f);
                let exact = if p % 2 == 0 {
                    2.0 / (p as f64 + 1.0)
                } else {
                    0.0
                };
                // Relative for even p; odd p has exact value 0, so compare
                // absolutely (|x|^p <= 1 and the weights sum to 2).
                let err = if exact != 0.0 {
                    (q - exact).abs() / exact
                } else {
                    q.abs()
                };
                assert!(err < 1e-13, "n={n}, p={p}: q={q}, exact={exact}");
            }
        }
        // Degree 2N is not integrated exactly.
        let g = grid(5);
        let f: Vec<f64> = g.tau.iter().map(|&x| x.powi(10)).collect();
        let err = (g.quadrature(&f) - 2.0 / 11.0).abs();
        assert!(err > 1e-8, "err={err}");
    }

    #[test]
    fn d_exact_on_degree_n_polynomials() {
        for n in [5, 10, 20] {
            let g = grid(n);
            assert_eq!(g.d.shape(), (n, n + 1));
            let mut support = vec![-1.0];
            support.extend_from_slice(&g.tau);
            let tol = 1e-13 * (n * n) as f64;
            assert_differentiates_monomials(&g.d, &support, &g.tau, tol);
        }
    }

    #[test]
    fn d_column0_is_minus_sum_of_node_columns() {
        for n in [2, 3, 10, 33, 64] {
            let g = grid(n);
            for k in 0..n {
                let s: f64 = (1..=n).map(|i| g.d[(k, i)]).sum();
                let scale = (0..=n).map(|i| g.d[(k, i)].abs()).fold(0.0, f64::max);
                assert!(
                    (g.d[(k, 0)] + s).abs() <= 1e-13 * scale,
                    "n={n}, k={k}: col0={}, -sum={}",
                    g.d[(k, 0)],
                    -s
                );
            }
        }
    }

    #[test]
    fn d_dagger_entrywise_relation() {
        let g = grid(10);
        assert_eq!(g.d_dagger.shape(), (10, 11));
        for k in 0..10 {
            for i in 0..10 {
                let expect = -(g.w[i] / g.w[k]) * g.d[(i, k + 1)];
                assert_eq!(g.d_dagger[(k, i)], expect, "k={k}, i={i}");
            }
            let row: f64 = (0..=10).map(|i| g.d_dagger[(k, i)]).sum();
            assert!(row.abs() < 1e-12, "row {k} sum {row}");
        }
    }

    #[test]
    fn d_dagger_differentiates_polynomials() {
        // Exact up to degree N (the integration-by-parts argument behind
        // eq. 5 needs deg(p) + N - 1 <= 2N - 1), in particular degree N - 1.
        let mut rng = Lcg(7);
        for n in [5, 10, 20] {
            let g = grid(n);
            let mut support = g.tau.clone();
            support.push(1.0);
            let tol = 1e-12 * (n * n) as f64;
            assert_differentiates_monomials(&g.d_dagger, &support, &g.tau, tol);
            // A random degree N-1 polynomial as well.
            let c: Vec<f64> = (0..n).map(|_| rng.next(-1.0, 1.0)).collect();
            let f = nalgebra::DVector::from_iterator(n + 1, support.iter().map(|&s| poly(&c, s).0));
            let df = &g.d_dagger * f;
            for k in 0..n {
                let exact = poly(&c, g.tau[k]).1;
                assert!((df[k] - exact).abs() < tol, "n={n}, k={k}");
            }
        }
    }

    #[test]
    fn d_dagger_is_not_exact_beyond_degree_n() {
        // Sanity check that the previous test has teeth: degree N + 1 fails.
        let n = 5;
        let g = grid(n);
        let mut support = g.tau.clone();
        support.push(1.0);
        let p = n as i32 + 1;
        let f = nalgebra::DVector::from_iterator(n + 1, support.iter().map(|&s| s.powi(p)));
        let df = &g.d_dagger * f;
        let max_err = (0..n)
            .map(|k| (df[k] - p as f64 * g.tau[k].powi(p - 1)).abs())
            .fold(0.0, f64::max);
        assert!(max_err > 1e-6, "max_err={max_err}");
    }

    #[test]
    fn lagrange_weights_sum_to_one_and_are_delta_at_nodes() {
        let mut rng = Lcg(42);
        for n in [2, 7, 10, 31, 64] {
            let g = grid(n);
            let mut l = vec![f64::NAN; n];
            for _ in 0..200 {
                let t = rng.next(-1.3, 1.3);
                g.lagrange_weights_at(t, &mut l);
                let s: f64 = l.iter().sum();
                let scale: f64 = l.iter().map(|v| v.abs()).sum::<f64>().max(1.0);
                assert!((s - 1.0).abs() < 1e-13 * scale, "n={n}, t={t}, s={s}");
            }
            for k in 0..n {
                g.lagrange_weights_at(g.tau[k], &mut l);
                for (j, &v) in l.iter().enumerate() {
                    assert_eq!(v, if j == k { 1.0 } else { 0.0 });
                }
            }
        }
    }

    #[test]
    fn eval_control_reproduces_degree_n_minus_1_polynomials() {
        let mut rng = Lcg(3);
        for n in [2, 5, 10, 20] {
            let g = grid(n);
            let c0: Vec<f64> = (0..n).map(|_| rng.next(-1.0, 1.0)).collect();
            let c1: Vec<f64> = (0..n).map(|_| rng.next(-1.0, 1.0)).collect();
            let vals: Vec<[f64; 2]> = g
                .tau
                .iter()
                .map(|&x| [poly(&c0, x).0, poly(&c1, x).0])
                .collect();
            // Inside, at the ends, and outside [-1, 1] (extrapolation).
            let mut l = vec![0.0; n];
            let mut taus: Vec<f64> = (0..100).map(|_| rng.next(-1.0, 1.0)).collect();
            taus.extend([-1.0, 1.0, -1.5, 1.5, 1.05, -1.2, 2.0]);
            for &t in &taus {
                let u = g.eval_control(t, &vals);
                let e0 = poly(&c0, t).0;
                let e1 = poly(&c1, t).0;
                // Rounding in the node values is amplified by the Lebesgue
                // function sum_k |L_k(t)| (~1 inside, growing geometrically
                // when extrapolating), so that is the honest error scale.
                g.lagrange_weights_at(t, &mut l);
                let lebesgue: f64 = l.iter().map(|v| v.abs()).sum();
                let vmax = vals.iter().flatten().fold(1.0f64, |m, v| m.max(v.abs()));
                let tol = 8.0 * n as f64 * f64::EPSILON * lebesgue * vmax;
                assert!((u[0] - e0).abs() < tol, "n={n}, t={t}");
                assert!((u[1] - e1).abs() < tol, "n={n}, t={t}");
            }
            for (k, &x) in g.tau.iter().enumerate() {
                assert_eq!(g.eval_control(x, &vals), vals[k]);
            }
        }
    }

    #[test]
    fn evaluation_is_robust_to_odd_inputs() {
        let g = grid(5); // odd: middle node is exactly 0
        assert_eq!(g.tau[2], 0.0);
        let vals = [[1.0, 2.0], [3.0, 4.0], [5.0, 6.0], [7.0, 8.0], [9.0, 10.0]];
        // Subnormal distance from the 0 node would overflow the second-kind
        // terms; the result must still be that node's value, not NaN.
        let u = g.eval_control(1e-310, &vals);
        assert_eq!(u, vals[2]);
        let mut l = [0.0; 5];
        g.lagrange_weights_at(-1e-310, &mut l);
        assert_eq!(l, [0.0, 0.0, 1.0, 0.0, 0.0]);
        // Short/long buffers and short values never panic.
        let mut short = [0.0; 2];
        g.lagrange_weights_at(0.3, &mut short);
        let mut long = [9.0; 7];
        g.lagrange_weights_at(0.3, &mut long);
        assert_eq!(long[5..], [9.0, 9.0]);
        assert_eq!(short, long[..2]);
        let _ = g.eval_control(0.3, &vals[..2]);
        assert_eq!(g.eval_control(g.tau[4], &vals[..2]), [0.0, 0.0]);
        assert_eq!(g.quadrature(&[]), 0.0);
        assert!(g.eval_control(f64::NAN, &vals)[0].is_nan());
    }

    #[test]
    fn time_mapping_round_trips() {
        let g = grid(10);
        let (t0, tf) = (3.0, 11.0);
        let mut t = [0.0; 10];
        g.node_times(t0, tf, &mut t);
        for (k, &tk) in t.iter().enumerate() {
            assert!(tk > t0 && tk < tf);
            assert!((LgGrid::tau_of(tk, t0, tf) - g.tau[k]).abs() < 1e-15);
        }
        assert_eq!(LgGrid::tau_of(t0, t0, tf), -1.0);
        assert_eq!(LgGrid::tau_of(tf, t0, tf), 1.0);
        assert_eq!(LgGrid::tau_of(7.0, t0, tf), 0.0);
        assert!((t[0] - (t0 + (g.tau[0] + 1.0) * 4.0)).abs() < 1e-15);
    }

    #[test]
    fn out_of_range_node_counts_are_rejected() {
        for n in [0, 1, 65, usize::MAX] {
            assert_eq!(
                LgGrid::new(n),
                Err(GaussError::NodesOutOfRange {
                    got: n,
                    min: 2,
                    max: 64
                })
            );
        }
        let msg = GaussError::NodesOutOfRange {
            got: 1,
            min: MIN_NODES,
            max: MAX_NODES,
        }
        .to_string();
        assert!(msg.contains("nodes") && msg.contains("2..=64"), "{msg}");
        assert!(LgGrid::new(2).is_ok() && LgGrid::new(64).is_ok());
    }
}
