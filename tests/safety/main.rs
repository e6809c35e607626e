//! Every fault path of a REALTIME run on a simulated rig, through the daemon in-process
//! (and the real `ckcmd` for SIGTERM and a full disk): an injected fault (e-stop, lost
//! heartbeat, lost and taken-over lease, a plant driven to diverge, a non-finite sensor
//! value, a velocity limit, SIGTERM, a full disk), then from the run's own recording: the
//! safe state (zero force) within one tick of the trigger, the recorded reason and
//! values, the recording complete, and no new run without a reset.

use ckcm_proto::v1 as pb;
use ckcm_testkit::grpc::{self, recording, start_run as start, wait_run as wait};
use ckcm_testkit::{Daemon, Setup};
use tonic::transport::Channel;
use tonic::{Code, Status};

mod contention;
mod limits;
mod outside;
mod process;
mod recording;

/// sim0 with the default limits; `tight` trips on |e| > 2 mm and `slow` on |q̇| > 0.2 m/s,
/// both with 30 N actuators (the paper's run needs at most 26 N), so a larger disturbance
/// cannot be rejected and the plant is driven away.
const CONFIG: &str = r#"
[server]
max_ticks = 1000000
# Normal scheduling: nine daemons run side by side here, and SCHED_FIFO run threads
# would starve the test's own heartbeats on a 2-core machine.
realtime_priority = 0

[rigs.sim0]
kind = "simulated"

[rigs.tight]
kind = "simulated"
force_limit_n = [30.0, 30.0]
[rigs.tight.limits]
tracking_error_max_m = 0.002

[rigs.held]
kind = "simulated"
[rigs.held.safe_state]
policy = "hold"
hold_s = 0.5

[rigs.slow]
kind = "simulated"
force_limit_n = [30.0, 30.0]
[rigs.slow.limits]
velocity_max_m_s = 0.2
"#;

async fn daemon(name: &str) -> Daemon {
    Setup::new(name).toml(CONFIG).start().await
}

async fn controller(ch: &Channel, rig: &str) -> String {
    grpc::create_preset(ch, rig, pb::Law::SynTdeNftsmc).await.id
}

/// The daemon (named `name`), a channel to it and the id of a controller on `rig`.
async fn daemon_with_controller(name: &str, rig: &str) -> (Daemon, Channel, String) {
    let d = daemon(name).await;
    let ch = d.channel().await;
    let id = controller(&ch, rig).await;
    (d, ch, id)
}

fn realtime(controller_id: &str, duration_s: f64, heartbeat_window_s: f64) -> pb::StartRunRequest {
    grpc::paper_run(
        controller_id,
        duration_s,
        pb::Clock::Realtime,
        heartbeat_window_s,
    )
}

/// A 5 s REALTIME run of `controller_id` with `simulation`, waited for until it ends.
async fn run_simulated(
    ch: &Channel,
    controller_id: &str,
    simulation: pb::SimulationOptions,
) -> pb::Run {
    let mut request = realtime(controller_id, 5.0, 60.0);
    request.simulation = Some(simulation);
    let run = start(ch, request).await.unwrap();
    wait(ch, &run.id).await
}

/// [`run_simulated`] with a step disturbance `force_n` from `from_s`.
async fn run_pushed(ch: &Channel, controller_id: &str, force_n: [f64; 2], from_s: f64) -> pb::Run {
    let pushed = pb::SimulationOptions {
        step_force_n: force_n.to_vec(),
        step_start_s: from_s,
        ..Default::default()
    };
    run_simulated(ch, controller_id, pushed).await
}

/// The checks every fault path shares: reason and rule recorded, the recording whole
/// (ticks 0..=halt tick, as many as the run did), the last sample at zero force, within
/// one tick of the trigger. Returns the halt record.
async fn assert_safe_halt(
    ch: &Channel,
    run: &pb::Run,
    reason: pb::EndReason,
    rule: pb::HaltRule,
) -> pb::Halt {
    assert_eq!(run.state, pb::RunState::Ended as i32);
    assert_eq!(run.end_reason, reason as i32, "{run:?}");
    let halt = run
        .halt
        .clone()
        .unwrap_or_else(|| panic!("no halt record: {run:?}"));
    assert_eq!(halt.rule, rule as i32, "{halt:?}");
    assert!(
        halt.tick >= halt.trigger_tick && halt.tick - halt.trigger_tick <= 1,
        "safe state at tick {} for a trigger at tick {}",
        halt.tick,
        halt.trigger_tick
    );
    let samples = recording(ch, &run.id).await;
    assert_eq!(samples.len() as u64, run.ticks_done, "recording complete");
    assert!(
        samples.iter().enumerate().all(|(i, s)| s.tick == i as u64),
        "contiguous ticks"
    );
    let last = samples.last().unwrap();
    assert_eq!(
        last.tick, halt.tick,
        "the last recorded tick is the safe one"
    );
    assert_eq!(last.force_n, vec![0.0, 0.0], "zero force at the safe tick");
    assert!(
        samples[..samples.len() - 1]
            .iter()
            .any(|s| s.force_n.iter().any(|f| *f != 0.0)),
        "the law was pushing before"
    );
    halt
}

/// Asserts that a refusal has `code` and a message that contains `part`.
fn assert_refused(status: &Status, code: Code, part: &str) {
    assert_eq!(status.code(), code, "{status:?}");
    assert!(status.message().contains(part), "{}", status.message());
}

/// After a latching end: the rig refuses new runs until ResetRig, then takes one.
async fn assert_latched_until_reset(
    ch: &Channel,
    rig: &str,
    controller_id: &str,
    state: pb::RigState,
) {
    let view = grpc::get_rig(ch, rig).await.unwrap();
    assert_eq!(view.state, state as i32, "{view:?}");
    let refused = start(ch, realtime(controller_id, 0.05, 60.0))
        .await
        .unwrap_err();
    assert_refused(&refused, Code::FailedPrecondition, "until ResetRig");
    let reset = grpc::reset_rig(ch, rig, "test").await.unwrap();
    assert_eq!(reset.state, pb::RigState::Idle as i32, "{reset:?}");
    let again = start(ch, realtime(controller_id, 0.05, 60.0))
        .await
        .unwrap();
    assert_eq!(
        wait(ch, &again.id).await.end_reason,
        pb::EndReason::Completed as i32
    );
}
