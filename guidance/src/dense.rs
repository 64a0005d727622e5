//! Small dense linear algebra that works in place on preallocated buffers, so the guidance
//! cycle does not allocate.

use nalgebra::DMatrix;

/// Solves `A X = B` in place by Gaussian elimination with partial pivoting: on return `b`
/// holds `X` and `a` is destroyed. Returns `false` when a pivot is below `1e-14` times the
/// largest entry of `A` (singular to working precision).
pub fn solve_in_place(a: &mut DMatrix<f64>, b: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    if a.ncols() != n || b.nrows() != n {
        return false;
    }
    let m = b.ncols();
    let scale = a.iter().fold(0.0_f64, |s, v| s.max(v.abs()));
    if !(scale.is_finite() && scale > 0.0) {
        return false;
    }
    let tiny = scale * 1e-14;
    for k in 0..n {
        // Pivot: the largest entry of column k at or below the diagonal.
        let mut p = k;
        let mut best = a[(k, k)].abs();
        for i in (k + 1)..n {
            let v = a[(i, k)].abs();
            if v > best {
                best = v;
                p = i;
            }
        }
        if !(best > tiny) {
            return false;
        }
        if p != k {
            a.swap_rows(k, p);
            b.swap_rows(k, p);
        }
        let piv = a[(k, k)];
        for i in (k + 1)..n {
            let l = a[(i, k)] / piv;
            if l == 0.0 {
                continue;
            }
            a[(i, k)] = 0.0;
            for j in (k + 1)..n {
                a[(i, j)] -= l * a[(k, j)];
            }
            for j in 0..m {
                b[(i, j)] -= l * b[(k, j)];
            }
        }
    }
    for k in (0..n).rev() {
        let piv = a[(k, k)];
        for j in 0..m {
            let mut s = b[(k, j)];
            for i in (k + 1)..n {
                s -= a[(k, i)] * b[(i, j)];
            }
            b[(k, j)] = s / piv;
        }
    }
    b.iter().all(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_known_system_and_detects_singular() {
        let mut a = DMatrix::from_row_slice(3, 3, &[0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0]);
        let x = DMatrix::from_row_slice(3, 2, &[1.0, -1.0, 2.0, 0.5, -3.0, 4.0]);
        let mut b = &a * &x;
        let a0 = a.clone();
        assert!(solve_in_place(&mut a, &mut b));
        assert!((&b - &x).abs().max() < 1e-14, "{b} vs {x}");
        let _ = a0;
        let mut s = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        let mut r = DMatrix::from_row_slice(2, 1, &[1.0, 1.0]);
        assert!(!solve_in_place(&mut s, &mut r));
        let mut nan = DMatrix::from_row_slice(1, 1, &[f64::NAN]);
        let mut r1 = DMatrix::from_row_slice(1, 1, &[1.0]);
        assert!(!solve_in_place(&mut nan, &mut r1));
    }
}
