//! Online run metrics: the absolute averages of Tables 3-5 (AATE, AASE, AACE, AAEE), RMS
//! and maximum tracking error, maximum force, and a chattering index.

use ckcm_control::Vector;
use serde::{Deserialize, Serialize};

use super::sample::Sample;

/// Running sums over every tick so far; fixed size, updated without allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MetricsAccumulator<const N: usize> {
    ticks: u64,
    sum_abs_e: Vector<N>,
    sum_abs_e_s: Vector<N>,
    sum_abs_e_c: Vector<N>,
    sum_sq_e: Vector<N>,
    max_abs_e: Vector<N>,
    estimation_ticks: u64,
    sum_abs_estimation: Vector<N>,
    max_abs_force: f64,
    sum_abs_force_step: Vector<N>,
    last_force: Option<Vector<N>>,
}

/// The metrics of a run, in the units of the paper's tables (errors in mm, forces in N).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricsSummary {
    /// AATE: mean |e_i| per joint, mm (Table 3).
    pub aate_mm: Vec<f64>,
    /// AASE: mean |e_s,i| per joint, mm (Table 4).
    pub aase_mm: Vec<f64>,
    /// AACE: mean |e_c,i| per joint, mm (Table 4).
    pub aace_mm: Vec<f64>,
    /// AAEE: mean |H_i − Ĥ_i| per joint, N (Table 5); `None` for a law without Ĥ or a
    /// plant that does not know its H.
    pub aaee_n: Option<Vec<f64>>,
    /// RMS of e_i per joint, mm.
    pub rms_e_mm: Vec<f64>,
    /// max |e_i| per joint, mm.
    pub max_abs_e_mm: Vec<f64>,
    /// max |τ_i| over joints and ticks, N.
    pub max_abs_force_n: f64,
    /// Chattering index: mean |τ_k − τ_(k−1)| per joint, N.
    pub chattering_n: Vec<f64>,
}

impl<const N: usize> Default for MetricsAccumulator<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> MetricsAccumulator<N> {
    /// Nothing accumulated yet.
    pub fn new() -> Self {
        MetricsAccumulator {
            ticks: 0,
            sum_abs_e: Vector::<N>::zeros(),
            sum_abs_e_s: Vector::<N>::zeros(),
            sum_abs_e_c: Vector::<N>::zeros(),
            sum_sq_e: Vector::<N>::zeros(),
            max_abs_e: Vector::<N>::zeros(),
            estimation_ticks: 0,
            sum_abs_estimation: Vector::<N>::zeros(),
            max_abs_force: 0.0,
            sum_abs_force_step: Vector::<N>::zeros(),
            last_force: None,
        }
    }

    /// Adds one tick.
    #[inline]
    pub fn add(&mut self, s: &Sample<N>) {
        self.ticks += 1;
        let abs_e = s.e.abs();
        self.sum_abs_e += abs_e;
        self.sum_abs_e_s += s.e_s.abs();
        self.sum_abs_e_c += s.e_c.abs();
        self.sum_sq_e += s.e.component_mul(&s.e);
        self.max_abs_e = self.max_abs_e.sup(&abs_e);
        if let Some(est) = s.estimation_error {
            self.estimation_ticks += 1;
            self.sum_abs_estimation += est.abs();
        }
        self.max_abs_force = self.max_abs_force.max(s.force.amax());
        if let Some(last) = self.last_force {
            self.sum_abs_force_step += (s.force - last).abs();
        }
        self.last_force = Some(s.force);
    }

    /// Ticks so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// The summary over the ticks so far.
    pub fn summary(&self) -> MetricsSummary {
        let n = self.ticks.max(1) as f64;
        let mm = |v: &Vector<N>, scale: f64| v.iter().map(|x| x * scale).collect::<Vec<f64>>();
        MetricsSummary {
            aate_mm: mm(&self.sum_abs_e, 1e3 / n),
            aase_mm: mm(&self.sum_abs_e_s, 1e3 / n),
            aace_mm: mm(&self.sum_abs_e_c, 1e3 / n),
            aaee_n: (self.estimation_ticks > 0)
                .then(|| mm(&self.sum_abs_estimation, 1.0 / self.estimation_ticks as f64)),
            rms_e_mm: self.sum_sq_e.iter().map(|s| (s / n).sqrt() * 1e3).collect(),
            max_abs_e_mm: mm(&self.max_abs_e, 1e3),
            max_abs_force_n: self.max_abs_force,
            chattering_n: mm(
                &self.sum_abs_force_step,
                1.0 / (self.ticks.saturating_sub(1).max(1)) as f64,
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(tick: u64, e: [f64; 2], force: [f64; 2], est: Option<[f64; 2]>) -> Sample<2> {
        let v = |a: [f64; 2]| Vector::<2>::from(a);
        Sample {
            tick,
            t_s: tick as f64 * 1e-3,
            q_d: Vector::<2>::zeros(),
            q: Vector::<2>::zeros(),
            e: v(e),
            e_s: v(e) * 2.0,
            e_c: v(e) * 3.0,
            s: None,
            force: v(force),
            h_hat: None,
            estimation_error: est.map(v),
            x: Vector::<2>::zeros(),
            x_d: Vector::<2>::zeros(),
            link: None,
            setpoints: None,
        }
    }

    #[test]
    fn averages_maxima_and_chattering() {
        let mut m = MetricsAccumulator::<2>::new();
        m.add(&sample(0, [1e-3, -2e-3], [1.0, 0.0], Some([0.5, -0.5])));
        m.add(&sample(1, [-3e-3, 0.0], [-1.0, 4.0], Some([1.5, 0.5])));
        m.add(&sample(2, [0.0, 2e-3], [1.0, 4.0], None));
        let s = m.summary();
        assert_eq!(m.ticks(), 3);
        let close = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-12);
        assert!(
            close(&s.aate_mm, &[4.0 / 3.0, 4.0 / 3.0]),
            "{:?}",
            s.aate_mm
        );
        assert!(close(&s.aase_mm, &[8.0 / 3.0, 8.0 / 3.0]));
        assert!(close(&s.aace_mm, &[4.0, 4.0]));
        assert!(close(s.aaee_n.as_deref().unwrap(), &[1.0, 0.5]));
        assert!(close(
            &s.rms_e_mm,
            &[(10.0f64 / 3.0).sqrt(), (8.0f64 / 3.0).sqrt()]
        ));
        assert!(close(&s.max_abs_e_mm, &[3.0, 2.0]));
        assert_eq!(s.max_abs_force_n, 4.0);
        // |Δτ|: (2, 4) then (2, 0), over 2 steps.
        assert!(close(&s.chattering_n, &[2.0, 2.0]));
    }

    #[test]
    fn no_estimate_means_no_aaee() {
        let mut m = MetricsAccumulator::<2>::new();
        m.add(&sample(0, [0.0, 0.0], [0.0, 0.0], None));
        assert_eq!(m.summary().aaee_n, None);
    }
}
