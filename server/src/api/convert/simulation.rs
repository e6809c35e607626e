//! A StartRun request's simulation options: disturbance, sensor, mass scale and
//! substeps over the rig's configuration.

use ckcm_control::params::short;
use ckcm_plant_sim::disturbance::{NoiseDisturbance, SineDisturbance, StepDisturbance};
use ckcm_plant_sim::{DisturbanceSpec, SensorSpec};
use ckcm_proto::v1 as pb;

use super::{AtField, FieldErrors};
use crate::daemon::SimulationOverrides;

/// One value per joint, or none (the option is off).
fn pair(values: &[f64]) -> Result<Option<[f64; 2]>, FieldErrors> {
    match values {
        [] => Ok(None),
        [a, b] => Ok(Some([*a, *b])),
        other => Err(FieldErrors::new(
            "",
            format!(
                "must have 2 entries (one per joint) or none, got {}",
                other.len()
            ),
        )),
    }
}

/// Every rule the values of the options break, by field: a value is checked even where
/// the option it belongs to is off, and the overrides' own rules are listed with them.
fn check(o: &pb::SimulationOptions, substeps: Option<u32>) -> Result<(), FieldErrors> {
    let mut errors = Vec::new();
    let mut check = |field: String, v: f64, nonneg: bool| {
        if !(v.is_finite() && (!nonneg || v >= 0.0)) {
            let rule = if nonneg {
                "must be finite and ≥ 0"
            } else {
                "must be finite"
            };
            errors.push((field, format!("{rule}, got {}", short(v))));
        }
    };
    for (name, values, nonneg) in [
        ("step_force_n", &o.step_force_n, false),
        ("sine_amplitude_n", &o.sine_amplitude_n, false),
        ("noise_std_n", &o.noise_std_n, true),
    ] {
        for (i, v) in values.iter().enumerate() {
            check(format!("{name}[{i}]"), *v, nonneg);
        }
    }
    for (name, v, nonneg) in [
        ("step_start_s", o.step_start_s, true),
        ("sine_frequency_hz", o.sine_frequency_hz, true),
        ("sine_phase_rad", o.sine_phase_rad, false),
        ("position_resolution_m", o.position_resolution_m, true),
        ("position_noise_std_m", o.position_noise_std_m, true),
        ("velocity_noise_std_m_s", o.velocity_noise_std_m_s, true),
    ] {
        check(name.into(), v, nonneg);
    }
    if let Some(t) = o.sensor_failure_at_s {
        check("sensor_failure_at_s".into(), t, true);
    }
    if o.mass_scale != 0.0 && !(o.mass_scale.is_finite() && o.mass_scale > 0.0) {
        errors.push((
            "mass_scale".into(),
            format!(
                "must be finite and > 0 (0: the nominal masses), got {}",
                short(o.mass_scale)
            ),
        ));
    }
    // The daemon's rules on the overrides themselves; the other fields keep their
    // defaults, which break none.
    let own = SimulationOverrides {
        substeps,
        ..SimulationOverrides::default()
    };
    let mut errors = FieldErrors::all(errors).err().unwrap_or_default();
    if let Err(own) = own.validate() {
        errors.append(own);
    }
    errors.into_result()
}

/// Zero (proto3's absent) means "keep the rig's value" for `mass_scale` and `substeps`;
/// the sensor model applies when any of its values is given.
impl TryFrom<pb::SimulationOptions> for SimulationOverrides {
    type Error = FieldErrors;

    fn try_from(o: pb::SimulationOptions) -> Result<Self, FieldErrors> {
        let substeps = (o.substeps != 0).then_some(o.substeps);
        check(&o, substeps)?;
        let pb::SimulationOptions {
            mass_scale,
            step_force_n,
            step_start_s,
            sine_amplitude_n,
            sine_frequency_hz,
            sine_phase_rad,
            noise_std_n,
            position_resolution_m,
            position_noise_std_m,
            velocity_noise_std_m_s,
            seed,
            substeps: _,
            sensor_failure_at_s,
        } = o;
        let disturbance = DisturbanceSpec {
            step: pair(&step_force_n)
                .at("step_force_n")?
                .map(|force_n| StepDisturbance {
                    start_s: step_start_s,
                    force_n,
                }),
            sine: pair(&sine_amplitude_n)
                .at("sine_amplitude_n")?
                .map(|amplitude_n| SineDisturbance {
                    amplitude_n,
                    frequency_hz: sine_frequency_hz,
                    phase_rad: sine_phase_rad,
                }),
            noise: pair(&noise_std_n)
                .at("noise_std_n")?
                .map(|std_n| NoiseDisturbance { std_n, seed }),
        };
        let sensor_used = position_resolution_m != 0.0
            || position_noise_std_m != 0.0
            || velocity_noise_std_m_s != 0.0
            || sensor_failure_at_s.is_some();
        Ok(SimulationOverrides {
            mass_scale: (mass_scale != 0.0).then_some(mass_scale),
            disturbance,
            sensor: sensor_used.then_some(SensorSpec {
                position_resolution_m,
                position_noise_std_m,
                velocity_noise_std_m_s,
                seed,
                failure_at_s: sensor_failure_at_s,
                ..SensorSpec::default()
            }),
            substeps,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn convert(o: pb::SimulationOptions) -> Result<SimulationOverrides, FieldErrors> {
        SimulationOverrides::try_from(o).at("simulation")
    }

    #[test]
    fn simulation_values_are_checked_by_request_field_even_when_unused() {
        let o = pb::SimulationOptions {
            mass_scale: f64::NAN,
            step_start_s: f64::NAN,
            sine_amplitude_n: vec![1.0, f64::INFINITY],
            noise_std_n: vec![-1.0, 0.0],
            position_noise_std_m: -1e-3,
            substeps: u32::MAX,
            ..Default::default()
        };
        let m = convert(o).unwrap_err().to_string();
        let fields: Vec<_> = m
            .split("; ")
            .map(|part| part.split_once(": ").unwrap().0)
            .collect();
        assert_eq!(
            fields,
            [
                "simulation.sine_amplitude_n[1]",
                "simulation.noise_std_n[0]",
                "simulation.step_start_s",
                "simulation.position_noise_std_m",
                "simulation.mass_scale",
                "simulation.substeps",
            ],
            "{m}"
        );
        assert!(
            m.ends_with("simulation.substeps: must be ≤ 10000 (0: the rig's), got 4294967295"),
            "{m}"
        );
        let most = pb::SimulationOptions {
            substeps: SimulationOverrides::MAX_SUBSTEPS,
            mass_scale: -0.0,
            ..Default::default()
        };
        assert!(convert(most).is_ok());
    }

    #[test]
    fn simulation_options_become_disturbance_sensor_and_mass_scale() {
        let o = pb::SimulationOptions {
            mass_scale: 1.5,
            step_force_n: vec![2.0, -1.0],
            step_start_s: 0.5,
            noise_std_n: vec![0.1, 0.2],
            position_resolution_m: 1e-6,
            seed: 9,
            ..Default::default()
        };
        let s = convert(o).unwrap();
        assert_eq!(s.mass_scale, Some(1.5));
        assert_eq!(s.substeps, None, "0 keeps the rig's substeps");
        let five = pb::SimulationOptions {
            substeps: 5,
            ..Default::default()
        };
        assert_eq!(convert(five).unwrap().substeps, Some(5));
        assert_eq!(
            s.disturbance.step,
            Some(StepDisturbance {
                start_s: 0.5,
                force_n: [2.0, -1.0]
            })
        );
        assert_eq!(
            s.disturbance.noise,
            Some(NoiseDisturbance {
                std_n: [0.1, 0.2],
                seed: 9
            })
        );
        assert_eq!(s.disturbance.sine, None);
        let sensor = s.sensor.unwrap();
        assert_eq!((sensor.position_resolution_m, sensor.seed), (1e-6, 9));
        let none = convert(pb::SimulationOptions::default()).unwrap();
        assert_eq!(none, SimulationOverrides::default());
        let bad = pb::SimulationOptions {
            sine_amplitude_n: vec![1.0],
            ..Default::default()
        };
        assert!(
            convert(bad)
                .unwrap_err()
                .to_string()
                .starts_with("simulation.sine_amplitude_n")
        );
    }
}
