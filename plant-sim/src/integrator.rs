//! Fixed-step classical Runge–Kutta (RK4) for the second-order joint dynamics.

use nalgebra::SVector;

/// Position and velocity of every joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseState<const N: usize> {
    /// q, m.
    pub q: SVector<f64, N>,
    /// q̇, m/s.
    pub q_dot: SVector<f64, N>,
}

/// One RK4 step of q̇ = v, v̇ = accel(t, q, v) from `t` to `t + h`.
#[inline]
pub fn rk4_step<const N: usize, F>(x: &PhaseState<N>, t: f64, h: f64, mut accel: F) -> PhaseState<N>
where
    F: FnMut(f64, &SVector<f64, N>, &SVector<f64, N>) -> SVector<f64, N>,
{
    let half = 0.5 * h;
    let k1v = x.q_dot;
    let k1a = accel(t, &x.q, &x.q_dot);
    let q2 = x.q + k1v * half;
    let v2 = x.q_dot + k1a * half;
    let k2a = accel(t + half, &q2, &v2);
    let q3 = x.q + v2 * half;
    let v3 = x.q_dot + k2a * half;
    let k3a = accel(t + half, &q3, &v3);
    let q4 = x.q + v3 * h;
    let v4 = x.q_dot + k3a * h;
    let k4a = accel(t + h, &q4, &v4);
    let sixth = h / 6.0;
    PhaseState {
        q: x.q + (k1v + 2.0 * v2 + 2.0 * v3 + v4) * sixth,
        q_dot: x.q_dot + (k1a + 2.0 * k2a + 2.0 * k3a + k4a) * sixth,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_is_fourth_order_on_a_harmonic_oscillator() {
        // q̈ = −ω² q from q = 1, v = 0: exact q(T) = cos ωT.
        let omega = 3.0;
        let err = |steps: usize| {
            let h = 2.0 / steps as f64;
            let mut x = PhaseState::<1> {
                q: SVector::<f64, 1>::new(1.0),
                q_dot: SVector::<f64, 1>::zeros(),
            };
            for k in 0..steps {
                x = rk4_step(&x, k as f64 * h, h, |_, q, _| -omega * omega * q);
            }
            (x.q[0] - (omega * 2.0).cos()).abs()
        };
        let (e1, e2) = (err(200), err(400));
        let order = (e1 / e2).log2();
        assert!(
            (order - 4.0).abs() < 0.2,
            "observed order {order} ({e1:e}, {e2:e})"
        );
        assert!(e2 < 1e-8);
    }
}
