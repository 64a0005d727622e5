//! The layout of the QP: its end rows, its sparsity pattern, the order of its rows and the
//! limits of one solve.

use super::*;

/// The profile's values at the horizon's ends are extrapolations of the node polynomial:
/// `u(t0) = sum_k w_start[k] U_k`, `u(tf) = sum_k w_end[k] U_k`. With them the QP also bounds
/// the angles there and the rate between each end and its nearest node, where the node-pair
/// rate rows do not reach (a steep extrapolated end is what the plant's rate limit cannot fly).
#[derive(Debug, Clone, PartialEq)]
pub struct QpEnds {
    /// Lagrange weights of the node values at the horizon start.
    pub w_start: Vec<f64>,
    /// Lagrange weights at the horizon end.
    pub w_end: Vec<f64>,
    /// Horizon start, s.
    pub t0_s: f64,
    /// Horizon end, s.
    pub tf_s: f64,
}

impl QpEnds {
    /// The end rows of `grid`'s node polynomial over the horizon `[t0_s, tf_s]`.
    pub fn of(grid: &LgGrid, t0_s: f64, tf_s: f64) -> QpEnds {
        let mut ends = QpEnds {
            w_start: vec![0.0; grid.n],
            w_end: vec![0.0; grid.n],
            t0_s,
            tf_s,
        };
        grid.lagrange_weights_at(-1.0, &mut ends.w_start);
        grid.lagrange_weights_at(1.0, &mut ends.w_end);
        ends
    }
}

/// What fixes the sparsity pattern of `P` and `A` and the cones: two calls with the same
/// pattern differ only in values, so the second can update the first's solver in place.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct QpPattern {
    /// Nodes.
    pub(super) n: usize,
    /// Primary conditions (equality rows and slack columns).
    pub(super) np: usize,
    /// Secondary conditions as slacked equality rows (after the primary ones), 0 unless
    /// `sparse_secondary`.
    pub(super) ns: usize,
    /// Whether the secondary term makes the `z` block of `P` dense.
    pub(super) secondary: bool,
    /// Whether there is a `dtfs` column (and its two rows).
    pub(super) free_tf: bool,
    /// Whether the horizon-end rows are present.
    pub(super) ends: bool,
    /// Whether the end values are auxiliary unknowns (with `ends` only).
    pub(super) end_unknowns: bool,
}

impl QpPattern {
    /// Equality rows (and slack columns): primary, then secondary.
    pub(super) fn eq_rows(&self) -> usize {
        self.np + self.ns
    }

    /// Auxiliary end unknowns (after the slacks), one per end and axis, and as many
    /// defining equality rows (after the slacked ones).
    pub(super) fn aux(&self) -> usize {
        if self.ends && self.end_unknowns {
            2 * NU
        } else {
            0
        }
    }

    /// Unknowns: the step, the slacks, the end unknowns.
    pub(super) fn columns(&self, nz: usize) -> usize {
        nz + self.eq_rows() + self.aux()
    }
}

/// The first row of each block of `A` (and `b`): slacked equalities (primary, secondary),
/// end-unknown definitions, node bounds (upper, lower per unknown; the first inequality
/// row), rate bounds (upper, lower per adjacent pair and axis), dtf bounds, end rows; `m`
/// rows in all.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct RowLayout {
    pub(super) aux: usize,
    pub(super) node: usize,
    pub(super) rate: usize,
    pub(super) dtf: usize,
    pub(super) end: usize,
    pub(super) m: usize,
}

impl RowLayout {
    pub(super) fn of(pattern: &QpPattern) -> RowLayout {
        let n = pattern.n;
        let aux = pattern.eq_rows();
        let node = aux + pattern.aux();
        let rate = node + 2 * NU * n;
        let dtf = rate + 2 * NU * (n - 1);
        let end = dtf + if pattern.free_tf { 2 } else { 0 };
        let m = end + if pattern.ends { 8 * NU } else { 0 };
        RowLayout {
            aux,
            node,
            rate,
            dtf,
            end,
            m,
        }
    }
}

/// The solver limits, the only settings that change with the inputs (the rest are constants).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct QpLimits {
    pub(super) time_limit_s: f64,
    pub(super) max_iter: u32,
}
