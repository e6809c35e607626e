//! Streamed setpoints: a message's points to the engine's `Setpoint` (one field error per
//! malformed point, named `points[i].…`, which refuses that point alone), and a batch's
//! acknowledgement back.

use ckcm_control::FieldError;
use ckcm_engine::Setpoint;
use ckcm_engine::setpoints::{TASK_DOF, TaskPoint};
use ckcm_proto::v1 as pb;

use crate::daemon::BatchAck;

/// A vector of the task space's size; `optional` lets it be empty (absent).
fn task_vector(
    values: &[f64],
    field: &str,
    optional: bool,
) -> Result<Option<TaskPoint>, FieldError> {
    if values.is_empty() && optional {
        return Ok(None);
    }
    let point: TaskPoint = values.try_into().map_err(|_| {
        FieldError::new(
            field,
            format!(
                "must have {TASK_DOF} values (x, y: the rig's task space){}, got {}",
                if optional { " or none" } else { "" },
                values.len()
            ),
        )
    })?;
    Ok(Some(point))
}

/// Point `index` of a message as a setpoint (its values are the gate's to check).
pub fn setpoint(index: usize, p: &pb::Setpoint) -> Result<Setpoint, FieldError> {
    let pb::Setpoint {
        t_s,
        position_m,
        velocity_m_s,
        acceleration_m_s2,
    } = p;
    let at = |name: &str| format!("points[{index}].{name}");
    Ok(Setpoint {
        t_s: *t_s,
        position_m: task_vector(position_m, &at("position_m"), false)?.expect("required above"),
        velocity_m_s: task_vector(velocity_m_s, &at("velocity_m_s"), true)?,
        acceleration_m_s2: task_vector(acceleration_m_s2, &at("acceleration_m_s2"), true)?,
    })
}

impl From<BatchAck> for pb::SetpointAck {
    fn from(a: BatchAck) -> Self {
        let BatchAck {
            sequence,
            accepted,
            refused,
            buffer_depth,
            buffer_capacity,
            newest_t_s,
            playback_t_s,
            accepted_total,
            refused_total,
        } = a;
        pb::SetpointAck {
            sequence,
            accepted,
            refused: refused
                .into_iter()
                .map(|r| pb::SetpointRefusal {
                    index: r.index,
                    field: r.field,
                    rule: r.rule,
                })
                .collect(),
            buffer_depth,
            buffer_capacity,
            newest_t_s,
            // −∞ before the loop's first tick: the proto says 0 s then (nothing played).
            playback_t_s: if playback_t_s.is_finite() {
                playback_t_s
            } else {
                0.0
            },
            accepted_total,
            refused_total,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn malformed_points_name_their_field_and_the_size() {
        let p = |position_m: Vec<f64>, velocity_m_s: Vec<f64>| pb::Setpoint {
            t_s: 0.5,
            position_m,
            velocity_m_s,
            acceleration_m_s2: vec![],
        };
        let ok = setpoint(0, &p(vec![0.3, -0.4], vec![])).unwrap();
        assert_eq!(ok, Setpoint::at(0.5, [0.3, -0.4]));
        let e = setpoint(3, &p(vec![0.3], vec![])).unwrap_err();
        assert_eq!(e.field, "points[3].position_m");
        assert_eq!(
            e.rule,
            "must have 2 values (x, y: the rig's task space), got 1"
        );
        let e = setpoint(4, &p(vec![0.3, -0.4], vec![1.0, 2.0, 3.0])).unwrap_err();
        assert_eq!(e.field, "points[4].velocity_m_s");
        assert!(e.rule.contains("or none, got 3"), "{}", e.rule);
    }
}
