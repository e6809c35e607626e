//! What the daemon hands out and takes in: the views of rigs, controllers, runs and
//! leases that handlers convert to replies, and the inputs of a run. Plain data, copied
//! out of the registry under its lock, so no handler holds the lock while it replies.

use std::path::PathBuf;

use ckcm_control::{ControllerConfig, FieldErrors, LawKind};
use ckcm_plant_sim::{DisturbanceSpec, SensorSpec, TrajectorySpec};

use super::custom_laws::CustomLawView;
use super::ids::{ControllerId, LeaseId, RigId};
use crate::config::RigConfig;
use crate::link::{LinkState, LinkView};
use crate::run::{ClockMode, EndReason, EndRecord, LiveSnapshot};
use ckcm_engine::Halt;

/// A rig as the daemon sees it.
#[derive(Clone, Debug)]
pub struct RigView {
    /// Id.
    pub id: RigId,
    /// Configuration.
    pub config: RigConfig,
    /// The run going on it.
    pub active_run: Option<String>,
    /// Whether a StartRun is preparing a run on it (reserved, not yet committed).
    pub starting: bool,
    /// The e-stop latched on it, until a reset.
    pub estop: Option<EstopRecord>,
    /// The fault latched by its last run's end, until a reset.
    pub latch: Option<Latch>,
    /// Its lease, if one was acquired and not released.
    pub lease: Option<LeaseView>,
    /// The link of a remote rig.
    pub link: Option<LinkView>,
}

/// Where a rig is: what GetRig's `state` says and the metrics export.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RigState {
    /// No run is going; nothing latched.
    Idle,
    /// A run is going.
    Running,
    /// Its last run's end, or its link, is latched until a reset.
    Faulted,
    /// Its e-stop is latched until a reset.
    Estopped,
    /// A StartRun is preparing a run on it.
    Starting,
}

impl RigState {
    /// Every state.
    pub const ALL: [RigState; 5] = [
        RigState::Idle,
        RigState::Running,
        RigState::Faulted,
        RigState::Estopped,
        RigState::Starting,
    ];

    /// In lower case (`idle`, `running`, `faulted`, `estopped`, `starting`).
    pub fn name(self) -> &'static str {
        match self {
            RigState::Idle => "idle",
            RigState::Running => "running",
            RigState::Faulted => "faulted",
            RigState::Estopped => "estopped",
            RigState::Starting => "starting",
        }
    }
}

impl RigView {
    /// Its state: running beats an e-stop (a run is halting), an e-stop beats a start
    /// being prepared (which it rolls back), which beats a latched fault (including a
    /// link latched FAULTED).
    pub fn state(&self) -> RigState {
        if self.active_run.is_some() {
            RigState::Running
        } else if self.estop.is_some() {
            RigState::Estopped
        } else if self.starting {
            RigState::Starting
        } else if self.latch.is_some()
            || self
                .link
                .as_ref()
                .is_some_and(|l| l.state == LinkState::Faulted)
        {
            RigState::Faulted
        } else {
            RigState::Idle
        }
    }
}

/// An e-stop, latched on a rig until an explicit reset.
#[derive(Clone, Debug, PartialEq)]
pub struct EstopRecord {
    /// Who pressed it.
    pub by: String,
    /// When, s since the Unix epoch.
    pub at_unix_s: f64,
    /// The run it halted, if one was going.
    pub run_id: Option<String>,
}

/// The end of a rig's last run that keeps the rig from starting another until a reset.
#[derive(Clone, Debug, PartialEq)]
pub struct Latch {
    /// The run.
    pub run_id: String,
    /// How it ended.
    pub reason: EndReason,
    /// The rule, tick and values, for a halt.
    pub halt: Option<Halt>,
    /// The fault in words.
    pub fault: Option<String>,
}

/// A rig's lease as clients see it.
#[derive(Clone, Debug, PartialEq)]
pub struct LeaseView {
    /// Lease id (the credential commands carry).
    pub id: LeaseId,
    /// Rig.
    pub rig_id: String,
    /// Who holds it.
    pub holder: String,
    /// Its timeout, s.
    pub timeout_s: f64,
    /// Whether it went stale (not retained within its timeout): anyone may acquire it.
    pub stale: bool,
    /// Seconds since it was last retained.
    pub since_retained_s: f64,
    /// When it was acquired, s since the Unix epoch.
    pub acquired_unix_s: f64,
    /// The holder it was taken over from, if it was.
    pub taken_over_from: Option<String>,
}

/// A controller as the daemon sees it.
#[derive(Clone, Debug)]
pub struct ControllerView {
    /// Id.
    pub id: ControllerId,
    /// Its rig.
    pub rig_id: String,
    /// Law, gains, options.
    pub config: ControllerConfig,
    /// The run it is in.
    pub active_run: Option<String>,
    /// A custom law's module, parameters in effect and dry run.
    pub custom: Option<CustomLawView>,
}

/// A run as the daemon sees it.
#[derive(Clone, Debug)]
pub struct RunView {
    /// Id.
    pub id: String,
    /// Rig.
    pub rig_id: String,
    /// Controller.
    pub controller_id: String,
    /// Law in effect (the law of `spec`).
    pub law: LawKind,
    /// Law, gains and options in effect now.
    pub spec: ControllerConfig,
    /// Accepted mid-run updates.
    pub updates: u64,
    /// Pacing.
    pub clock: ClockMode,
    /// Period, s.
    pub period_s: f64,
    /// Ticks planned.
    pub total_ticks: u64,
    /// Ticks done.
    pub ticks_done: u64,
    /// Live metrics and timing.
    pub live: LiveSnapshot,
    /// Set once ended; an interrupted run's (its daemon was killed, the recording has no
    /// end) is [`EndReason::Interrupted`] with the ticks and metrics of the samples
    /// recovered.
    pub ended: Option<EndRecord>,
    /// Samples lost by slow subscribers.
    pub telemetry_dropped: u64,
    /// Recording file.
    pub recording_path: PathBuf,
    /// Its size now, bytes.
    pub recording_bytes: u64,
    /// Wall-clock time of tick 0's deadline, s since the Unix epoch.
    pub started_unix_s: f64,
    /// Whether the run thread runs with SCHED_FIFO priority.
    pub realtime_elevated: bool,
    /// The CPUs the run thread is pinned to (empty: not pinned).
    pub realtime_cpus: Vec<u32>,
    /// The heartbeat window, s (`None`: no heartbeat needed).
    pub heartbeat_window_s: Option<f64>,
    /// The lease it was started under.
    pub lease_id: Option<String>,
    /// The daemon's link socket of a going run on a remote rig.
    pub link_local_address: Option<std::net::SocketAddr>,
}

/// A run's inputs after conversion from the request.
#[derive(Clone, Debug)]
pub struct StartRun {
    /// Which controller.
    pub controller_id: ControllerId,
    /// Desired path.
    pub trajectory: TrajectorySpec,
    /// Length, s.
    pub duration_s: f64,
    /// Pacing.
    pub clock: ClockMode,
    /// Simulation options applied on top of the rig's configuration.
    pub simulation: SimulationOverrides,
    /// Heartbeat window, s (`None`: the configured default).
    pub heartbeat_window_s: Option<f64>,
    /// The lease the caller holds on the rig, if any.
    pub lease_id: Option<LeaseId>,
}

/// Per-run options of a simulated rig.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SimulationOverrides {
    /// Mass factor (1: none).
    pub mass_scale: Option<f64>,
    /// Disturbance.
    pub disturbance: DisturbanceSpec,
    /// Sensor model.
    pub sensor: Option<SensorSpec>,
    /// RK4 substeps per period, instead of the rig's.
    pub substeps: Option<u32>,
}

impl SimulationOverrides {
    /// Most RK4 substeps per period a run may ask for: a run stops only at a tick
    /// boundary, so a tick must stay short. A run's rule, not the plant's: a rig's own
    /// configuration is not bound by it.
    pub const MAX_SUBSTEPS: u32 = 10_000;

    /// Every rule these overrides break on their own, by field; the values they share
    /// with the rig's configuration are the plant's to check once merged into it.
    pub fn validate(&self) -> Result<(), FieldErrors> {
        match self.substeps {
            Some(n) if n > Self::MAX_SUBSTEPS => Err(FieldErrors::new(
                "substeps",
                format!("must be ≤ {} (0: the rig's), got {n}", Self::MAX_SUBSTEPS),
            )),
            _ => Ok(()),
        }
    }
}

/// Where a run is in its life, as ListRuns filters it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum RunPhase {
    /// Going.
    Running,
    /// Ended, with an end record.
    Ended,
    /// Its daemon was killed mid-run: no end record.
    Interrupted,
}

/// Which runs a ListRuns page holds.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct RunQuery {
    /// Most runs in the page (≥ 1).
    pub page_size: usize,
    /// The last id of the previous page: this page starts after it in `newest_first`
    /// order (a key, not an offset, so runs added or deleted meanwhile shift nothing).
    pub after: Option<String>,
    /// Only this rig's runs.
    pub rig_id: Option<RigId>,
    /// Only runs in one of these phases (empty: every phase).
    pub phases: Vec<RunPhase>,
    /// Newest first (else oldest first).
    pub newest_first: bool,
}

/// One ListRuns page.
#[derive(Clone, Debug)]
pub struct RunPage {
    /// The query it answers (its filter and order frame the next page's token).
    pub query: RunQuery,
    /// The runs, in the query's order.
    pub runs: Vec<RunView>,
    /// The last id of this page, when more runs follow it.
    pub more_after: Option<String>,
    /// Runs matching the filter, on every page together.
    pub total_size: u64,
}
