//! Small dense linear algebra that works in place on preallocated buffers, so the guidance
//! cycle does not allocate.

use nalgebra::DMatrix;

/// Solves `A X = B` in place by Gaussian elimination with partial pivoting: on return `b`
/// holds `X` and `a` is destroyed. Returns `false` when a pivot is below `1e-14` times the
/// largest entry of `A` (singular to working precision) or the result is not finite.
///
/// The elimination runs down columns of the column-major storage, so the inner loops are
/// contiguous and vectorise.
pub fn solve_in_place(a: &mut DMatrix<f64>, b: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    if a.ncols() != n || b.nrows() != n {
        return false;
    }
    let m = b.ncols();
    solve_slices(n, a.as_mut_slice(), m, b.as_mut_slice())
}

/// [`solve_in_place`] on raw column-major slices: `a` is `n x n`, `b` is `n x m`.
pub fn solve_slices(n: usize, a: &mut [f64], m: usize, b: &mut [f64]) -> bool {
    if a.len() != n * n || b.len() != n * m {
        return false;
    }
    let scale = a.iter().fold(0.0_f64, |s, v| s.max(v.abs()));
    if !(scale.is_finite() && scale > 0.0) {
        return false;
    }
    let tiny = scale * 1e-14;
    for k in 0..n {
        // Pivot: the largest entry of column k at or below the diagonal.
        let col = &a[k * n..(k + 1) * n];
        let (mut p, mut best) = (k, col[k].abs());
        for (i, v) in col.iter().enumerate().skip(k + 1) {
            if v.abs() > best {
                best = v.abs();
                p = i;
            }
        }
        // `best` is NaN-free here (the scale check above), so `<=` is the negation of `>`.
        if best <= tiny {
            return false;
        }
        if p != k {
            for j in 0..n {
                a.swap(j * n + k, j * n + p);
            }
            for j in 0..m {
                b.swap(j * n + k, j * n + p);
            }
        }
        // Multipliers below the pivot, stored in place.
        let inv = 1.0 / a[k * n + k];
        for v in &mut a[k * n + k + 1..(k + 1) * n] {
            *v *= inv;
        }
        let (left, right) = a.split_at_mut((k + 1) * n);
        let lcol = &left[k * n + k + 1..(k + 1) * n];
        for j in 0..(n - k - 1) {
            let c = &mut right[j * n..(j + 1) * n];
            let f = c[k];
            if f != 0.0 {
                for (x, l) in c[k + 1..].iter_mut().zip(lcol) {
                    *x -= f * l;
                }
            }
        }
        for j in 0..m {
            let c = &mut b[j * n..(j + 1) * n];
            let f = c[k];
            if f != 0.0 {
                for (x, l) in c[k + 1..].iter_mut().zip(lcol) {
                    *x -= f * l;
                }
            }
        }
    }
    // Back substitution, column by column of the upper triangle.
    for j in 0..m {
        let c = &mut b[j * n..(j + 1) * n];
        for k in (0..n).rev() {
            let xk = c[k] / a[k * n + k];
            c[k] = xk;
            if xk != 0.0 {
                for (i, v) in c[..k].iter_mut().enumerate() {
                    *v -= xk * a[k * n + i];
                }
            }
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
        assert!(solve_in_place(&mut a, &mut b));
        assert!((&b - &x).abs().max() < 1e-14, "{b} vs {x}");
        let mut s = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        let mut r = DMatrix::from_row_slice(2, 1, &[1.0, 1.0]);
        assert!(!solve_in_place(&mut s, &mut r));
        let mut nan = DMatrix::from_row_slice(1, 1, &[f64::NAN]);
        let mut r1 = DMatrix::from_row_slice(1, 1, &[1.0]);
        assert!(!solve_in_place(&mut nan, &mut r1));
    }

    #[test]
    fn matches_nalgebra_on_a_random_well_conditioned_system() {
        let n = 37;
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let a = DMatrix::from_fn(n, n, |i, j| rnd() + if i == j { 3.0 } else { 0.0 });
        let b = DMatrix::from_fn(n, 4, |_, _| rnd());
        let want = a.clone().lu().solve(&b).unwrap();
        let (mut a2, mut b2) = (a.clone(), b.clone());
        assert!(solve_in_place(&mut a2, &mut b2));
        assert!((&b2 - &want).abs().max() < 1e-12);
    }
}
