//! A sample as the protobuf message `ckcm.v1.Sample`, both ways: the one mapping, used
//! by the recording (whose `/samples` messages are this message) and by the API's
//! telemetry (which then drops the fields a subscriber did not ask for).
//!
//! The recorder speaks proto for this one purpose: the recording format is the proto
//! message, so the file a user opens in Foxglove decodes with the API's own schema.

use ckcm_control::Vector;
use ckcm_engine::Sample;
use ckcm_proto::v1 as pb;

/// `s` as `ckcm.v1.Sample`, every field set (the optional signals empty where the law
/// has none).
pub fn sample_to_proto(s: &Sample<2>) -> pb::Sample {
    let mut p = pb::Sample::default();
    fill_proto(s, &mut p);
    p
}

/// Overwrites `p` with `s` as [`sample_to_proto`] would, reusing `p`'s vectors: the
/// recorder encodes every sample through one `pb::Sample` without allocating.
pub fn fill_proto(s: &Sample<2>, p: &mut pb::Sample) {
    let Sample {
        tick,
        t_s,
        q_d,
        q,
        e,
        e_s,
        e_c,
        s,
        force,
        h_hat,
        estimation_error,
        x,
        x_d,
        link,
        setpoints,
    } = s;
    let pb::Sample {
        tick: p_tick,
        t_s: p_t_s,
        q_d_m,
        q_m,
        e_m,
        e_s_m,
        e_c_m,
        s: p_s,
        force_n,
        h_hat_n,
        estimation_error_n,
        x_m,
        x_d_m,
        rtt_s,
        state_missing,
        rig_time_s,
        rig_force_n,
        setpoint_depth,
        setpoint_newest_age_s,
    } = p;
    *p_tick = *tick;
    *setpoint_depth = setpoints.map(|b| b.depth);
    *setpoint_newest_age_s = setpoints.map(|b| b.newest_age_s);
    // A tick of a simulated rig has no link: both times absent, no missing state, no
    // rig force.
    *rtt_s = link.map(|l| l.rtt_s).filter(|r| !r.is_nan());
    *state_missing = link.is_some_and(|l| l.state_missing);
    *rig_time_s = link.map(|l| l.rig_time_s);
    rig_force_n.clear();
    if let Some(l) = link {
        rig_force_n.extend_from_slice(&l.rig_force_n);
    }
    *p_t_s = *t_s;
    let set = |out: &mut Vec<f64>, x: Option<&Vector<2>>| {
        out.clear();
        if let Some(x) = x {
            out.extend_from_slice(&[x[0], x[1]]);
        }
    };
    set(q_d_m, Some(q_d));
    set(q_m, Some(q));
    set(e_m, Some(e));
    set(e_s_m, Some(e_s));
    set(e_c_m, Some(e_c));
    set(p_s, s.as_ref());
    set(force_n, Some(force));
    set(h_hat_n, h_hat.as_ref());
    set(estimation_error_n, estimation_error.as_ref());
    set(x_m, Some(x));
    set(x_d_m, Some(x_d));
}

/// A `ckcm.v1.Sample` that is not a whole recorded sample.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("sample field `{field}` has {len} values, expected {expected}")]
pub struct SampleDecodeError {
    /// The proto field.
    pub field: &'static str,
    /// How many values it has.
    pub len: usize,
    /// What it may have: "2" or "0 or 2".
    pub expected: &'static str,
}

/// The sample a whole `ckcm.v1.Sample` (as [`sample_to_proto`] writes it) stands for.
pub fn sample_from_proto(p: &pb::Sample) -> Result<Sample<2>, SampleDecodeError> {
    let pb::Sample {
        tick,
        t_s,
        q_d_m,
        q_m,
        e_m,
        e_s_m,
        e_c_m,
        s,
        force_n,
        h_hat_n,
        estimation_error_n,
        x_m,
        x_d_m,
        rtt_s,
        state_missing,
        rig_time_s,
        rig_force_n,
        setpoint_depth,
        setpoint_newest_age_s,
    } = p;
    // A streamed run's buffer: both present on its every tick, both absent otherwise.
    let setpoints = match (setpoint_depth, setpoint_newest_age_s) {
        (Some(depth), Some(newest_age_s)) => Some(ckcm_engine::SetpointTick {
            depth: *depth,
            newest_age_s: *newest_age_s,
        }),
        (None, None) => None,
        (Some(_), None) | (None, Some(_)) => {
            return Err(SampleDecodeError {
                field: "setpoint_newest_age_s",
                len: usize::from(setpoint_newest_age_s.is_some()),
                expected: "as many as setpoint_depth (0 or 1)",
            });
        }
    };
    // The rig time is present exactly on the ticks of a remote rig; its force too, but
    // in a file written before it was recorded (NaN then).
    let rig_force_n = match rig_force_n.as_slice() {
        [] => [f64::NAN; 2],
        [a, b] => [*a, *b],
        other => {
            return Err(SampleDecodeError {
                field: "rig_force_n",
                len: other.len(),
                expected: "0 or 2",
            });
        }
    };
    let link = rig_time_s.map(|rig_time_s| ckcm_plant_interface::LinkTick {
        rtt_s: rtt_s.unwrap_or(f64::NAN),
        state_missing: *state_missing,
        rig_time_s,
        rig_force_n,
    });
    let v = |field: &'static str, x: &[f64]| match x {
        [a, b] => Ok(Vector::<2>::new(*a, *b)),
        _ => Err(SampleDecodeError {
            field,
            len: x.len(),
            expected: "2",
        }),
    };
    let o = |field: &'static str, x: &[f64]| match x {
        [] => Ok(None),
        [a, b] => Ok(Some(Vector::<2>::new(*a, *b))),
        _ => Err(SampleDecodeError {
            field,
            len: x.len(),
            expected: "0 or 2",
        }),
    };
    Ok(Sample {
        tick: *tick,
        t_s: *t_s,
        q_d: v("q_d_m", q_d_m)?,
        q: v("q_m", q_m)?,
        e: v("e_m", e_m)?,
        e_s: v("e_s_m", e_s_m)?,
        e_c: v("e_c_m", e_c_m)?,
        s: o("s", s)?,
        force: v("force_n", force_n)?,
        h_hat: o("h_hat_n", h_hat_n)?,
        estimation_error: o("estimation_error_n", estimation_error_n)?,
        x: v("x_m", x_m)?,
        x_d: v("x_d_m", x_d_m)?,
        link,
        setpoints,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ckcm_control::LawKind;
    use ckcm_engine::reproduction::{PaperOptions, paper_engine};

    #[test]
    fn a_sample_goes_to_proto_and_back_unchanged_and_a_short_field_is_named() {
        for kind in [LawKind::Linear, LawKind::SynTdeNftsmc] {
            let mut engine = paper_engine(
                kind,
                &PaperOptions {
                    duration_s: 0.01,
                    ..PaperOptions::default()
                },
            )
            .unwrap();
            engine.step().unwrap();
            let sample = engine.step().unwrap();
            let p = sample_to_proto(&sample);
            assert_eq!(p.tick, 1);
            assert_eq!(p.h_hat_n.len(), if kind == LawKind::Linear { 0 } else { 2 });
            assert_eq!(sample_from_proto(&p).unwrap(), sample);
        }
        let mut p = pb::Sample::default();
        assert_eq!(
            sample_from_proto(&p).unwrap_err().to_string(),
            "sample field `q_d_m` has 0 values, expected 2"
        );
        p.q_d_m = vec![1.0, 2.0];
        p.q_m = vec![1.0, 2.0];
        p.e_m = vec![1.0, 2.0];
        p.e_s_m = vec![1.0, 2.0];
        p.e_c_m = vec![1.0, 2.0];
        p.s = vec![1.0];
        assert_eq!(
            sample_from_proto(&p).unwrap_err(),
            SampleDecodeError {
                field: "s",
                len: 1,
                expected: "0 or 2"
            }
        );
    }
}
