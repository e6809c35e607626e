//! Writing whole families into a scrape: counters and gauges from rows of (labels,
//! value), a family with no rows left out, and 0/1 for a flag.

use std::fmt;

use prometheus_client::encoding::{DescriptorEncoder, EncodeLabelSet, MetricEncoder, NoLabelSet};
use prometheus_client::metrics::MetricType;

/// Writes one family of `kind` (skipped when it has no rows).
pub fn family<L: EncodeLabelSet, V>(
    encoder: &mut DescriptorEncoder,
    name: &str,
    help: &str,
    kind: MetricType,
    rows: &[(L, V)],
    mut write: impl FnMut(MetricEncoder, &V) -> fmt::Result,
) -> fmt::Result {
    if rows.is_empty() {
        return Ok(());
    }
    let mut metric = encoder.encode_descriptor(name, help, None, kind)?;
    for (labels, value) in rows {
        write(metric.encode_family(labels)?, value)?;
    }
    Ok(())
}

/// Counters, one per row.
pub fn counters<L: EncodeLabelSet>(
    encoder: &mut DescriptorEncoder,
    name: &str,
    help: &str,
    rows: &[(L, u64)],
) -> fmt::Result {
    family(
        encoder,
        name,
        help,
        MetricType::Counter,
        rows,
        |mut m, v| m.encode_counter::<NoLabelSet, u64, u64>(v, None),
    )
}

/// Gauges (NaN: nothing measured yet, as the text format allows).
pub fn gauges<L: EncodeLabelSet>(
    encoder: &mut DescriptorEncoder,
    name: &str,
    help: &str,
    rows: Vec<(L, f64)>,
) -> fmt::Result {
    family(encoder, name, help, MetricType::Gauge, &rows, |mut m, v| {
        m.encode_gauge(v)
    })
}

/// 1 for true, 0 for false.
pub fn flag(b: bool) -> f64 {
    if b { 1.0 } else { 0.0 }
}
