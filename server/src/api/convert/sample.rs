//! Samples on the wire: the field selection of a subscription, and samples and batches
//! with only the selected fields.

use crate::daemon::RunId;
use ckcm_engine::Sample;
use ckcm_proto::v1 as pb;

use super::{AtField, FieldErrors, id};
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
        let mut p = crate::recorder::sample_to_proto(s);
        for (field, values) in [
            (F::QD, &mut p.q_d_m),
            (F::Q, &mut p.q_m),
            (F::E, &mut p.e_m),
            (F::ES, &mut p.e_s_m),
            (F::EC, &mut p.e_c_m),
            (F::S, &mut p.s),
            (F::Force, &mut p.force_n),
            (F::HHat, &mut p.h_hat_n),
            (F::EstimationError, &mut p.estimation_error_n),
            (F::X, &mut p.x_m),
            (F::XD, &mut p.x_d_m),
        ] {
            if !self.has(field) {
                *values = Vec::new();
            }
        }
        p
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
    type Error = FieldErrors;

    fn try_from(fields: &[i32]) -> Result<Self, FieldErrors> {
        if fields.is_empty() {
            return Ok(FieldMask::ALL);
        }
        let mut bits = 0;
        for (i, f) in fields.iter().enumerate() {
            match pb::SampleField::try_from(*f) {
                Ok(pb::SampleField::Unspecified) | Err(_) => {
                    return Err(FieldErrors::new(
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
    type Error = FieldErrors;

    fn try_from(req: pb::SubscribeRequest) -> Result<Self, FieldErrors> {
        let pb::SubscribeRequest {
            run_id,
            decimation,
            fields,
            from_start,
        } = req;
        let run_id = id::<RunId>("run_id", run_id)?;
        Ok(SubscribeArgs {
            mask: FieldMask::try_from(fields.as_slice()).at("fields")?,
            replay: ReplayRequest {
                run_id: run_id.into_string(),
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
