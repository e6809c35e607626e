//! The synchronization subsystem (Section 4.1): e (9), e_s = C e (12)-(13) and
//! e_c = (I + αC) e (14).

use serde::{Deserialize, Serialize};

use crate::{Matrix, Vector};

/// Which synchronization transformation matrix C to use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SyncKind {
    /// The cyclic definition (12): e_si = 2e_i − (e_(i+1) + e_(i−1)), indices mod n.
    /// For n = 2 both neighbours are the other joint, so C = [[2, −2], [−2, 2]].
    #[default]
    Cyclic,
    /// The tridiagonal band 2 on the diagonal, −1 beside it, no wrap-around corners;
    /// for n = 2, C = [[2, −1], [−1, 2]].
    Tridiagonal,
}

impl SyncKind {
    /// The name used on the command line and in configuration files.
    pub fn name(self) -> &'static str {
        match self {
            SyncKind::Cyclic => "cyclic",
            SyncKind::Tridiagonal => "tridiagonal",
        }
    }
}

impl std::str::FromStr for SyncKind {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "cyclic" => Ok(SyncKind::Cyclic),
            "tridiagonal" => Ok(SyncKind::Tridiagonal),
            other => Err(format!(
                "sync: expected `cyclic` or `tridiagonal`, got `{other}`"
            )),
        }
    }
}

/// Entry (i, j) of the synchronization transformation matrix C of (13) for n joints.
///
/// Read off (12) term by term, so that the n = 2 case (where the neighbours i + 1 and
/// i − 1 coincide and both terms land on the same entry) follows from the definition
/// rather than from the printed band.
pub fn sync_entry(kind: SyncKind, n: usize, i: usize, j: usize) -> f64 {
    let mut value = if i == j { 2.0 } else { 0.0 };
    match kind {
        SyncKind::Cyclic => {
            if j == (i + 1) % n {
                value -= 1.0;
            }
            if j == (i + n - 1) % n {
                value -= 1.0;
            }
        }
        SyncKind::Tridiagonal => {
            if j == i + 1 || i == j + 1 {
                value -= 1.0;
            }
        }
    }
    value
}

/// The synchronization transformation matrix C of (13) for `N` joints.
pub fn sync_matrix<const N: usize>(kind: SyncKind) -> Matrix<N> {
    Matrix::<N>::from_fn(|i, j| sync_entry(kind, N, i, j))
}

/// Whether I + αC is positive definite for a diagonal α of any length (used when
/// parameters are validated, before a fixed-size controller exists).
pub fn coupling_is_positive_definite(alpha: &[f64], kind: SyncKind) -> bool {
    let n = alpha.len();
    let coupling = nalgebra::DMatrix::<f64>::from_fn(n, n, |i, j| {
        f64::from(u8::from(i == j)) + alpha[i] * sync_entry(kind, n, i, j)
    });
    if coupling.iter().any(|v| !v.is_finite()) {
        return false;
    }
    let symmetric = (&coupling + coupling.transpose()) * 0.5;
    nalgebra::Cholesky::new(symmetric).is_some()
}

/// The cross-coupling matrix I + αC of (14) for a diagonal α given by its diagonal.
pub fn coupling_matrix<const N: usize>(alpha: &Vector<N>, c: &Matrix<N>) -> Matrix<N> {
    Matrix::<N>::identity() + Matrix::<N>::from_diagonal(alpha) * c
}

/// Whether A is positive definite in the sense xᵀAx > 0 for every x ≠ 0.
///
/// I + αC is not symmetric when the entries of α differ, so the test is on its symmetric
/// part (A + Aᵀ)/2, by Cholesky factorisation. For symmetric A this is Sylvester's
/// criterion that the paper cites below (14).
pub fn is_positive_definite<const N: usize>(a: &Matrix<N>) -> bool {
    if a.iter().any(|v| !v.is_finite()) {
        return false;
    }
    let symmetric = (a + a.transpose()) * 0.5;
    nalgebra::Cholesky::new(symmetric).is_some()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_cyclic<const N: usize>() {
        let c = sync_matrix::<N>(SyncKind::Cyclic);
        // Every row of (12) sums to zero: equal errors are perfectly synchronized.
        for i in 0..N {
            assert_eq!(c.row(i).sum(), 0.0, "row {i} of cyclic C for n = {N}");
            assert_eq!(c[(i, i)], 2.0);
        }
        if N >= 3 {
            assert_eq!(c[(0, N - 1)], -1.0);
            assert_eq!(c[(N - 1, 0)], -1.0);
            assert_eq!(c[(0, 1)], -1.0);
        }
        assert_eq!(c, c.transpose());
        let t = sync_matrix::<N>(SyncKind::Tridiagonal);
        for i in 0..N {
            for j in 0..N {
                let want = if i == j {
                    2.0
                } else if i.abs_diff(j) == 1 {
                    -1.0
                } else {
                    0.0
                };
                assert_eq!(t[(i, j)], want, "tridiagonal C[{i},{j}] for n = {N}");
            }
        }
        // I + αC with α = 0.5 I: positive definite for both forms.
        let alpha = Vector::<N>::repeat(0.5);
        for kind in [SyncKind::Cyclic, SyncKind::Tridiagonal] {
            let m = coupling_matrix(&alpha, &sync_matrix::<N>(kind));
            assert!(is_positive_definite(&m), "{kind:?} n = {N}");
            for i in 0..N {
                assert_eq!(m[(i, i)], 2.0);
            }
        }
    }

    #[test]
    fn sync_matrices_for_n_2_to_6() {
        check_cyclic::<2>();
        check_cyclic::<3>();
        check_cyclic::<4>();
        check_cyclic::<5>();
        check_cyclic::<6>();
    }

    #[test]
    fn cyclic_n2_is_the_doubled_neighbour_form() {
        let c = sync_matrix::<2>(SyncKind::Cyclic);
        assert_eq!(c, Matrix::<2>::new(2.0, -2.0, -2.0, 2.0));
        let e = Vector::<2>::new(0.3, -0.1);
        // e_s1 = 2 e1 − (e2 + e2)
        assert!(((c * e)[0] - (2.0 * 0.3 - 2.0 * -0.1)).abs() < 1e-15);
        let m = coupling_matrix(&Vector::<2>::repeat(0.5), &c);
        assert_eq!(m, Matrix::<2>::new(2.0, -1.0, -1.0, 2.0));
        let t = sync_matrix::<2>(SyncKind::Tridiagonal);
        assert_eq!(t, Matrix::<2>::new(2.0, -1.0, -1.0, 2.0));
    }

    #[test]
    fn positive_definiteness_of_coupling() {
        let c = sync_matrix::<2>(SyncKind::Cyclic);
        // Symmetric part [[1+2a1, −(a1+a2)], [−(a1+a2), 1+2a2]]: det = 1 + 2(a1+a2) + 4a1a2 − (a1+a2)².
        // a = (0, 3): det = 1 + 6 − 9 < 0.
        assert!(!is_positive_definite(&coupling_matrix(
            &Vector::<2>::new(0.0, 3.0),
            &c
        )));
        assert!(is_positive_definite(&coupling_matrix(
            &Vector::<2>::new(0.5, 2.0),
            &c
        )));
        // Negative α: I + αC has eigenvalue 1 + 4a < 0 along (1, −1) for a < −1/4.
        assert!(!is_positive_definite(&coupling_matrix(
            &Vector::<2>::repeat(-0.3),
            &c
        )));
        assert!(!is_positive_definite(&Matrix::<2>::new(
            f64::NAN,
            0.0,
            0.0,
            1.0
        )));
    }
}
