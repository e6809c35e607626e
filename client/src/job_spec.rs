//! What the sweep and the tuning spec files share: the base of the job (a controller
//! id, or a law's Table 2 preset on a rig), its run length and simulation options, the
//! values a point or a scenario sets, and the strict reading of either file (TOML, or
//! JSON for `.json`). [`job_spec_file!`] declares a spec file's struct with the base's
//! fields in it, so each file stays one flat table read with `deny_unknown_fields`
//! (serde's `flatten` would give that strictness up).

use std::path::Path;

use ckcm_proto::v1 as pb;
use serde::Deserialize;

/// Declares a spec file `pub struct NAME { … }`: the fields given, after the base's
/// (`controller`, `law`, `rig`, `switching`, `duration_s`, `simulation`), read strictly.
macro_rules! job_spec_file {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( $(#[$field_meta:meta])* pub $field:ident : $ty:ty, )*
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        pub struct $name {
            /// The base controller's id; or `law` (and `rig`, `switching`) for a preset.
            pub controller: Option<String>,
            /// A law whose Table 2 preset is the base (a controller made for the job).
            pub law: Option<String>,
            /// The rig of `law`'s preset.
            #[serde(default = "crate::job_spec::sim0")]
            pub rig: String,
            /// `law`'s switching function (sliding-mode laws): sign, sat:PHI, tanh:PHI.
            pub switching: Option<String>,
            /// Each point's or run's length, s.
            pub duration_s: f64,
            /// The base's simulation options (the StartRun ones).
            #[serde(default)]
            pub simulation: crate::job_spec::Simulation,
            $( $(#[$field_meta])* pub $field: $ty, )*
        }
    };
}
pub(crate) use job_spec_file;

/// The rig of a law's preset when the file names none.
pub(crate) fn sim0() -> String {
    "sim0".into()
}

/// The base's simulation options.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Simulation {
    mass_scale: Option<f64>,
    step_force_n: Option<Vec<f64>>,
    step_start_s: Option<f64>,
    sine_amplitude_n: Option<Vec<f64>>,
    sine_frequency_hz: Option<f64>,
    sine_phase_rad: Option<f64>,
    noise_std_n: Option<Vec<f64>>,
    position_resolution_m: Option<f64>,
    position_noise_std_m: Option<f64>,
    velocity_noise_std_m_s: Option<f64>,
    seed: Option<u64>,
    substeps: Option<u32>,
}

impl Simulation {
    /// The StartRun options these are.
    pub fn to_proto(&self) -> pb::SimulationOptions {
        let s = self;
        pb::SimulationOptions {
            mass_scale: s.mass_scale.unwrap_or(0.0),
            step_force_n: s.step_force_n.clone().unwrap_or_default(),
            step_start_s: s.step_start_s.unwrap_or(0.0),
            sine_amplitude_n: s.sine_amplitude_n.clone().unwrap_or_default(),
            sine_frequency_hz: s.sine_frequency_hz.unwrap_or(0.0),
            sine_phase_rad: s.sine_phase_rad.unwrap_or(0.0),
            noise_std_n: s.noise_std_n.clone().unwrap_or_default(),
            position_resolution_m: s.position_resolution_m.unwrap_or(0.0),
            position_noise_std_m: s.position_noise_std_m.unwrap_or(0.0),
            velocity_noise_std_m_s: s.velocity_noise_std_m_s.unwrap_or(0.0),
            seed: s.seed.unwrap_or(0),
            substeps: s.substeps.unwrap_or(0),
            sensor_failure_at_s: None,
        }
    }
}

/// A value: a number or a word.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
pub enum ValueFile {
    /// A number.
    Number(f64),
    /// A word.
    Text(String),
}

/// The proto form of a value.
pub fn value(v: &ValueFile) -> pb::SweepValue {
    pb::SweepValue {
        value: Some(match v {
            ValueFile::Number(x) => pb::sweep_value::Value::Number(*x),
            ValueFile::Text(t) => pb::sweep_value::Value::Text(t.clone()),
        }),
    }
}

/// Points or scenarios: one value each per axis or target.
pub fn points(points: &[Vec<ValueFile>]) -> Vec<pb::SweepPoint> {
    points
        .iter()
        .map(|p| pb::SweepPoint {
            values: p.iter().map(value).collect(),
        })
        .collect()
}

/// Reads a spec file of either kind (TOML, or JSON for `.json`), strictly.
pub fn read_file<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let parsed = if path.extension().is_some_and(|e| e == "json") {
        serde_json::from_str(&text).map_err(|e| e.to_string())
    } else {
        toml::from_str(&text).map_err(|e| e.to_string())
    };
    parsed.map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    job_spec_file! {
        /// A spec file with one field of its own.
        pub struct Probe {
            /// Its own.
            pub budget: u64,
        }
    }

    fn probe(name: &str, text: &str) -> Result<Probe, String> {
        let path =
            std::env::temp_dir().join(format!("ckcm-job-spec-{}-{name}", std::process::id()));
        std::fs::write(&path, text).unwrap();
        let read = read_file(&path);
        std::fs::remove_file(&path).ok();
        read
    }

    #[test]
    fn the_base_fields_read_with_their_defaults_and_an_unknown_key_is_refused() {
        let p = probe(
            "ok.toml",
            "law = \"linear\"\nduration_s = 2.5\nbudget = 9\n",
        )
        .unwrap();
        assert_eq!(
            (p.law.as_deref(), p.rig.as_str(), p.duration_s, p.budget),
            (Some("linear"), "sim0", 2.5, 9)
        );
        assert!(p.controller.is_none() && p.switching.is_none());
        assert_eq!(p.simulation.to_proto(), pb::SimulationOptions::default());
        let json = probe(
            "ok.json",
            r#"{"controller": "ctl-3", "duration_s": 1, "budget": 1, "simulation": {"mass_scale": 1.5}}"#,
        )
        .unwrap();
        assert_eq!(json.controller.as_deref(), Some("ctl-3"));
        assert_eq!(json.simulation.to_proto().mass_scale, 1.5);
        let err = probe("bad.toml", "duration_s = 1\nbudget = 1\nbudgte = 2\n").unwrap_err();
        assert!(err.contains("unknown field `budgte`"), "{err}");
        let err = probe(
            "badsim.toml",
            "duration_s = 1\nbudget = 1\n[simulation]\nmass = 2\n",
        )
        .unwrap_err();
        assert!(err.contains("unknown field `mass`"), "{err}");
    }

    #[test]
    fn values_and_points_keep_numbers_and_words() {
        let pts = points(&[vec![
            ValueFile::Number(0.5),
            ValueFile::Text("tanh:0.1".into()),
        ]]);
        assert_eq!(pts.len(), 1);
        assert_eq!(
            pts[0].values[0].value,
            Some(pb::sweep_value::Value::Number(0.5))
        );
        assert_eq!(
            pts[0].values[1].value,
            Some(pb::sweep_value::Value::Text("tanh:0.1".into()))
        );
    }
}
