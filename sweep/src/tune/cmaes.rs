//! CMA-ES as ask/tell (Hansen's (μ/μ_w, λ)-CMA-ES with rank-one and rank-μ updates and
//! cumulative step-size adaptation, "The CMA Evolution Strategy: A Tutorial", 2016),
//! on nalgebra, seeded, so a tuning run repeats exactly. A small implementation of our
//! own: the crates that exist pull a second nalgebra and an RNG stack, and a tuner must
//! let its caller evaluate a whole generation at once on the sweep pool (ask, then
//! tell), which this shape gives.

use ckcm_plant_sim::rng::SplitMix64;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// A CMA-ES search over ℝⁿ.
pub struct CmaEs {
    n: usize,
    lambda: usize,
    mu: usize,
    weights: DVector<f64>,
    mu_eff: f64,
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c_1: f64,
    c_mu: f64,
    chi_n: f64,
    mean: DVector<f64>,
    sigma: f64,
    cov: DMatrix<f64>,
    p_sigma: DVector<f64>,
    p_c: DVector<f64>,
    basis: DMatrix<f64>,
    scales: DVector<f64>,
    generation: u64,
    rng: SplitMix64,
    asked: Vec<DVector<f64>>,
}

impl CmaEs {
    /// A search from `mean` with step `sigma`, `lambda` candidates a generation (0: the
    /// default 4 + ⌊3 ln n⌋), seeded with `seed`.
    pub fn new(mean: Vec<f64>, sigma: f64, lambda: usize, seed: u64) -> CmaEs {
        let n = mean.len().max(1);
        let lambda = if lambda == 0 {
            4 + (3.0 * (n as f64).ln()).floor() as usize
        } else {
            lambda.max(2)
        };
        let mu = lambda / 2;
        let raw: Vec<f64> = (0..mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - ((i + 1) as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights = DVector::from_iterator(mu, raw.iter().map(|w| w / sum));
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let nf = n as f64;
        let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        let c_1 = 2.0 / ((nf + 1.3).powi(2) + mu_eff);
        let c_mu =
            (1.0 - c_1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + mu_eff));
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        CmaEs {
            n,
            lambda,
            mu,
            weights,
            mu_eff,
            c_sigma,
            d_sigma,
            c_c,
            c_1,
            c_mu,
            chi_n,
            mean: DVector::from_vec(mean),
            sigma,
            cov: DMatrix::identity(n, n),
            p_sigma: DVector::zeros(n),
            p_c: DVector::zeros(n),
            basis: DMatrix::identity(n, n),
            scales: DVector::from_element(n, 1.0),
            generation: 0,
            rng: SplitMix64::new(seed),
            asked: Vec::new(),
        }
    }

    /// Candidates a generation.
    pub fn lambda(&self) -> usize {
        self.lambda
    }

    /// The current mean.
    pub fn mean(&self) -> &[f64] {
        self.mean.as_slice()
    }

    /// The current step size.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// Generations told so far.
    pub fn generation(&self) -> u64 {
        self.generation
    }

    /// The next generation's λ candidates.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        self.asked = (0..self.lambda)
            .map(|_| {
                let z = DVector::from_iterator(self.n, (0..self.n).map(|_| self.rng.next_normal()));
                let y = &self.basis * z.component_mul(&self.scales);
                &self.mean + y * self.sigma
            })
            .collect();
        self.asked.iter().map(|x| x.as_slice().to_vec()).collect()
    }

    /// Draws candidate `i` of the last [`CmaEs::ask`] again (for a caller that rejects a
    /// candidate before valuing it, e.g. one that breaks a rule of the law).
    pub fn resample(&mut self, i: usize) -> Vec<f64> {
        let z = DVector::from_iterator(self.n, (0..self.n).map(|_| self.rng.next_normal()));
        let y = &self.basis * z.component_mul(&self.scales);
        self.asked[i] = &self.mean + y * self.sigma;
        self.asked[i].as_slice().to_vec()
    }

    /// The values (lower is better) of the candidates [`CmaEs::ask`] gave, in its order;
    /// a non-finite value ranks last.
    pub fn tell(&mut self, values: &[f64]) {
        assert_eq!(
            values.len(),
            self.asked.len(),
            "one value per asked candidate"
        );
        let mut order: Vec<usize> = (0..values.len()).collect();
        let key = |v: f64| if v.is_finite() { v } else { f64::INFINITY };
        order.sort_by(|a, b| key(values[*a]).total_cmp(&key(values[*b])));
        let old = self.mean.clone();
        let steps: Vec<DVector<f64>> = order[..self.mu]
            .iter()
            .map(|&i| (&self.asked[i] - &old) / self.sigma)
            .collect();
        let mut y_w = DVector::zeros(self.n);
        for (w, y) in self.weights.iter().zip(&steps) {
            y_w += y * *w;
        }
        self.mean = &old + &y_w * self.sigma;
        // C^(-1/2) y_w through the eigenbasis.
        let inv_sqrt = &self.basis
            * DMatrix::from_diagonal(&self.scales.map(|d| 1.0 / d))
            * self.basis.transpose();
        self.p_sigma = &self.p_sigma * (1.0 - self.c_sigma)
            + &inv_sqrt * &y_w * (self.c_sigma * (2.0 - self.c_sigma) * self.mu_eff).sqrt();
        let norm = self.p_sigma.norm();
        let g = (self.generation + 1) as f64;
        let h_sigma = norm / (1.0 - (1.0 - self.c_sigma).powf(2.0 * g)).sqrt() / self.chi_n
            < 1.4 + 2.0 / (self.n as f64 + 1.0);
        let h = if h_sigma { 1.0 } else { 0.0 };
        self.p_c = &self.p_c * (1.0 - self.c_c)
            + &y_w * (h * (self.c_c * (2.0 - self.c_c) * self.mu_eff).sqrt());
        let mut rank_mu = DMatrix::zeros(self.n, self.n);
        for (w, y) in self.weights.iter().zip(&steps) {
            rank_mu += y * y.transpose() * *w;
        }
        let delta = (1.0 - h) * self.c_c * (2.0 - self.c_c);
        self.cov = &self.cov * (1.0 - self.c_1 - self.c_mu + self.c_1 * delta)
            + &self.p_c * self.p_c.transpose() * self.c_1
            + rank_mu * self.c_mu;
        self.sigma *= ((self.c_sigma / self.d_sigma) * (norm / self.chi_n - 1.0)).exp();
        // Symmetrize against rounding, then refresh the eigenbasis.
        self.cov = (&self.cov + self.cov.transpose()) * 0.5;
        let eigen = SymmetricEigen::new(self.cov.clone());
        self.basis = eigen.eigenvectors;
        self.scales = eigen.eigenvalues.map(|v| v.max(1e-300).sqrt());
        self.generation += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn optimize(
        f: impl Fn(&[f64]) -> f64,
        start: Vec<f64>,
        sigma: f64,
        generations: usize,
    ) -> (Vec<f64>, f64) {
        let mut es = CmaEs::new(start, sigma, 0, 7);
        let mut best = (Vec::new(), f64::INFINITY);
        for _ in 0..generations {
            let xs = es.ask();
            let values: Vec<f64> = xs.iter().map(|x| f(x)).collect();
            for (x, v) in xs.iter().zip(&values) {
                if *v < best.1 {
                    best = (x.clone(), *v);
                }
            }
            es.tell(&values);
        }
        best
    }

    #[test]
    fn it_finds_the_minimum_of_a_shifted_ill_conditioned_quadratic() {
        let f = |x: &[f64]| {
            (x[0] - 3.0).powi(2) + 100.0 * (x[1] + 1.0).powi(2) + 10.0 * (x[2] - 0.5).powi(2)
        };
        let (x, v) = optimize(f, vec![0.0, 0.0, 0.0], 1.0, 200);
        assert!(v < 1e-10, "{v}");
        assert!(
            (x[0] - 3.0).abs() < 1e-5 && (x[1] + 1.0).abs() < 1e-5 && (x[2] - 0.5).abs() < 1e-5,
            "{x:?}"
        );
    }

    #[test]
    fn it_solves_rosenbrock_and_repeats_with_its_seed() {
        let rosen = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let (x, v) = optimize(rosen, vec![-1.0, 2.0], 0.5, 400);
        assert!(v < 1e-8 && (x[0] - 1.0).abs() < 1e-3, "{x:?} {v}");
        assert_eq!(
            optimize(rosen, vec![-1.0, 2.0], 0.5, 50),
            optimize(rosen, vec![-1.0, 2.0], 0.5, 50)
        );
    }
}
