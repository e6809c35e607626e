//! Time-delay estimation (16)-(18): Ĥ = τ(t−L) − M̄ q̈(t−L), with q̈(t−L) from the
//! second difference (17) of measured positions — over the nominal period L, or over the
//! intervals a rig's own clock measured between its samples.

use crate::Vector;

/// The history the estimate needs: q(t−L), q(t−2L) and τ(t−L).
///
/// Pre-history: the plant is at rest before t = 0, so the first measurement primes
/// q(−L) = q(−2L) = q(0); τ(−L) is the configured preload (zero by default).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimeDelayEstimator<const N: usize> {
    mbar: Vector<N>,
    period_s: f64,
    inv_period_sq: f64,
    /// The interval that ended at q(t−L): L, or what the rig measured.
    interval_prev_s: f64,
    q_prev: Vector<N>,
    q_prev2: Vector<N>,
    tau_prev: Vector<N>,
    preload: Vector<N>,
    primed: bool,
}

impl<const N: usize> TimeDelayEstimator<N> {
    /// An estimator with constant diagonal M̄, delay `period_s` (= L) and τ(−L) = `preload`.
    pub fn new(mbar: Vector<N>, period_s: f64, preload: Vector<N>) -> Self {
        TimeDelayEstimator {
            mbar,
            period_s,
            inv_period_sq: 1.0 / (period_s * period_s),
            interval_prev_s: period_s,
            q_prev: Vector::<N>::zeros(),
            q_prev2: Vector::<N>::zeros(),
            tau_prev: preload,
            preload,
            primed: false,
        }
    }

    /// Forgets the history: the next measurement starts a new pre-history.
    pub fn reset(&mut self) {
        self.primed = false;
        self.tau_prev = self.preload;
    }

    /// Replaces M̄ (a parameter update), keeping the history.
    pub fn set_mbar(&mut self, mbar: Vector<N>) {
        self.mbar = mbar;
    }

    /// Fills the pre-history from the first measurement of a run (no-op afterwards).
    #[inline]
    pub fn prime(&mut self, q: &Vector<N>) {
        if !self.primed {
            self.q_prev = *q;
            self.q_prev2 = *q;
            self.interval_prev_s = self.period_s;
            self.primed = true;
        }
    }

    /// q(t−L), the previous measured position.
    #[inline]
    pub fn previous_position(&self) -> &Vector<N> {
        &self.q_prev
    }

    /// τ(t−L), the force applied at the previous tick.
    #[inline]
    pub fn previous_force(&self) -> &Vector<N> {
        &self.tau_prev
    }

    /// q̈(t−L) of (17) given the current measurement q(t).
    #[inline]
    pub fn delayed_acceleration(&self, q: &Vector<N>) -> Vector<N> {
        (q - 2.0 * self.q_prev + self.q_prev2) * self.inv_period_sq
    }

    /// q̈(t−L) given q(t) measured `interval_s` after q(t−L): the second difference over
    /// unequal steps h₁ = `interval_s` and h₂ (the interval before),
    /// 2 ((q − q₁)/h₁ − (q₁ − q₂)/h₂) / (h₁ + h₂), exact for a parabola. Where both steps
    /// are L it is (17) itself, computed as (17) is (so a rig whose clock keeps L exactly
    /// gives the in-process run bit for bit).
    #[inline]
    pub fn delayed_acceleration_over(&self, q: &Vector<N>, interval_s: f64) -> Vector<N> {
        let (h1, h2) = (interval_s, self.interval_prev_s);
        if h1 == self.period_s && h2 == self.period_s {
            return self.delayed_acceleration(q);
        }
        ((q - self.q_prev) / h1 - (self.q_prev - self.q_prev2) / h2) * (2.0 / (h1 + h2))
    }

    /// Ĥ of (18) given the current measurement q(t).
    #[inline]
    pub fn estimate(&self, q: &Vector<N>) -> Vector<N> {
        self.estimate_over(q, self.period_s)
    }

    /// Ĥ of (18) given q(t) measured `interval_s` after q(t−L).
    #[inline]
    pub fn estimate_over(&self, q: &Vector<N>, interval_s: f64) -> Vector<N> {
        self.tau_prev
            - self
                .mbar
                .component_mul(&self.delayed_acceleration_over(q, interval_s))
    }

    /// Shifts the history by one period: q(t) and the force τ(t) actually applied.
    #[inline]
    pub fn advance(&mut self, q: &Vector<N>, applied_force: &Vector<N>) {
        self.advance_over(q, applied_force, self.period_s);
    }

    /// Shifts the history by one step of `interval_s`, the time from q(t−L) to q(t).
    #[inline]
    pub fn advance_over(&mut self, q: &Vector<N>, applied_force: &Vector<N>, interval_s: f64) {
        self.q_prev2 = self.q_prev;
        self.q_prev = *q;
        self.tau_prev = *applied_force;
        self.interval_prev_s = interval_s;
    }

    /// Overrides τ(t−L) with the force actually applied (after saturation).
    #[inline]
    pub fn set_applied_force(&mut self, applied_force: &Vector<N>) {
        self.tau_prev = *applied_force;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimate_recovers_h_of_a_plant_with_constant_dynamics() {
        // Plant m q̈ + h = τ with constant h, τ constant: q̈ = (τ − h)/m exactly, and the
        // second difference of a parabola is exact, so Ĥ = τ − m̄ q̈ is exact when m̄ = m.
        let (m, h, tau, l) = (0.59, 7.5, 3.0, 1e-3);
        let a = (tau - h) / m;
        let q = |t: f64| 0.4 + 0.5 * a * t * t;
        let mut est = TimeDelayEstimator::<2>::new(Vector::<2>::repeat(m), l, Vector::<2>::zeros());
        // Start from an ongoing motion: history q(−2L), q(−L), τ.
        est.prime(&Vector::<2>::repeat(q(-2.0 * l)));
        est.advance(&Vector::<2>::repeat(q(-l)), &Vector::<2>::repeat(tau));
        let h_hat = est.estimate(&Vector::<2>::repeat(q(0.0)));
        assert!((h_hat[0] - h).abs() < 1e-6, "{h_hat}");
    }

    #[test]
    fn unequal_steps_recover_the_acceleration_of_a_parabola() {
        let (a, l) = (-3.7, 1e-3);
        let q = |t: f64| Vector::<2>::repeat(0.4 + 0.2 * t + 0.5 * a * t * t);
        let mut est =
            TimeDelayEstimator::<2>::new(Vector::<2>::repeat(1.0), l, Vector::<2>::zeros());
        // Samples at −2.1 L, −L (a late one) and +0.8 L (an early one).
        est.prime(&q(-2.1 * l));
        est.advance_over(&q(-l), &Vector::<2>::zeros(), 1.1 * l);
        let qdd = est.delayed_acceleration_over(&q(0.8 * l), 1.8 * l);
        assert!((qdd[0] - a).abs() < 1e-6 * a.abs(), "{qdd}");
        // The nominal formula on the same samples is off by a lot.
        let nominal = est.delayed_acceleration(&q(0.8 * l));
        assert!((nominal[0] - a).abs() > 10.0 * a.abs(), "{nominal}");
    }

    #[test]
    fn nominal_steps_are_bit_for_bit_the_printed_formula() {
        let l = 0.0009999;
        let mut est =
            TimeDelayEstimator::<2>::new(Vector::<2>::repeat(0.3), l, Vector::<2>::zeros());
        est.prime(&Vector::<2>::new(0.41, 0.52));
        est.advance(
            &Vector::<2>::new(0.4101, 0.5199),
            &Vector::<2>::new(1.0, 2.0),
        );
        let q = Vector::<2>::new(0.41023, 0.51977);
        assert_eq!(est.estimate_over(&q, l), est.estimate(&q));
        let expected = (q - 2.0 * Vector::<2>::new(0.4101, 0.5199) + Vector::<2>::new(0.41, 0.52))
            * (1.0 / (l * l));
        assert_eq!(est.delayed_acceleration_over(&q, l), expected);
    }

    #[test]
    fn pre_history_is_rest_and_preload() {
        let preload = Vector::<2>::new(1.5, -2.0);
        let mut est = TimeDelayEstimator::<2>::new(Vector::<2>::repeat(0.1), 1e-3, preload);
        let q0 = Vector::<2>::new(0.55, 0.6);
        est.prime(&q0);
        assert_eq!(est.delayed_acceleration(&q0), Vector::<2>::zeros());
        assert_eq!(est.estimate(&q0), preload);
        est.advance(&q0, &Vector::<2>::repeat(9.0));
        est.reset();
        est.prime(&q0);
        assert_eq!(est.estimate(&q0), preload);
    }
}
