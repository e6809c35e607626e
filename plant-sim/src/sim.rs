//! The in-process simulated CKCM: the repaired dynamics integrated by RK4 with a
//! zero-order-hold force, plus disturbance, sensor and mass-mismatch options.

use ckcm_control::FieldErrors;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::disturbance::{Disturbance, DisturbanceSpec};
use crate::dynamics::{Dynamics, ModelParams};
use crate::integrator::{PhaseState, rk4_step};
use crate::kinematics::{Kinematics, LegLimits};
use crate::sensor::{Sensor, SensorSpec};
use ckcm_plant_interface::{Measurement, Plant, PlantError};

/// Default number of RK4 substeps per control period.
pub const DEFAULT_SUBSTEPS: u32 = 10;

/// Everything a simulated rig is built from; every field has a default (Table 1, ideal
/// sensors, no disturbance, no mismatch, 10 substeps).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    /// The nominal physical parameters (Table 1).
    #[serde(default)]
    pub model: ModelParams,
    /// Leg travel.
    #[serde(default)]
    pub legs: LegLimits,
    /// RK4 substeps per control period (≥ 1).
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    /// The true masses are the nominal ones times this factor (payload or model
    /// mismatch for robustness studies); 1 by default.
    #[serde(default = "default_mass_scale")]
    pub mass_scale: f64,
    /// External disturbance τ_d.
    #[serde(default)]
    pub disturbance: DisturbanceSpec,
    /// Sensor model.
    #[serde(default)]
    pub sensor: SensorSpec,
}

fn default_substeps() -> u32 {
    DEFAULT_SUBSTEPS
}

fn default_mass_scale() -> f64 {
    1.0
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            model: ModelParams::default(),
            legs: LegLimits::default(),
            substeps: DEFAULT_SUBSTEPS,
            mass_scale: 1.0,
            disturbance: DisturbanceSpec::default(),
            sensor: SensorSpec::default(),
        }
    }
}

impl SimConfig {
    /// Every rule this configuration breaks, as (field, rule) pairs with full field paths.
    pub fn validate(&self) -> FieldErrors {
        let mut errors = self.model.validate().at("model");
        let legs = self.legs;
        if !(legs.min_m.is_finite() && legs.min_m > 0.0) {
            errors.push(
                "legs.min_m",
                format!("must be finite and > 0, got {}", legs.min_m),
            );
        }
        if !(legs.max_m.is_finite() && legs.max_m > legs.min_m) {
            errors.push(
                "legs.max_m",
                format!(
                    "must be finite and > legs.min_m ({}), got {}",
                    legs.min_m, legs.max_m
                ),
            );
        }
        if self.substeps == 0 {
            errors.push("substeps", "must be ≥ 1, got 0");
        }
        if !(self.mass_scale.is_finite() && self.mass_scale > 0.0) {
            errors.push(
                "mass_scale",
                format!("must be finite and > 0, got {}", self.mass_scale),
            );
        }
        errors.extend(self.disturbance.validate());
        errors.extend(self.sensor.validate());
        errors
    }
}

/// Substeps between two looks at a simulation's abort flag: a look is one relaxed
/// atomic load, a substep one RK4 step (about a microsecond), so the flag is seen within
/// about 0.1 ms of substeps however many a period has.
pub const ABORT_CHECK_SUBSTEPS: u32 = 64;

/// The flag an abortable simulation looks at between substeps (equal whatever it holds:
/// it is no part of the plant's state).
#[derive(Clone, Debug, Default)]
struct AbortFlag(Option<Arc<AtomicBool>>);

impl PartialEq for AbortFlag {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl AbortFlag {
    #[inline]
    fn raised(&self) -> bool {
        self.0.as_ref().is_some_and(|f| f.load(Ordering::Relaxed))
    }
}

/// The simulated 2-DOF CKCM.
#[derive(Clone, Debug, PartialEq)]
pub struct SimulatedCkcm {
    config: SimConfig,
    truth: Dynamics,
    kinematics: Kinematics,
    state: PhaseState<2>,
    force: Vec2,
    time_s: f64,
    disturbance: Disturbance,
    sensor: Sensor,
    abort: AbortFlag,
}

impl SimulatedCkcm {
    /// A simulated rig; every invalid field is listed in the error.
    pub fn new(config: SimConfig) -> Result<Self, FieldErrors> {
        let errors = config.validate();
        if !errors.is_empty() {
            return Err(errors);
        }
        Ok(SimulatedCkcm {
            config,
            truth: config.model.with_mass_scale(config.mass_scale).dynamics(),
            kinematics: Kinematics::new(config.model.d_m, config.legs),
            state: PhaseState {
                q: Vec2::zeros(),
                q_dot: Vec2::zeros(),
            },
            force: Vec2::zeros(),
            time_s: 0.0,
            disturbance: Disturbance::new(config.disturbance),
            sensor: Sensor::new(config.sensor),
            abort: AbortFlag::default(),
        })
    }

    /// The same plant, stopping [`Plant::advance`] with [`PlantError::Aborted`] within
    /// [`ABORT_CHECK_SUBSTEPS`] substeps of `flag` being raised (a sweep's cancel).
    pub fn abort_on(mut self, flag: Arc<AtomicBool>) -> Self {
        self.abort = AbortFlag(Some(flag));
        self
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The true dynamics (nominal masses times the mass scale).
    pub fn true_model(&self) -> &Dynamics {
        &self.truth
    }

    /// The kinematics (base width and leg limits).
    pub fn kinematics(&self) -> &Kinematics {
        &self.kinematics
    }

    /// The true (not measured) state.
    pub fn state(&self) -> &PhaseState<2> {
        &self.state
    }

    /// The true acceleration under the held force at the current state, m/s².
    pub fn acceleration(&self) -> Vec2 {
        self.truth.acceleration(
            &self.state.q,
            &self.state.q_dot,
            &self.force,
            &self.disturbance.force(self.time_s),
        )
    }
}

impl Plant<2> for SimulatedCkcm {
    fn start_at_rest(&mut self, q: &SVector<f64, 2>) -> Result<(), PlantError> {
        if self.kinematics.forward(q).is_none_or(|p| !(p.y < 0.0)) {
            return Err(PlantError::CannotStart {
                reason: "the legs do not close a triangle below the base",
            });
        }
        self.state = PhaseState {
            q: *q,
            q_dot: Vec2::zeros(),
        };
        self.force = Vec2::zeros();
        self.time_s = 0.0;
        self.disturbance.reset();
        self.sensor.reset();
        Ok(())
    }

    #[inline]
    fn apply_force(&mut self, force: &SVector<f64, 2>) {
        self.force = *force;
    }

    fn advance(&mut self, dt_s: f64) -> Result<(), PlantError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(PlantError::InvalidStep { dt_s });
        }
        if !self.force.iter().all(|f| f.is_finite()) {
            return Err(PlantError::NonFinite {
                time_s: self.time_s,
            });
        }
        self.disturbance.next_period();
        let substeps = self.config.substeps;
        let h = dt_s / f64::from(substeps);
        let t0 = self.time_s;
        let (truth, force, disturbance) = (&self.truth, self.force, &self.disturbance);
        let mut x = self.state;
        for i in 0..substeps {
            if i % ABORT_CHECK_SUBSTEPS == ABORT_CHECK_SUBSTEPS - 1 && self.abort.raised() {
                return Err(PlantError::Aborted { time_s: t0 });
            }
            let t = t0 + f64::from(i) * h;
            x = rk4_step(&x, t, h, |t, q, v| {
                truth.acceleration(q, v, &force, &disturbance.force(t))
            });
        }
        self.time_s = t0 + dt_s;
        if !(x.q.iter().chain(x.q_dot.iter()).all(|v| v.is_finite())) {
            return Err(PlantError::NonFinite {
                time_s: self.time_s,
            });
        }
        // Beyond its travel a leg is on its end stop, which this model does not simulate.
        if self.kinematics.check_joints(&x.q).is_err() {
            return Err(PlantError::LeftWorkspace {
                time_s: self.time_s,
                q1: x.q.x,
                q2: x.q.y,
            });
        }
        self.state = x;
        Ok(())
    }

    #[inline]
    fn measure(&mut self) -> Measurement<2> {
        let (q, q_dot) = self
            .sensor
            .read(self.time_s, &self.state.q, &self.state.q_dot);
        Measurement { q, q_dot }
    }

    fn measures_velocity(&self) -> bool {
        self.sensor.measures_velocity()
    }

    #[inline]
    fn lumped_dynamics(&self, mbar: &SVector<f64, 2>) -> Option<SVector<f64, 2>> {
        let tau_d = self.disturbance.force(self.time_s);
        Some(self.truth.lumped_under_force(
            &self.state.q,
            &self.state.q_dot,
            &self.force,
            mbar,
            &tau_d,
        ))
    }

    fn time_s(&self) -> f64 {
        self.time_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_centre() -> Vec2 {
        Kinematics::new(0.74, LegLimits::default()).inverse(&Vec2::new(0.3683, -0.4183))
    }

    #[test]
    fn a_raised_abort_flag_stops_a_period_between_substeps() {
        let flag = Arc::new(AtomicBool::new(false));
        let config = SimConfig {
            substeps: 1_000_000_000,
            ..SimConfig::default()
        };
        let mut plant = SimulatedCkcm::new(config)
            .unwrap()
            .abort_on(Arc::clone(&flag));
        plant.start_at_rest(&paper_centre()).unwrap();
        flag.store(true, Ordering::Relaxed);
        // A billion substeps would take minutes; the flag ends it at the first look.
        assert_eq!(
            plant.advance(1e-3),
            Err(PlantError::Aborted { time_s: 0.0 })
        );
        let mut free = SimulatedCkcm::new(SimConfig::default())
            .unwrap()
            .abort_on(Arc::new(AtomicBool::new(false)));
        free.start_at_rest(&paper_centre()).unwrap();
        assert_eq!(free.advance(1e-3), Ok(()));
    }

    #[test]
    fn holding_the_gravity_force_keeps_the_plant_at_rest() {
        let mut plant = SimulatedCkcm::new(SimConfig::default()).unwrap();
        let q0 = paper_centre();
        plant.start_at_rest(&q0).unwrap();
        let hold = plant.true_model().gravity(&q0);
        plant.apply_force(&hold);
        for _ in 0..1000 {
            plant.advance(1e-3).unwrap();
        }
        // Not exactly: a rounding-level imbalance gives q̇ ≈ 1e-19 m/s, and sign(q̇)
        // then switches the full 5 N of Coulomb friction on and off. 10 nm after 1 s.
        let drift = (plant.state().q - q0).norm();
        assert!(drift < 1e-7, "{drift}");
        // The chatter's speed is one substep of Coulomb friction: 5 N / 0.59 kg × 0.1 ms.
        let speed = plant.state().q_dot.amax();
        assert!(speed < 2.0 * 5.0 / 0.59 * 1e-4, "{speed}");
        assert!((plant.time_s() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn unpowered_plant_falls_and_friction_limits_its_speed() {
        let mut plant = SimulatedCkcm::new(SimConfig::default()).unwrap();
        let q0 = paper_centre();
        plant.start_at_rest(&q0).unwrap();
        plant.apply_force(&Vec2::zeros());
        plant.advance(1e-3).unwrap();
        // Legs lengthen under gravity (G < 0 ⇒ q̈ = −G/m1 − friction > 0 once moving).
        let m = plant.measure();
        assert!(m.q.iter().zip(q0.iter()).all(|(q, q0)| q > q0), "{:?}", m.q);
        assert!(m.q_dot.unwrap().iter().all(|v| *v > 0.0));
    }

    #[test]
    fn rk4_substeps_converge() {
        // The same 0.2 s of free fall with 1, 10 and 100 substeps. Coulomb friction is
        // off: its jump at q̇ = 0 (sign(0) = 0 at rest) caps any integrator at first order.
        let run = |substeps| {
            let mut plant = SimulatedCkcm::new(SimConfig {
                substeps,
                model: ModelParams {
                    coulomb_n: [0.0, 0.0],
                    ..ModelParams::default()
                },
                ..SimConfig::default()
            })
            .unwrap();
            plant.start_at_rest(&paper_centre()).unwrap();
            plant.apply_force(&Vec2::zeros());
            for _ in 0..200 {
                plant.advance(1e-3).unwrap();
            }
            plant.state().q
        };
        let (a, b, c) = (run(1), run(10), run(100));
        assert!((b - c).norm() < (a - c).norm());
        assert!(
            (b - c).norm() < 1e-9,
            "{} vs {}",
            (b - c).norm(),
            (a - c).norm()
        );
    }

    #[test]
    fn bad_steps_and_forces_are_refused() {
        let mut plant = SimulatedCkcm::new(SimConfig::default()).unwrap();
        plant.start_at_rest(&paper_centre()).unwrap();
        assert_eq!(
            plant.advance(0.0),
            Err(PlantError::InvalidStep { dt_s: 0.0 })
        );
        assert!(matches!(
            plant.advance(f64::NAN),
            Err(PlantError::InvalidStep { .. })
        ));
        plant.apply_force(&Vec2::new(f64::NAN, 0.0));
        assert_eq!(
            plant.advance(1e-3),
            Err(PlantError::NonFinite { time_s: 0.0 })
        );
        assert!(plant.start_at_rest(&Vec2::new(0.2, 0.2)).is_err());
    }

    #[test]
    fn invalid_configuration_lists_every_field() {
        let config = SimConfig {
            substeps: 0,
            mass_scale: -2.0,
            ..SimConfig::default()
        };
        let fields: Vec<_> = SimulatedCkcm::new(config)
            .unwrap_err()
            .into_iter()
            .map(|e| e.field)
            .collect();
        assert_eq!(fields, ["substeps", "mass_scale"]);
    }

    #[test]
    fn mass_scale_changes_the_true_model_only() {
        let plant = SimulatedCkcm::new(SimConfig {
            mass_scale: 1.5,
            ..SimConfig::default()
        })
        .unwrap();
        assert!((plant.true_model().params().m1_kg - 0.885).abs() < 1e-12);
        assert_eq!(plant.config().model.m1_kg, 0.59);
    }
}
