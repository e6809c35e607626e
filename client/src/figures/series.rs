//! The recorded samples of one run as the figures read them: one column per quantity,
//! joints as the inner index.

use ckcm_proto::v1 as pb;

/// The recorded samples of one run, by column, joints as the inner index.
#[derive(Clone, Debug, Default)]
pub struct Series {
    /// Legend label (the law's name).
    pub label: String,
    /// The law's place in the paper's order (0 LINEAR … 4 Syn-TDE-NFTSMC): its colour,
    /// and the order lines are drawn in (the proposed law last, on top); 5 and up for a
    /// law the client does not know.
    pub law: usize,
    /// Time, s.
    pub t: Vec<f64>,
    /// End-effector position, m.
    pub x: Vec<(f64, f64)>,
    /// Desired end-effector position, m.
    pub x_d: Vec<(f64, f64)>,
    /// Tracking error per joint, m.
    pub e: Vec<Vec<f64>>,
    /// Synchronization error per joint, m.
    pub e_s: Vec<Vec<f64>>,
    /// Cross-coupling error per joint, m.
    pub e_c: Vec<Vec<f64>>,
    /// H − Ĥ per joint, N (empty for laws without an estimator).
    pub estimation_error: Vec<Vec<f64>>,
    /// Applied force per joint, N.
    pub force: Vec<Vec<f64>>,
}

fn push_joints(columns: &mut Vec<Vec<f64>>, values: &[f64]) {
    if columns.len() < values.len() {
        columns.resize(values.len(), Vec::new());
    }
    for (column, v) in columns.iter_mut().zip(values) {
        column.push(*v);
    }
}

fn point(v: &[f64]) -> (f64, f64) {
    (
        v.first().copied().unwrap_or(f64::NAN),
        v.get(1).copied().unwrap_or(f64::NAN),
    )
}

impl Series {
    /// An empty series with this legend label, of the law at `law` in the paper's order.
    pub fn new(label: impl Into<String>, law: usize) -> Self {
        Self {
            label: label.into(),
            law,
            ..Self::default()
        }
    }

    /// Appends one telemetry or recording sample.
    pub fn push(&mut self, s: &pb::Sample) {
        self.t.push(s.t_s);
        self.x.push(point(&s.x_m));
        self.x_d.push(point(&s.x_d_m));
        push_joints(&mut self.e, &s.e_m);
        push_joints(&mut self.e_s, &s.e_s_m);
        push_joints(&mut self.e_c, &s.e_c_m);
        push_joints(&mut self.estimation_error, &s.estimation_error_n);
        push_joints(&mut self.force, &s.force_n);
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub(super) fn joints(&self) -> usize {
        self.e.len()
    }
}
