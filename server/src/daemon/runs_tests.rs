//! The run plan is pure: these check its rules on a registry built by hand, with no
//! thread, file or clock involved.

use super::*;
use crate::config::Overrides;
use crate::daemon::registry::ControllerEntry;
use crate::daemon::{EstopRecord, SimulationOverrides};
use ckcm_control::LawKind;

/// The default configuration (one simulated rig `sim0`) and its registry with one
/// paper controller `ctl-1` on that rig.
fn setup() -> (DaemonConfig, Registry) {
    let config = DaemonConfig::load(None, std::iter::empty(), &Overrides::default())
        .expect("the defaults are valid");
    let mut reg = Registry::new(&config);
    reg.controllers.insert(
        "ctl-1".into(),
        ControllerEntry {
            rig_id: "sim0".into(),
            config: ControllerConfig::paper(LawKind::SynTdeNftsmc, 2),
        },
    );
    (config, reg)
}

fn request(clock: ClockMode) -> StartRun {
    StartRun {
        controller_id: "ctl-1".into(),
        trajectory: TrajectorySpec::Paper,
        duration_s: 0.1,
        clock,
        simulation: SimulationOverrides::default(),
        heartbeat_window_s: None,
        lease_id: None,
    }
}

#[test]
fn a_plan_merges_the_overrides_and_arms_the_heartbeat_of_a_realtime_run() {
    let (config, reg) = setup();
    let mut start = request(ClockMode::Realtime);
    start.simulation.mass_scale = Some(1.5);
    start.simulation.substeps = Some(3);
    let plan = RunPlan::resolve(&reg, &config, start).expect("valid");
    assert_eq!(plan.rig_id, "sim0");
    assert_eq!((plan.plant.mass_scale, plan.plant.substeps), (1.5, 3));
    assert_eq!(
        plan.heartbeat_window_s,
        Some(config.safety.heartbeat_window_s)
    );
    assert_eq!(plan.engine.total_ticks(), 100);
    let accelerated = RunPlan::resolve(&reg, &config, request(ClockMode::Accelerated));
    assert_eq!(accelerated.expect("valid").heartbeat_window_s, None);
}

#[test]
fn an_unknown_controller_or_an_e_stopped_rig_is_refused_before_anything_is_built() {
    let (config, mut reg) = setup();
    let mut start = request(ClockMode::Accelerated);
    start.controller_id = "ctl-9".into();
    assert_eq!(
        RunPlan::resolve(&reg, &config, start).err(),
        Some(DaemonError::not_found("controller", "ctl-9"))
    );
    reg.rig_mut("sim0").unwrap().estop = Some(EstopRecord {
        by: "op".into(),
        at_unix_s: 0.0,
        run_id: None,
    });
    let refused = RunPlan::resolve(&reg, &config, request(ClockMode::Accelerated));
    assert!(
        matches!(&refused, Err(DaemonError::FailedPrecondition(m)) if m.contains("e-stopped (by `op`)")),
        "{:?}",
        refused.err()
    );
}

#[test]
fn a_duration_past_the_cap_names_the_field_and_the_setting() {
    let (config, reg) = setup();
    let mut start = request(ClockMode::Accelerated);
    start.duration_s = config.server.max_duration_s * 2.0;
    match RunPlan::resolve(&reg, &config, start) {
        Err(DaemonError::InvalidArgument(m)) => {
            assert!(m.starts_with("duration_s:") && m.contains("server.max_duration_s"))
        }
        other => panic!("expected INVALID_ARGUMENT, got {:?}", other.err()),
    }
}
