//! The simulated joint sensors: ideal by default, with optional quantization and seeded
//! Gaussian noise on positions and velocities.

use ckcm_control::{FieldError, FieldErrors};
use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::rng::SplitMix64;

/// What the sensors do to the true state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Whether the plant reports joint velocities (true: a tachometer or encoder
    /// velocity; false: positions only, the controller differentiates).
    #[serde(default = "yes")]
    pub measures_velocity: bool,
    /// Position quantum (encoder resolution), m; 0 for none.
    #[serde(default)]
    pub position_resolution_m: f64,
    /// Standard deviation of position noise, m.
    #[serde(default)]
    pub position_noise_std_m: f64,
    /// Standard deviation of velocity noise, m/s.
    #[serde(default)]
    pub velocity_noise_std_m_s: f64,
    /// Seed of the noise.
    #[serde(default)]
    pub seed: u64,
    /// Fault injection: from this simulated time on, s, the position sensor reads NaN
    /// (a broken encoder line), so the loop's non-finite rule can be exercised.
    #[serde(default)]
    pub failure_at_s: Option<f64>,
}

fn yes() -> bool {
    true
}

impl Default for SensorSpec {
    fn default() -> Self {
        SensorSpec {
            measures_velocity: true,
            position_resolution_m: 0.0,
            position_noise_std_m: 0.0,
            velocity_noise_std_m_s: 0.0,
            seed: 0,
            failure_at_s: None,
        }
    }
}

impl SensorSpec {
    /// Every rule this specification breaks, as (field, rule) pairs.
    pub fn validate(&self) -> FieldErrors {
        [
            ("sensor.position_resolution_m", self.position_resolution_m),
            ("sensor.position_noise_std_m", self.position_noise_std_m),
            ("sensor.velocity_noise_std_m_s", self.velocity_noise_std_m_s),
        ]
        .into_iter()
        .filter(|(_, v)| !(v.is_finite() && *v >= 0.0))
        .map(|(f, v)| FieldError::new(f, format!("must be finite and ≥ 0, got {v}")))
        .chain(
            self.failure_at_s
                .filter(|t| !(t.is_finite() && *t >= 0.0))
                .map(|t| {
                    FieldError::new(
                        "sensor.failure_at_s",
                        format!("must be finite and ≥ 0, got {t}"),
                    )
                }),
        )
        .collect()
    }
}

/// The running sensor model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensor {
    spec: SensorSpec,
    rng: SplitMix64,
}

impl Sensor {
    /// Sensors as described by `spec`.
    pub fn new(spec: SensorSpec) -> Self {
        Sensor {
            spec,
            rng: SplitMix64::new(spec.seed),
        }
    }

    /// Restarts the noise sequence from its seed.
    pub fn reset(&mut self) {
        self.rng = SplitMix64::new(self.spec.seed);
    }

    /// Whether velocities are reported.
    pub fn measures_velocity(&self) -> bool {
        self.spec.measures_velocity
    }

    /// What the sensors read at simulated time `time_s` for the true positions `q` and
    /// velocities `q_dot`.
    #[inline]
    pub fn read(&mut self, time_s: f64, q: &Vec2, q_dot: &Vec2) -> (Vec2, Option<Vec2>) {
        let s = self.spec;
        let mut qm = *q;
        if s.failure_at_s.is_some_and(|t| time_s >= t) {
            qm = Vec2::repeat(f64::NAN);
        }
        if s.position_noise_std_m > 0.0 {
            qm +=
                Vec2::new(self.rng.next_normal(), self.rng.next_normal()) * s.position_noise_std_m;
        }
        if s.position_resolution_m > 0.0 {
            qm = qm.map(|v| (v / s.position_resolution_m).round() * s.position_resolution_m);
        }
        let vm = s.measures_velocity.then(|| {
            if s.velocity_noise_std_m_s > 0.0 {
                q_dot
                    + Vec2::new(self.rng.next_normal(), self.rng.next_normal())
                        * s.velocity_noise_std_m_s
            } else {
                *q_dot
            }
        });
        (qm, vm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ideal_sensor_reads_truth() {
        let mut s = Sensor::new(SensorSpec::default());
        let (q, v) = s.read(0.0, &Vec2::new(0.5, 0.6), &Vec2::new(0.1, 0.2));
        assert_eq!(q, Vec2::new(0.5, 0.6));
        assert_eq!(v, Some(Vec2::new(0.1, 0.2)));
    }

    #[test]
    fn an_injected_failure_reads_nan_from_its_time_on() {
        let mut s = Sensor::new(SensorSpec {
            failure_at_s: Some(0.5),
            ..Default::default()
        });
        let q = Vec2::new(0.5, 0.6);
        assert_eq!(s.read(0.499, &q, &Vec2::zeros()).0, q);
        assert!(s.read(0.5, &q, &Vec2::zeros()).0.iter().all(|v| v.is_nan()));
        let bad = SensorSpec {
            failure_at_s: Some(f64::NAN),
            ..Default::default()
        };
        assert_eq!(bad.validate()[0].field, "sensor.failure_at_s");
    }

    #[test]
    fn quantization_rounds_to_the_resolution() {
        let mut s = Sensor::new(SensorSpec {
            position_resolution_m: 1e-5,
            measures_velocity: false,
            ..Default::default()
        });
        let (q, v) = s.read(0.0, &Vec2::new(0.123_456_7, 0.5), &Vec2::zeros());
        assert!((q.x - 0.12346).abs() < 1e-15, "{q:?}");
        assert_eq!(v, None);
    }

    #[test]
    fn noise_has_the_requested_spread_and_repeats_with_the_seed() {
        let spec = SensorSpec {
            position_noise_std_m: 1e-4,
            seed: 3,
            ..Default::default()
        };
        let mut s = Sensor::new(spec);
        let n = 50_000;
        let mut sum_sq = 0.0;
        for _ in 0..n {
            let (q, _) = s.read(0.0, &Vec2::zeros(), &Vec2::zeros());
            sum_sq += q.x * q.x;
        }
        let std = (sum_sq / n as f64).sqrt();
        assert!((std - 1e-4).abs() < 3e-6, "{std}");
        let mut a = Sensor::new(spec);
        let mut b = Sensor::new(spec);
        assert_eq!(
            a.read(0.0, &Vec2::zeros(), &Vec2::zeros()),
            b.read(0.0, &Vec2::zeros(), &Vec2::zeros())
        );
    }
}
