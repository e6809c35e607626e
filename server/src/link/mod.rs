//! Remote rigs: the link to a rig behind the UDP rig protocol (docs/rig-protocol.md).
//! Per remote rig a [`RigLink`] owns one [`Session`] and a background std thread that
//! keeps it while no run is on (HELLO until WELCOME, KEEPALIVE every 100 ms, idle STATEs
//! read so GetRig shows the rig live); a run takes the session for its run thread as a
//! [`RemotePlant`] and gives it back when the plant is dropped (STOP sent, drained).
//! [`RigPlant`] is the engine's plant on any rig, simulated or remote. No tokio here:
//! the per-tick path is std sockets and fixed buffers.

mod idle;
mod plant;
mod session;
mod stats;

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use ckcm_engine::{Engine, PlanarReference, RunRecipe, SetupError};
use ckcm_plant_interface::{LinkTick, Measurement, Plant, PlantError};
use ckcm_plant_sim::SimulatedCkcm;
use ckcm_rig_protocol::{Message, Mode, State, Status};
use nalgebra::SVector;

use crate::config::{RemoteConfig, RemoteMode};
use crate::outcome::LinkMode;

pub use plant::RemotePlant;
pub use session::{Session, Terms};
pub use stats::{LinkStats, SUCCESS_WINDOW};

/// The link rules a plant applies.
#[derive(Clone, Copy, Debug)]
pub struct Timeouts {
    max_missed: u16,
    lockstep_timeout: Duration,
    lockstep_retry: Duration,
}

/// Where a remote rig's link is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinkState {
    /// No session.
    Disconnected,
    /// Handshake done, STATEs read, no commands.
    Connected,
    /// A run holds it.
    Running,
    /// Latched (the rig's latch, or a run's link end) until ResetRig.
    Faulted,
}

impl LinkState {
    /// In capitals, for messages.
    pub fn name(self) -> &'static str {
        match self {
            LinkState::Disconnected => "DISCONNECTED",
            LinkState::Connected => "CONNECTED",
            LinkState::Running => "RUNNING",
            LinkState::Faulted => "FAULTED",
        }
    }
}

/// What GetRig shows of a remote rig's link.
#[derive(Clone, Debug, PartialEq)]
pub struct LinkView {
    /// The configured address.
    pub address: String,
    /// Its mode.
    pub mode: LinkMode,
    /// Its state.
    pub state: LinkState,
    /// The rig's time of the last STATE, s (NaN before one).
    pub rig_time_s: f64,
    /// That STATE's status bits.
    pub status_bits: u16,
    /// Its latch reason code.
    pub latch_reason: u8,
    /// Its positions, m.
    pub q: [f64; 2],
    /// The daemon's socket.
    pub local_address: Option<SocketAddr>,
    /// Why the last handshake failed.
    pub last_error: Option<String>,
    /// WELCOMEs so far.
    pub sessions: u64,
    /// The periods the daemon asks of the rig, [shortest, longest], s
    /// (`period_range_ms`).
    pub period_range_s: [f64; 2],
    /// The period the daemon's HELLOs ask for now, s (the open session's once connected).
    pub period_s: f64,
    /// The open session's terms (`None`: no session).
    pub terms: Option<Terms>,
    /// The daemon's own force limit per joint, N (`rigs.ID.force_limit_n`).
    pub daemon_force_limit_n: [f64; 2],
    /// Datagrams dropped as coming from another address than the rig's, since start.
    pub foreign_datagrams: u64,
}

impl LinkView {
    /// The force limit a run on the rig applies per joint: the smaller of the daemon's
    /// and the rig's (WELCOME); the daemon's alone before a session.
    pub fn force_limit_n(&self) -> [f64; 2] {
        self.terms.map_or(self.daemon_force_limit_n, |t| {
            t.force_limit_n(self.daemon_force_limit_n)
        })
    }
}

/// What the link shares between its idle thread, a run's plant and the handlers.
pub struct Shared {
    slot: Mutex<Option<Session>>,
    returned: Condvar,
    view: Mutex<LinkView>,
    /// A run holds the session.
    running: AtomicBool,
    /// Latched until ResetRig.
    faulted: AtomicBool,
    /// A run or a reset waits for the session: the idle thread leaves it alone.
    wanted: AtomicBool,
    stop: AtomicBool,
}

impl Shared {
    fn view_mut(&self) -> std::sync::MutexGuard<'_, LinkView> {
        crate::sync::lock(&self.view)
    }

    fn slot(&self) -> std::sync::MutexGuard<'_, Option<Session>> {
        crate::sync::lock(&self.slot)
    }

    fn note_state(&self, s: &State) {
        let mut v = self.view_mut();
        v.rig_time_s = s.rig_time_ns as f64 * 1e-9;
        v.status_bits = s.status.0;
        v.latch_reason = s.latch_reason as u8;
        v.q = [s.q[0], s.q[1]];
        if s.status.has(Status::LATCHED) {
            self.faulted.store(true, Ordering::Release);
        }
    }

    /// A handshake's outcome into the view: CONNECTED with the session's terms, or
    /// DISCONNECTED with the reason.
    fn note_handshake(
        &self,
        session: &Session,
        result: &Result<ckcm_rig_protocol::Welcome, String>,
    ) {
        let mut v = self.view_mut();
        v.period_s = f64::from(session.period_ns) * 1e-9;
        v.foreign_datagrams = session.malformed.foreign;
        match result {
            Ok(_) => {
                v.state = LinkState::Connected;
                v.last_error = None;
                v.sessions += 1;
                v.terms = session.terms();
            }
            Err(e) => {
                v.state = LinkState::Disconnected;
                v.last_error = Some(e.clone());
                v.terms = None;
            }
        }
    }

    /// Takes the session for a run or a reset, ahead of the idle thread, waiting
    /// `timeout` at most for whoever has it.
    fn take_first(&self, timeout: Duration) -> Option<Session> {
        self.wanted.store(true, Ordering::Release);
        let session = self.take(timeout);
        self.wanted.store(false, Ordering::Release);
        session
    }

    /// Takes the session out for a while, waiting `timeout` at most for whoever has it.
    fn take(&self, timeout: Duration) -> Option<Session> {
        let deadline = Instant::now() + timeout;
        let mut slot = self.slot();
        loop {
            if let Some(session) = slot.take() {
                return Some(session);
            }
            let now = Instant::now();
            if now >= deadline {
                return None;
            }
            slot = self
                .returned
                .wait_timeout(slot, deadline - now)
                .unwrap_or_else(|p| p.into_inner())
                .0;
        }
    }

    fn put(&self, session: Session) {
        *self.slot() = Some(session);
        self.returned.notify_all();
    }
}

/// Called by a dropped plant: the session back, the run's end noted.
fn give_back(shared: &Shared, session: Session, last: Option<State>, failed: bool) {
    if let Some(s) = &last {
        shared.note_state(s);
    }
    if failed {
        shared.faulted.store(true, Ordering::Release);
    }
    shared.running.store(false, Ordering::Release);
    shared.put(session);
}

/// One remote rig's link.
pub struct RigLink {
    config: RemoteConfig,
    force_limit_n: [f64; 2],
    shared: Arc<Shared>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl RigLink {
    /// Opens the socket and starts the idle thread, which connects as soon as the rig
    /// answers. `rig_id` names the thread.
    pub fn start(
        rig_id: &str,
        config: &RemoteConfig,
        force_limit_n: [f64; 2],
    ) -> std::io::Result<RigLink> {
        let peer = config
            .resolve()
            .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidInput, e))?;
        let mut session = Session::open(
            peer,
            wire_mode(config.mode),
            config.max_missed_in_row,
            force_limit_n,
        )?;
        session.period_ns = config.idle_period_ns();
        let shared = Arc::new(Shared {
            view: Mutex::new(LinkView {
                address: config.address.clone(),
                mode: link_mode(config.mode),
                state: LinkState::Disconnected,
                rig_time_s: f64::NAN,
                status_bits: 0,
                latch_reason: 0,
                q: [f64::NAN; 2],
                local_address: session.local_addr(),
                last_error: None,
                sessions: 0,
                period_range_s: config.period_range_ms.map(|ms| ms * 1e-3),
                period_s: f64::from(session.period_ns) * 1e-9,
                terms: None,
                daemon_force_limit_n: force_limit_n,
                foreign_datagrams: 0,
            }),
            slot: Mutex::new(Some(session)),
            returned: Condvar::new(),
            running: AtomicBool::new(false),
            faulted: AtomicBool::new(false),
            wanted: AtomicBool::new(false),
            stop: AtomicBool::new(false),
        });
        let idle_shared = Arc::clone(&shared);
        let idle_config = config.clone();
        let thread = std::thread::Builder::new()
            .name(format!("ckcm-link-{rig_id}"))
            .spawn(move || idle::idle_loop(&idle_shared, &idle_config))?;
        Ok(RigLink {
            config: config.clone(),
            force_limit_n,
            shared,
            thread: Some(thread),
        })
    }

    /// What GetRig shows.
    pub fn view(&self) -> LinkView {
        let mut v = self.shared.view_mut().clone();
        v.state = self.state_with(v.state);
        v
    }

    /// The link's state now.
    pub fn state(&self) -> LinkState {
        let connected = self.shared.view_mut().state;
        self.state_with(connected)
    }

    fn state_with(&self, connected: LinkState) -> LinkState {
        if self.shared.running.load(Ordering::Acquire) {
            LinkState::Running
        } else if self.shared.faulted.load(Ordering::Acquire) {
            LinkState::Faulted
        } else {
            connected
        }
    }

    /// Whether a run on this rig is paced by the rig.
    pub fn rig_clocked(&self) -> bool {
        self.config.mode == RemoteMode::RigClocked
    }

    /// Latches the link FAULTED (a run on it ended with a link or rig reason).
    pub fn mark_faulted(&self) {
        self.shared.faulted.store(true, Ordering::Release);
    }

    /// A plant for a run at `period_s`: takes the session (re-handshaking if the period
    /// differs from the session's). Fails, changing nothing, if the link is not CONNECTED.
    pub fn plant(&self, period_s: f64) -> Result<RemotePlant, String> {
        let state = self.state();
        if state != LinkState::Connected {
            return Err(format!("its link is {}", state.name()));
        }
        let period_ns = (period_s * 1e9).round();
        let [lo, hi] = self.config.period_range_ns();
        if !(period_ns >= f64::from(lo) && period_ns <= f64::from(hi)) {
            let [lo_ms, hi_ms] = self.config.period_range_ms;
            return Err(format!(
                "the controller's period {} ms is outside the periods the rig accepts (remote.period_range_ms = [{}, {}] ms)",
                ckcm_control::params::short(period_s * 1e3),
                ckcm_control::params::short(lo_ms),
                ckcm_control::params::short(hi_ms)
            ));
        }
        let period_ns = period_ns as u32;
        let mut session = self
            .shared
            .take_first(self.config.connect_timeout() * 2)
            .ok_or("its link is busy")?;
        if session.period_ns != period_ns || session.welcome.is_none() {
            let idle_period_ns = session.period_ns;
            let shared = &self.shared;
            let result = session.handshake(period_ns, self.config.connect_timeout(), true, |s| {
                shared.note_state(s)
            });
            shared.note_handshake(&session, &result);
            if let Err(e) = result {
                // The idle link opens its next session at the period that last worked.
                session.period_ns = idle_period_ns;
                self.shared.put(session);
                return Err(format!("the HELLO at period {period_s} s failed: {e}"));
            }
        }
        let terms = session.terms().ok_or("its session has no WELCOME")?;
        self.shared.running.store(true, Ordering::Release);
        Ok(RemotePlant::new(
            session,
            Arc::clone(&self.shared),
            Timeouts {
                // The N both sides apply: the rig's WELCOME may have lowered the HELLO's.
                max_missed: terms.max_missed_in_row,
                lockstep_timeout: self.config.lockstep_timeout(),
                lockstep_retry: self.config.lockstep_retry(),
            },
            period_s,
            terms,
        ))
    }

    /// ResetRig on the link: RESET to a connected rig until a STATE with LATCHED clear
    /// (bounded by lockstep_timeout_ms), then the FAULTED latch is cleared. A rig that
    /// stays latched (its e-stop still pressed) is an error and stays FAULTED.
    pub fn reset(&self) -> Result<(), String> {
        if self.shared.running.load(Ordering::Acquire) {
            return Err("a run holds its link".into());
        }
        let Some(mut session) = self.shared.take_first(self.config.connect_timeout() * 2) else {
            return Err("its link is busy".into());
        };
        let connected = session.welcome.is_some();
        let mut cleared = !connected;
        let mut still = None;
        if connected {
            let give_up = Instant::now() + self.config.lockstep_timeout();
            'reset: while Instant::now() < give_up {
                let stamp = session.stamp();
                session.send(&Message::Reset(stamp));
                let retry = (Instant::now() + self.config.lockstep_retry()).min(give_up);
                while let Some((message, _)) = session.recv_until(retry) {
                    if let Message::State(s) = message {
                        self.shared.note_state(&s);
                        if !s.status.has(Status::LATCHED) {
                            cleared = true;
                            break 'reset;
                        }
                        still = Some(s);
                    }
                }
            }
        }
        self.shared.put(session);
        if cleared {
            self.shared.faulted.store(false, Ordering::Release);
            return Ok(());
        }
        Err(match still {
            Some(s) => format!(
                "the rig is still latched after RESET (latch reason {}{}); release its e-stop and reset again",
                s.latch_reason as u8,
                if s.status.has(Status::ESTOP) {
                    ", e-stop pressed"
                } else {
                    ""
                }
            ),
            None => format!(
                "the rig did not answer RESET within {} ms (lockstep_timeout_ms)",
                self.config.lockstep_timeout_ms
            ),
        })
    }

    /// The rig's force limit as configured (the daemon's side; a run applies the
    /// smaller of it and the rig's, see [`run_force_limit`]).
    pub fn force_limit_n(&self) -> [f64; 2] {
        self.force_limit_n
    }
}

impl Drop for RigLink {
    /// The daemon is going away: the idle thread ends, and a connected rig gets BYE
    /// (docs/rig-protocol.md §4) so that it is UNCONNECTED at once, not after its
    /// session timeout. A run's plant has given the session back by now (STOP sent).
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        self.shared.returned.notify_all();
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
        if let Some(mut session) = self.shared.slot().take() {
            session.bye();
        }
    }
}

fn wire_mode(mode: RemoteMode) -> Mode {
    match mode {
        RemoteMode::RigClocked => Mode::RigClocked,
        RemoteMode::Lockstep => Mode::Lockstep,
    }
}

fn link_mode(mode: RemoteMode) -> LinkMode {
    match mode {
        RemoteMode::RigClocked => LinkMode::RigClocked,
        RemoteMode::Lockstep => LinkMode::Lockstep,
    }
}

/// The engine's plant on any rig. (Moved once, into the engine; unboxed so a tick
/// reaches either plant without an indirection.)
#[allow(clippy::large_enum_variant)]
pub enum RigPlant {
    /// The in-process simulation.
    Simulated(SimulatedCkcm),
    /// A remote rig.
    Remote(RemotePlant),
}

/// A run's engine on any rig.
pub type RigEngine = Engine<2, RigPlant, PlanarReference>;

/// The engine of a streamed-setpoint run on a rig (simulated or remote).
pub type RigStreamedEngine = ckcm_engine::StreamedEngine<RigPlant>;

impl RigPlant {
    /// The remote plant, if this is one.
    pub fn remote(&self) -> Option<&RemotePlant> {
        match self {
            RigPlant::Remote(p) => Some(p),
            RigPlant::Simulated(_) => None,
        }
    }

    /// What drives this plant, for the run's manifest: the one source of its rig kind.
    pub fn kind(&self) -> ckcm_recording::RigKind {
        match self {
            RigPlant::Simulated(_) => ckcm_recording::RigKind::Simulated,
            RigPlant::Remote(_) => ckcm_recording::RigKind::Remote,
        }
    }

    /// A remote rig's session terms as a run with `controller` uses them, for its
    /// manifest (`None` on the simulated rig).
    pub fn link_terms(
        &self,
        controller: &ckcm_control::ControllerConfig,
    ) -> Option<ckcm_recording::LinkTerms> {
        self.remote().map(|p| p.link_terms(controller))
    }
}

/// The force limit a run applies per joint: on a remote rig the smaller of the
/// daemon's (`daemon`, `rigs.ID.force_limit_n`) and the rig's own (its WELCOME), so the
/// daemon commands, records and counts saturation against the limit the rig really
/// applies; on the simulated rig the daemon's.
pub fn run_force_limit(remote: Option<&RemotePlant>, daemon: Option<[f64; 2]>) -> Option<[f64; 2]> {
    match (remote, daemon) {
        (Some(p), Some(daemon)) => Some(p.terms().force_limit_n(daemon)),
        (Some(p), None) => Some(p.terms().rig_force_limit_n),
        (None, daemon) => daemon,
    }
}

impl From<SimulatedCkcm> for RigPlant {
    fn from(p: SimulatedCkcm) -> Self {
        RigPlant::Simulated(p)
    }
}

macro_rules! delegate {
    ($self:ident, $p:ident => $e:expr) => {
        match $self {
            RigPlant::Simulated($p) => $e,
            RigPlant::Remote($p) => $e,
        }
    };
}

impl Plant<2> for RigPlant {
    fn start_at_rest(&mut self, q: &SVector<f64, 2>) -> Result<(), PlantError> {
        delegate!(self, p => p.start_at_rest(q))
    }
    #[inline]
    fn apply_force(&mut self, force: &SVector<f64, 2>) {
        delegate!(self, p => p.apply_force(force))
    }
    #[inline]
    fn advance(&mut self, dt_s: f64) -> Result<(), PlantError> {
        delegate!(self, p => p.advance(dt_s))
    }
    #[inline]
    fn measure(&mut self) -> Measurement<2> {
        delegate!(self, p => p.measure())
    }
    fn measures_velocity(&self) -> bool {
        delegate!(self, p => p.measures_velocity())
    }
    #[inline]
    fn lumped_dynamics(&self, mbar: &SVector<f64, 2>) -> Option<SVector<f64, 2>> {
        delegate!(self, p => p.lumped_dynamics(mbar))
    }
    fn time_s(&self) -> f64 {
        delegate!(self, p => p.time_s())
    }
    #[inline]
    fn link_tick(&self) -> Option<LinkTick> {
        delegate!(self, p => p.link_tick())
    }
    #[inline]
    fn sample_interval_s(&self) -> Option<f64> {
        delegate!(self, p => p.sample_interval_s())
    }
    #[inline]
    fn applied_force(&self) -> Option<SVector<f64, 2>> {
        delegate!(self, p => p.applied_force())
    }
}

/// A ready-to-run engine of `recipe` on the rig's plant: the `remote` rig's (whose START
/// happens when the engine puts it at rest), or else the recipe's simulation in the run
/// thread. Built by the recipe's one builder, as a replay or a sweep point builds its;
/// a custom law's module instantiated by `laws`.
pub fn rig_engine(
    remote: Option<RemotePlant>,
    recipe: &RunRecipe,
    laws: Option<&dyn ckcm_control::ExternalLawSource>,
) -> Result<RigEngine, SetupError> {
    let plant = match remote {
        Some(p) => RigPlant::Remote(p),
        None => RigPlant::Simulated(recipe.simulated_plant()?),
    };
    recipe.engine_over(plant, laws)
}

/// As [`rig_engine`], for a recipe whose trajectory is `streamed`: its reference is fed
/// by `feed` (the run's [`ckcm_engine::setpoint_stream`]).
pub fn rig_streamed_engine(
    remote: Option<RemotePlant>,
    recipe: &RunRecipe,
    feed: ckcm_engine::SetpointFeed,
    laws: Option<&dyn ckcm_control::ExternalLawSource>,
) -> Result<RigStreamedEngine, SetupError> {
    let plant = match remote {
        Some(p) => RigPlant::Remote(p),
        None => RigPlant::Simulated(recipe.simulated_plant()?),
    };
    recipe.streamed_engine_over(plant, feed, laws)
}
