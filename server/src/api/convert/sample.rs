//! Samples on the wire: the field selection of a subscription, and samples and batches
//! with only the selected fields.

use ckcm_control::Vector;
use ckcm_engine::Sample;
use ckcm_proto::v1 as pb;

use super::{AtField, FieldError, id};
use crate::daemon::ReplayRequest;
use crate::telemetry::LiveBatch;

/// Which sample fields a subscriber wants (bit i for `SampleField` value i).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FieldMask(u32);

impl FieldMask {
    /// Every field.
    pub const ALL: FieldMask = FieldMask(u32::MAX);

    fn has(self, field: pb::SampleField) -> bool {
        self.0 & (1 << (field as i32)) != 0
    }

    /// The proto form of a sample, with only the fields in this mask.
    pub fn sample(self, s: &Sample<2>) -> pb::Sample {
        use pb::SampleField as F;
        let v = |field: F, x: &Vector<2>| {
            if self.has(field) {
                vec![x[0], x[1]]
            } else {
                Vec::new()
            }
        };
        let o = |field: F, x: &Option<Vector<2>>| match x {
            Some(x) if self.has(field) => vec![x[0], x[1]],
            _ => Vec::new(),
        };
        pb::Sample {
            tick: s.tick,
            t_s: s.t_s,
            q_d_m: v(F::QD, &s.q_d),
            q_m: v(F::Q, &s.q),
            e_m: v(F::E, &s.e),
            e_s_m: v(F::ES, &s.e_s),
            e_c_m: v(F::EC, &s.e_c),
            s: o(F::S, &s.s),
            force_n: v(F::Force, &s.force),
            h_hat_n: o(F::HHat, &s.h_hat),
            estimation_error_n: o(F::EstimationError, &s.estimation_error),
            x_m: v(F::X, &s.x),
            x_d_m: v(F::XD, &s.x_d),
        }
    }

    /// The proto form of a batch, with only the fields in this mask.
    pub fn batch(self, batch: &LiveBatch) -> pb::SampleBatch {
        let LiveBatch {
            first_sequence,
            samples,
            lost_before,
            lost_total,
        } = batch;
        pb::SampleBatch {
            first_sequence: *first_sequence,
            samples: samples.iter().map(|s| self.sample(s)).collect(),
            lost_before: *lost_before,
            lost_total: *lost_total,
        }
    }
}

/// A request's field list (empty: all).
impl TryFrom<&[i32]> for FieldMask {
    type Error = FieldError;

    fn try_from(fields: &[i32]) -> Result<Self, FieldError> {
        if fields.is_empty() {
            return Ok(FieldMask::ALL);
        }
        let mut bits = 0;
        for (i, f) in fields.iter().enumerate() {
            match pb::SampleField::try_from(*f) {
                Ok(pb::SampleField::Unspecified) | Err(_) => {
                    return Err(FieldError::new(
                        format!("[{i}]"),
                        format!("unknown sample field {f}"),
                    ));
                }
                Ok(field) => bits |= 1 << (field as i32),
            }
        }
        Ok(FieldMask(bits))
    }
}

/// A Subscribe request: what to replay, and which fields to send of it.
#[derive(Clone, Debug, PartialEq)]
pub struct SubscribeArgs {
    /// The run, the decimation and where to start.
    pub replay: ReplayRequest,
    /// The fields wanted.
    pub mask: FieldMask,
}

impl TryFrom<pb::SubscribeRequest> for SubscribeArgs {
    type Error = FieldError;

    fn try_from(req: pb::SubscribeRequest) -> Result<Self, FieldError> {
        let pb::SubscribeRequest {
            run_id,
            decimation,
            fields,
            from_start,
        } = req;
        let run_id = id("run_id", run_id)?;
        Ok(SubscribeArgs {
            mask: FieldMask::try_from(fields.as_slice()).at("fields")?,
            replay: ReplayRequest {
                run_id,
                // 0 (absent) is every sample.
                decimation: u64::from(decimation.max(1)),
                from_start,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ckcm_control::LawKind;

    #[test]
    fn field_mask_selects_fields_and_refuses_unknown_ones() {
        let mask =
            FieldMask::try_from(&[pb::SampleField::E as i32, pb::SampleField::Force as i32][..])
                .unwrap();
        let mut engine = ckcm_engine::reproduction::paper_engine(
            LawKind::SynTdeSmc,
            &ckcm_engine::reproduction::PaperOptions {
                duration_s: 0.01,
                ..Default::default()
            },
        )
        .unwrap();
        let s = mask.sample(&engine.step().unwrap());
        assert_eq!(s.e_m.len(), 2);
        assert_eq!(s.force_n.len(), 2);
        assert!(s.q_m.is_empty() && s.s.is_empty() && s.x_m.is_empty());
        assert!(
            FieldMask::try_from(&[99][..])
                .at("fields")
                .unwrap_err()
                .to_string()
                .starts_with("fields[0]")
        );
        let args = SubscribeArgs::try_from(pb::SubscribeRequest {
            run_id: "run-1".into(),
            ..Default::default()
        })
        .unwrap();
        assert_eq!((args.mask, args.replay.decimation), (FieldMask::ALL, 1));
    }
}
