//! Conversions between the `ckcm.v1` messages and the domain types, with errors that
//! name the request field (as the client spelled it) and the rule it breaks.

use ckcm_control::{
    Controller, ControllerConfig, LawKind, LawParams, LinearParams, NftsmcParams, SmcParams,
    Switching, SynLinearParams, SyncKind, VelocitySource,
};
use ckcm_plant_sim::disturbance::{NoiseDisturbance, SineDisturbance, StepDisturbance};
use ckcm_plant_sim::trajectory::Waypoint;
use ckcm_plant_sim::{DisturbanceSpec, SensorSpec, Trajectory, TrajectorySpec};
use ckcm_proto::v1 as pb;

use super::{ControllerView, DaemonError, RigView, RunView, SimulationOverrides};
use crate::run::{ClockMode, EndReason, TimingStats};
use ckcm_engine::{Halt, HaltRule, MetricsSummary, Sample};

fn invalid(field: &str, rule: impl std::fmt::Display) -> DaemonError {
    DaemonError::InvalidArgument(format!("{field}: {rule}"))
}

/// The law of a proto enum value.
pub fn law_from_proto(value: i32, field: &str) -> Result<LawKind, DaemonError> {
    match pb::Law::try_from(value) {
        Ok(pb::Law::Linear) => Ok(LawKind::Linear),
        Ok(pb::Law::TdeLinear) => Ok(LawKind::TdeLinear),
        Ok(pb::Law::SynTdeLinear) => Ok(LawKind::SynTdeLinear),
        Ok(pb::Law::SynTdeSmc) => Ok(LawKind::SynTdeSmc),
        Ok(pb::Law::SynTdeNftsmc) => Ok(LawKind::SynTdeNftsmc),
        Ok(pb::Law::Unspecified) | Err(_) => Err(invalid(
            field,
            format!(
                "must be one of LAW_LINEAR, LAW_TDE_LINEAR, LAW_SYN_TDE_LINEAR, LAW_SYN_TDE_SMC, LAW_SYN_TDE_NFTSMC, got {value}"
            ),
        )),
    }
}

/// The proto enum value of a law.
pub fn law_to_proto(kind: LawKind) -> pb::Law {
    match kind {
        LawKind::Linear => pb::Law::Linear,
        LawKind::TdeLinear => pb::Law::TdeLinear,
        LawKind::SynTdeLinear => pb::Law::SynTdeLinear,
        LawKind::SynTdeSmc => pb::Law::SynTdeSmc,
        LawKind::SynTdeNftsmc => pb::Law::SynTdeNftsmc,
    }
}

fn gains_field(kind: LawKind) -> &'static str {
    match kind {
        LawKind::Linear => "linear",
        LawKind::TdeLinear => "tde_linear",
        LawKind::SynTdeLinear => "syn_tde_linear",
        LawKind::SynTdeSmc => "syn_tde_smc",
        LawKind::SynTdeNftsmc => "syn_tde_nftsmc",
    }
}

/// The request field that a domain validation field corresponds to.
fn spec_field(prefix: &str, kind: LawKind, field: &str) -> String {
    if field.starts_with("period_s") || field.starts_with("preload_n") || field == "n" {
        return format!("{prefix}{field}");
    }
    // The ratio rule `p1/q1` is named by its numerator, a real request field.
    let field = field.split_once('/').map_or(field, |(p, _)| p);
    let field = field
        .strip_prefix("mbar")
        .map_or_else(|| field.to_owned(), |rest| format!("mbar_kg{rest}"));
    format!("{prefix}gains.{}.{field}", gains_field(kind))
}

/// Validates a controller configuration for a 2-DOF rig, naming request fields. It builds
/// the controller, so the rules checked only while building (K2 (I + αC) invertible) are
/// named here too.
pub fn validate_spec(config: &ControllerConfig, prefix: &str) -> Result<(), DaemonError> {
    Controller::<2>::new(config).map(drop).map_err(|errors| {
        DaemonError::InvalidArgument(
            errors
                .0
                .iter()
                .map(|e| {
                    format!(
                        "{}: {}",
                        spec_field(prefix, config.law.kind(), &e.field),
                        e.rule
                    )
                })
                .collect::<Vec<_>>()
                .join("; "),
        )
    })
}

/// The switching function of a request (absent: sign). `phi` must be finite, and > 0
/// for SAT and TANH.
pub fn switching_from_proto(
    s: Option<&pb::Switching>,
    field: &str,
) -> Result<Switching, DaemonError> {
    let Some(s) = s else {
        return Ok(Switching::Sign);
    };
    let switching = match pb::switching::Kind::try_from(s.kind) {
        Ok(pb::switching::Kind::Unspecified | pb::switching::Kind::Sign) => Switching::Sign,
        Ok(pb::switching::Kind::Sat) => Switching::Sat { phi: s.phi },
        Ok(pb::switching::Kind::Tanh) => Switching::Tanh { phi: s.phi },
        Err(_) => {
            return Err(invalid(
                &format!("{field}.kind"),
                format!("unknown switching kind {}", s.kind),
            ));
        }
    };
    let bounded = switching.phi().is_some();
    if !(s.phi.is_finite() && (!bounded || s.phi > 0.0)) {
        let rule = if bounded {
            "must be finite and > 0 with KIND_SAT or KIND_TANH"
        } else {
            "must be finite (it is unused with KIND_SIGN)"
        };
        return Err(invalid(
            &format!("{field}.phi"),
            format!("{rule}, got {}", s.phi),
        ));
    }
    Ok(switching)
}

fn switching_to_proto(s: Switching) -> pb::Switching {
    match s {
        Switching::Sign => pb::Switching {
            kind: pb::switching::Kind::Sign.into(),
            phi: 0.0,
        },
        Switching::Sat { phi } => pb::Switching {
            kind: pb::switching::Kind::Sat.into(),
            phi,
        },
        Switching::Tanh { phi } => pb::Switching {
            kind: pb::switching::Kind::Tanh.into(),
            phi,
        },
    }
}

/// A controller specification from a request (not yet validated: see [`validate_spec`]).
pub fn spec_from_proto(
    spec: Option<&pb::ControllerSpec>,
    prefix: &str,
) -> Result<ControllerConfig, DaemonError> {
    let spec = spec.ok_or_else(|| invalid(prefix.trim_end_matches('.'), "is required"))?;
    let gains = spec
        .gains
        .as_ref()
        .and_then(|g| g.gains.as_ref())
        .ok_or_else(|| invalid(&format!("{prefix}gains"), "one law's gains are required (linear, tde_linear, syn_tde_linear, syn_tde_smc or syn_tde_nftsmc)"))?;
    use pb::law_gains::Gains;
    let law = match gains {
        Gains::Linear(g) | Gains::TdeLinear(g) => {
            let p = LinearParams {
                mbar: g.mbar_kg.clone(),
                kp: g.kp.clone(),
                kd: g.kd.clone(),
            };
            if matches!(gains, Gains::Linear(_)) {
                LawParams::Linear(p)
            } else {
                LawParams::TdeLinear(p)
            }
        }
        Gains::SynTdeLinear(g) => LawParams::SynTdeLinear(SynLinearParams {
            mbar: g.mbar_kg.clone(),
            kp: g.kp.clone(),
            kd: g.kd.clone(),
            alpha: g.alpha.clone(),
        }),
        Gains::SynTdeSmc(g) => LawParams::SynTdeSmc(SmcParams {
            mbar: g.mbar_kg.clone(),
            k1: g.k1.clone(),
            ke: g.ke.clone(),
            ksw: g.ksw.clone(),
            alpha: g.alpha.clone(),
            switching: switching_from_proto(
                g.switching.as_ref(),
                &format!("{prefix}gains.syn_tde_smc.switching"),
            )?,
        }),
        Gains::SynTdeNftsmc(g) => LawParams::SynTdeNftsmc(NftsmcParams {
            mbar: g.mbar_kg.clone(),
            p1: g.p1,
            q1: g.q1,
            p2: g.p2,
            q2: g.q2,
            k1: g.k1.clone(),
            k2: g.k2.clone(),
            k: g.k.clone(),
            ksw: g.ksw.clone(),
            alpha: g.alpha.clone(),
            switching: switching_from_proto(
                g.switching.as_ref(),
                &format!("{prefix}gains.syn_tde_nftsmc.switching"),
            )?,
        }),
    };
    let sync = match pb::SyncMatrix::try_from(spec.sync) {
        Ok(pb::SyncMatrix::Unspecified | pb::SyncMatrix::Cyclic) => SyncKind::Cyclic,
        Ok(pb::SyncMatrix::Tridiagonal) => SyncKind::Tridiagonal,
        Err(_) => {
            return Err(invalid(
                &format!("{prefix}sync"),
                format!("unknown sync matrix {}", spec.sync),
            ));
        }
    };
    let velocity = match pb::VelocitySource::try_from(spec.velocity) {
        Ok(pb::VelocitySource::Unspecified | pb::VelocitySource::Measured) => {
            VelocitySource::Measured
        }
        Ok(pb::VelocitySource::Difference) => VelocitySource::Difference,
        Err(_) => {
            return Err(invalid(
                &format!("{prefix}velocity"),
                format!("unknown velocity source {}", spec.velocity),
            ));
        }
    };
    Ok(ControllerConfig {
        law,
        period_s: spec.period_s,
        sync,
        velocity,
        preload_n: (!spec.preload_n.is_empty()).then(|| spec.preload_n.clone()),
    })
}

/// The proto form of a controller configuration.
pub fn spec_to_proto(c: &ControllerConfig) -> pb::ControllerSpec {
    use pb::law_gains::Gains;
    let gains = match &c.law {
        LawParams::Linear(p) | LawParams::TdeLinear(p) => {
            let g = pb::LinearGains {
                mbar_kg: p.mbar.clone(),
                kp: p.kp.clone(),
                kd: p.kd.clone(),
            };
            if matches!(c.law, LawParams::Linear(_)) {
                Gains::Linear(g)
            } else {
                Gains::TdeLinear(g)
            }
        }
        LawParams::SynTdeLinear(p) => Gains::SynTdeLinear(pb::SynLinearGains {
            mbar_kg: p.mbar.clone(),
            kp: p.kp.clone(),
            kd: p.kd.clone(),
            alpha: p.alpha.clone(),
        }),
        LawParams::SynTdeSmc(p) => Gains::SynTdeSmc(pb::SmcGains {
            mbar_kg: p.mbar.clone(),
            k1: p.k1.clone(),
            ke: p.ke.clone(),
            ksw: p.ksw.clone(),
            alpha: p.alpha.clone(),
            switching: Some(switching_to_proto(p.switching)),
        }),
        LawParams::SynTdeNftsmc(p) => Gains::SynTdeNftsmc(pb::NftsmcGains {
            mbar_kg: p.mbar.clone(),
            p1: p.p1,
            q1: p.q1,
            p2: p.p2,
            q2: p.q2,
            k1: p.k1.clone(),
            k2: p.k2.clone(),
            k: p.k.clone(),
            ksw: p.ksw.clone(),
            alpha: p.alpha.clone(),
            switching: Some(switching_to_proto(p.switching)),
        }),
    };
    pb::ControllerSpec {
        gains: Some(pb::LawGains { gains: Some(gains) }),
        period_s: c.period_s,
        sync: match c.sync {
            SyncKind::Cyclic => pb::SyncMatrix::Cyclic,
            SyncKind::Tridiagonal => pb::SyncMatrix::Tridiagonal,
        }
        .into(),
        velocity: match c.velocity {
            VelocitySource::Measured => pb::VelocitySource::Measured,
            VelocitySource::Difference => pb::VelocitySource::Difference,
        }
        .into(),
        preload_n: c.preload_n.clone().unwrap_or_default(),
    }
}

/// The configuration a CreateController request asks for.
pub fn create_request(req: &pb::CreateControllerRequest) -> Result<ControllerConfig, DaemonError> {
    use pb::create_controller_request::Source;
    // Checked whenever given, so that no bad value is taken silently.
    let preset_switching = switching_from_proto(req.preset_switching.as_ref(), "preset_switching")?;
    let config = match &req.source {
        Some(Source::Preset(law)) => {
            let kind = law_from_proto(*law, "preset")?;
            let mut c = ControllerConfig::paper(kind, 2);
            c.law.set_switching(preset_switching);
            c
        }
        Some(Source::Spec(spec)) => spec_from_proto(Some(spec), "spec.")?,
        None => {
            return Err(invalid(
                "source",
                "give either `preset` (a law) or `spec` (explicit gains)",
            ));
        }
    };
    let prefix = if matches!(req.source, Some(Source::Spec(_))) {
        "spec."
    } else {
        "preset."
    };
    validate_spec(&config, prefix)?;
    Ok(config)
}

/// The pacing of a run.
pub fn clock_from_proto(value: i32) -> Result<ClockMode, DaemonError> {
    match pb::Clock::try_from(value) {
        Ok(pb::Clock::Realtime) => Ok(ClockMode::Realtime),
        Ok(pb::Clock::Accelerated) => Ok(ClockMode::Accelerated),
        _ => Err(invalid(
            "clock",
            format!("must be CLOCK_REALTIME or CLOCK_ACCELERATED, got {value}"),
        )),
    }
}

fn clock_to_proto(c: ClockMode) -> pb::Clock {
    match c {
        ClockMode::Realtime => pb::Clock::Realtime,
        ClockMode::Accelerated => pb::Clock::Accelerated,
    }
}

fn point(p: Option<&pb::Point>, field: &str) -> Result<[f64; 2], DaemonError> {
    let p = p.ok_or_else(|| invalid(field, "is required"))?;
    Ok([p.x_m, p.y_m])
}

/// The request field of a plant-sim trajectory field: `trajectory.center_m[0]` of a
/// circle is `trajectory.circle.center.x_m`, `trajectory.points[2].time_s` is
/// `trajectory.waypoints.points[2].time_s`.
fn trajectory_field(kind: &str, field: &str) -> String {
    let rest = field.strip_prefix("trajectory.").unwrap_or(field);
    let rest = rest.replace("_m[0]", ".x_m").replace("_m[1]", ".y_m");
    format!("trajectory.{kind}.{rest}")
}

/// The trajectory of a StartRun request, validated (finite values, positive durations,
/// increasing waypoint times; not yet the workspace), with errors naming request fields.
pub fn trajectory_from_proto(t: Option<&pb::Trajectory>) -> Result<TrajectorySpec, DaemonError> {
    use pb::trajectory::Kind;
    let kind = t.and_then(|t| t.kind.as_ref()).ok_or_else(|| {
        invalid(
            "trajectory",
            "one of paper, circle, line, minimum_jerk or waypoints is required",
        )
    })?;
    let name = match kind {
        Kind::Paper(_) => "paper",
        Kind::Circle(_) => "circle",
        Kind::Line(_) => "line",
        Kind::MinimumJerk(_) => "minimum_jerk",
        Kind::Waypoints(_) => "waypoints",
    };
    let spec = match kind {
        Kind::Paper(_) => TrajectorySpec::Paper,
        Kind::Circle(c) => TrajectorySpec::Circle {
            center_m: point(c.center.as_ref(), "trajectory.circle.center")?,
            radius_m: c.radius_m,
            angular_velocity_rad_s: c.angular_velocity_rad_s,
            phase_rad: c.phase_rad,
        },
        Kind::Line(l) => TrajectorySpec::Line {
            start_m: point(l.start.as_ref(), "trajectory.line.start")?,
            end_m: point(l.end.as_ref(), "trajectory.line.end")?,
            duration_s: l.duration_s,
        },
        Kind::MinimumJerk(l) => TrajectorySpec::MinimumJerk {
            start_m: point(l.start.as_ref(), "trajectory.minimum_jerk.start")?,
            end_m: point(l.end.as_ref(), "trajectory.minimum_jerk.end")?,
            duration_s: l.duration_s,
        },
        Kind::Waypoints(w) => TrajectorySpec::Waypoints {
            points: w
                .points
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    Ok(Waypoint {
                        time_s: p.time_s,
                        position_m: point(
                            p.position.as_ref(),
                            &format!("trajectory.waypoints.points[{i}].position"),
                        )?,
                    })
                })
                .collect::<Result<_, DaemonError>>()?,
        },
    };
    Trajectory::new(spec.clone()).map_err(|errors| {
        DaemonError::InvalidArgument(
            errors
                .iter()
                .map(|e| format!("{}: {}", trajectory_field(name, &e.field), e.rule))
                .collect::<Vec<_>>()
                .join("; "),
        )
    })?;
    Ok(spec)
}

fn pair(values: &[f64], field: &str) -> Result<Option<[f64; 2]>, DaemonError> {
    match values {
        [] => Ok(None),
        [a, b] => Ok(Some([*a, *b])),
        other => Err(invalid(
            field,
            format!(
                "must have 2 entries (one per joint) or none, got {}",
                other.len()
            ),
        )),
    }
}

/// Most RK4 substeps per period a run may ask for: a run stops only at a tick
/// boundary, so a tick must stay short.
pub const MAX_SUBSTEPS: u32 = 10_000;

/// Every rule the values of simulation options break, named by request field (a value
/// is checked even where the option it belongs to is off).
fn check_simulation(o: &pb::SimulationOptions) -> Result<(), DaemonError> {
    let mut errors = Vec::new();
    let mut check = |field: String, v: f64, nonneg: bool| {
        if !(v.is_finite() && (!nonneg || v >= 0.0)) {
            let rule = if nonneg {
                "must be finite and ≥ 0"
            } else {
                "must be finite"
            };
            errors.push(format!("simulation.{field}: {rule}, got {v}"));
        }
    };
    for (name, values, nonneg) in [
        ("step_force_n", &o.step_force_n, false),
        ("sine_amplitude_n", &o.sine_amplitude_n, false),
        ("noise_std_n", &o.noise_std_n, true),
    ] {
        for (i, v) in values.iter().enumerate() {
            check(format!("{name}[{i}]"), *v, nonneg);
        }
    }
    for (name, v, nonneg) in [
        ("step_start_s", o.step_start_s, true),
        ("sine_frequency_hz", o.sine_frequency_hz, true),
        ("sine_phase_rad", o.sine_phase_rad, false),
        ("position_resolution_m", o.position_resolution_m, true),
        ("position_noise_std_m", o.position_noise_std_m, true),
        ("velocity_noise_std_m_s", o.velocity_noise_std_m_s, true),
    ] {
        check(name.into(), v, nonneg);
    }
    if let Some(t) = o.sensor_failure_at_s {
        check("sensor_failure_at_s".into(), t, true);
    }
    if o.mass_scale != 0.0 && !(o.mass_scale.is_finite() && o.mass_scale > 0.0) {
        errors.push(format!(
            "simulation.mass_scale: must be finite and > 0 (0: the nominal masses), got {}",
            o.mass_scale
        ));
    }
    if o.substeps > MAX_SUBSTEPS {
        errors.push(format!(
            "simulation.substeps: must be ≤ {MAX_SUBSTEPS} (0: the rig's), got {}",
            o.substeps
        ));
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(DaemonError::InvalidArgument(errors.join("; ")))
    }
}

/// The simulation options of a StartRun request, validated.
pub fn simulation_from_proto(
    o: Option<&pb::SimulationOptions>,
) -> Result<SimulationOverrides, DaemonError> {
    let Some(o) = o else {
        return Ok(SimulationOverrides::default());
    };
    check_simulation(o)?;
    let disturbance = DisturbanceSpec {
        step: pair(&o.step_force_n, "simulation.step_force_n")?.map(|force_n| StepDisturbance {
            start_s: o.step_start_s,
            force_n,
        }),
        sine: pair(&o.sine_amplitude_n, "simulation.sine_amplitude_n")?.map(|amplitude_n| {
            SineDisturbance {
                amplitude_n,
                frequency_hz: o.sine_frequency_hz,
                phase_rad: o.sine_phase_rad,
            }
        }),
        noise: pair(&o.noise_std_n, "simulation.noise_std_n")?.map(|std_n| NoiseDisturbance {
            std_n,
            seed: o.seed,
        }),
    };
    let sensor_used = o.position_resolution_m != 0.0
        || o.position_noise_std_m != 0.0
        || o.velocity_noise_std_m_s != 0.0
        || o.sensor_failure_at_s.is_some();
    Ok(SimulationOverrides {
        mass_scale: (o.mass_scale != 0.0).then_some(o.mass_scale),
        disturbance,
        sensor: sensor_used.then_some(SensorSpec {
            position_resolution_m: o.position_resolution_m,
            position_noise_std_m: o.position_noise_std_m,
            velocity_noise_std_m_s: o.velocity_noise_std_m_s,
            seed: o.seed,
            failure_at_s: o.sensor_failure_at_s,
            ..SensorSpec::default()
        }),
        substeps: (o.substeps != 0).then_some(o.substeps),
    })
}

/// The proto form of a rig.
pub fn rig_to_proto(r: &RigView) -> pb::Rig {
    let m = &r.config.model;
    pb::Rig {
        id: r.id.clone(),
        kind: pb::RigKind::Simulated.into(),
        dof: 2,
        model: Some(pb::PlantModel {
            m_kg: m.m_kg,
            m1_kg: m.m1_kg,
            d_m: m.d_m,
            ls_m: m.ls_m,
            viscous_n_s_per_m: m.viscous_n_s_per_m.to_vec(),
            coulomb_n: m.coulomb_n.to_vec(),
            g_m_s2: m.g_m_s2,
        }),
        leg_min_m: r.config.legs.min_m,
        leg_max_m: r.config.legs.max_m,
        force_limit_n: r
            .config
            .force_limit_n
            .map(|f| f.to_vec())
            .unwrap_or_default(),
        substeps: r.config.substeps,
        state: if r.active_run.is_some() {
            pb::RigState::Running
        } else if r.estop.is_some() {
            pb::RigState::Estopped
        } else if r.latch.is_some() {
            pb::RigState::Faulted
        } else {
            pb::RigState::Idle
        }
        .into(),
        active_run_id: r.active_run.clone().unwrap_or_default(),
        estop: r.estop.as_ref().map(|e| pb::EStopState {
            by: e.by.clone(),
            at_unix_s: e.at_unix_s,
            run_id: e.run_id.clone().unwrap_or_default(),
        }),
        latched: r.latch.as_ref().map(|l| pb::LatchedFault {
            run_id: l.run_id.clone(),
            end_reason: end_reason_to_proto(l.reason).into(),
            halt: l.halt.as_ref().map(halt_to_proto),
            fault: l.fault.clone().unwrap_or_default(),
        }),
        lease: r.lease.as_ref().map(lease_to_proto),
        velocity_max_m_s: r.config.limits.velocity_max_m_s,
        condition_number_max: r.config.limits.condition_number_max,
        tracking_error_max_m: r.config.limits.tracking_error_max_m,
        surface_max: r.config.limits.surface_max,
        workspace_m: r
            .config
            .limits
            .workspace_m
            .map(|b| vec![b.x_min, b.x_max, b.y_min, b.y_max])
            .unwrap_or_default(),
        safe_state: match r.config.safe_state.policy {
            crate::config::SafePolicy::ZeroForce => "zero_force",
            crate::config::SafePolicy::Hold => "hold",
        }
        .into(),
        hold_s: match r.config.safe_state.policy {
            crate::config::SafePolicy::ZeroForce => 0.0,
            crate::config::SafePolicy::Hold => r.config.safe_state.hold_s,
        },
    }
}

/// The proto form of a lease.
pub fn lease_to_proto(l: &super::LeaseView) -> pb::Lease {
    pb::Lease {
        lease_id: l.id.clone(),
        rig_id: l.rig_id.clone(),
        holder: l.holder.clone(),
        timeout_s: l.timeout_s,
        stale: l.stale,
        since_retained_s: l.since_retained_s,
        acquired_unix_s: l.acquired_unix_s,
        taken_over_from: l.taken_over_from.clone().unwrap_or_default(),
    }
}

fn halt_rule_to_proto(r: HaltRule) -> pb::HaltRule {
    match r {
        HaltRule::NonFinite => pb::HaltRule::NonFinite,
        HaltRule::LegLength => pb::HaltRule::LegLength,
        HaltRule::Velocity => pb::HaltRule::Velocity,
        HaltRule::Workspace => pb::HaltRule::Workspace,
        HaltRule::Singularity => pb::HaltRule::Singularity,
        HaltRule::TrackingDivergence => pb::HaltRule::TrackingDivergence,
        HaltRule::SurfaceDivergence => pb::HaltRule::SurfaceDivergence,
        HaltRule::EStop => pb::HaltRule::Estop,
        HaltRule::HeartbeatLost => pb::HaltRule::HeartbeatLost,
        HaltRule::LeaseLost => pb::HaltRule::LeaseLost,
        HaltRule::LeaseRevoked => pb::HaltRule::LeaseRevoked,
        HaltRule::Stopped => pb::HaltRule::Stopped,
        HaltRule::Shutdown => pb::HaltRule::Shutdown,
    }
}

/// The proto form of a halt record.
pub fn halt_to_proto(h: &Halt) -> pb::Halt {
    pb::Halt {
        rule: halt_rule_to_proto(h.rule).into(),
        tick: h.tick,
        trigger_tick: h.trigger_tick,
        joint: h.joint.map_or(0, |j| j as u32 + 1),
        value: h.value,
        bound: h.bound,
        description: crate::run::describe_halt(h),
    }
}

/// The proto form of a controller.
pub fn controller_to_proto(c: &ControllerView) -> pb::Controller {
    pb::Controller {
        id: c.id.clone(),
        rig_id: c.rig_id.clone(),
        law: law_to_proto(c.config.law.kind()).into(),
        spec: Some(spec_to_proto(&c.config)),
        active_run_id: c.active_run.clone().unwrap_or_default(),
    }
}

/// The proto form of metrics over `ticks` ticks.
pub fn metrics_to_proto(m: &MetricsSummary, ticks: u64) -> pb::Metrics {
    pb::Metrics {
        ticks,
        aate_mm: m.aate_mm.clone(),
        aase_mm: m.aase_mm.clone(),
        aace_mm: m.aace_mm.clone(),
        aaee_n: m.aaee_n.clone().unwrap_or_default(),
        rms_e_mm: m.rms_e_mm.clone(),
        max_abs_e_mm: m.max_abs_e_mm.clone(),
        max_abs_force_n: m.max_abs_force_n,
        chattering_n: m.chattering_n.clone(),
    }
}

fn timing_to_proto(t: &TimingStats) -> pb::LoopTiming {
    pb::LoopTiming {
        samples: t.samples,
        period_error_p50_s: t.p50_s,
        period_error_p99_s: t.p99_s,
        period_error_p999_s: t.p999_s,
        period_error_max_s: t.max_s,
        overruns: t.overruns,
        missed_ticks: t.missed_ticks,
    }
}

fn end_reason_to_proto(r: EndReason) -> pb::EndReason {
    match r {
        EndReason::Completed => pb::EndReason::Completed,
        EndReason::Stopped => pb::EndReason::Stopped,
        EndReason::Fault => pb::EndReason::Fault,
        EndReason::Shutdown => pb::EndReason::Shutdown,
        EndReason::Overflow => pb::EndReason::Overflow,
        EndReason::Estop => pb::EndReason::Estop,
        EndReason::HeartbeatLost => pb::EndReason::HeartbeatLost,
        EndReason::LeaseLost => pb::EndReason::LeaseLost,
        EndReason::LeaseRevoked => pb::EndReason::LeaseRevoked,
        EndReason::LimitTrip => pb::EndReason::LimitTrip,
    }
}

/// The proto form of a run.
pub fn run_to_proto(r: &RunView) -> pb::Run {
    let (state, reason, fault, metrics, timing, ticks) = match &r.ended {
        Some(end) => (
            pb::RunState::Ended,
            end_reason_to_proto(end.reason),
            end.fault.clone().unwrap_or_default(),
            end.metrics.clone(),
            end.timing,
            end.ticks,
        ),
        None => (
            pb::RunState::Running,
            pb::EndReason::Unspecified,
            String::new(),
            r.live.metrics.summary(),
            r.live.timing,
            r.live.metrics.ticks(),
        ),
    };
    let done = r.ended.as_ref().map_or(r.ticks_done, |e| e.ticks);
    pb::Run {
        id: r.id.clone(),
        rig_id: r.rig_id.clone(),
        controller_id: r.controller_id.clone(),
        law: law_to_proto(r.law).into(),
        clock: clock_to_proto(r.clock).into(),
        state: state.into(),
        end_reason: reason.into(),
        fault,
        ticks_done: done,
        total_ticks: r.total_ticks,
        period_s: r.period_s,
        progress: if r.total_ticks == 0 {
            0.0
        } else {
            done as f64 / r.total_ticks as f64
        },
        metrics: Some(metrics_to_proto(&metrics, ticks)),
        timing: Some(timing_to_proto(&timing)),
        telemetry_dropped: r.telemetry_dropped,
        recording_path: r.recording_path.display().to_string(),
        started_unix_s: r.started_unix_s,
        realtime_elevated: r.realtime_elevated,
        halt: r
            .ended
            .as_ref()
            .and_then(|e| e.halt.as_ref())
            .map(halt_to_proto),
        saturated_ticks: r
            .ended
            .as_ref()
            .map_or(r.live.saturated_ticks, |e| e.saturated_ticks)
            .to_vec(),
        heartbeat_window_s: r.heartbeat_window_s.unwrap_or(0.0),
        lease_id: r.lease_id.clone().unwrap_or_default(),
    }
}

/// Which sample fields a subscriber wants (bit i for `SampleField` value i).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FieldMask(u32);

impl FieldMask {
    /// Every field.
    pub const ALL: FieldMask = FieldMask(u32::MAX);

    /// The mask of a request's field list (empty: all).
    pub fn from_proto(fields: &[i32]) -> Result<FieldMask, DaemonError> {
        if fields.is_empty() {
            return Ok(FieldMask::ALL);
        }
        let mut bits = 0;
        for (i, f) in fields.iter().enumerate() {
            match pb::SampleField::try_from(*f) {
                Ok(pb::SampleField::Unspecified) | Err(_) => {
                    return Err(invalid(
                        &format!("fields[{i}]"),
                        format!("unknown sample field {f}"),
                    ));
                }
                Ok(field) => bits |= 1 << (field as i32),
            }
        }
        Ok(FieldMask(bits))
    }

    fn has(self, field: pb::SampleField) -> bool {
        self.0 & (1 << (field as i32)) != 0
    }
}

/// The proto form of a sample, with only the fields in `mask`.
pub fn sample_to_proto(s: &Sample<2>, mask: FieldMask) -> pb::Sample {
    use pb::SampleField as F;
    let v = |field: F, x: &ckcm_control::Vector<2>| {
        if mask.has(field) {
            vec![x[0], x[1]]
        } else {
            Vec::new()
        }
    };
    let o = |field: F, x: &Option<ckcm_control::Vector<2>>| match x {
        Some(x) if mask.has(field) => vec![x[0], x[1]],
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_of_every_law_convert_and_round_trip() {
        for law in [
            pb::Law::Linear,
            pb::Law::TdeLinear,
            pb::Law::SynTdeLinear,
            pb::Law::SynTdeSmc,
            pb::Law::SynTdeNftsmc,
        ] {
            let req = pb::CreateControllerRequest {
                rig_id: "sim0".into(),
                source: Some(pb::create_controller_request::Source::Preset(law.into())),
                preset_switching: None,
            };
            let config = create_request(&req).unwrap();
            assert_eq!(law_to_proto(config.law.kind()), law);
            let back = spec_from_proto(Some(&spec_to_proto(&config)), "spec.").unwrap();
            assert_eq!(back, config);
        }
    }

    #[test]
    fn bad_gains_name_the_request_field() {
        let mut spec = spec_to_proto(&ControllerConfig::paper(LawKind::SynTdeNftsmc, 2));
        if let Some(pb::LawGains {
            gains: Some(pb::law_gains::Gains::SynTdeNftsmc(g)),
        }) = &mut spec.gains
        {
            g.p2 = 10;
            g.mbar_kg[1] = f64::NAN;
        }
        let req = pb::CreateControllerRequest {
            rig_id: "sim0".into(),
            source: Some(pb::create_controller_request::Source::Spec(spec)),
            preset_switching: None,
        };
        let DaemonError::InvalidArgument(message) = create_request(&req).unwrap_err() else {
            panic!("expected INVALID_ARGUMENT");
        };
        assert!(
            message
                .contains("spec.gains.syn_tde_nftsmc.p2: must be a positive odd integer, got 10"),
            "{message}"
        );
        assert!(
            message.contains("spec.gains.syn_tde_nftsmc.mbar_kg[1]: must be finite and > 0"),
            "{message}"
        );
        let none = pb::CreateControllerRequest::default();
        assert!(
            create_request(&none)
                .unwrap_err()
                .to_string()
                .starts_with("source:")
        );
    }

    fn message(e: DaemonError) -> String {
        match e {
            DaemonError::InvalidArgument(m) => m,
            other => panic!("expected INVALID_ARGUMENT, got {other:?}"),
        }
    }

    fn nftsmc_request(edit: impl Fn(&mut pb::NftsmcGains)) -> pb::CreateControllerRequest {
        let mut spec = spec_to_proto(&ControllerConfig::paper(LawKind::SynTdeNftsmc, 2));
        if let Some(pb::LawGains {
            gains: Some(pb::law_gains::Gains::SynTdeNftsmc(g)),
        }) = &mut spec.gains
        {
            edit(g);
        }
        pb::CreateControllerRequest {
            rig_id: "sim0".into(),
            source: Some(pb::create_controller_request::Source::Spec(spec)),
            preset_switching: None,
        }
    }

    #[test]
    fn exponent_ratio_and_k2_errors_name_request_fields() {
        let m = message(create_request(&nftsmc_request(|g| (g.p1, g.q1) = (17, 19))).unwrap_err());
        assert!(
            m.starts_with("spec.gains.syn_tde_nftsmc.p1: must satisfy 1 < p1/q1 < 2"),
            "{m}"
        );
        // 2q overflows i64 here (a panic in debug builds), and p/q rounds to 1 in f64.
        let huge = nftsmc_request(|g| (g.p2, g.q2) = (i64::MAX, i64::MAX - 2));
        let m = message(create_request(&huge).unwrap_err());
        assert!(m.starts_with("spec.gains.syn_tde_nftsmc.p2: "), "{m}");
        // K2 (I + αC) singular in floating point, or with an infinite inverse: was
        // refused as `k2` (no request field) or accepted.
        for k2 in [[5e-324, 5e-324], [1e300, 5e-324]] {
            let m = message(create_request(&nftsmc_request(|g| g.k2 = k2.to_vec())).unwrap_err());
            assert!(
                m.starts_with("spec.gains.syn_tde_nftsmc.k2: K2 (I + αC) must be invertible"),
                "{k2:?}: {m}"
            );
        }
    }

    #[test]
    fn switching_phi_is_checked_wherever_it_is_given() {
        let sw = |kind: pb::switching::Kind, phi: f64| pb::Switching {
            kind: kind.into(),
            phi,
        };
        let preset = |law: pb::Law, s: pb::Switching| pb::CreateControllerRequest {
            rig_id: "sim0".into(),
            source: Some(pb::create_controller_request::Source::Preset(law.into())),
            preset_switching: Some(s),
        };
        use pb::switching::Kind;
        for req in [
            // Was refused as `preset.gains.syn_tde_smc.switching.phi`.
            preset(pb::Law::SynTdeSmc, sw(Kind::Tanh, 0.0)),
            // Were accepted: a NaN taken silently.
            preset(pb::Law::Linear, sw(Kind::Sat, f64::NAN)),
            preset(pb::Law::SynTdeNftsmc, sw(Kind::Sign, f64::NAN)),
            pb::CreateControllerRequest {
                preset_switching: Some(sw(Kind::Sat, f64::INFINITY)),
                ..nftsmc_request(|_| {})
            },
        ] {
            let m = message(create_request(&req).unwrap_err());
            assert!(m.starts_with("preset_switching.phi: must be finite"), "{m}");
        }
        // What `ckcmctl paper --switching sat:PHI` sends for every law stays accepted.
        assert!(create_request(&preset(pb::Law::Linear, sw(Kind::Sat, 0.01))).is_ok());
        let bad_gains = nftsmc_request(|g| g.switching = Some(sw(Kind::Sat, -1.0)));
        let m = message(create_request(&bad_gains).unwrap_err());
        assert!(
            m.starts_with("spec.gains.syn_tde_nftsmc.switching.phi: must be finite and > 0"),
            "{m}"
        );
    }

    #[test]
    fn trajectory_errors_name_request_fields() {
        use pb::trajectory::Kind;
        let p = |x_m: f64, y_m: f64| Some(pb::Point { x_m, y_m });
        let check = |kind: Kind, expected: &[&str]| {
            let t = pb::Trajectory { kind: Some(kind) };
            let m = message(trajectory_from_proto(Some(&t)).unwrap_err());
            let fields: Vec<_> = m
                .split("; ")
                .map(|part| part.split_once(": ").unwrap().0)
                .collect();
            assert_eq!(fields, expected, "{m}");
        };
        check(
            Kind::Circle(pb::trajectory::Circle {
                center: p(f64::NAN, -0.4),
                radius_m: -1.0,
                angular_velocity_rad_s: f64::INFINITY,
                phase_rad: 0.0,
            }),
            &[
                "trajectory.circle.center.x_m",
                "trajectory.circle.radius_m",
                "trajectory.circle.angular_velocity_rad_s",
            ],
        );
        check(
            Kind::MinimumJerk(pb::trajectory::MinimumJerk {
                start: p(0.3, -0.4),
                end: p(0.3, f64::NEG_INFINITY),
                duration_s: 0.0,
            }),
            &[
                "trajectory.minimum_jerk.end.y_m",
                "trajectory.minimum_jerk.duration_s",
            ],
        );
        let w = |time_s: f64, y: f64| pb::Waypoint {
            time_s,
            position: p(0.3, y),
        };
        check(
            Kind::Waypoints(pb::trajectory::Waypoints {
                points: vec![w(0.0, -0.4), w(1.0, f64::NAN), w(1.0, -0.4)],
            }),
            &[
                "trajectory.waypoints.points[1].position.y_m",
                "trajectory.waypoints.points[2].time_s",
            ],
        );
        check(
            Kind::Waypoints(pb::trajectory::Waypoints {
                points: vec![w(0.0, -0.4)],
            }),
            &["trajectory.waypoints.points"],
        );
    }

    #[test]
    fn simulation_values_are_checked_by_request_field_even_when_unused() {
        let o = pb::SimulationOptions {
            mass_scale: f64::NAN,
            step_start_s: f64::NAN,
            sine_amplitude_n: vec![1.0, f64::INFINITY],
            noise_std_n: vec![-1.0, 0.0],
            position_noise_std_m: -1e-3,
            substeps: u32::MAX,
            ..Default::default()
        };
        let m = message(simulation_from_proto(Some(&o)).unwrap_err());
        let fields: Vec<_> = m
            .split("; ")
            .map(|part| part.split_once(": ").unwrap().0)
            .collect();
        assert_eq!(
            fields,
            [
                "simulation.sine_amplitude_n[1]",
                "simulation.noise_std_n[0]",
                "simulation.step_start_s",
                "simulation.position_noise_std_m",
                "simulation.mass_scale",
                "simulation.substeps",
            ],
            "{m}"
        );
        let most = pb::SimulationOptions {
            substeps: MAX_SUBSTEPS,
            mass_scale: -0.0,
            ..Default::default()
        };
        assert!(simulation_from_proto(Some(&most)).is_ok());
    }

    #[test]
    fn simulation_options_become_disturbance_sensor_and_mass_scale() {
        let o = pb::SimulationOptions {
            mass_scale: 1.5,
            step_force_n: vec![2.0, -1.0],
            step_start_s: 0.5,
            noise_std_n: vec![0.1, 0.2],
            position_resolution_m: 1e-6,
            seed: 9,
            ..Default::default()
        };
        let s = simulation_from_proto(Some(&o)).unwrap();
        assert_eq!(s.mass_scale, Some(1.5));
        assert_eq!(s.substeps, None, "0 keeps the rig's substeps");
        let five = pb::SimulationOptions {
            substeps: 5,
            ..Default::default()
        };
        assert_eq!(
            simulation_from_proto(Some(&five)).unwrap().substeps,
            Some(5)
        );
        assert_eq!(
            s.disturbance.step,
            Some(StepDisturbance {
                start_s: 0.5,
                force_n: [2.0, -1.0]
            })
        );
        assert_eq!(
            s.disturbance.noise,
            Some(NoiseDisturbance {
                std_n: [0.1, 0.2],
                seed: 9
            })
        );
        assert_eq!(s.disturbance.sine, None);
        let sensor = s.sensor.unwrap();
        assert_eq!((sensor.position_resolution_m, sensor.seed), (1e-6, 9));
        let none = simulation_from_proto(Some(&pb::SimulationOptions::default())).unwrap();
        assert_eq!(none, SimulationOverrides::default());
        let bad = pb::SimulationOptions {
            sine_amplitude_n: vec![1.0],
            ..Default::default()
        };
        assert!(
            simulation_from_proto(Some(&bad))
                .unwrap_err()
                .to_string()
                .starts_with("simulation.sine_amplitude_n")
        );
    }

    #[test]
    fn field_mask_selects_fields_and_refuses_unknown_ones() {
        let mask =
            FieldMask::from_proto(&[pb::SampleField::E as i32, pb::SampleField::Force as i32])
                .unwrap();
        let mut engine = ckcm_engine::reproduction::paper_engine(
            LawKind::SynTdeSmc,
            &ckcm_engine::reproduction::PaperOptions {
                duration_s: 0.01,
                ..Default::default()
            },
        )
        .unwrap();
        let s = sample_to_proto(&engine.step().unwrap(), mask);
        assert_eq!(s.e_m.len(), 2);
        assert_eq!(s.force_n.len(), 2);
        assert!(s.q_m.is_empty() && s.s.is_empty() && s.x_m.is_empty());
        assert!(
            FieldMask::from_proto(&[99])
                .unwrap_err()
                .to_string()
                .starts_with("fields[0]")
        );
    }
}
