//! In-place dense LU factorisation with partial pivoting, on caller-owned buffers.
//!
//! nalgebra's `LU` takes its matrix by value and allocates its result, and the
//! solvers' `step()` must not allocate; these two functions work on preallocated slices.

/// Factors the row-major `n x n` matrix `a` in place into `P A = L U` (unit lower `L`
/// below the diagonal, `U` on and above it), recording the row swapped with row `k` in
/// `piv[k]`. Fails with the column `k` whose pivot is zero or not finite (singular).
pub fn lu_factor(a: &mut [f64], n: usize, piv: &mut [usize]) -> Result<(), usize> {
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))
            .unwrap_or(k);
        piv[k] = p;
        let pivot = a[p * n + k];
        if pivot == 0.0 || !pivot.is_finite() {
            return Err(k);
        }
        if p != k {
            for j in 0..n {
                a.swap(k * n + j, p * n + j);
            }
        }
        for i in k + 1..n {
            let l = a[i * n + k] / pivot;
            a[i * n + k] = l;
            if l != 0.0 {
                for j in k + 1..n {
                    a[i * n + j] -= l * a[k * n + j];
                }
            }
        }
    }
    Ok(())
}

/// Solves `A x = b` in place (`b` becomes `x`) with the factors from [`lu_factor`].
pub fn lu_solve(a: &[f64], n: usize, piv: &[usize], b: &mut [f64]) {
    for (k, &p) in piv.iter().enumerate().take(n) {
        b.swap(k, p);
    }
    for i in 0..n {
        let s: f64 = (0..i).map(|j| a[i * n + j] * b[j]).sum();
        b[i] -= s;
    }
    for i in (0..n).rev() {
        let s: f64 = (i + 1..n).map(|j| a[i * n + j] * b[j]).sum();
        b[i] = (b[i] - s) / a[i * n + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_system_that_needs_pivoting() {
        // Zero leading entry: fails without row exchanges.
        let a0 = [
            0.0, 2.0, 1.0, -1.0, //
            3.0, -1.0, 0.5, 2.0, //
            1.0, 4.0, -2.0, 0.0, //
            -2.0, 1.0, 3.0, 5.0,
        ];
        let x_true = [1.0, -2.0, 0.5, 3.0];
        let n = 4;
        let mut b: Vec<f64> = (0..n)
            .map(|i| (0..n).map(|j| a0[i * n + j] * x_true[j]).sum())
            .collect();
        let mut a = a0;
        let mut piv = [0; 4];
        assert_eq!(lu_factor(&mut a, n, &mut piv), Ok(()));
        lu_solve(&a, n, &piv, &mut b);
        for (x, e) in b.iter().zip(x_true) {
            assert!((x - e).abs() < 1e-12, "{x} vs {e}");
        }
    }

    #[test]
    fn reports_singular_and_non_finite_matrices() {
        let mut a = [1.0, 2.0, 2.0, 4.0];
        assert_eq!(lu_factor(&mut a, 2, &mut [0; 2]), Err(1));
        let mut a = [f64::NAN, 0.0, 0.0, 1.0];
        assert_eq!(lu_factor(&mut a, 2, &mut [0; 2]), Err(0));
    }
}
