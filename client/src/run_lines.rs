//! One run in full for people (`ckcmctl runs get`): its table row, then `name  value`
//! lines with the error figures (AATE, RMS, max |e|, max |force|), the loop's timing and
//! overruns, saturation, the halt and the recording; lengths and times in their units.

use ckcm_proto::v1 as pb;

use crate::output::{self, fields, short_name};
use crate::units::{self, quantity};

/// The run's row and its detail lines.
pub fn run_lines(r: &pb::Run) -> String {
    let mut rows: Vec<(&str, String)> = Vec::new();
    if !r.fault.is_empty() {
        rows.push(("fault", r.fault.clone()));
    }
    if let Some(m) = &r.metrics {
        let mm = |v: &[f64]| units::each(v, units::mm);
        rows.push(("AATE", mm(&m.aate_mm)));
        rows.push(("RMS e", mm(&m.rms_e_mm)));
        rows.push(("max |e|", mm(&m.max_abs_e_mm)));
        rows.push(("max |force|", quantity(m.max_abs_force_n, "N")));
        rows.push((
            "chattering",
            units::each(&m.chattering_n, |v| quantity(v, "N")),
        ));
    }
    rows.push(("period", quantity(r.period_s, "s")));
    if let Some(t) = &r.timing
        && t.samples > 0
    {
        rows.push((
            "loop timing",
            format!(
                "period error p50 {}, p99 {}, p99.9 {}, max {} over {} ticks",
                quantity(t.period_error_p50_s, "s"),
                quantity(t.period_error_p99_s, "s"),
                quantity(t.period_error_p999_s, "s"),
                quantity(t.period_error_max_s, "s"),
                t.samples
            ),
        ));
    }
    let t = r.timing.unwrap_or_default();
    rows.push((
        "overruns",
        format!("{} ({} missed ticks)", t.overruns, t.missed_ticks),
    ));
    rows.push((
        "saturated ticks",
        r.saturated_ticks
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(", "),
    ));
    if r.telemetry_dropped > 0 {
        rows.push(("telemetry dropped", r.telemetry_dropped.to_string()));
    }
    if let Some(h) = &r.halt {
        rows.push((
            "halt",
            format!(
                "{} at tick {} (triggered at tick {}): {}",
                short_name(h.rule, pb::HaltRule::as_str_name, "HALT_RULE_"),
                h.tick,
                h.trigger_tick,
                h.description
            ),
        ));
    }
    rows.push(("recording", r.recording_path.clone()));
    format!(
        "{}{}",
        output::run_rows(std::slice::from_ref(r)),
        fields(&rows)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_shows_its_error_figures_timing_and_overruns() {
        let run = pb::Run {
            id: "run-7".into(),
            rig_id: "sim0".into(),
            period_s: 1e-3,
            metrics: Some(pb::Metrics {
                aate_mm: vec![0.5, 0.25],
                rms_e_mm: vec![0.6, 0.3],
                max_abs_e_mm: vec![1.25, 0.75],
                max_abs_force_n: 12.0,
                chattering_n: vec![0.1, 0.2],
                ..Default::default()
            }),
            timing: Some(pb::LoopTiming {
                samples: 5000,
                period_error_p50_s: 4.2e-6,
                period_error_p99_s: 17e-6,
                period_error_p999_s: 80e-6,
                period_error_max_s: 2.5e-4,
                overruns: 3,
                missed_ticks: 1,
            }),
            saturated_ticks: vec![9, 0],
            fault: "sensor\u{1b}[31m".into(),
            ..Default::default()
        };
        let text = run_lines(&run);
        for line in [
            "  RMS e            600.0 µm, 300.0 µm\n",
            "  max |e|          1.250 mm, 750.0 µm\n",
            "  AATE             500.0 µm, 250.0 µm\n",
            "  loop timing      period error p50 4.200 µs, p99 17.00 µs, p99.9 80.00 µs, max 250.0 µs over 5000 ticks\n",
            "  overruns         3 (1 missed ticks)\n",
            "  saturated ticks  9, 0\n",
            "  fault            sensor\\x1b[31m\n",
        ] {
            assert!(text.contains(line), "{line:?} missing from\n{text}");
        }
        assert!(text.starts_with("RUN "), "{text}");
    }
}
