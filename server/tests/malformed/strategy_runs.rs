//! Strategies: trajectories, simulation options, StartRun cases with their follow-ups,
//! UpdateController cases and every other request.

use super::*;

/// A point near the paper's path, sometimes outside the workspace or weird.
pub(crate) fn point() -> BoxedStrategy<Option<pb::Point>> {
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

pub(crate) fn waypoints() -> BoxedStrategy<Vec<pb::Waypoint>> {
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

pub(crate) fn trajectory() -> BoxedStrategy<Option<pb::Trajectory>> {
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
    oneof_message(kind, 20, |kind| pb::Trajectory { kind })
}

pub(crate) fn duration() -> BoxedStrategy<f64> {
    prop_oneof![
        12 => 2e-3..0.05,
        1 => weird(),
        1 => select(vec![3600.000001, 3601.0, 7200.0, 1e300, 1e-4, 4e-4, -0.01]),
    ]
    .boxed()
}

pub(crate) fn often_zero(s: BoxedStrategy<f64>) -> BoxedStrategy<f64> {
    prop_oneof![3 => Just(0.0), 2 => s].boxed()
}

pub(crate) fn optional_joints(lo: f64, hi: f64) -> BoxedStrategy<Vec<f64>> {
    prop_oneof![3 => Just(Vec::new()), 2 => joints(lo, hi)].boxed()
}

pub(crate) fn simulation() -> BoxedStrategy<Option<pb::SimulationOptions>> {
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
        .prop_map(|(forces, sensors)| {
            // Every field but the sensor failure, drawn above in this order.
            let mut drawn = pb::SimulationOptions::default();
            (
                drawn.mass_scale,
                drawn.step_force_n,
                drawn.step_start_s,
                drawn.sine_amplitude_n,
                drawn.sine_frequency_hz,
                drawn.sine_phase_rad,
            ) = forces;
            (
                drawn.noise_std_n,
                drawn.position_resolution_m,
                drawn.position_noise_std_m,
                drawn.velocity_noise_std_m_s,
                drawn.seed,
                drawn.substeps,
            ) = sensors;
            drawn
        });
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
pub(crate) fn heartbeat_window() -> BoxedStrategy<f64> {
    prop_oneof![
        6 => Just(0.0),
        1 => select(vec![f64::NAN, f64::INFINITY, -1.0, 1e-3, 60.5, 1e9]),
        1 => num(0.01, 60.0),
    ]
    .boxed()
}

/// A lease id: mostly none, sometimes one that names no lease.
pub(crate) fn lease_id() -> BoxedStrategy<String> {
    prop_oneof![
        8 => Just(String::new()),
        1 => Just("lease-404".to_owned()),
        1 => "[a-z0-9-]{1,12}",
    ]
    .boxed()
}

/// A StartRun request, with its controller id still to resolve.
#[derive(Clone, Debug)]
pub(crate) struct StartCase {
    pub(crate) controller: Id,
    pub(crate) request: pb::StartRunRequest,
    pub(crate) followups: Followups,
}

/// Requests thrown at an accepted run while it may still be going.
#[derive(Clone, Debug)]
pub(crate) struct Followups {
    pub(crate) subscribe: Option<SubscribeShape>,
    pub(crate) update: Option<pb::ControllerSpec>,
    pub(crate) read_recording: bool,
    pub(crate) delete_controller: bool,
    /// Another run: on the same rig (busy) or the other one (the accelerated cap).
    pub(crate) second_run: Option<bool>,
}

#[derive(Clone, Debug)]
pub(crate) struct SubscribeShape {
    pub(crate) decimation: u32,
    pub(crate) fields: Vec<i32>,
    pub(crate) from_start: bool,
}

pub(crate) fn subscribe_shape() -> BoxedStrategy<SubscribeShape> {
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

pub(crate) fn start_case() -> BoxedStrategy<StartCase> {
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
pub(crate) struct UpdateCase {
    pub(crate) controller: Id,
    pub(crate) spec: Option<pb::ControllerSpec>,
    pub(crate) while_running: bool,
}

pub(crate) fn update_case() -> BoxedStrategy<UpdateCase> {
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
pub(crate) enum Other {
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

pub(crate) fn lease_request() -> BoxedStrategy<pb::AcquireLeaseRequest> {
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

pub(crate) fn other() -> BoxedStrategy<Other> {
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
