//! `RemotePlant`: the engine's [`Plant`] over a rig link. START and STATE 0 at the start;
//! per tick one COMMAND answering the STATE the tick used and the next STATE by the
//! rules of docs/rig-protocol.md §5 (rig-clocked: a deadline 1.5 periods after the last
//! arrival, drain, keep the newest, a missing state reuses the last) or §6 (lockstep:
//! resend until STATE k + 1, a timeout ends the link). The rig's e-stop, fault and latch
//! end the run. Fixed buffers, no allocation per tick. Dropping it sends STOP and gives
//! the session back to its rig's link.

use std::sync::Arc;
use std::time::{Duration, Instant};

use ckcm_plant_interface::{LinkTick, Measurement, Plant, PlantError};
use ckcm_rig_protocol::{
    Command, CommandMode, MAX_DOF, Message, Mode, NO_SEQUENCE, Start, State, Status,
};
use nalgebra::SVector;

use super::session::{DOF, Session, Terms};
use super::stats::LinkStats;
use super::{Shared, Timeouts};
use crate::outcome::{LinkMode, LinkSummary};

/// The engine's plant on a remote rig.
pub struct RemotePlant {
    session: Option<Session>,
    shared: Arc<Shared>,
    timeouts: Timeouts,
    period: Duration,
    force: [f64; MAX_DOF],
    last: State,
    /// When the last used STATE arrived (rig-clocked: the next deadline is 1.5 periods on).
    wait_from: Instant,
    last_echo: u64,
    missing_in_row: u32,
    tick: LinkTick,
    /// Arrival of the last used STATE minus the one before, ns (rig-clocked pacing).
    interarrival_ns: Option<u64>,
    /// Rig time of the used STATE minus the one before, ns (rig-clocked; the TDE laws'
    /// interval). Integer ns from the rig's own clock: never a cross-host difference.
    sample_interval_ns: Option<u64>,
    stats: LinkStats,
    time_s: f64,
    /// Set when the link or the rig ended the run: the rig is FAULTED until ResetRig.
    failed: bool,
    /// The session's drop counts when the run began (the run reports its own).
    malformed_at_start: crate::outcome::MalformedCounts,
    /// Rig-clocked: START again at this q0 in the first `advance` (see `start_at_rest`).
    restart_q0: Option<[f64; MAX_DOF]>,
    /// What the session's WELCOME agreed.
    terms: Terms,
    /// Whether the last `advance` took a new STATE (its `force` is what the rig applied).
    answered: bool,
}

impl RemotePlant {
    /// A plant on `session` at control period `period_s`, its link's rules in
    /// `timeouts`; `shared` gets the session back when the plant is dropped.
    pub(super) fn new(
        session: Session,
        shared: Arc<Shared>,
        timeouts: Timeouts,
        period_s: f64,
        terms: Terms,
    ) -> Self {
        let mode = match session.mode {
            Mode::RigClocked => LinkMode::RigClocked,
            Mode::Lockstep => LinkMode::Lockstep,
        };
        let malformed_at_start = session.malformed;
        RemotePlant {
            session: Some(session),
            shared,
            timeouts,
            period: Duration::from_secs_f64(period_s),
            force: [0.0; MAX_DOF],
            last: empty_state(),
            wait_from: Instant::now(),
            last_echo: 0,
            missing_in_row: 0,
            tick: LinkTick {
                rtt_s: f64::NAN,
                state_missing: false,
                rig_time_s: f64::NAN,
                rig_force_n: [f64::NAN; 2],
            },
            interarrival_ns: None,
            sample_interval_ns: None,
            stats: LinkStats::new(mode),
            time_s: 0.0,
            failed: false,
            malformed_at_start,
            restart_q0: None,
            terms,
            answered: false,
        }
    }

    /// What the session's WELCOME agreed.
    pub fn terms(&self) -> Terms {
        self.terms
    }

    /// The session's terms as a run with `controller` uses them, for its manifest: the
    /// laws use the rig's velocities only if it measures them and the controller asks
    /// for measured ones; else the backward difference.
    pub fn link_terms(
        &self,
        controller: &ckcm_control::ControllerConfig,
    ) -> ckcm_recording::LinkTerms {
        use ckcm_control::params::VelocitySource;
        let t = self.terms;
        ckcm_recording::LinkTerms {
            mode: match self.rig_clocked() {
                true => LinkMode::RigClocked,
                false => LinkMode::Lockstep,
            },
            period_ns: t.period_ns,
            max_missed_in_row: t.max_missed_in_row,
            rig_force_limit_n: t.rig_force_limit_n,
            rig_measures_velocity: t.measures_velocity,
            velocity_source: match (controller.velocity, t.measures_velocity) {
                (VelocitySource::Measured, true) => VelocitySource::Measured,
                _ => VelocitySource::Difference,
            },
        }
    }

    /// Whether the rig keeps time (a rig-clocked link paces the run).
    pub fn rig_clocked(&self) -> bool {
        self.session
            .as_ref()
            .is_some_and(|s| s.mode == Mode::RigClocked)
    }

    /// The last STATE's inter-arrival, ns (rig-clocked; `None` on a missing state).
    pub fn interarrival_ns(&self) -> Option<u64> {
        self.interarrival_ns
    }

    /// The statistics so far (percentiles computed: call it rarely).
    pub fn summary(&self) -> LinkSummary {
        let mut s = self.stats.summary();
        if let Some(session) = &self.session {
            let (now, then) = (session.malformed, self.malformed_at_start);
            s.counters.malformed = now - then;
        }
        s
    }

    fn session(&mut self) -> &mut Session {
        self.session
            .as_mut()
            .expect("the session is held until drop")
    }

    /// Ends the run on a STATE that says so: e-stop, fault, or a latch.
    fn check_status(&mut self, state: &State) -> Result<(), PlantError> {
        let rig_time_s = state.rig_time_ns as f64 * 1e-9;
        let status = state.status;
        let error = if status.has(Status::ESTOP) {
            PlantError::RigEstop { rig_time_s }
        } else if status.has(Status::FAULT) {
            PlantError::RigFault { rig_time_s }
        } else if status.has(Status::LATCHED) {
            PlantError::LinkLost {
                time_s: self.time_s,
                missing: self.missing_in_row,
                rig_latched: true,
            }
        } else {
            return Ok(());
        };
        self.failed = true;
        Err(error)
    }

    /// Uses `state` (arrived at `at`) as this tick's.
    fn take_state(&mut self, state: State, at: Instant, answered: u64) {
        let session = self.session.as_ref().expect("held");
        let arrival = session.stamp_of(at);
        let rtt_s = if state.echo != self.last_echo && state.echo != 0 {
            self.last_echo = state.echo;
            let ns = arrival
                .saturating_sub(state.echo)
                .saturating_sub(u64::from(state.echo_hold_ns));
            self.stats.record_rtt(ns);
            ns as f64 * 1e-9
        } else {
            f64::NAN
        };
        // START's STATE 0 answers no command: it is not a tick of the success rate.
        if answered != NO_SEQUENCE {
            self.stats.record_tick(state.answered_sequence == answered);
        }
        self.stats.record_rig(&state);
        self.stats.counters.states_received += 1;
        if state.sequence > self.last.sequence.wrapping_add(1)
            && self.stats.counters.states_received > 1
        {
            self.stats.counters.lost += state.sequence - self.last.sequence - 1;
        }
        self.interarrival_ns = Some(at.saturating_duration_since(self.wait_from).as_nanos() as u64);
        self.sample_interval_ns = (self.rig_clocked() && self.stats.counters.states_received > 1)
            .then(|| state.rig_time_ns.saturating_sub(self.last.rig_time_ns));
        self.wait_from = at;
        self.missing_in_row = 0;
        self.last = state;
        let mut rig_force_n = [0.0; 2];
        rig_force_n.copy_from_slice(&state.force[..DOF]);
        self.answered = true;
        self.tick = LinkTick {
            rtt_s,
            state_missing: false,
            rig_time_s: state.rig_time_ns as f64 * 1e-9,
            rig_force_n,
        };
    }

    fn send_command(&mut self) {
        let stamp = self.session().stamp();
        let command = Command {
            state_sequence: self.last.sequence,
            stamp,
            mode: CommandMode::Force,
            force: self.force,
        };
        self.session().send(&Message::Command(command));
    }

    /// §5: the next STATE by 1.5 periods after the last arrival, the newest of those
    /// queued; none is a missing state.
    fn advance_rig_clocked(&mut self) -> Result<(), PlantError> {
        let answered = self.last.sequence;
        self.send_command();
        let deadline = self.wait_from + self.period.mul_f64(1.5);
        let mut newest: Option<(State, Instant)> = None;
        while newest.is_none() {
            let Some((message, at)) = self.session().recv_until(deadline) else {
                break;
            };
            self.sort_state(message, at, &mut newest);
        }
        // Drain what is queued (also when the wait found nothing: a read timeout is
        // counted in scheduler ticks, so the wait may have ended late with STATEs queued).
        while let Some((message, at)) = self.session().try_recv() {
            self.sort_state(message, at, &mut newest);
        }
        match newest {
            Some((state, at)) => {
                self.take_state(state, at, answered);
                self.check_status(&state)
            }
            None => self.missing(Instant::now()),
        }
    }

    /// Keeps `message` in `newest` if it is a STATE newer than every one seen; counts
    /// duplicates and reordered ones.
    fn sort_state(&mut self, message: Message, at: Instant, newest: &mut Option<(State, Instant)>) {
        let Message::State(state) = message else {
            self.session().malformed.stale += 1;
            return;
        };
        if !of_a_run(&state) {
            self.session().malformed.stale += 1;
            return;
        }
        let floor = newest.map_or(self.last.sequence, |(s, _)| s.sequence);
        if state.sequence > floor {
            *newest = Some((state, at));
        } else if state.sequence == floor {
            self.stats.counters.duplicates += 1;
        } else {
            self.stats.counters.reordered += 1;
        }
    }

    /// No STATE by the deadline: the wait ended at `ended`, the next one counts from it.
    fn missing(&mut self, ended: Instant) -> Result<(), PlantError> {
        self.stats.counters.missing_states += 1;
        self.stats.record_tick(false);
        self.missing_in_row += 1;
        self.wait_from = ended;
        self.interarrival_ns = None;
        self.sample_interval_ns = None;
        self.tick.state_missing = true;
        self.tick.rtt_s = f64::NAN;
        self.tick.rig_force_n = [f64::NAN; 2];
        if self.missing_in_row >= u32::from(self.timeouts.max_missed) {
            self.failed = true;
            return Err(PlantError::LinkLost {
                time_s: self.time_s,
                missing: self.missing_in_row,
                rig_latched: false,
            });
        }
        Ok(())
    }

    /// §6: COMMAND k again every retry until STATE k + 1; the timeout ends the link.
    fn advance_lockstep(&mut self) -> Result<(), PlantError> {
        let answered = self.last.sequence;
        let give_up = Instant::now() + self.timeouts.lockstep_timeout;
        loop {
            self.send_command();
            let retry = (Instant::now() + self.timeouts.lockstep_retry).min(give_up);
            while let Some((message, at)) = self.session().recv_until(retry) {
                let Message::State(state) = message else {
                    self.session().malformed.stale += 1;
                    continue;
                };
                if !of_a_run(&state) {
                    self.session().malformed.stale += 1;
                    continue;
                }
                // STATE k + 1 answers COMMAND k; a higher sequence (a rig that skipped
                // numbers) answers it too, the skipped ones counted lost (§6).
                if state.sequence > answered {
                    self.take_state(state, at, answered);
                    return self.check_status(&state);
                } else if state.sequence == answered {
                    self.stats.counters.duplicates += 1;
                } else {
                    self.stats.counters.reordered += 1;
                }
            }
            if Instant::now() >= give_up {
                self.stats.counters.missing_states += 1;
                self.tick.state_missing = true;
                self.tick.rig_force_n = [f64::NAN; 2];
                self.failed = true;
                return Err(PlantError::LinkLost {
                    time_s: self.time_s,
                    missing: 1,
                    rig_latched: false,
                });
            }
            self.stats.counters.resent_commands += 1;
        }
    }

    /// START at `q0` and STATE 0 with ACTIVE, START resent every retry, within the
    /// lockstep timeout.
    fn start(&mut self, q0: [f64; MAX_DOF]) -> Result<(), PlantError> {
        let timeouts = self.timeouts;
        let give_up = Instant::now() + timeouts.lockstep_timeout;
        loop {
            let stamp = self.session().stamp();
            self.session().send(&Message::Start(Start { stamp, q0 }));
            let retry = (Instant::now() + timeouts.lockstep_retry).min(give_up);
            while let Some((message, at)) = self.session().recv_until(retry) {
                let Message::State(state) = message else {
                    continue;
                };
                if state.status.has(Status::LATCHED) {
                    return Err(PlantError::RigStart {
                        reason: "the rig is latched (its STATE has LATCHED); ResetRig first",
                    });
                }
                if state.status.has(Status::ACTIVE) {
                    self.wait_from = at;
                    self.take_state(state, at, NO_SEQUENCE);
                    self.sample_interval_ns = None;
                    self.stats.counters.lost = 0;
                    self.time_s = 0.0;
                    return self.check_status(&state);
                }
            }
            if Instant::now() >= give_up {
                return Err(PlantError::RigStart {
                    reason: "no STATE 0 (ACTIVE) within lockstep_timeout_ms of START",
                });
            }
        }
    }
}

impl Plant<2> for RemotePlant {
    /// START and STATE 0 (a rig that cannot start fails StartRun here). A rig-clocked
    /// rig is then stopped again and started for real by the run thread's first
    /// `advance`: between here and the first tick (recording created, threads started)
    /// more than N periods may pass, which a started rig counts as misses and latches on.
    fn start_at_rest(&mut self, q: &SVector<f64, 2>) -> Result<(), PlantError> {
        let mut q0 = [0.0; MAX_DOF];
        q0[..DOF].copy_from_slice(q.as_slice());
        self.start(q0)?;
        if self.rig_clocked() {
            let timeouts = self.timeouts;
            if stop_rig(self.session(), &timeouts).is_none() {
                self.failed = true;
                return Err(PlantError::RigStart {
                    reason: "no STATE (IDLE) within lockstep_timeout_ms of STOP after START",
                });
            }
            self.restart_q0 = Some(q0);
        }
        Ok(())
    }

    fn apply_force(&mut self, force: &SVector<f64, 2>) {
        self.force[..DOF].copy_from_slice(force.as_slice());
    }

    fn advance(&mut self, dt_s: f64) -> Result<(), PlantError> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(PlantError::InvalidStep { dt_s });
        }
        if self.force[..DOF].iter().any(|f| !f.is_finite()) {
            return Err(PlantError::NonFinite {
                time_s: self.time_s,
            });
        }
        // The rig-clocked START for real, in the run thread (see `start_at_rest`); the
        // first tick's command answers its STATE 0.
        if let Some(q0) = self.restart_q0.take() {
            self.start(q0)?;
        }
        self.answered = false;
        let result = match self.rig_clocked() {
            true => self.advance_rig_clocked(),
            false => self.advance_lockstep(),
        };
        self.time_s += dt_s;
        result
    }

    fn measure(&mut self) -> Measurement<2> {
        let q = SVector::<f64, 2>::new(self.last.q[0], self.last.q[1]);
        let q_dot = self
            .last
            .status
            .has(Status::VELOCITY_VALID)
            .then(|| SVector::<f64, 2>::new(self.last.q_dot[0], self.last.q_dot[1]));
        Measurement { q, q_dot }
    }

    fn measures_velocity(&self) -> bool {
        self.session
            .as_ref()
            .is_some_and(Session::rig_measures_velocity)
    }

    /// The force the STATE the last `advance` took says was applied over the period it
    /// closes; `None` after a missing state.
    fn applied_force(&self) -> Option<SVector<f64, 2>> {
        self.answered
            .then(|| SVector::<f64, 2>::new(self.tick.rig_force_n[0], self.tick.rig_force_n[1]))
    }

    fn lumped_dynamics(&self, _mbar: &SVector<f64, 2>) -> Option<SVector<f64, 2>> {
        None
    }

    fn time_s(&self) -> f64 {
        self.time_s
    }

    fn link_tick(&self) -> Option<LinkTick> {
        Some(self.tick)
    }

    /// Rig-clocked: the rig's own period between the used STATE and the one before (a
    /// lost STATE makes it two); lockstep: `None`, the rig moved by exactly the step.
    fn sample_interval_s(&self) -> Option<f64> {
        self.sample_interval_ns.map(|ns| ns as f64 * 1e-9)
    }
}

impl Drop for RemotePlant {
    /// STOP (the safe state), until a STATE says the run is over or the timeout, then the
    /// session goes back to the rig's link.
    fn drop(&mut self) {
        let Some(mut session) = self.session.take() else {
            return;
        };
        let last = stop_rig(&mut session, &self.timeouts);
        while session.try_recv().is_some() {}
        super::give_back(&self.shared, session, last, self.failed);
    }
}

/// STOP, sent again every retry, until a STATE with ACTIVE clear (returned) or the
/// timeout (`None`).
fn stop_rig(session: &mut Session, timeouts: &Timeouts) -> Option<State> {
    let give_up = Instant::now() + timeouts.lockstep_timeout;
    loop {
        let stamp = session.stamp();
        session.send(&Message::Stop(stamp));
        let retry = (Instant::now() + timeouts.lockstep_retry).min(give_up);
        while let Some((message, _)) = session.recv_until(retry) {
            if let Message::State(s) = message
                && !s.status.has(Status::ACTIVE)
            {
                return Some(s);
            }
        }
        if Instant::now() >= give_up {
            return None;
        }
    }
}

/// Whether a STATE belongs to a run: ACTIVE, or the rig's latch, e-stop or fault (which
/// end it). An idle STATE sent before START took effect and still on the way (a delayed
/// link) carries the idle count's higher sequence; taken for the newest, it would make
/// every COMMAND answer a STATE the rig has not sent in this run.
fn of_a_run(state: &State) -> bool {
    state.status.has(Status::ACTIVE)
        || state.status.has(Status::LATCHED)
        || state.status.has(Status::ESTOP)
        || state.status.has(Status::FAULT)
}

fn empty_state() -> State {
    State {
        sequence: 0,
        rig_time_ns: 0,
        answered_sequence: NO_SEQUENCE,
        echo: 0,
        echo_hold_ns: 0,
        status: Status(0),
        misses_in_row: 0,
        missed_total: 0,
        late_total: 0,
        malformed_total: 0,
        latch_reason: ckcm_rig_protocol::LatchReason::None,
        q: [0.0; MAX_DOF],
        q_dot: [0.0; MAX_DOF],
        force: [0.0; MAX_DOF],
    }
}
