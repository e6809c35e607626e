//! The rig side of the ckcm rig protocol (docs/rig-protocol.md): a simulated CKCM served
//! over UDP in rig-clocked or lockstep mode, with the rig's own safe-state latch and
//! seeded fault injection. [`RigServer`] binds the socket; [`RigServer::spawn`] serves it on
//! a named std thread; [`RigHandle`] watches and steers it. `ckcm-plant` is this module
//! behind a command line; the tests use it directly. The per-period path allocates nothing.

use ckcm_control::FieldErrors;

pub mod impair;
mod machine;
mod serve;

use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

pub use ckcm_rig_protocol::{LatchReason, Mode};
pub use impair::{DELAY_LINE_CAPACITY, DelayLine, ImpairCounters, Impairment, SLOT_BYTES};
pub use serve::{Waiter, elevate_current_thread};

use crate::sim::SimConfig;

/// Shortest period a HELLO may ask for, ns (10 µs).
pub const MIN_PERIOD_NS: u32 = 10_000;
/// Longest period a HELLO may ask for, ns (1 s).
pub const MAX_PERIOD_NS: u32 = 1_000_000_000;
/// The default actuator limit of the simulated rig, N per joint: a simulator has no
/// actuator, so the limit is far above any force of the paper's runs and the clip never
/// changes a lockstep run.
pub const DEFAULT_FORCE_LIMIT_N: f64 = 1.0e6;

/// Which modes the rig accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ModesSupported {
    /// Rig-clocked (the rig keeps time).
    pub rig_clocked: bool,
    /// Lockstep (the rig advances on each command).
    pub lockstep: bool,
}

impl Default for ModesSupported {
    fn default() -> Self {
        ModesSupported {
            rig_clocked: true,
            lockstep: true,
        }
    }
}

impl ModesSupported {
    /// Whether `mode` is accepted.
    pub fn supports(self, mode: Mode) -> bool {
        match mode {
            Mode::RigClocked => self.rig_clocked,
            Mode::Lockstep => self.lockstep,
        }
    }

    /// WELCOME's `modes` bit mask.
    pub fn bits(self) -> u8 {
        let mut bits = 0;
        if self.rig_clocked {
            bits |= Mode::RigClocked.bit();
        }
        if self.lockstep {
            bits |= Mode::Lockstep.bit();
        }
        bits
    }
}

/// Seeded faults injected by the rig.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FaultPlan {
    /// Seed of every draw.
    pub seed: u64,
    /// Impairment of what the rig sends.
    pub outgoing: Impairment,
    /// Impairment of what the rig receives (before its checks).
    pub incoming: Impairment,
    /// (after the first START, for): the rig neither reads nor sends for that long.
    pub stall: Option<(Duration, Duration)>,
    /// After the first START: the rig's thread stops at once, no BYE, socket closed
    /// (the binary exits with code 3).
    pub crash_after: Option<Duration>,
    /// After the first START: the rig's e-stop is pressed (latch reason 2).
    pub estop_after: Option<Duration>,
}

/// What the rig is and does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigOptions {
    /// Modes accepted (default both).
    pub modes: ModesSupported,
    /// The simulated plant served (default Table 1).
    pub sim: SimConfig,
    /// Joints (2, the CKCM); a HELLO with another number gets REFUSE dof.
    pub dof: usize,
    /// The rig's own actuator limit per joint, N: reported in WELCOME, forces clipped to it.
    pub force_limit_n: [f64; 2],
    /// The rig applies min(HELLO's N, this).
    pub max_missed_in_row_cap: u16,
    /// The periods the rig accepts, [shortest, longest] ns (default
    /// [`MIN_PERIOD_NS`], [`MAX_PERIOD_NS`]); a HELLO outside gets REFUSE period.
    pub period_range_ns: [u32; 2],
    /// Injected faults (default none).
    pub faults: FaultPlan,
    /// No valid datagram of the session for this long while IDLE or LATCHED closes it.
    pub session_timeout: Duration,
    /// No COMMAND for this long while ACTIVE in lockstep latches (reason 1).
    pub lockstep_liveness: Duration,
    /// SCHED_FIFO priority (1-99) of the serving thread; 0 (the default) keeps normal
    /// scheduling. A rig-clocked rig counts the periods it was not scheduled in as
    /// misses (as a real one would), so on a busy machine a stand-in rig needs it.
    pub realtime_priority: u8,
}

impl Default for RigOptions {
    fn default() -> Self {
        RigOptions {
            modes: ModesSupported::default(),
            sim: SimConfig::default(),
            dof: 2,
            force_limit_n: [DEFAULT_FORCE_LIMIT_N; 2],
            max_missed_in_row_cap: 20,
            period_range_ns: [MIN_PERIOD_NS, MAX_PERIOD_NS],
            faults: FaultPlan::default(),
            session_timeout: Duration::from_secs(1),
            lockstep_liveness: Duration::from_secs(2),
            realtime_priority: 0,
        }
    }
}

impl RigOptions {
    /// Every rule these options break, as (field, rule) pairs.
    pub fn validate(&self) -> FieldErrors {
        let mut errors = self.sim.validate().at("sim");
        if self.dof != 2 {
            errors.push("dof", format!("must be 2 (the CKCM), got {}", self.dof));
        }
        for (i, limit) in self.force_limit_n.iter().enumerate() {
            if !(limit.is_finite() && *limit > 0.0) {
                errors.push(
                    format!("force_limit_n[{i}]"),
                    format!("must be finite and > 0, got {limit}"),
                );
            }
        }
        let [lo, hi] = self.period_range_ns;
        if !(MIN_PERIOD_NS <= lo && lo <= hi && hi <= MAX_PERIOD_NS) {
            errors.push(
                "period_range_ns",
                format!(
                    "must be [shortest, longest] within {MIN_PERIOD_NS}..={MAX_PERIOD_NS} ns, got [{lo}, {hi}]"
                ));
        }
        if self.max_missed_in_row_cap == 0 {
            errors.push("max_missed_in_row_cap", "must be ≥ 1, got 0");
        }
        if !self.modes.rig_clocked && !self.modes.lockstep {
            errors.push("modes", "at least one mode must be supported");
        }
        for (dir, imp) in [
            ("faults.outgoing", self.faults.outgoing),
            ("faults.incoming", self.faults.incoming),
        ] {
            for (f, r) in imp.validate() {
                errors.push(format!("{dir}.{f}"), r);
            }
        }
        for (field, d) in [
            ("session_timeout", self.session_timeout),
            ("lockstep_liveness", self.lockstep_liveness),
        ] {
            if d.is_zero() {
                errors.push(field, "must be > 0");
            }
        }
        errors
    }
}

/// The rig's counters, live or final.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct RigCounters {
    /// STATE datagrams sent (resends included).
    pub states_sent: u64,
    /// Commands applied to the plant.
    pub commands_applied: u64,
    /// Periods that ended without a command (rig-clocked), all runs.
    pub missed_total: u64,
    /// Commands dropped as late, all runs.
    pub late_total: u64,
    /// Duplicate commands (a second one for the same STATE) and repeated STARTs.
    pub duplicates: u64,
    /// Datagrams dropped by the checks of docs §3 (a wrong-version HELLO included,
    /// though it is also answered), and commands for a STATE not sent yet.
    pub malformed_total: u64,
    /// HELLOs refused.
    pub refused: u64,
    /// Sessions opened.
    pub sessions: u64,
    /// Whether the rig is latched now.
    pub latched: bool,
    /// The latch reason code (0 none, 1 missed commands, 2 e-stop, 3 fault).
    pub latch_reason: u8,
    /// Rig-clocked: periods from the last applied command (or START) to the last latch.
    pub latch_after_periods: u64,
    /// Rig time from the last applied command (or START) to the last latch, s.
    pub latch_time_s: f64,
    /// "unconnected", "idle", "active" or "latched".
    pub state: &'static str,
}

/// Something that happened on the rig, for a log (sent without blocking; dropped when the
/// receiver is behind).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RigEvent {
    /// A session was opened.
    Session {
        /// Its id.
        session: u32,
        /// The daemon's address.
        peer: SocketAddr,
        /// Its mode.
        mode: Mode,
        /// Its period, ns.
        period_ns: u32,
        /// The miss rule applied.
        max_missed_in_row: u16,
    },
    /// A run started.
    Start {
        /// The session.
        session: u32,
    },
    /// A run stopped (STOP, or BYE while active).
    Stop,
    /// The rig latched its safe state.
    Latched {
        /// Why.
        reason: LatchReason,
        /// Rig-clocked: periods since the last applied command.
        after_periods: u64,
        /// Rig time since the last applied command, s.
        latch_time_s: f64,
    },
    /// RESET cleared the latch.
    Reset,
    /// The session closed: BYE (`bye`) or the session timeout.
    Closed {
        /// Closed by BYE rather than by silence.
        bye: bool,
    },
    /// The injected crash: the thread has stopped.
    Crashed,
}

/// What the rig thread and its handle share.
#[derive(Default)]
struct Shared {
    stop: AtomicBool,
    estop: AtomicBool,
    /// A stall asked by [`RigHandle::stall_for`], ns; taken (zeroed) by the thread.
    stall_ns: AtomicU64,
    counters: Mutex<RigCounters>,
}

/// A bound rig, not yet serving.
pub struct RigServer {
    socket: UdpSocket,
    options: RigOptions,
    events: Option<SyncSender<RigEvent>>,
}

impl RigServer {
    /// Binds `addr` (port 0: an ephemeral port) to serve a rig with `options`; invalid
    /// options are an `InvalidInput` error naming each field and rule.
    pub fn bind(addr: SocketAddr, options: RigOptions) -> std::io::Result<RigServer> {
        let errors = options.validate();
        if !errors.is_empty() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                errors.to_string(),
            ));
        }
        let socket = UdpSocket::bind(addr)?;
        Ok(RigServer {
            socket,
            options,
            events: None,
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> SocketAddr {
        self.socket
            .local_addr()
            .expect("a bound UDP socket has an address")
    }

    /// A receiver of the rig's events (up to 256 waiting; more are dropped).
    pub fn subscribe(&mut self) -> Receiver<RigEvent> {
        let (tx, rx) = sync_channel(256);
        self.events = Some(tx);
        rx
    }

    /// Serves on a named thread ("ckcm-rig") until stopped.
    pub fn spawn(self) -> RigHandle {
        let shared = Arc::new(Shared::default());
        let local_addr = self.local_addr();
        let thread_shared = shared.clone();
        let thread = std::thread::Builder::new()
            .name("ckcm-rig".into())
            .spawn(move || serve::serve(self.socket, self.options, self.events, thread_shared))
            .expect("spawning the rig thread");
        RigHandle {
            shared,
            thread,
            local_addr,
        }
    }
}

/// A serving rig.
pub struct RigHandle {
    shared: Arc<Shared>,
    thread: JoinHandle<RigCounters>,
    local_addr: SocketAddr,
}

impl RigHandle {
    /// A live copy of the counters.
    pub fn counters(&self) -> RigCounters {
        *self
            .shared
            .counters
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// The rig's address.
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// Presses the rig's e-stop: it latches at once (reason 2).
    pub fn press_estop(&self) {
        self.shared.estop.store(true, Ordering::SeqCst);
    }

    /// Releases the e-stop (the latch stays until RESET).
    pub fn release_estop(&self) {
        self.shared.estop.store(false, Ordering::SeqCst);
    }

    /// From now, the rig neither reads nor sends for `d`.
    pub fn stall_for(&self, d: Duration) {
        let ns = u64::try_from(d.as_nanos()).unwrap_or(u64::MAX).max(1);
        self.shared.stall_ns.store(ns, Ordering::SeqCst);
    }

    /// Whether the thread has ended (stopped, or the injected crash).
    pub fn is_finished(&self) -> bool {
        self.thread.is_finished()
    }

    /// Ends the thread; the final counters.
    pub fn stop(self) -> RigCounters {
        self.shared.stop.store(true, Ordering::SeqCst);
        match self.thread.join() {
            Ok(counters) => counters,
            Err(_) => *self
                .shared
                .counters
                .lock()
                .unwrap_or_else(|poisoned| poisoned.into_inner()),
        }
    }
}
