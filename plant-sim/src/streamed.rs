//! The `streamed` trajectory kind's settings: a path that is not known ahead but arrives
//! as time-stamped setpoints while the run goes (`ckcm_engine::setpoints` buffers,
//! checks and interpolates them). Only its settings live here, where every trajectory
//! kind is declared; it has no closed form, so [`crate::Trajectory::new`] refuses it.

use ckcm_control::FieldErrors;
use serde::{Deserialize, Serialize};

/// How the points of a streamed trajectory are joined.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    /// Cubic Hermite through the points: velocity where a point gives it, else the
    /// Catmull-Rom tangent of its neighbours (position and velocity continuous).
    #[default]
    Cubic,
    /// Straight segments between the points (velocity steps at each point, zero
    /// acceleration).
    Linear,
}

/// Largest lookahead, s.
pub const LOOKAHEAD_MAX_S: f64 = 1.0;
/// Largest `max_gap_s`, s.
pub const MAX_GAP_MAX_S: f64 = 10.0;
/// Largest `first_point_timeout_s`, s.
pub const FIRST_POINT_TIMEOUT_MAX_S: f64 = 60.0;

/// A streamed trajectory (`{"kind": "streamed", "lookahead_s": 0.02, …}`): the run starts
/// at rest on `start_m` and follows the points a client streams (stamped on the run's
/// clock, t = 0 at tick 0), played `lookahead_s` behind the run's time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StreamedSpec {
    /// The playback time is τ = t − lookahead_s: how long a point may take to arrive
    /// before it is needed, s. Default 0.02; range [one control period, 1] s.
    #[serde(default = "default_lookahead_s")]
    pub lookahead_s: f64,
    /// How long the buffer may run dry (τ past the newest point while the stream is
    /// open) before the run halts SETPOINTS_STARVED, s. Default 0.1; range [one control
    /// period, 10] s.
    #[serde(default = "default_max_gap_s")]
    pub max_gap_s: f64,
    /// How long the run holds `start_m` waiting for its first point, counted as a gap
    /// from τ = 0, s. Default 5; range [0, 60] s.
    #[serde(default = "default_first_point_timeout_s")]
    pub first_point_timeout_s: f64,
    /// How the points are joined. Default cubic.
    #[serde(default)]
    pub interpolation: Interpolation,
    /// Where the end effector starts, at rest, (x, y) m: the path's first knot, at
    /// t = 0. Default (0.3683, −0.4683), where the paper's path starts.
    #[serde(default = "default_start_m")]
    pub start_m: [f64; 2],
}

fn default_lookahead_s() -> f64 {
    0.02
}

fn default_max_gap_s() -> f64 {
    0.1
}

fn default_first_point_timeout_s() -> f64 {
    5.0
}

fn default_start_m() -> [f64; 2] {
    [0.3683, -0.4683]
}

impl Default for StreamedSpec {
    fn default() -> Self {
        StreamedSpec {
            lookahead_s: default_lookahead_s(),
            max_gap_s: default_max_gap_s(),
            first_point_timeout_s: default_first_point_timeout_s(),
            interpolation: Interpolation::Cubic,
            start_m: default_start_m(),
        }
    }
}

impl StreamedSpec {
    /// Checks every value against its range for a run at control period `period_s`;
    /// the fields are named `trajectory.streamed.…`.
    pub fn validate(&self, period_s: f64) -> Result<(), FieldErrors> {
        let mut errors = FieldErrors::none();
        let mut range = |name: &str, v: f64, lo: f64, hi: f64, lo_text: &str| {
            if !(v >= lo && v <= hi) {
                errors.push(
                    format!("trajectory.streamed.{name}"),
                    format!("must lie within [{lo_text}, {hi}] s, got {v}"),
                );
            }
        };
        let period = format!("one control period ({period_s} s)");
        range(
            "lookahead_s",
            self.lookahead_s,
            period_s,
            LOOKAHEAD_MAX_S,
            &period,
        );
        range(
            "max_gap_s",
            self.max_gap_s,
            period_s,
            MAX_GAP_MAX_S,
            &period,
        );
        range(
            "first_point_timeout_s",
            self.first_point_timeout_s,
            0.0,
            FIRST_POINT_TIMEOUT_MAX_S,
            "0",
        );
        for (i, v) in self.start_m.iter().enumerate() {
            if !v.is_finite() {
                errors.push(
                    format!("trajectory.streamed.start_m[{i}]"),
                    format!("must be finite, got {v}"),
                );
            }
        }
        errors.into_result()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_fill_a_bare_spec_and_round_trip() {
        let spec: StreamedSpec = serde_json::from_str("{}").unwrap();
        assert_eq!(spec, StreamedSpec::default());
        assert_eq!(spec.lookahead_s, 0.02);
        assert_eq!(spec.interpolation, Interpolation::Cubic);
        let linear: StreamedSpec =
            serde_json::from_str(r#"{"interpolation":"linear","max_gap_s":0.5}"#).unwrap();
        assert_eq!(linear.interpolation, Interpolation::Linear);
        assert_eq!(linear.max_gap_s, 0.5);
        let text = serde_json::to_string(&linear).unwrap();
        assert_eq!(serde_json::from_str::<StreamedSpec>(&text).unwrap(), linear);
        assert!(serde_json::from_str::<StreamedSpec>(r#"{"lookahead":1}"#).is_err());
    }

    #[test]
    fn each_range_is_checked_and_named() {
        assert_eq!(StreamedSpec::default().validate(1e-3), Ok(()));
        let spec = StreamedSpec {
            lookahead_s: 1e-4,
            max_gap_s: 11.0,
            first_point_timeout_s: f64::NAN,
            interpolation: Interpolation::Linear,
            start_m: [0.3, f64::INFINITY],
        };
        let errors = spec.validate(1e-3).unwrap_err();
        let fields: Vec<_> = errors.iter().map(|e| e.field.as_str()).collect();
        assert_eq!(
            fields,
            [
                "trajectory.streamed.lookahead_s",
                "trajectory.streamed.max_gap_s",
                "trajectory.streamed.first_point_timeout_s",
                "trajectory.streamed.start_m[1]",
            ]
        );
        assert_eq!(
            errors[0].rule,
            "must lie within [one control period (0.001 s), 1] s, got 0.0001"
        );
    }
}
