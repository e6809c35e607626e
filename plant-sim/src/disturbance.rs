//! External disturbance forces τ_d of (5): a step, a sine and seeded noise, summed.

use ckcm_control::FieldErrors;
use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::rng::SplitMix64;

/// A force that switches on at `start_s` and stays.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepDisturbance {
    /// When it switches on, s.
    pub start_s: f64,
    /// The force on each joint, N.
    pub force_n: [f64; 2],
}

/// A sinusoidal force a sin(2π f t + φ).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SineDisturbance {
    /// Amplitude on each joint, N.
    pub amplitude_n: [f64; 2],
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// Phase, rad.
    #[serde(default)]
    pub phase_rad: f64,
}

/// Zero-mean Gaussian force noise, drawn once per control period and held over it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseDisturbance {
    /// Standard deviation on each joint, N.
    pub std_n: [f64; 2],
    /// Seed of the random source: the same seed gives the same noise.
    pub seed: u64,
}

/// τ_d: the sum of the components present (none by default).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceSpec {
    /// A step force.
    #[serde(default)]
    pub step: Option<StepDisturbance>,
    /// A sinusoidal force.
    #[serde(default)]
    pub sine: Option<SineDisturbance>,
    /// Seeded noise.
    #[serde(default)]
    pub noise: Option<NoiseDisturbance>,
}

impl DisturbanceSpec {
    /// Every rule this specification breaks, as (field, rule) pairs.
    pub fn validate(&self) -> FieldErrors {
        let mut errors = FieldErrors::none();
        let mut finite = |field: String, v: f64, nonneg: bool| {
            if !v.is_finite() || (nonneg && v < 0.0) {
                let rule = if nonneg {
                    "must be finite and ≥ 0"
                } else {
                    "must be finite"
                };
                errors.push(field, format!("{rule}, got {v}"));
            }
        };
        if let Some(s) = &self.step {
            finite("disturbance.step.start_s".into(), s.start_s, true);
            for (i, v) in s.force_n.iter().enumerate() {
                finite(format!("disturbance.step.force_n[{i}]"), *v, false);
            }
        }
        if let Some(s) = &self.sine {
            finite("disturbance.sine.frequency_hz".into(), s.frequency_hz, true);
            finite("disturbance.sine.phase_rad".into(), s.phase_rad, false);
            for (i, v) in s.amplitude_n.iter().enumerate() {
                finite(format!("disturbance.sine.amplitude_n[{i}]"), *v, false);
            }
        }
        if let Some(s) = &self.noise {
            for (i, v) in s.std_n.iter().enumerate() {
                finite(format!("disturbance.noise.std_n[{i}]"), *v, true);
            }
        }
        errors
    }
}

/// The running disturbance: the deterministic part is a function of time; the noise part
/// is redrawn by [`Disturbance::next_period`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disturbance {
    spec: DisturbanceSpec,
    rng: SplitMix64,
    held_noise: Vec2,
}

impl Disturbance {
    /// The disturbance described by `spec`.
    pub fn new(spec: DisturbanceSpec) -> Self {
        Disturbance {
            spec,
            rng: SplitMix64::new(spec.noise.map_or(0, |n| n.seed)),
            held_noise: Vec2::zeros(),
        }
    }

    /// Restarts the noise sequence from its seed.
    pub fn reset(&mut self) {
        *self = Disturbance::new(self.spec);
    }

    /// Draws the noise held over the next period.
    #[inline]
    pub fn next_period(&mut self) {
        if let Some(n) = self.spec.noise {
            self.held_noise = Vec2::new(
                n.std_n[0] * self.rng.next_normal(),
                n.std_n[1] * self.rng.next_normal(),
            );
        }
    }

    /// τ_d at time `t_s`, N.
    #[inline]
    pub fn force(&self, t_s: f64) -> Vec2 {
        let mut f = self.held_noise;
        if let Some(s) = self.spec.step
            && t_s >= s.start_s
        {
            f += Vec2::from(s.force_n);
        }
        if let Some(s) = self.spec.sine {
            let phase = std::f64::consts::TAU * s.frequency_hz * t_s + s.phase_rad;
            f += Vec2::from(s.amplitude_n) * phase.sin();
        }
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn components_add_up() {
        let spec = DisturbanceSpec {
            step: Some(StepDisturbance {
                start_s: 1.0,
                force_n: [2.0, -1.0],
            }),
            sine: Some(SineDisturbance {
                amplitude_n: [0.5, 0.5],
                frequency_hz: 0.25,
                phase_rad: 0.0,
            }),
            noise: None,
        };
        let d = Disturbance::new(spec);
        assert_eq!(
            d.force(0.5),
            Vec2::new(0.5, 0.5) * (std::f64::consts::TAU * 0.125).sin()
        );
        let at_one = d.force(1.0);
        assert!((at_one - Vec2::new(2.5, -0.5)).norm() < 1e-12, "{at_one:?}");
        assert_eq!(
            Disturbance::new(DisturbanceSpec::default()).force(3.0),
            Vec2::zeros()
        );
    }

    #[test]
    fn noise_is_seeded_and_held() {
        let spec = DisturbanceSpec {
            noise: Some(NoiseDisturbance {
                std_n: [1.0, 2.0],
                seed: 7,
            }),
            ..Default::default()
        };
        let mut a = Disturbance::new(spec);
        let mut b = Disturbance::new(spec);
        a.next_period();
        b.next_period();
        assert_eq!(a.force(0.1), b.force(0.1));
        assert_eq!(a.force(0.1), a.force(0.2));
        assert_ne!(a.force(0.1), Vec2::zeros());
        let first = a.force(0.0);
        a.reset();
        a.next_period();
        assert_eq!(a.force(0.0), first);
    }

    #[test]
    fn validation_names_fields() {
        let spec = DisturbanceSpec {
            step: Some(StepDisturbance {
                start_s: -1.0,
                force_n: [f64::NAN, 0.0],
            }),
            ..Default::default()
        };
        let fields: Vec<_> = spec.validate().into_iter().map(|e| e.field).collect();
        assert_eq!(
            fields,
            ["disturbance.step.start_s", "disturbance.step.force_n[0]"]
        );
    }
}
