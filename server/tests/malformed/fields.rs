//! The field paths of each request (from proto/ckcm/v1/*.proto) that a rejection may name, and
//! the numbers of a request that must all be finite when it is accepted.

use super::*;

// ---------------------------------------------------------------------------------------
// Field paths of each request, from proto/ckcm/v1/*.proto (`[]` stands for any index)
// ---------------------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Req {
    /// AcquireLease.
    Lease,
    Create,
    Update,
    Start,
    Subscribe,
    /// A request whose only field is this id.
    Id(&'static str),
}

pub(crate) fn spec_paths(out: &mut Vec<String>) {
    const LINEAR: &[&str] = &["mbar_kg", "kp", "kd"];
    const SYN_LINEAR: &[&str] = &["mbar_kg", "kp", "kd", "alpha"];
    const SMC: &[&str] = &["mbar_kg", "k1", "ke", "ksw", "alpha"];
    const NFTSMC: &[&str] = &["mbar_kg", "k1", "k2", "k", "ksw", "alpha"];
    for p in [
        "spec",
        "spec.gains",
        "spec.period_s",
        "spec.sync",
        "spec.velocity",
    ] {
        out.push(p.into());
    }
    out.push("spec.preload_n".into());
    out.push("spec.preload_n[]".into());
    for (law, repeated, switching) in [
        ("linear", LINEAR, false),
        ("tde_linear", LINEAR, false),
        ("syn_tde_linear", SYN_LINEAR, false),
        ("syn_tde_smc", SMC, true),
        ("syn_tde_nftsmc", NFTSMC, true),
    ] {
        let base = format!("spec.gains.{law}");
        for f in repeated {
            out.push(format!("{base}.{f}"));
            out.push(format!("{base}.{f}[]"));
        }
        if switching {
            for f in ["switching", "switching.kind", "switching.phi"] {
                out.push(format!("{base}.{f}"));
            }
        }
        if law == "syn_tde_nftsmc" {
            for f in ["p1", "q1", "p2", "q2"] {
                out.push(format!("{base}.{f}"));
            }
        }
        out.push(base);
    }
}

pub(crate) fn start_paths(out: &mut Vec<String>) {
    for p in [
        "controller_id",
        "duration_s",
        "clock",
        "trajectory",
        "simulation",
        "heartbeat_window_s",
        "lease_id",
    ] {
        out.push(p.into());
    }
    let point = |out: &mut Vec<String>, base: &str| {
        for f in ["", ".x_m", ".y_m"] {
            out.push(format!("{base}{f}"));
        }
    };
    for kind in ["paper", "circle", "line", "minimum_jerk", "waypoints"] {
        out.push(format!("trajectory.{kind}"));
    }
    point(out, "trajectory.circle.center");
    for f in ["radius_m", "angular_velocity_rad_s", "phase_rad"] {
        out.push(format!("trajectory.circle.{f}"));
    }
    for kind in ["line", "minimum_jerk"] {
        point(out, &format!("trajectory.{kind}.start"));
        point(out, &format!("trajectory.{kind}.end"));
        out.push(format!("trajectory.{kind}.duration_s"));
    }
    out.push("trajectory.waypoints.points".into());
    out.push("trajectory.waypoints.points[]".into());
    out.push("trajectory.waypoints.points[].time_s".into());
    point(out, "trajectory.waypoints.points[].position");
    for f in ["step_force_n", "sine_amplitude_n", "noise_std_n"] {
        out.push(format!("simulation.{f}"));
        out.push(format!("simulation.{f}[]"));
    }
    for f in [
        "mass_scale",
        "step_start_s",
        "sine_frequency_hz",
        "sine_phase_rad",
        "position_resolution_m",
        "position_noise_std_m",
        "velocity_noise_std_m_s",
        "seed",
        "substeps",
        "sensor_failure_at_s",
    ] {
        out.push(format!("simulation.{f}"));
    }
}

pub(crate) fn field_paths(req: Req) -> Vec<String> {
    let mut out = Vec::new();
    match req {
        Req::Create => {
            for p in [
                "rig_id",
                "source",
                "preset",
                "preset_switching",
                "preset_switching.kind",
                "preset_switching.phi",
            ] {
                out.push(p.into());
            }
            spec_paths(&mut out);
        }
        Req::Update => {
            out.push("controller_id".into());
            spec_paths(&mut out);
        }
        Req::Start => start_paths(&mut out),
        Req::Subscribe => {
            for p in ["run_id", "decimation", "fields", "fields[]", "from_start"] {
                out.push(p.into());
            }
        }
        Req::Lease => {
            for p in ["rig_id", "holder", "timeout_s", "take_over"] {
                out.push(p.into());
            }
        }
        Req::Id(field) => out.push(field.into()),
    }
    out
}

/// `a.b[12].c` → `a.b[].c`.
pub(crate) fn normalize(field: &str) -> String {
    let mut out = String::with_capacity(field.len());
    let mut in_index = false;
    for c in field.chars() {
        match c {
            '[' => {
                in_index = true;
                out.push('[');
            }
            ']' => {
                in_index = false;
                out.push(']');
            }
            _ if in_index => {}
            _ => out.push(c),
        }
    }
    out
}

/// `^[a-z_][a-z0-9_.\[\]]*$`
pub(crate) fn is_field_name(field: &str) -> bool {
    let mut chars = field.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_lowercase() || c == '_')
        && chars.all(|c| {
            c.is_ascii_lowercase() || c.is_ascii_digit() || matches!(c, '_' | '.' | '[' | ']')
        })
}

pub(crate) fn check_rejection(req: Req, status: &Status) -> Result<(), TestCaseError> {
    match status.code() {
        Code::InvalidArgument => {
            let message = status.message();
            let paths = field_paths(req);
            for part in message.split("; ") {
                let Some((field, rule)) = part.split_once(": ") else {
                    return Err(TestCaseError::fail(format!(
                        "{req:?}: `{part}` is not `field: rule` (message `{message}`)"
                    )));
                };
                prop_assert!(
                    is_field_name(field) && !rule.trim().is_empty(),
                    "{req:?}: `{part}` is not `field: rule` (message `{message}`)"
                );
                prop_assert!(
                    paths.contains(&normalize(field)),
                    "{req:?}: `{field}` is no field of the request (message `{message}`)"
                );
            }
        }
        Code::NotFound | Code::FailedPrecondition | Code::ResourceExhausted | Code::OutOfRange => {}
        code => {
            return Err(TestCaseError::fail(format!(
                "{req:?}: unexpected code {code:?}: {}",
                status.message()
            )));
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Non-finite numbers in requests
// ---------------------------------------------------------------------------------------

pub(crate) fn switching_numbers(s: &Option<pb::Switching>, out: &mut Vec<f64>) {
    if let Some(s) = s {
        out.push(s.phi);
    }
}

pub(crate) fn spec_numbers(spec: &pb::ControllerSpec, out: &mut Vec<f64>) {
    use pb::law_gains::Gains;
    out.push(spec.period_s);
    out.extend(&spec.preload_n);
    match spec.gains.as_ref().and_then(|g| g.gains.as_ref()) {
        Some(Gains::Linear(g) | Gains::TdeLinear(g)) => {
            for v in [&g.mbar_kg, &g.kp, &g.kd] {
                out.extend(v);
            }
        }
        Some(Gains::SynTdeLinear(g)) => {
            for v in [&g.mbar_kg, &g.kp, &g.kd, &g.alpha] {
                out.extend(v);
            }
        }
        Some(Gains::SynTdeSmc(g)) => {
            for v in [&g.mbar_kg, &g.k1, &g.ke, &g.ksw, &g.alpha] {
                out.extend(v);
            }
            switching_numbers(&g.switching, out);
        }
        Some(Gains::SynTdeNftsmc(g)) => {
            for v in [&g.mbar_kg, &g.k1, &g.k2, &g.k, &g.ksw, &g.alpha] {
                out.extend(v);
            }
            switching_numbers(&g.switching, out);
        }
        Some(Gains::Custom(g)) => out.extend(g.params.values()),
        None => {}
    }
}

pub(crate) fn point_numbers(p: &Option<pb::Point>, out: &mut Vec<f64>) {
    if let Some(p) = p {
        out.extend([p.x_m, p.y_m]);
    }
}

pub(crate) fn start_numbers(r: &pb::StartRunRequest) -> Vec<f64> {
    use pb::trajectory::Kind;
    let mut out = vec![r.duration_s];
    match r.trajectory.as_ref().and_then(|t| t.kind.as_ref()) {
        Some(Kind::Circle(c)) => {
            point_numbers(&c.center, &mut out);
            out.extend([c.radius_m, c.angular_velocity_rad_s, c.phase_rad]);
        }
        Some(Kind::Line(pb::trajectory::Line {
            start,
            end,
            duration_s,
        }))
        | Some(Kind::MinimumJerk(pb::trajectory::MinimumJerk {
            start,
            end,
            duration_s,
        })) => {
            point_numbers(start, &mut out);
            point_numbers(end, &mut out);
            out.push(*duration_s);
        }
        Some(Kind::Waypoints(w)) => {
            for p in &w.points {
                out.push(p.time_s);
                point_numbers(&p.position, &mut out);
            }
        }
        Some(Kind::Streamed(s)) => {
            point_numbers(&s.start, &mut out);
            out.extend([s.lookahead_s, s.max_gap_s]);
            out.extend(s.first_point_timeout_s);
        }
        Some(Kind::Paper(_)) | None => {}
    }
    if let Some(o) = &r.simulation {
        for v in [&o.step_force_n, &o.sine_amplitude_n, &o.noise_std_n] {
            out.extend(v);
        }
        out.extend([
            o.mass_scale,
            o.step_start_s,
            o.sine_frequency_hz,
            o.sine_phase_rad,
            o.position_resolution_m,
            o.position_noise_std_m,
            o.velocity_noise_std_m_s,
        ]);
    }
    out
}

pub(crate) fn all_finite(numbers: &[f64]) -> bool {
    numbers.iter().all(|v| v.is_finite())
}
