//! Nelder–Mead, ask/tell, to polish what CMA-ES found: a simplex around a start point,
//! reflection, expansion, contraction and shrink with the standard coefficients
//! (1, 2, ½, ½). One candidate at a time (shrinks ask for n), so a caller that
//! evaluates on a pool batches what it can.

/// The state of a Nelder–Mead search over ℝⁿ.
pub struct NelderMead {
    simplex: Vec<(Vec<f64>, f64)>,
    pending: Pending,
}

enum Pending {
    /// Points of the first simplex still unvalued.
    Initial(Vec<Vec<f64>>),
    Reflect(Vec<f64>),
    Expand {
        reflected: (Vec<f64>, f64),
        expanded: Vec<f64>,
    },
    Contract(Vec<f64>),
    Shrink(Vec<Vec<f64>>),
}

fn centroid(simplex: &[(Vec<f64>, f64)]) -> Vec<f64> {
    let n = simplex[0].0.len();
    let m = simplex.len() - 1;
    (0..n)
        .map(|j| simplex[..m].iter().map(|(x, _)| x[j]).sum::<f64>() / m as f64)
        .collect()
}

fn along(a: &[f64], b: &[f64], t: f64) -> Vec<f64> {
    // a + t (b − a)
    a.iter().zip(b).map(|(a, b)| a + t * (b - a)).collect()
}

fn finite(v: f64) -> f64 {
    if v.is_finite() { v } else { f64::INFINITY }
}

impl NelderMead {
    /// A simplex of `start` and `start + step_j e_j`.
    pub fn new(start: Vec<f64>, steps: &[f64]) -> NelderMead {
        let mut points = vec![start.clone()];
        for (j, step) in steps.iter().enumerate() {
            let mut p = start.clone();
            p[j] += step;
            points.push(p);
        }
        NelderMead {
            simplex: Vec::new(),
            pending: Pending::Initial(points),
        }
    }

    /// The points to value next.
    pub fn ask(&self) -> Vec<Vec<f64>> {
        match &self.pending {
            Pending::Initial(points) | Pending::Shrink(points) => points.clone(),
            Pending::Reflect(x) | Pending::Contract(x) => vec![x.clone()],
            Pending::Expand { expanded, .. } => vec![expanded.clone()],
        }
    }

    /// The best point so far and its value.
    pub fn best(&self) -> Option<(&[f64], f64)> {
        self.simplex.first().map(|(x, v)| (x.as_slice(), *v))
    }

    /// The spread of the simplex's values (a stop rule).
    pub fn spread(&self) -> f64 {
        match (self.simplex.first(), self.simplex.last()) {
            (Some(a), Some(b)) => b.1 - a.1,
            _ => f64::INFINITY,
        }
    }

    fn sort(&mut self) {
        self.simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    }

    fn next_reflection(&mut self) {
        self.sort();
        let c = centroid(&self.simplex);
        let worst = &self.simplex.last().expect("a simplex").0;
        self.pending = Pending::Reflect(along(&c, worst, -1.0));
    }

    /// The values of the points [`NelderMead::ask`] gave, in its order.
    pub fn tell(&mut self, values: &[f64]) {
        let pending = std::mem::replace(&mut self.pending, Pending::Initial(Vec::new()));
        match pending {
            Pending::Initial(points) | Pending::Shrink(points) => {
                if self.simplex.is_empty() {
                    self.simplex = points
                        .into_iter()
                        .zip(values.iter().map(|v| finite(*v)))
                        .collect();
                } else {
                    for ((x, v), slot) in points
                        .into_iter()
                        .zip(values)
                        .zip(self.simplex.iter_mut().skip(1))
                    {
                        *slot = (x, finite(*v));
                    }
                }
                self.next_reflection();
            }
            Pending::Reflect(r) => {
                let fr = finite(values[0]);
                let best = self.simplex[0].1;
                let second_worst = self.simplex[self.simplex.len() - 2].1;
                let worst = self.simplex.last().expect("a simplex").1;
                if fr < best {
                    let c = centroid(&self.simplex);
                    let expanded = along(&c, &r, 2.0);
                    self.pending = Pending::Expand {
                        reflected: (r, fr),
                        expanded,
                    };
                } else if fr < second_worst {
                    *self.simplex.last_mut().expect("a simplex") = (r, fr);
                    self.next_reflection();
                } else {
                    let c = centroid(&self.simplex);
                    let towards = if fr < worst {
                        r
                    } else {
                        self.simplex.last().expect("a simplex").0.clone()
                    };
                    self.pending = Pending::Contract(along(&c, &towards, 0.5));
                }
            }
            Pending::Expand {
                reflected,
                expanded,
            } => {
                let fe = finite(values[0]);
                *self.simplex.last_mut().expect("a simplex") = if fe < reflected.1 {
                    (expanded, fe)
                } else {
                    reflected
                };
                self.next_reflection();
            }
            Pending::Contract(x) => {
                let fc = finite(values[0]);
                if fc < self.simplex.last().expect("a simplex").1 {
                    *self.simplex.last_mut().expect("a simplex") = (x, fc);
                    self.next_reflection();
                } else {
                    let best = self.simplex[0].0.clone();
                    let points = self.simplex[1..]
                        .iter()
                        .map(|(x, _)| along(&best, x, 0.5))
                        .collect();
                    self.pending = Pending::Shrink(points);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_polishes_a_quadratic_to_its_minimum() {
        let f = |x: &[f64]| (x[0] - 1.5).powi(2) + 4.0 * (x[1] + 0.25).powi(2) + 0.5 * x[0] * x[1];
        // Minimum of the coupled quadratic: ∇ = 0.
        let (a, b) = {
            // 2(x−1.5) + 0.5y = 0; 8(y+0.25) + 0.5x = 0.
            let m = [[2.0, 0.5], [0.5, 8.0]];
            let r = [3.0, -2.0];
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            (
                (r[0] * m[1][1] - m[0][1] * r[1]) / det,
                (m[0][0] * r[1] - r[0] * m[1][0]) / det,
            )
        };
        let mut nm = NelderMead::new(vec![0.0, 0.0], &[0.5, 0.5]);
        for _ in 0..300 {
            let xs = nm.ask();
            let v: Vec<f64> = xs.iter().map(|x| f(x)).collect();
            nm.tell(&v);
        }
        let (x, _) = nm.best().unwrap();
        assert!(
            (x[0] - a).abs() < 1e-6 && (x[1] - b).abs() < 1e-6,
            "{x:?} vs {a} {b}"
        );
    }
}
