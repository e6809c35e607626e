//! How ckcmctl shows the daemon's answers: aligned tables for people, one JSON document
//! per command for scripts.

use crate::stdout::{out, outln};
use ckcm_control::LawKind;
use ckcm_proto::v1 as pb;
use serde_json::{Value, json};

use crate::{text, units};

/// The two output forms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Aligned columns.
    Table,
    /// One JSON document.
    Json,
}

/// The proto name of an enum field's value (`RUN_STATE_ENDED`), `UNKNOWN` for a
/// number the proto does not define.
pub fn enum_name<E: TryFrom<i32>>(value: i32, as_str_name: impl Fn(&E) -> &'static str) -> String {
    E::try_from(value)
        .map_or("UNKNOWN", |e| as_str_name(&e))
        .to_owned()
}

/// An enum value as a word for table cells (`ended`, `simulated`; the unspecified value
/// empty): [`units::word`] of its proto name.
pub fn short_name<E: TryFrom<i32>>(
    value: i32,
    as_str_name: impl Fn(&E) -> &'static str,
    prefix: &str,
) -> String {
    units::word(&enum_name(value, as_str_name), prefix)
}

/// The proto name of a law.
pub fn law_name(value: i32) -> String {
    enum_name(value, pb::Law::as_str_name)
}

/// `lead` and `value` (`", running run-3"`), or nothing when `value` is empty: the
/// optional clauses of a line for people.
pub fn clause(lead: &str, value: &str) -> String {
    if value.is_empty() {
        String::new()
    } else {
        format!("{lead}{value}")
    }
}

/// The five laws in the paper's order, as the API names them and as the tables do.
pub const LAWS: [(pb::Law, LawKind); 5] = [
    (pb::Law::Linear, LawKind::Linear),
    (pb::Law::TdeLinear, LawKind::TdeLinear),
    (pb::Law::SynTdeLinear, LawKind::SynTdeLinear),
    (pb::Law::SynTdeSmc, LawKind::SynTdeSmc),
    (pb::Law::SynTdeNftsmc, LawKind::SynTdeNftsmc),
];

/// The paper's name of a law (`Syn-TDE-NFTSMC`), `custom` for a module of the
/// client's, or its proto name when unknown.
pub fn law_label(law: i32) -> String {
    if law == pb::Law::Custom as i32 {
        return "custom".into();
    }
    LAWS.iter()
        .find(|(l, _)| *l as i32 == law)
        .map_or_else(|| law_name(law), |(_, kind)| kind.paper_label().to_owned())
}

/// Prints one JSON document on stdout.
pub fn print_json(value: &Value) {
    outln!(
        "{}",
        serde_json::to_string_pretty(value).unwrap_or_default()
    );
}

/// Prints a list: `{"KEY": [...]}` for scripts, or the table `rows` makes for people.
pub fn print_list<T>(
    json: bool,
    key: &str,
    items: &[T],
    item_json: impl Fn(&T) -> Value,
    rows: impl FnOnce(&[T]) -> String,
) {
    if json {
        print_json(&json!({ key: items.iter().map(item_json).collect::<Vec<_>>() }));
    } else {
        out!("{}", rows(items));
    }
}

/// JSON of a rig.
pub fn rig_json(r: &pb::Rig) -> Value {
    let m = r.model.clone().unwrap_or_default();
    json!({
        "id": r.id,
        "kind": enum_name(r.kind, pb::RigKind::as_str_name),
        "dof": r.dof,
        "state": enum_name(r.state, pb::RigState::as_str_name),
        "active_run_id": r.active_run_id,
        "model": {
            "m_kg": m.m_kg, "m1_kg": m.m1_kg, "d_m": m.d_m, "ls_m": m.ls_m,
            "viscous_n_s_per_m": m.viscous_n_s_per_m, "coulomb_n": m.coulomb_n, "g_m_s2": m.g_m_s2,
        },
        "leg_min_m": r.leg_min_m,
        "leg_max_m": r.leg_max_m,
        "force_limit_n": r.force_limit_n,
        "substeps": r.substeps,
        "limits": {
            "velocity_max_m_s": r.velocity_max_m_s, "condition_number_max": r.condition_number_max,
            "tracking_error_max_m": r.tracking_error_max_m, "surface_max": r.surface_max,
            "workspace_m": r.workspace_m,
        },
        "estop": r.estop.as_ref().map(|e| json!({"by": e.by, "at_unix_s": e.at_unix_s, "run_id": e.run_id})),
        "latched": r.latched.as_ref().map(|l| json!({
            "run_id": l.run_id,
            "end_reason": enum_name(l.end_reason, pb::EndReason::as_str_name),
            "halt": l.halt.as_ref().map(halt_json),
            "fault": l.fault,
        })),
        "lease": r.lease.as_ref().map(|l| json!({"lease_id": l.lease_id, "holder": l.holder, "timeout_s": l.timeout_s, "stale": l.stale, "taken_over_from": l.taken_over_from})),
        "link": r.link.as_ref().map(|l| json!({
            "address": l.address,
            "mode": enum_name(l.mode, pb::LinkMode::as_str_name),
            "state": enum_name(l.state, pb::LinkState::as_str_name),
            "rig_time_s": l.rig_time_s,
            "status_bits": l.status_bits,
            "latch_reason": l.latch_reason,
            "q_m": l.q_m,
            "local_address": l.local_address,
            "last_error": l.last_error,
            "sessions": l.sessions,
        })),
    })
}

/// A rig in full for people: `name  value` lines, lengths, forces and times in their
/// units (masses and gains as given: a prefix on kg reads wrong), enum values as words;
/// the e-stop, latched fault, lease and link only when there is one.
pub fn rig_lines(r: &pb::Rig) -> String {
    let q = units::quantity;
    let m = r.model.clone().unwrap_or_default();
    let mut rows: Vec<(&str, String)> = vec![
        (
            "kind",
            short_name(r.kind, pb::RigKind::as_str_name, "RIG_KIND_"),
        ),
        ("dof", r.dof.to_string()),
        (
            "state",
            short_name(r.state, pb::RigState::as_str_name, "RIG_STATE_"),
        ),
        ("active run", r.active_run_id.clone()),
        (
            "model",
            format!(
                "m {} kg, m1 {} kg, d {}, ls {}, viscous {} N·s/m, coulomb {}, g {} m/s²",
                m.m_kg,
                m.m1_kg,
                q(m.d_m, "m"),
                q(m.ls_m, "m"),
                units::each(&m.viscous_n_s_per_m, |v| v.to_string()),
                units::each(&m.coulomb_n, |v| q(v, "N")),
                m.g_m_s2
            ),
        ),
        (
            "legs",
            format!("{} to {}", q(r.leg_min_m, "m"), q(r.leg_max_m, "m")),
        ),
        ("force limit", units::each(&r.force_limit_n, |v| q(v, "N"))),
        (
            "safety limits",
            format!(
                "|s| ≤ {}, tracking error ≤ {}, velocity ≤ {}/s, condition number ≤ {}",
                r.surface_max,
                q(r.tracking_error_max_m, "m"),
                q(r.velocity_max_m_s, "m"),
                r.condition_number_max
            ),
        ),
        (
            "safe state",
            format!("{} (hold {})", r.safe_state, q(r.hold_s, "s")),
        ),
    ];
    if let Some(e) = &r.estop {
        rows.push((
            "e-stop",
            format!(
                "by {}{}",
                text::shown(&e.by),
                clause(", halted ", &e.run_id)
            ),
        ));
    }
    if let Some(l) = &r.latched {
        let reason = short_name(l.end_reason, pb::EndReason::as_str_name, "END_REASON_");
        rows.push((
            "latched",
            format!("{reason} in {}: {}", l.run_id, text::shown(&l.fault)),
        ));
    }
    if let Some(l) = &r.lease {
        rows.push((
            "lease",
            format!(
                "held by {} ({} timeout){}",
                text::shown(&l.holder),
                q(l.timeout_s, "s"),
                if l.stale { ", stale" } else { "" }
            ),
        ));
    }
    if let Some(l) = &r.link {
        rows.push((
            "link",
            format!(
                "{} {}, {}, {} session(s){}",
                short_name(l.state, pb::LinkState::as_str_name, "LINK_STATE_"),
                l.address,
                short_name(l.mode, pb::LinkMode::as_str_name, "LINK_MODE_"),
                l.sessions,
                clause(", last error: ", &l.last_error)
            ),
        ));
        if !l.rig_time_s.is_nan() {
            rows.push((
                "rig",
                format!(
                    "time {}, status bits {:#06x}, latch reason {}, q {}",
                    q(l.rig_time_s, "s"),
                    l.status_bits,
                    l.latch_reason,
                    units::each(&l.q_m, |v| q(v, "m"))
                ),
            ));
        }
    }
    format!("{}\n{}", r.id, fields(&rows))
}

/// Indented `name  value` lines, the values aligned (each through [`text::shown`]: they
/// hold the daemon's text); a row with an empty value is left out.
pub fn fields(rows: &[(&str, String)]) -> String {
    let shown: Vec<(&str, String)> = rows
        .iter()
        .filter(|(_, v)| !v.is_empty())
        .map(|(n, v)| (*n, text::shown(v)))
        .collect();
    let width = shown
        .iter()
        .map(|(n, _)| n.chars().count())
        .max()
        .unwrap_or(0);
    shown
        .iter()
        .map(|(name, value)| format!("  {name:<width$}  {value}\n"))
        .collect()
}

/// JSON of a run's link statistics.
pub fn run_link_json(l: &pb::RunLink) -> Value {
    json!({
        "mode": enum_name(l.mode, pb::LinkMode::as_str_name),
        "rtt_samples": l.rtt_samples, "rtt_p50_s": l.rtt_p50_s, "rtt_p99_s": l.rtt_p99_s, "rtt_max_s": l.rtt_max_s,
        "states_received": l.states_received, "missing_states": l.missing_states, "lost": l.lost,
        "duplicates": l.duplicates, "reordered": l.reordered,
        "malformed": {
            "size": l.malformed_size, "magic": l.malformed_magic, "version": l.malformed_version,
            "crc": l.malformed_crc, "layout": l.malformed_layout, "stale": l.stale,
        },
        "rig_missed_total": l.rig_missed_total, "rig_late_total": l.rig_late_total,
        "rig_malformed_total": l.rig_malformed_total,
        "success_rate": l.success_rate, "resent_commands": l.resent_commands,
        "local_address": l.local_address,
    })
}

/// A halt record: rule, ticks, values.
pub fn halt_json(h: &pb::Halt) -> Value {
    json!({
        "rule": enum_name(h.rule, pb::HaltRule::as_str_name),
        "tick": h.tick, "trigger_tick": h.trigger_tick, "joint": h.joint,
        "value": h.value, "bound": h.bound, "description": h.description,
    })
}

/// A law's gains and switching as (name, JSON value), in the law's own order.
fn gain_entries(spec: &pb::ControllerSpec) -> Vec<(&'static str, Value)> {
    use pb::law_gains::Gains;
    let switching = |s: &Option<pb::Switching>| {
        s.as_ref().map_or(
            Value::Null,
            |s| json!({"kind": enum_name(s.kind, pb::switching::Kind::as_str_name), "phi": s.phi}),
        )
    };
    match spec.gains.as_ref().and_then(|g| g.gains.as_ref()) {
        Some(Gains::Linear(g)) | Some(Gains::TdeLinear(g)) => {
            vec![
                ("mbar_kg", json!(g.mbar_kg)),
                ("kp", json!(g.kp)),
                ("kd", json!(g.kd)),
            ]
        }
        Some(Gains::SynTdeLinear(g)) => vec![
            ("mbar_kg", json!(g.mbar_kg)),
            ("kp", json!(g.kp)),
            ("kd", json!(g.kd)),
            ("alpha", json!(g.alpha)),
        ],
        Some(Gains::SynTdeSmc(g)) => vec![
            ("mbar_kg", json!(g.mbar_kg)),
            ("k1", json!(g.k1)),
            ("ke", json!(g.ke)),
            ("ksw", json!(g.ksw)),
            ("alpha", json!(g.alpha)),
            ("switching", switching(&g.switching)),
        ],
        Some(Gains::SynTdeNftsmc(g)) => vec![
            ("mbar_kg", json!(g.mbar_kg)),
            ("p1", json!(g.p1)),
            ("q1", json!(g.q1)),
            ("p2", json!(g.p2)),
            ("q2", json!(g.q2)),
            ("k1", json!(g.k1)),
            ("k2", json!(g.k2)),
            ("k", json!(g.k)),
            ("ksw", json!(g.ksw)),
            ("alpha", json!(g.alpha)),
            ("switching", switching(&g.switching)),
        ],
        Some(Gains::Custom(g)) => {
            let params: std::collections::BTreeMap<_, _> = g.params.iter().collect();
            vec![
                ("params", json!(params)),
                ("fuel_per_tick", json!(g.fuel_per_tick)),
            ]
        }
        None => vec![],
    }
}

fn gains_json(spec: &pb::ControllerSpec) -> Value {
    let entries = gain_entries(spec);
    if entries.is_empty() {
        return Value::Null;
    }
    Value::Object(
        entries
            .into_iter()
            .map(|(k, v)| (k.to_owned(), v))
            .collect(),
    )
}

/// A gain's value for people: numbers as Rust prints them (plain, exact), lists joined,
/// switching as `sign`, or its kind and boundary layer (`sat, φ = 0.01`).
fn gain_text(value: &Value) -> String {
    match value {
        Value::Array(items) => items.iter().map(gain_text).collect::<Vec<_>>().join(", "),
        Value::Object(o) => {
            let kind = units::word(o["kind"].as_str().unwrap_or(""), "KIND_");
            match o["phi"].as_f64() {
                Some(phi) if kind != "sign" => format!("{kind}, φ = {phi}"),
                _ => kind,
            }
        }
        Value::Null => "(none)".into(),
        Value::Number(n) => n.as_f64().map_or_else(|| n.to_string(), |v| v.to_string()),
        other => other.to_string(),
    }
}

/// A controller's specification as indented `name  value` lines: the gains in the law's
/// order, then the options.
pub fn spec_lines(spec: &pb::ControllerSpec) -> String {
    let mut rows: Vec<(&str, String)> = gain_entries(spec)
        .iter()
        .map(|(name, value)| (*name, gain_text(value)))
        .collect();
    rows.push((
        "sync",
        short_name(spec.sync, pb::SyncMatrix::as_str_name, "SYNC_MATRIX_"),
    ));
    rows.push((
        "velocity",
        short_name(
            spec.velocity,
            pb::VelocitySource::as_str_name,
            "VELOCITY_SOURCE_",
        ),
    ));
    if !spec.preload_n.is_empty() {
        rows.push((
            "preload",
            units::each(&spec.preload_n, |v| units::quantity(v, "N")),
        ));
    }
    fields(&rows)
}

/// JSON of what the daemon holds of a custom law (its module's digest and size, the
/// parameters it declares and those in effect, the dry run it passed).
pub fn custom_json(c: &pb::CustomLawInfo) -> Value {
    let d = c.dry_run.clone().unwrap_or_default();
    let params: std::collections::BTreeMap<_, _> = c.params.iter().collect();
    json!({
        "module_sha256": c.module_sha256,
        "module_size_bytes": c.module_size_bytes,
        "declared_params": c.declared_params.iter().map(|p| json!({
            "name": p.name, "default": p.default, "min": p.min, "max": p.max,
        })).collect::<Vec<_>>(),
        "params": params,
        "fuel_per_tick": c.fuel_per_tick,
        "dry_run": {
            "trajectory": d.trajectory, "duration_s": d.duration_s, "ticks": d.ticks,
            "aate_mm": d.aate_mm, "max_abs_force_n": d.max_abs_force_n,
        },
    })
}

/// A custom law as indented `name  value` lines: the module, each declared parameter
/// with its value and range, the fuel, the dry run.
pub fn custom_lines(c: &pb::CustomLawInfo) -> String {
    let mut rows: Vec<(&str, String)> = vec![
        (
            "module",
            format!("sha256 {}, {} bytes", c.module_sha256, c.module_size_bytes),
        ),
        ("fuel/tick", c.fuel_per_tick.to_string()),
    ];
    for p in &c.declared_params {
        let value = c
            .params
            .get(&p.name)
            .map_or_else(|| "(unset)".to_owned(), |v| v.to_string());
        let default = p
            .default
            .map_or_else(String::new, |d| format!(", default {d}"));
        rows.push((
            "param",
            format!("{} = {value}  [{}, {}]{default}", p.name, p.min, p.max),
        ));
    }
    let d = c.dry_run.clone().unwrap_or_default();
    rows.push((
        "dry run",
        format!(
            "passed: {} over {} ({} ticks), AATE {}, max |τ| {}",
            d.trajectory,
            units::quantity(d.duration_s, "s"),
            d.ticks,
            units::each(&d.aate_mm, |v| units::quantity(v, "mm")),
            units::quantity(d.max_abs_force_n, "N"),
        ),
    ));
    fields(&rows)
}

/// JSON of a controller.
pub fn controller_json(c: &pb::Controller) -> Value {
    let spec = c.spec.clone().unwrap_or_default();
    json!({
        "custom": c.custom.as_ref().map_or(Value::Null, custom_json),
        "id": c.id,
        "rig_id": c.rig_id,
        "law": law_name(c.law),
        "active_run_id": c.active_run_id,
        "period_s": spec.period_s,
        "sync": enum_name(spec.sync, pb::SyncMatrix::as_str_name),
        "velocity": enum_name(spec.velocity, pb::VelocitySource::as_str_name),
        "preload_n": spec.preload_n,
        "gains": gains_json(&spec),
    })
}

/// JSON of run metrics.
pub fn metrics_json(m: &pb::Metrics) -> Value {
    json!({
        "ticks": m.ticks,
        "aate_mm": m.aate_mm, "aase_mm": m.aase_mm, "aace_mm": m.aace_mm,
        "aaee_n": if m.aaee_n.is_empty() { Value::Null } else { json!(m.aaee_n) },
        "rms_e_mm": m.rms_e_mm, "max_abs_e_mm": m.max_abs_e_mm,
        "max_abs_force_n": m.max_abs_force_n, "chattering_n": m.chattering_n,
    })
}

/// JSON of a run.
pub fn run_json(r: &pb::Run) -> Value {
    let t = r.timing.unwrap_or_default();
    json!({
        "id": r.id,
        "rig_id": r.rig_id,
        "controller_id": r.controller_id,
        "law": law_name(r.law),
        "clock": enum_name(r.clock, pb::Clock::as_str_name),
        "state": enum_name(r.state, pb::RunState::as_str_name),
        "end_reason": enum_name(r.end_reason, pb::EndReason::as_str_name),
        "fault": r.fault,
        "ticks_done": r.ticks_done,
        "total_ticks": r.total_ticks,
        "period_s": r.period_s,
        "progress": r.progress,
        "metrics": r.metrics.as_ref().map(metrics_json),
        "timing": {
            "samples": t.samples, "period_error_p50_s": t.period_error_p50_s, "period_error_p99_s": t.period_error_p99_s,
            "period_error_p999_s": t.period_error_p999_s, "period_error_max_s": t.period_error_max_s,
            "overruns": t.overruns, "missed_ticks": t.missed_ticks,
        },
        "telemetry_dropped": r.telemetry_dropped,
        "recording_path": r.recording_path,
        "realtime_elevated": r.realtime_elevated,
        "realtime_cpus": r.realtime_cpus,
        "halt": r.halt.as_ref().map(halt_json),
        "saturated_ticks": r.saturated_ticks,
        "heartbeat_window_s": r.heartbeat_window_s,
        "lease_id": r.lease_id,
        "link": r.link.as_ref().map(run_link_json),
    })
}

/// Prints rows as aligned columns under a header (every cell through [`text::shown`]:
/// cells hold the daemon's text).
pub fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let rows: Vec<Vec<String>> = rows
        .iter()
        .map(|row| row.iter().map(|c| text::shown(c)).collect())
        .collect();
    let mut width: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for row in &rows {
        for (w, cell) in width.iter_mut().zip(row) {
            *w = (*w).max(cell.chars().count());
        }
    }
    let line = |cells: &[String]| {
        cells
            .iter()
            .zip(&width)
            .map(|(c, w)| format!("{c:<w$}"))
            .collect::<Vec<_>>()
            .join("  ")
            .trim_end()
            .to_owned()
    };
    let header: Vec<String> = header.iter().map(|h| h.to_string()).collect();
    let mut out = line(&header);
    for row in &rows {
        out.push('\n');
        out.push_str(&line(row));
    }
    out.push('\n');
    out
}

/// Table rows of runs.
pub fn run_rows(runs: &[pb::Run]) -> String {
    let rows: Vec<Vec<String>> = runs
        .iter()
        .map(|r| {
            let m = r.metrics.clone().unwrap_or_default();
            let aate = units::each(&m.aate_mm, units::mm);
            vec![
                r.id.clone(),
                r.rig_id.clone(),
                law_label(r.law),
                short_name(r.clock, pb::Clock::as_str_name, "CLOCK_"),
                short_name(r.state, pb::RunState::as_str_name, "RUN_STATE_"),
                short_name(r.end_reason, pb::EndReason::as_str_name, "END_REASON_"),
                format!("{}/{}", r.ticks_done, r.total_ticks),
                aate,
            ]
        })
        .collect();
    table(
        &[
            "RUN", "RIG", "LAW", "CLOCK", "STATE", "END", "TICKS", "AATE",
        ],
        &rows,
    )
}

#[cfg(test)]
#[path = "output_tests.rs"]
mod tests;
