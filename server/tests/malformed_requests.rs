//! Throws at least 10,000 random and malformed requests at the daemon's conversion and
//! validation layer through the gRPC service traits, called directly (no network).
//!
//! Properties, for every request:
//! - nothing panics, on the calling thread or any other (a panic hook counts them);
//! - a rejection is INVALID_ARGUMENT, NOT_FOUND, FAILED_PRECONDITION, RESOURCE_EXHAUSTED
//!   or OUT_OF_RANGE;
//! - an INVALID_ARGUMENT message is `field: rule` parts joined by `; `, each field a real
//!   field path of that request (the lists below are derived from ckcm.proto);
//! - a rejection changes nothing: rigs, controllers (ids and specs) and runs (ids and
//!   configuration) listed before and after are the same;
//! - an accepted request holds no NaN or infinity.
//!
//! A fraction of the requests is valid, so the accepted path (and requests against a
//! running run) is exercised too; every run started is stopped and waited for. The
//! safety requests (Heartbeat, EStop, ResetRig, the lease RPCs) are among them; an
//! accepted e-stop or a run that tripped is reset, an acquired lease released, so that
//! later cases are not refused for a latch or a lease.
//!
//! `CKCM_PROPTEST_SEED=N` changes the (otherwise fixed) seed.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::future::Future;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use ckcm_proto::v1 as pb;
use ckcm_server::api::Api;
use ckcm_server::config::{DaemonConfig, Overrides};
use ckcm_server::daemon::{Daemon, SimulationOverrides};
use pb::controller_service_server::ControllerService;
use pb::recording_service_server::RecordingService;
use pb::rig_service_server::RigService;
use pb::run_service_server::RunService;
use pb::safety_service_server::SafetyService;
use pb::telemetry_service_server::TelemetryService;
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::sample::select;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};
use tonic::{Code, Request, Status};

/// Cases of each of the four properties.
const CASES_PER_PROPERTY: u32 = 2_500;
/// A valid run longer than this many ticks is shortened, to keep the test fast (a
/// controller may validly have a tiny period).
const MAX_TEST_TICKS: f64 = 5_000.0;
/// Longest any one call may take.
const CALL_TIMEOUT: Duration = Duration::from_secs(30);

static PANICS: AtomicUsize = AtomicUsize::new(0);

// ---------------------------------------------------------------------------------------
// Field paths of each request, from ckcm.proto (`[]` stands for any index)
// ---------------------------------------------------------------------------------------

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Req {
    /// AcquireLease.
    Lease,
    Create,
    Update,
    Start,
    Subscribe,
    /// A request whose only field is this id.
    Id(&'static str),
}

fn spec_paths(out: &mut Vec<String>) {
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

fn start_paths(out: &mut Vec<String>) {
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

fn field_paths(req: Req) -> Vec<String> {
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
fn normalize(field: &str) -> String {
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
fn is_field_name(field: &str) -> bool {
    let mut chars = field.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_lowercase() || c == '_')
        && chars.all(|c| {
            c.is_ascii_lowercase() || c.is_ascii_digit() || matches!(c, '_' | '.' | '[' | ']')
        })
}

fn check_rejection(req: Req, status: &Status) -> Result<(), TestCaseError> {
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

fn switching_numbers(s: &Option<pb::Switching>, out: &mut Vec<f64>) {
    if let Some(s) = s {
        out.push(s.phi);
    }
}

fn spec_numbers(spec: &pb::ControllerSpec, out: &mut Vec<f64>) {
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
        None => {}
    }
}

fn point_numbers(p: &Option<pb::Point>, out: &mut Vec<f64>) {
    if let Some(p) = p {
        out.extend([p.x_m, p.y_m]);
    }
}

fn start_numbers(r: &pb::StartRunRequest) -> Vec<f64> {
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

fn all_finite(numbers: &[f64]) -> bool {
    numbers.iter().all(|v| v.is_finite())
}

// ---------------------------------------------------------------------------------------
// Strategies
// ---------------------------------------------------------------------------------------

/// Values that break most rules, and some extreme ones that break none.
fn weird() -> BoxedStrategy<f64> {
    prop_oneof![
        select(vec![
            f64::NAN,
            -f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            -0.0,
            5e-324,
            -5e-324,
            f64::MIN_POSITIVE,
            1e-300,
            -1.0,
            1e308,
            f64::MAX,
            f64::MIN,
        ]),
        any::<f64>(),
    ]
    .boxed()
}

/// Mostly a plausible number in [lo, hi), sometimes a weird one.
fn num(lo: f64, hi: f64) -> BoxedStrategy<f64> {
    prop_oneof![10 => lo..hi, 1 => weird()].boxed()
}

/// A per-joint vector: mostly two plausible entries, sometimes a wrong length or a weird
/// entry.
fn joints(lo: f64, hi: f64) -> BoxedStrategy<Vec<f64>> {
    prop_oneof![
        14 => [lo..hi, lo..hi].prop_map(|v| v.to_vec()),
        1 => vec(weird(), 0..4),
        1 => (lo..hi, weird(), any::<bool>())
            .prop_map(|(a, b, swap)| if swap { vec![b, a] } else { vec![a, b] }),
        1 => vec(lo..hi, 3..5),
    ]
    .boxed()
}

fn enum_value(valid: std::ops::RangeInclusive<i32>) -> BoxedStrategy<i32> {
    prop_oneof![12 => valid, 1 => Just(0), 1 => any::<i32>()].boxed()
}

fn switching() -> BoxedStrategy<Option<pb::Switching>> {
    prop_oneof![
        2 => Just(None),
        3 => (enum_value(0..=3), num(1e-3, 0.1)).prop_map(|(kind, phi)| Some(pb::Switching {
            kind,
            phi
        })),
    ]
    .boxed()
}

fn exponents() -> BoxedStrategy<(i64, i64)> {
    prop_oneof![
        12 => select(vec![(19, 17), (11, 9), (5, 3), (7, 5), (9, 7), (13, 11), (15, 13)]),
        1 => (any::<i64>(), any::<i64>()),
        1 => select(vec![
            (17, 19),
            (9, 9),
            (10, 9),
            (19, 18),
            (0, 1),
            (1, 0),
            (-3, -5),
            (3, 1),
            (i64::MAX, i64::MAX - 2),
            (i64::MIN, i64::MIN + 1),
        ]),
        // Odd q > i64::MAX / 2: 2q overflows.
        1 => (i64::MAX / 4..i64::MAX / 2 - 2).prop_map(|q| (2 * q + 3, 2 * q + 1)),
    ]
    .boxed()
}

fn law_gains() -> BoxedStrategy<Option<pb::LawGains>> {
    use pb::law_gains::Gains;
    let linear = (joints(0.01, 1.0), joints(10.0, 1e4), joints(1.0, 300.0))
        .prop_map(|(mbar_kg, kp, kd)| pb::LinearGains { mbar_kg, kp, kd });
    let gains = prop_oneof![
        linear.clone().prop_map(Gains::Linear),
        linear.prop_map(Gains::TdeLinear),
        (
            joints(0.01, 1.0),
            joints(10.0, 1e4),
            joints(1.0, 300.0),
            joints(0.01, 0.9)
        )
            .prop_map(
                |(mbar_kg, kp, kd, alpha)| Gains::SynTdeLinear(pb::SynLinearGains {
                    mbar_kg,
                    kp,
                    kd,
                    alpha
                })
            ),
        (
            joints(0.01, 1.0),
            joints(0.01, 10.0),
            joints(1.0, 50.0),
            joints(0.1, 20.0),
            joints(0.01, 0.9),
            switching()
        )
            .prop_map(|(mbar_kg, k1, ke, ksw, alpha, switching)| Gains::SynTdeSmc(
                pb::SmcGains {
                    mbar_kg,
                    k1,
                    ke,
                    ksw,
                    alpha,
                    switching
                }
            )),
        (
            joints(0.01, 1.0),
            exponents(),
            exponents(),
            (joints(1.0, 50.0), joints(0.5, 10.0), joints(0.01, 1.0)),
            joints(1.0, 30.0),
            joints(0.01, 0.9),
            switching()
        )
            .prop_map(
                |(mbar_kg, (p1, q1), (p2, q2), (k1, k2, k), ksw, alpha, switching)| {
                    Gains::SynTdeNftsmc(pb::NftsmcGains {
                        mbar_kg,
                        p1,
                        q1,
                        p2,
                        q2,
                        k1,
                        k2,
                        k,
                        ksw,
                        alpha,
                        switching,
                    })
                }
            ),
    ];
    prop_oneof![
        1 => Just(None),
        1 => Just(Some(pb::LawGains { gains: None })),
        24 => gains.prop_map(|g| Some(pb::LawGains { gains: Some(g) })),
    ]
    .boxed()
}

fn period() -> BoxedStrategy<f64> {
    prop_oneof![
        6 => Just(9.999e-4),
        4 => 2e-4..5e-3,
        1 => weird(),
        1 => select(vec![0.5, 1e-12, 1e300]),
    ]
    .boxed()
}

fn controller_spec() -> BoxedStrategy<pb::ControllerSpec> {
    (
        law_gains(),
        period(),
        enum_value(0..=2),
        enum_value(0..=2),
        prop_oneof![4 => Just(Vec::new()), 2 => joints(-5.0, 5.0)],
    )
        .prop_map(
            |(gains, period_s, sync, velocity, preload_n)| pb::ControllerSpec {
                gains,
                period_s,
                sync,
                velocity,
                preload_n,
            },
        )
        .boxed()
}

fn text_id() -> BoxedStrategy<String> {
    prop_oneof![
        3 => "\\PC{0,24}",
        1 => Just(String::new()),
        1 => Just("x".repeat(100_000)),
        1 => select(vec![
            "sím0".to_owned(),
            "sim0 ".to_owned(),
            "SIM0".to_owned(),
            "sim0\0".to_owned(),
            "ctl-1".to_owned(),
            "run-1".to_owned(),
            "ctl-18446744073709551615".to_owned(),
            "run--1".to_owned(),
            "../../etc/passwd".to_owned(),
        ]),
    ]
    .boxed()
}

fn rig_id() -> BoxedStrategy<String> {
    prop_oneof![
        8 => Just("sim0".to_owned()),
        4 => Just("sim1".to_owned()),
        2 => text_id(),
    ]
    .boxed()
}

/// An id: mostly one the daemon has (resolved against the bookkeeping), or any text.
#[derive(Clone, Debug)]
enum Id {
    Known(usize),
    Text(String),
}

fn id() -> BoxedStrategy<Id> {
    prop_oneof![6 => any::<usize>().prop_map(Id::Known), 1 => text_id().prop_map(Id::Text)].boxed()
}

fn create_request() -> BoxedStrategy<pb::CreateControllerRequest> {
    use pb::create_controller_request::Source;
    (
        rig_id(),
        prop_oneof![
            1 => Just(None),
            4 => enum_value(1..=5).prop_map(|l| Some(Source::Preset(l))),
            10 => controller_spec().prop_map(|s| Some(Source::Spec(s))),
        ],
        switching(),
    )
        .prop_map(
            |(rig_id, source, preset_switching)| pb::CreateControllerRequest {
                rig_id,
                source,
                preset_switching,
            },
        )
        .boxed()
}

/// A point near the paper's path, sometimes outside the workspace or weird.
fn point() -> BoxedStrategy<Option<pb::Point>> {
    prop_oneof![
        1 => Just(None),
        16 => (0.31..0.43, -0.47..-0.37).prop_map(|(x_m, y_m)| Some(pb::Point { x_m, y_m })),
        2 => (weird(), -0.47..-0.37).prop_map(|(x_m, y_m)| Some(pb::Point { x_m, y_m })),
        2 => (0.31..0.43, weird()).prop_map(|(x_m, y_m)| Some(pb::Point { x_m, y_m })),
        2 => select(vec![(0.37, 0.1), (0.37, 0.0), (5.0, -5.0), (0.0, -0.01), (-1.0, -0.4)])
            .prop_map(|(x_m, y_m)| Some(pb::Point { x_m, y_m })),
    ]
    .boxed()
}

fn waypoints() -> BoxedStrategy<Vec<pb::Waypoint>> {
    let increasing = vec((0.01..0.5, point()), 0..8).prop_map(|steps| {
        let mut t = 0.0;
        steps
            .into_iter()
            .enumerate()
            .map(|(i, (dt, position))| {
                if i > 0 {
                    t += dt;
                }
                pb::Waypoint {
                    time_s: t,
                    position,
                }
            })
            .collect::<Vec<_>>()
    });
    let any_times = vec(
        (
            prop_oneof![3 => 0.0..2.0, 1 => Just(0.0), 1 => weird()],
            point(),
        )
            .prop_map(|(time_s, position)| pb::Waypoint { time_s, position }),
        0..8,
    );
    let many = (2_000usize..4_000).prop_map(|n| {
        (0..n)
            .map(|i| pb::Waypoint {
                time_s: i as f64 * 1e-3,
                position: Some(pb::Point {
                    x_m: 0.3683 + 0.01 * (i as f64 * 0.01).sin(),
                    y_m: -0.42,
                }),
            })
            .collect()
    });
    prop_oneof![6 => increasing, 3 => any_times, 1 => many].boxed()
}

fn trajectory() -> BoxedStrategy<Option<pb::Trajectory>> {
    use pb::trajectory::{Circle, Kind, Line, MinimumJerk, Paper, Waypoints};
    let kind = prop_oneof![
        3 => Just(Kind::Paper(Paper {})),
        3 => (
            prop_oneof![
                4 => (0.36..0.38, -0.43..-0.41).prop_map(|(x_m, y_m)| Some(pb::Point { x_m, y_m })),
                1 => point(),
            ],
            prop_oneof![6 => 1e-3..0.06, 1 => weird(), 1 => Just(0.5)],
            num(-10.0, 10.0),
            num(-4.0, 4.0)
        )
            .prop_map(|(center, radius_m, angular_velocity_rad_s, phase_rad)| {
                Kind::Circle(Circle {
                    center,
                    radius_m,
                    angular_velocity_rad_s,
                    phase_rad,
                })
            }),
        2 => (point(), point(), num(0.01, 2.0))
            .prop_map(|(start, end, duration_s)| Kind::Line(Line {
                start,
                end,
                duration_s
            })),
        2 => (point(), point(), num(0.01, 2.0)).prop_map(|(start, end, duration_s)| {
            Kind::MinimumJerk(MinimumJerk {
                start,
                end,
                duration_s,
            })
        }),
        3 => waypoints().prop_map(|points| Kind::Waypoints(Waypoints { points })),
    ];
    prop_oneof![
        1 => Just(None),
        1 => Just(Some(pb::Trajectory { kind: None })),
        20 => kind.prop_map(|k| Some(pb::Trajectory { kind: Some(k) })),
    ]
    .boxed()
}

fn duration() -> BoxedStrategy<f64> {
    prop_oneof![
        12 => 2e-3..0.05,
        1 => weird(),
        1 => select(vec![3600.000001, 3601.0, 7200.0, 1e300, 1e-4, 4e-4, -0.01]),
    ]
    .boxed()
}

fn often_zero(s: BoxedStrategy<f64>) -> BoxedStrategy<f64> {
    prop_oneof![3 => Just(0.0), 2 => s].boxed()
}

fn optional_joints(lo: f64, hi: f64) -> BoxedStrategy<Vec<f64>> {
    prop_oneof![3 => Just(Vec::new()), 2 => joints(lo, hi)].boxed()
}

fn simulation() -> BoxedStrategy<Option<pb::SimulationOptions>> {
    let options = (
        (
            prop_oneof![2 => Just(0.0), 2 => num(0.5, 2.0)],
            optional_joints(-5.0, 5.0),
            often_zero(num(0.0, 1.0)),
            optional_joints(-5.0, 5.0),
            often_zero(num(0.0, 5.0)),
            often_zero(num(-3.0, 3.0)),
        ),
        (
            optional_joints(0.0, 2.0),
            often_zero(num(0.0, 1e-5)),
            often_zero(num(0.0, 1e-5)),
            often_zero(num(0.0, 1e-3)),
            any::<u64>(),
            prop_oneof![
                6 => Just(0u32),
                4 => 1u32..20,
                1 => select(vec![
                    SimulationOverrides::MAX_SUBSTEPS,
                    SimulationOverrides::MAX_SUBSTEPS + 1,
                    1_000_000,
                    u32::MAX,
                ]),
            ],
        ),
    )
        .prop_map(
            |(
                (
                    mass_scale,
                    step_force_n,
                    step_start_s,
                    sine_amplitude_n,
                    sine_frequency_hz,
                    sine_phase_rad,
                ),
                (
                    noise_std_n,
                    position_resolution_m,
                    position_noise_std_m,
                    velocity_noise_std_m_s,
                    seed,
                    substeps,
                ),
            )| pb::SimulationOptions {
                mass_scale,
                step_force_n,
                step_start_s,
                sine_amplitude_n,
                sine_frequency_hz,
                sine_phase_rad,
                noise_std_n,
                position_resolution_m,
                position_noise_std_m,
                velocity_noise_std_m_s,
                seed,
                substeps,
                ..Default::default()
            },
        );
    let failure = prop_oneof![
        8 => Just(None),
        1 => select(vec![f64::NAN, f64::INFINITY, -1.0, -0.0]).prop_map(Some),
        1 => num(0.0, 0.05).prop_map(Some),
    ];
    let options = (options, failure).prop_map(|(mut o, failure)| {
        o.sensor_failure_at_s = failure;
        o
    });
    prop_oneof![2 => Just(None), 3 => options.prop_map(Some)].boxed()
}

/// A heartbeat window: mostly the default (0), sometimes out of range or not a number.
fn heartbeat_window() -> BoxedStrategy<f64> {
    prop_oneof![
        6 => Just(0.0),
        1 => select(vec![f64::NAN, f64::INFINITY, -1.0, 1e-3, 60.5, 1e9]),
        1 => num(0.01, 60.0),
    ]
    .boxed()
}

/// A lease id: mostly none, sometimes one that names no lease.
fn lease_id() -> BoxedStrategy<String> {
    prop_oneof![
        8 => Just(String::new()),
        1 => Just("lease-404".to_owned()),
        1 => "[a-z0-9-]{1,12}",
    ]
    .boxed()
}

/// A StartRun request, with its controller id still to resolve.
#[derive(Clone, Debug)]
struct StartCase {
    controller: Id,
    request: pb::StartRunRequest,
    followups: Followups,
}

/// Requests thrown at an accepted run while it may still be going.
#[derive(Clone, Debug)]
struct Followups {
    subscribe: Option<SubscribeShape>,
    update: Option<pb::ControllerSpec>,
    read_recording: bool,
    delete_controller: bool,
    /// Another run: on the same rig (busy) or the other one (the accelerated cap).
    second_run: Option<bool>,
}

#[derive(Clone, Debug)]
struct SubscribeShape {
    decimation: u32,
    fields: Vec<i32>,
    from_start: bool,
}

fn subscribe_shape() -> BoxedStrategy<SubscribeShape> {
    (
        prop_oneof![
            4 => 0u32..8,
            1 => select(vec![13u32, 1000, u32::MAX]),
            1 => any::<u32>(),
        ],
        prop_oneof![3 => Just(Vec::new()), 2 => vec(enum_value(1..=11), 1..5)],
        any::<bool>(),
    )
        .prop_map(|(decimation, fields, from_start)| SubscribeShape {
            decimation,
            fields,
            from_start,
        })
        .boxed()
}

fn start_case() -> BoxedStrategy<StartCase> {
    let request = (
        trajectory(),
        duration(),
        prop_oneof![
            8 => Just(pb::Clock::Accelerated as i32),
            2 => Just(pb::Clock::Realtime as i32),
            1 => Just(0),
            1 => any::<i32>(),
        ],
        simulation(),
        heartbeat_window(),
        lease_id(),
    )
        .prop_map(
            |(trajectory, duration_s, clock, simulation, heartbeat_window_s, lease_id)| {
                pb::StartRunRequest {
                    controller_id: String::new(),
                    trajectory,
                    duration_s,
                    clock,
                    simulation,
                    heartbeat_window_s,
                    lease_id,
                }
            },
        );
    let followups = (
        proptest::option::of(subscribe_shape()),
        proptest::option::weighted(0.3, controller_spec()),
        any::<bool>(),
        proptest::bool::weighted(0.2),
        proptest::option::weighted(0.3, any::<bool>()),
    )
        .prop_map(
            |(subscribe, update, read_recording, delete_controller, second_run)| Followups {
                subscribe,
                update,
                read_recording,
                delete_controller,
                second_run,
            },
        );
    (id(), request, followups)
        .prop_map(|(controller, request, followups)| StartCase {
            controller,
            request,
            followups,
        })
        .boxed()
}

/// An UpdateController request, possibly while the controller runs.
#[derive(Clone, Debug)]
struct UpdateCase {
    controller: Id,
    spec: Option<pb::ControllerSpec>,
    while_running: bool,
}

fn update_case() -> BoxedStrategy<UpdateCase> {
    (
        id(),
        prop_oneof![1 => Just(None), 15 => controller_spec().prop_map(Some)],
        proptest::bool::weighted(0.06),
    )
        .prop_map(|(controller, spec, while_running)| UpdateCase {
            controller,
            spec,
            while_running,
        })
        .boxed()
}

/// Every other request, by id.
#[derive(Clone, Debug)]
enum Other {
    GetRig(String),
    ListControllers(String),
    GetController(Id),
    DeleteController(Id),
    GetRun(Id),
    StopRun(Id),
    WaitRun(Id),
    Subscribe(Id, SubscribeShape),
    ReadRecording(Id),
    ExportCsv(Id),
    Heartbeat(Id),
    EStop(String),
    ResetRig(String),
    AcquireLease(pb::AcquireLeaseRequest),
    RetainLease(String),
    ReleaseLease(String),
}

fn lease_request() -> BoxedStrategy<pb::AcquireLeaseRequest> {
    (
        rig_id(),
        prop_oneof![3 => Just("alice".to_owned()), 1 => Just(String::new()), 2 => text_id()],
        prop_oneof![
            4 => Just(0.0),
            2 => num(0.01, 600.0),
            1 => select(vec![f64::NAN, f64::INFINITY, -1.0, 1e-3, 601.0]),
        ],
        any::<bool>(),
    )
        .prop_map(
            |(rig_id, holder, timeout_s, take_over)| pb::AcquireLeaseRequest {
                rig_id,
                holder,
                timeout_s,
                take_over,
            },
        )
        .boxed()
}

fn other() -> BoxedStrategy<Other> {
    prop_oneof![
        rig_id().prop_map(Other::GetRig),
        prop_oneof![Just(String::new()), rig_id()].prop_map(Other::ListControllers),
        id().prop_map(Other::GetController),
        id().prop_map(Other::DeleteController),
        id().prop_map(Other::GetRun),
        id().prop_map(Other::StopRun),
        id().prop_map(Other::WaitRun),
        (id(), subscribe_shape()).prop_map(|(i, s)| Other::Subscribe(i, s)),
        id().prop_map(Other::ReadRecording),
        id().prop_map(Other::ExportCsv),
        id().prop_map(Other::Heartbeat),
        prop_oneof![3 => text_id(), 1 => rig_id()].prop_map(Other::EStop),
        rig_id().prop_map(Other::ResetRig),
        lease_request().prop_map(Other::AcquireLease),
        prop_oneof![Just("lease-1".to_owned()), text_id()].prop_map(Other::RetainLease),
        prop_oneof![Just("lease-1".to_owned()), text_id()].prop_map(Other::ReleaseLease),
    ]
    .boxed()
}

// ---------------------------------------------------------------------------------------
// The daemon under test and the test's bookkeeping
// ---------------------------------------------------------------------------------------

/// What must not change on a rejection: rigs, controllers with their specs, runs with
/// their configuration (not their progress, which goes on by itself).
#[derive(Clone, Debug, PartialEq)]
struct Snapshot {
    rigs: Vec<pb::Rig>,
    controllers: Vec<pb::Controller>,
    runs: Vec<RunConfig>,
}

/// A run's id, rig, controller, law, clock, total ticks, period (bits) and recording.
type RunConfig = (String, String, String, i32, i32, u64, u64, String);

#[derive(Clone, Debug)]
struct ControllerInfo {
    id: String,
    rig_id: String,
    period_s: f64,
}

#[derive(Default)]
struct Book {
    controllers: Vec<ControllerInfo>,
    /// Ended runs.
    runs: Vec<String>,
    snapshot: Option<Snapshot>,
    /// Panics counted when the current case began.
    panics_before: usize,
    cases: BTreeMap<&'static str, usize>,
    outcomes: BTreeMap<String, usize>,
}

struct Harness {
    rt: tokio::runtime::Runtime,
    api: Api,
    book: RefCell<Book>,
}

type CaseResult = Result<(), TestCaseError>;

impl Harness {
    fn call<T>(
        &self,
        f: impl Future<Output = Result<tonic::Response<T>, Status>>,
    ) -> Result<T, Status> {
        self.rt.block_on(async {
            tokio::time::timeout(CALL_TIMEOUT, f)
                .await
                .unwrap_or_else(|_| Err(Status::deadline_exceeded("the call hung")))
                .map(tonic::Response::into_inner)
        })
    }

    fn snapshot(&self) -> Snapshot {
        let mut rigs = self
            .call(RigService::list_rigs(
                &self.api,
                Request::new(pb::ListRigsRequest {}),
            ))
            .expect("list rigs")
            .rigs;
        for r in &mut rigs {
            r.state = 0;
            r.active_run_id.clear();
            // A run accepted earlier may trip on its own while a later request is judged;
            // the latch it leaves is that run's doing, not the request's.
            r.latched = None;
        }
        let mut controllers = self
            .call(ControllerService::list_controllers(
                &self.api,
                Request::new(pb::ListControllersRequest::default()),
            ))
            .expect("list controllers")
            .controllers;
        for c in &mut controllers {
            c.active_run_id.clear();
        }
        let runs = self
            .call(RunService::list_runs(
                &self.api,
                Request::new(pb::ListRunsRequest {}),
            ))
            .expect("list runs")
            .runs
            .into_iter()
            .map(|r| {
                (
                    r.id,
                    r.rig_id,
                    r.controller_id,
                    r.law,
                    r.clock,
                    r.total_ticks,
                    r.period_s.to_bits(),
                    r.recording_path,
                )
            })
            .collect();
        Snapshot {
            rigs,
            controllers,
            runs,
        }
    }

    /// The state before a request: the last snapshot (state changes only by accepted
    /// requests, after which it is taken anew).
    fn before(&self) -> Snapshot {
        if let Some(s) = &self.book.borrow().snapshot {
            return s.clone();
        }
        let s = self.snapshot();
        self.book.borrow_mut().snapshot = Some(s.clone());
        s
    }

    fn state_changed(&self) {
        self.book.borrow_mut().snapshot = None;
    }

    fn tally(&self, outcome: String) {
        *self.book.borrow_mut().outcomes.entry(outcome).or_default() += 1;
    }

    /// Checks a result: a rejection by the rules, with the state unchanged.
    fn judge<T>(
        &self,
        req: Req,
        before: &Snapshot,
        result: Result<T, Status>,
    ) -> Result<Option<T>, TestCaseError> {
        let panics = PANICS.load(Ordering::SeqCst) - self.book.borrow().panics_before;
        prop_assert_eq!(
            panics,
            0,
            "{} panic(s) in this case (see the output above)",
            panics
        );
        match result {
            Ok(v) => {
                self.tally("accepted".into());
                Ok(Some(v))
            }
            Err(status) => {
                self.tally(format!("{:?}", status.code()));
                check_rejection(req, &status)?;
                let after = self.snapshot();
                prop_assert!(
                    *before == after,
                    "{req:?} was rejected ({}) but changed the state:\nbefore {before:?}\nafter {after:?}",
                    status.message()
                );
                Ok(None)
            }
        }
    }

    fn controller_id(&self, id: &Id) -> String {
        match id {
            Id::Known(i) => {
                let book = self.book.borrow();
                if book.controllers.is_empty() {
                    "ctl-0".into()
                } else {
                    book.controllers[i % book.controllers.len()].id.clone()
                }
            }
            Id::Text(t) => t.clone(),
        }
    }

    fn run_id(&self, id: &Id) -> String {
        match id {
            Id::Known(i) => {
                let book = self.book.borrow();
                if book.runs.is_empty() {
                    "run-0".into()
                } else {
                    book.runs[i % book.runs.len()].clone()
                }
            }
            Id::Text(t) => t.clone(),
        }
    }

    fn controller_info(&self, id: &str) -> Option<ControllerInfo> {
        self.book
            .borrow()
            .controllers
            .iter()
            .find(|c| c.id == id)
            .cloned()
    }

    fn count(&self, property: &'static str) {
        let mut book = self.book.borrow_mut();
        *book.cases.entry(property).or_default() += 1;
        book.panics_before = PANICS.load(Ordering::SeqCst);
    }

    /// Keeps a few controllers on each rig, and not too many in all.
    fn keep_pool(&self) {
        for rig in ["sim0", "sim1"] {
            let have = self
                .book
                .borrow()
                .controllers
                .iter()
                .filter(|c| c.rig_id == rig)
                .count();
            for _ in have..2 {
                let created = self
                    .call(ControllerService::create_controller(
                        &self.api,
                        Request::new(pb::CreateControllerRequest {
                            rig_id: rig.into(),
                            source: Some(pb::create_controller_request::Source::Preset(
                                pb::Law::SynTdeNftsmc.into(),
                            )),
                            preset_switching: None,
                        }),
                    ))
                    .expect("preset controller");
                self.remember_controller(&created);
            }
        }
        while self.book.borrow().controllers.len() > 12 {
            let oldest = self.book.borrow_mut().controllers.remove(0);
            self.call(ControllerService::delete_controller(
                &self.api,
                Request::new(pb::DeleteControllerRequest {
                    controller_id: oldest.id.clone(),
                }),
            ))
            .expect("delete an idle controller");
            self.state_changed();
        }
    }

    fn remember_controller(&self, c: &pb::Controller) {
        let period_s = c.spec.as_ref().map_or(f64::NAN, |s| s.period_s);
        let mut book = self.book.borrow_mut();
        match book.controllers.iter_mut().find(|k| k.id == c.id) {
            Some(k) => k.period_s = period_s,
            None => book.controllers.push(ControllerInfo {
                id: c.id.clone(),
                rig_id: c.rig_id.clone(),
                period_s,
            }),
        }
        book.snapshot = None;
    }

    fn forget_controller(&self, id: &str) {
        let mut book = self.book.borrow_mut();
        book.controllers.retain(|c| c.id != id);
        book.snapshot = None;
    }

    /// Shortens a valid duration that would make a long run on `controller`.
    fn bounded_duration(&self, controller: &str, duration_s: f64) -> f64 {
        match self.controller_info(controller) {
            Some(c)
                if duration_s.is_finite()
                    && duration_s > 0.0
                    && duration_s <= 3600.0
                    && duration_s / c.period_s > MAX_TEST_TICKS =>
            {
                c.period_s * 1000.0
            }
            _ => duration_s,
        }
    }

    /// Stops the runs and waits until they have ended.
    fn end_runs(&self, runs: &[String]) -> CaseResult {
        let mut latched = Vec::new();
        for run_id in runs {
            let stopped = self.call(RunService::stop_run(
                &self.api,
                Request::new(pb::StopRunRequest {
                    run_id: run_id.clone(),
                    ..Default::default()
                }),
            ));
            prop_assert!(stopped.is_ok(), "stop {run_id}: {stopped:?}");
            let ended = self.call(RunService::wait_run(
                &self.api,
                Request::new(pb::WaitRunRequest {
                    run_id: run_id.clone(),
                }),
            ));
            prop_assert!(
                ended
                    .as_ref()
                    .is_ok_and(|r| r.state == pb::RunState::Ended as i32),
                "wait {run_id}: {ended:?}"
            );
            // A run that ended by a trip (a lost heartbeat, a non-finite sensor, a limit)
            // latches its rig; reset it once every run is down, so later cases still
            // reach the accepted path.
            if let Ok(run) = &ended
                && ![
                    pb::EndReason::Completed as i32,
                    pb::EndReason::Stopped as i32,
                ]
                .contains(&run.end_reason)
            {
                self.tally(format!(
                    "latched by {:?}",
                    pb::EndReason::try_from(run.end_reason)
                ));
                latched.push(run.rig_id.clone());
            }
            self.book.borrow_mut().runs.push(run_id.clone());
        }
        for rig_id in latched {
            let reset = self.call(SafetyService::reset_rig(
                &self.api,
                Request::new(pb::ResetRigRequest {
                    rig_id: rig_id.clone(),
                    by: "proptest".into(),
                }),
            ));
            prop_assert!(reset.is_ok(), "reset {rig_id}: {reset:?}");
        }
        self.state_changed();
        Ok(())
    }

    fn subscribe(
        &self,
        run_id: String,
        shape: &SubscribeShape,
    ) -> Result<tokio_stream::wrappers::ReceiverStream<Result<pb::TelemetryMessage, Status>>, Status>
    {
        self.call(TelemetryService::subscribe(
            &self.api,
            Request::new(pb::SubscribeRequest {
                run_id,
                decimation: shape.decimation,
                fields: shape.fields.clone(),
                from_start: shape.from_start,
            }),
        ))
    }

    /// Reads a stream to its end; every item must be Ok, and a telemetry stream of an
    /// ended run ends with its RunEnd.
    fn drain<T: std::fmt::Debug>(
        &self,
        stream: tokio_stream::wrappers::ReceiverStream<Result<T, Status>>,
        is_end: impl Fn(&T) -> bool,
        must_end: bool,
    ) -> CaseResult {
        let mut rx = stream.into_inner();
        let mut last_is_end = false;
        loop {
            let item = self
                .rt
                .block_on(async { tokio::time::timeout(CALL_TIMEOUT, rx.recv()).await })
                .map_err(|_| TestCaseError::fail("a stream hung"))?;
            match item {
                None => break,
                Some(Ok(v)) => last_is_end = is_end(&v),
                Some(Err(status)) => {
                    return Err(TestCaseError::fail(format!("a stream failed: {status:?}")));
                }
            }
        }
        prop_assert!(
            !must_end || last_is_end,
            "the telemetry stream ended without its RunEnd"
        );
        Ok(())
    }

    fn read_and_export(&self, run_id: &str, before: &Snapshot) -> CaseResult {
        let read = self.call(RecordingService::read_recording(
            &self.api,
            Request::new(pb::ReadRecordingRequest {
                run_id: run_id.into(),
            }),
        ));
        if let Some(stream) = self.judge(Req::Id("run_id"), before, read)? {
            self.drain(stream, |_| false, false)?;
        }
        let csv = self.call(RecordingService::export_csv(
            &self.api,
            Request::new(pb::ExportCsvRequest {
                run_id: run_id.into(),
            }),
        ));
        if let Some(stream) = self.judge(Req::Id("run_id"), before, csv)? {
            self.drain(stream, |_| false, false)?;
        }
        Ok(())
    }

    /// A short valid run of `controller` (None if its period allows none).
    fn helper_run(
        &self,
        controller: &str,
        clock: pb::Clock,
    ) -> Result<Option<Result<pb::Run, Status>>, TestCaseError> {
        let Some(info) = self.controller_info(controller) else {
            return Ok(None);
        };
        if !(1e-5..=1e-2).contains(&info.period_s) {
            return Ok(None);
        }
        // An earlier run of random gains may have tripped and latched the rig: a helper
        // run needs it clear (a reset with a run going is refused, and then so is this).
        let _ = self.call(SafetyService::reset_rig(
            &self.api,
            Request::new(pb::ResetRigRequest {
                rig_id: info.rig_id.clone(),
                by: "proptest".into(),
            }),
        ));
        self.state_changed();
        let request = pb::StartRunRequest {
            controller_id: controller.into(),
            trajectory: Some(pb::Trajectory {
                kind: Some(pb::trajectory::Kind::Paper(pb::trajectory::Paper {})),
            }),
            duration_s: info.period_s * 300.0,
            clock: clock.into(),
            simulation: None,
            ..Default::default()
        };
        Ok(Some(self.call(RunService::start_run(
            &self.api,
            Request::new(request),
        ))))
    }

    // -----------------------------------------------------------------------------------
    // The four properties
    // -----------------------------------------------------------------------------------

    fn create(&self, req: pb::CreateControllerRequest) -> CaseResult {
        self.count("CreateController");
        self.keep_pool();
        let before = self.before();
        let result = self.call(ControllerService::create_controller(
            &self.api,
            Request::new(req.clone()),
        ));
        if let Some(created) = self.judge(Req::Create, &before, result)? {
            let mut numbers = Vec::new();
            if let Some(pb::create_controller_request::Source::Spec(spec)) = &req.source {
                spec_numbers(spec, &mut numbers);
            }
            switching_numbers(&req.preset_switching, &mut numbers);
            prop_assert!(all_finite(&numbers), "accepted a non-finite value: {req:?}");
            prop_assert_eq!(&created.rig_id, &req.rig_id);
            let mut stored = Vec::new();
            spec_numbers(created.spec.as_ref().expect("spec"), &mut stored);
            prop_assert!(
                all_finite(&stored),
                "stored a non-finite value: {created:?}"
            );
            self.remember_controller(&created);
        }
        Ok(())
    }

    fn update(&self, case: UpdateCase) -> CaseResult {
        self.count("UpdateController");
        self.keep_pool();
        let controller_id = self.controller_id(&case.controller);
        let mut running = Vec::new();
        if case.while_running
            && let Some(started) = self.helper_run(&controller_id, pb::Clock::Realtime)?
        {
            let run = started.map_err(|s| TestCaseError::fail(format!("helper run: {s:?}")))?;
            self.state_changed();
            running.push(run.id);
        }
        let before = self.before();
        let req = pb::UpdateControllerRequest {
            controller_id,
            spec: case.spec,
            ..Default::default()
        };
        let result = self.call(ControllerService::update_controller(
            &self.api,
            Request::new(req.clone()),
        ));
        if let Some(updated) = self.judge(Req::Update, &before, result)? {
            let mut numbers = Vec::new();
            spec_numbers(req.spec.as_ref().expect("spec"), &mut numbers);
            prop_assert!(all_finite(&numbers), "accepted a non-finite value: {req:?}");
            self.remember_controller(updated.controller.as_ref().expect("controller"));
        }
        self.end_runs(&running)
    }

    fn start(&self, case: StartCase) -> CaseResult {
        self.count("StartRun");
        self.keep_pool();
        let mut req = case.request;
        req.controller_id = self.controller_id(&case.controller);
        req.duration_s = self.bounded_duration(&req.controller_id, req.duration_s);
        let before = self.before();
        let result = self.call(RunService::start_run(&self.api, Request::new(req.clone())));
        let Some(run) = self.judge(Req::Start, &before, result)? else {
            return Ok(());
        };
        prop_assert!(
            all_finite(&start_numbers(&req)),
            "accepted a non-finite value: {req:?}"
        );
        self.state_changed();
        let mut runs = vec![run.id.clone()];
        let f = case.followups;
        let subscription = match &f.subscribe {
            Some(shape) => {
                let before = self.before();
                let result = self.subscribe(run.id.clone(), shape);
                self.judge(Req::Subscribe, &before, result)?
            }
            None => None,
        };
        if let Some(spec) = f.update {
            let before = self.before();
            let req = pb::UpdateControllerRequest {
                controller_id: req.controller_id.clone(),
                spec: Some(spec),
                ..Default::default()
            };
            let result = self.call(ControllerService::update_controller(
                &self.api,
                Request::new(req.clone()),
            ));
            if let Some(updated) = self.judge(Req::Update, &before, result)? {
                let mut numbers = Vec::new();
                spec_numbers(req.spec.as_ref().expect("spec"), &mut numbers);
                prop_assert!(all_finite(&numbers), "accepted a non-finite value: {req:?}");
                self.remember_controller(updated.controller.as_ref().expect("controller"));
            }
        }
        if f.read_recording {
            let before = self.before();
            self.read_and_export(&run.id, &before)?;
        }
        if f.delete_controller {
            let before = self.before();
            let result = self.call(ControllerService::delete_controller(
                &self.api,
                Request::new(pb::DeleteControllerRequest {
                    controller_id: req.controller_id.clone(),
                }),
            ));
            if self
                .judge(Req::Id("controller_id"), &before, result)?
                .is_some()
            {
                self.forget_controller(&req.controller_id);
            }
        }
        if let Some(same_rig) = f.second_run {
            let rig = &run.rig_id;
            let other = self
                .book
                .borrow()
                .controllers
                .iter()
                .find(|c| (c.rig_id == *rig) == same_rig && c.id != req.controller_id)
                .map(|c| c.id.clone());
            if let Some(other) = other {
                let before = self.before();
                if let Some(result) = self.helper_run(&other, pb::Clock::Accelerated)?
                    && let Some(second) = self.judge(Req::Start, &before, result)?
                {
                    self.state_changed();
                    runs.push(second.id);
                }
            }
        }
        self.end_runs(&runs)?;
        if let Some(stream) = subscription {
            self.drain(
                stream,
                |m| matches!(m.message, Some(pb::telemetry_message::Message::End(_))),
                true,
            )?;
        }
        if f.read_recording {
            let before = self.before();
            self.read_and_export(&run.id, &before)?;
        }
        Ok(())
    }

    fn other(&self, op: Other) -> CaseResult {
        self.count("Get/List/Delete/Stop/Wait/Subscribe/ReadRecording/ExportCsv/Heartbeat/EStop/ResetRig/Lease");
        self.keep_pool();
        let before = self.before();
        match op {
            Other::GetRig(rig_id) => {
                let r = self.call(RigService::get_rig(
                    &self.api,
                    Request::new(pb::GetRigRequest {
                        rig_id: rig_id.clone(),
                    }),
                ));
                if let Some(rig) = self.judge(Req::Id("rig_id"), &before, r)? {
                    prop_assert_eq!(rig.id, rig_id);
                }
            }
            Other::ListControllers(rig_id) => {
                let r = self.call(ControllerService::list_controllers(
                    &self.api,
                    Request::new(pb::ListControllersRequest {
                        rig_id: rig_id.clone(),
                    }),
                ));
                if let Some(list) = self.judge(Req::Id("rig_id"), &before, r)? {
                    prop_assert!(
                        list.controllers
                            .iter()
                            .all(|c| rig_id.is_empty() || c.rig_id == rig_id)
                    );
                }
            }
            Other::GetController(id) => {
                let controller_id = self.controller_id(&id);
                let r = self.call(ControllerService::get_controller(
                    &self.api,
                    Request::new(pb::GetControllerRequest { controller_id }),
                ));
                self.judge(Req::Id("controller_id"), &before, r)?;
            }
            Other::DeleteController(id) => {
                let controller_id = self.controller_id(&id);
                let r = self.call(ControllerService::delete_controller(
                    &self.api,
                    Request::new(pb::DeleteControllerRequest {
                        controller_id: controller_id.clone(),
                    }),
                ));
                if self.judge(Req::Id("controller_id"), &before, r)?.is_some() {
                    self.forget_controller(&controller_id);
                }
            }
            Other::GetRun(id) => {
                let run_id = self.run_id(&id);
                let r = self.call(RunService::get_run(
                    &self.api,
                    Request::new(pb::GetRunRequest { run_id }),
                ));
                self.judge(Req::Id("run_id"), &before, r)?;
            }
            Other::StopRun(id) => {
                let run_id = self.run_id(&id);
                let r = self.call(RunService::stop_run(
                    &self.api,
                    Request::new(pb::StopRunRequest {
                        run_id,
                        ..Default::default()
                    }),
                ));
                self.judge(Req::Id("run_id"), &before, r)?;
            }
            Other::WaitRun(id) => {
                let run_id = self.run_id(&id);
                let r = self.call(RunService::wait_run(
                    &self.api,
                    Request::new(pb::WaitRunRequest { run_id }),
                ));
                self.judge(Req::Id("run_id"), &before, r)?;
            }
            Other::Subscribe(id, shape) => {
                let r = self.subscribe(self.run_id(&id), &shape);
                if let Some(stream) = self.judge(Req::Subscribe, &before, r)? {
                    self.drain(
                        stream,
                        |m| matches!(m.message, Some(pb::telemetry_message::Message::End(_))),
                        true,
                    )?;
                }
            }
            Other::ReadRecording(id) | Other::ExportCsv(id) => {
                self.read_and_export(&self.run_id(&id), &before)?;
            }
            Other::Heartbeat(id) => {
                let run_id = self.run_id(&id);
                let r = self.call(RunService::heartbeat(
                    &self.api,
                    Request::new(pb::HeartbeatRequest { run_id }),
                ));
                self.judge(Req::Id("run_id"), &before, r)?;
            }
            Other::EStop(rig_id) => {
                // An empty rig_id e-stops every rig; an accepted one is reset at once so
                // later cases still reach the accepted path.
                let r = self.call(SafetyService::e_stop(
                    &self.api,
                    Request::new(pb::EStopRequest {
                        rig_id,
                        by: "proptest".into(),
                    }),
                ));
                if let Some(reply) = self.judge(Req::Id("rig_id"), &before, r)? {
                    for rig in reply.rigs {
                        prop_assert_eq!(rig.state, pb::RigState::Estopped as i32);
                        let reset = self.call(SafetyService::reset_rig(
                            &self.api,
                            Request::new(pb::ResetRigRequest {
                                rig_id: rig.id.clone(),
                                by: "proptest".into(),
                            }),
                        ));
                        prop_assert!(reset.is_ok(), "reset {}: {reset:?}", rig.id);
                    }
                    self.state_changed();
                }
            }
            Other::ResetRig(rig_id) => {
                let r = self.call(SafetyService::reset_rig(
                    &self.api,
                    Request::new(pb::ResetRigRequest {
                        rig_id,
                        by: "proptest".into(),
                    }),
                ));
                if self.judge(Req::Id("rig_id"), &before, r)?.is_some() {
                    self.state_changed();
                }
            }
            Other::AcquireLease(req) => {
                let r = self.call(SafetyService::acquire_lease(&self.api, Request::new(req)));
                if let Some(lease) = self.judge(Req::Lease, &before, r)? {
                    prop_assert!(lease.timeout_s.is_finite() && lease.timeout_s > 0.0);
                    // Give it back, so later cases are not refused for want of a lease.
                    let released = self.call(SafetyService::release_lease(
                        &self.api,
                        Request::new(pb::ReleaseLeaseRequest {
                            lease_id: lease.lease_id.clone(),
                        }),
                    ));
                    prop_assert!(released.is_ok(), "release {}: {released:?}", lease.lease_id);
                    self.state_changed();
                }
            }
            Other::RetainLease(lease_id) => {
                let r = self.call(SafetyService::retain_lease(
                    &self.api,
                    Request::new(pb::RetainLeaseRequest { lease_id }),
                ));
                self.judge(Req::Id("lease_id"), &before, r)?;
            }
            Other::ReleaseLease(lease_id) => {
                let r = self.call(SafetyService::release_lease(
                    &self.api,
                    Request::new(pb::ReleaseLeaseRequest { lease_id }),
                ));
                if self.judge(Req::Id("lease_id"), &before, r)?.is_some() {
                    self.state_changed();
                }
            }
        }
        Ok(())
    }
}

fn runner(seed: u64) -> TestRunner {
    TestRunner::new(Config {
        cases: CASES_PER_PROPERTY,
        // Nothing is written into the repository.
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(seed),
        max_shrink_iters: 256,
        ..Config::default()
    })
}

#[test]
fn malformed_requests_are_refused_by_name_and_change_nothing() {
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        PANICS.fetch_add(1, Ordering::SeqCst);
        default_hook(info);
    }));
    let seed = std::env::var("CKCM_PROPTEST_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x636b_636d);
    let dir: PathBuf =
        std::env::temp_dir().join(format!("ckcm-malformed-requests-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut config = DaemonConfig::load(
        None,
        std::iter::empty(),
        &Overrides {
            data_dir: Some(dir.clone()),
            ..Overrides::default()
        },
    )
    .expect("default configuration");
    // No SCHED_FIFO spinning on a shared machine; a second rig for the accelerated cap.
    config.server.realtime_priority = 0;
    config.server.max_accelerated_runs = 1;
    let sim0 = config.rigs["sim0"].clone();
    config.rigs.insert("sim1".into(), sim0);
    let h = Harness {
        rt: tokio::runtime::Builder::new_multi_thread()
            .worker_threads(2)
            .enable_all()
            .build()
            .expect("runtime"),
        api: Api::new(Daemon::new(config)),
        book: RefCell::new(Book::default()),
    };
    let started = Instant::now();
    let results = [
        (
            "CreateController",
            runner(seed)
                .run(&create_request(), |r| h.create(r))
                .map_err(|e| e.to_string()),
        ),
        (
            "UpdateController",
            runner(seed + 1)
                .run(&update_case(), |c| h.update(c))
                .map_err(|e| e.to_string()),
        ),
        (
            "StartRun",
            runner(seed + 2)
                .run(&start_case(), |c| h.start(c))
                .map_err(|e| e.to_string()),
        ),
        (
            "others",
            runner(seed + 3)
                .run(&other(), |o| h.other(o))
                .map_err(|e| e.to_string()),
        ),
    ];
    let elapsed = started.elapsed();
    let book = h.book.borrow();
    let total: usize = book.cases.values().sum();
    println!(
        "malformed_requests: {total} requests in {:.1} s (seed {seed}); cases {:?}; outcomes {:?}",
        elapsed.as_secs_f64(),
        book.cases,
        book.outcomes
    );
    let failed: Vec<String> = results
        .iter()
        .filter_map(|(name, r)| {
            r.as_ref()
                .err()
                .map(|e| format!("property {name} failed: {e}"))
        })
        .collect();
    assert!(failed.is_empty(), "{}", failed.join("\n\n"));
    let runs = h
        .call(RunService::list_runs(
            &h.api,
            Request::new(pb::ListRunsRequest {}),
        ))
        .expect("list runs")
        .runs;
    assert!(runs.iter().all(|r| r.state == pb::RunState::Ended as i32));
    assert_eq!(
        PANICS.load(Ordering::SeqCst),
        0,
        "panics (see the output above)"
    );
    assert!(total >= 10_000, "only {total} cases ran");
    drop(book);
    drop(h);
    let _ = std::fs::remove_dir_all(&dir);
}
