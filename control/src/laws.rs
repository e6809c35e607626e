//! The five control laws as built (precomputed) objects: each turns the errors of one tick
//! into the commanded acceleration u of (8)/(19) and, for the sliding-mode laws, s.

use crate::params::{LawParams, to_vector};
use crate::power::{Switching, nftsmc_velocity_factor, signed_pow};
use crate::{Matrix, Vector};

/// The inputs of a law for one tick.
#[derive(Clone, Copy, Debug)]
pub struct LawInput<'a, const N: usize> {
    /// q̈_d, the desired joint acceleration.
    pub qdd_d: &'a Vector<N>,
    /// e = q_d − q.
    pub e: &'a Vector<N>,
    /// ė.
    pub e_dot: &'a Vector<N>,
    /// e_c = (I + αC) e.
    pub e_c: &'a Vector<N>,
    /// ė_c = (I + αC) ė.
    pub e_c_dot: &'a Vector<N>,
}

/// A law with its gains in fixed-size form, ready to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Law<const N: usize> {
    /// (A1)-(A3): u = q̈_d + K_D ε̇ + K_P ε with ε = e (A1, A2) or e_c (A3).
    Linear {
        /// K_P.
        kp: Vector<N>,
        /// K_D.
        kd: Vector<N>,
        /// Whether ε is e_c (Syn-TDE-LINEAR) rather than e.
        on_coupled_error: bool,
    },
    /// (A4): s = ė_c + K_e e_c, u = q̈_d + K_e ė_c + K_sw sw(s) + K_1 s.
    Smc {
        /// K_e (Table 2's K).
        ke: Vector<N>,
        /// K_1.
        k1: Vector<N>,
        /// K_sw.
        ksw: Vector<N>,
        /// sw(·).
        switching: Switching,
    },
    /// (15), (20): s = e_c + K_1 e_c^[γ1] + K_2 ė_c^[γ2],
    /// u = q̈_d + (q2/p2)[K_2(I+αC)]⁻¹ (1 + γ1 K_1 |e_c|^(γ1−1)) |ė_c|^(2−γ2) sign(ė_c)
    ///     + K s + K_sw sw(s).
    Nftsmc {
        /// γ1 = p1/q1.
        gamma1: f64,
        /// γ2 = p2/q2.
        gamma2: f64,
        /// K_1.
        k1: Vector<N>,
        /// K_2.
        k2: Vector<N>,
        /// K.
        k: Vector<N>,
        /// K_sw.
        ksw: Vector<N>,
        /// (q2/p2) [K_2 (I + αC)]⁻¹, computed once when the parameters load.
        velocity_gain: Matrix<N>,
        /// sw(·).
        switching: Switching,
    },
    /// A custom law: the controller steps its module instead (this law commands nothing).
    External,
}

impl<const N: usize> Law<N> {
    /// Builds the law from validated parameters and the cross-coupling matrix I + αC.
    ///
    /// Returns `None` only if [K_2(I + αC)] is singular or its inverse is not finite,
    /// which validated parameters rule out except for extreme (subnormal) K_2.
    pub fn build(params: &LawParams, coupling: &Matrix<N>) -> Option<Law<N>> {
        Some(match params {
            LawParams::Linear(p) | LawParams::TdeLinear(p) => Law::Linear {
                kp: to_vector(&p.kp),
                kd: to_vector(&p.kd),
                on_coupled_error: false,
            },
            LawParams::SynTdeLinear(p) => Law::Linear {
                kp: to_vector(&p.kp),
                kd: to_vector(&p.kd),
                on_coupled_error: true,
            },
            LawParams::SynTdeSmc(p) => Law::Smc {
                ke: to_vector(&p.ke),
                k1: to_vector(&p.k1),
                ksw: to_vector(&p.ksw),
                switching: p.switching,
            },
            LawParams::Custom(_) => Law::External,
            LawParams::SynTdeNftsmc(p) => {
                let k2 = to_vector::<N>(&p.k2);
                let inverse = (Matrix::<N>::from_diagonal(&k2) * coupling)
                    .try_inverse()
                    .filter(|m| m.iter().all(|v| v.is_finite()))?;
                Law::Nftsmc {
                    gamma1: p.p1 as f64 / p.q1 as f64,
                    gamma2: p.p2 as f64 / p.q2 as f64,
                    k1: to_vector(&p.k1),
                    k2,
                    k: to_vector(&p.k),
                    ksw: to_vector(&p.ksw),
                    velocity_gain: inverse * (p.q2 as f64 / p.p2 as f64),
                    switching: p.switching,
                }
            }
        })
    }

    /// The commanded acceleration u and, for sliding-mode laws, the sliding variable s.
    #[inline]
    pub fn command(&self, x: &LawInput<'_, N>) -> (Vector<N>, Option<Vector<N>>) {
        match self {
            Law::Linear {
                kp,
                kd,
                on_coupled_error,
            } => {
                let (err, err_dot) = if *on_coupled_error {
                    (x.e_c, x.e_c_dot)
                } else {
                    (x.e, x.e_dot)
                };
                (
                    x.qdd_d + kd.component_mul(err_dot) + kp.component_mul(err),
                    None,
                )
            }
            Law::Smc {
                ke,
                k1,
                ksw,
                switching,
            } => {
                let s = x.e_c_dot + ke.component_mul(x.e_c);
                let sw = s.map(|v| switching.apply(v));
                let u = x.qdd_d
                    + ke.component_mul(x.e_c_dot)
                    + ksw.component_mul(&sw)
                    + k1.component_mul(&s);
                (u, Some(s))
            }
            Law::Nftsmc {
                gamma1,
                gamma2,
                k1,
                k2,
                k,
                ksw,
                velocity_gain,
                switching,
            } => {
                let mut s = Vector::<N>::zeros();
                let mut shaped = Vector::<N>::zeros();
                for i in 0..N {
                    let ec = x.e_c[i];
                    let ecd = x.e_c_dot[i];
                    let abs_ec = ec.abs();
                    let pow_ec = abs_ec.powf(*gamma1);
                    // |e_c|^(γ1 − 1) from |e_c|^γ1 saves a powf; exact 0 at e_c = 0
                    // (γ1 > 1), and the guard keeps the quotient away from underflow.
                    let pow_ec_minus_one = if abs_ec > 1e-150 {
                        pow_ec / abs_ec
                    } else {
                        abs_ec.powf(*gamma1 - 1.0)
                    };
                    s[i] = ec
                        + k1[i] * pow_ec * crate::power::sign(ec)
                        + k2[i] * signed_pow(ecd, *gamma2);
                    shaped[i] = (1.0 + *gamma1 * k1[i] * pow_ec_minus_one)
                        * nftsmc_velocity_factor(ecd, *gamma2);
                }
                let sw = s.map(|v| switching.apply(v));
                let u =
                    x.qdd_d + velocity_gain * shaped + k.component_mul(&s) + ksw.component_mul(&sw);
                (u, Some(s))
            }
            Law::External => (Vector::<N>::zeros(), None),
        }
    }
}
