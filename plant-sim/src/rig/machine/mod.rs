//! The rig's state machine of docs/rig-protocol.md §4-§6: what each received datagram and
//! each period boundary does to the session, the run, the latch and the simulated plant,
//! and the STATE it sends. No socket and no clock reads here: the caller passes `now` and
//! the delay line the replies go out through.

use ckcm_control::FieldErrors;

use std::net::SocketAddr;
use std::sync::mpsc::SyncSender;
use std::time::{Duration, Instant};

use ckcm_rig_protocol::{
    Command, CommandMode, LatchReason, MAX_DATAGRAM, MAX_DOF, Message, Mode, NO_SEQUENCE, State,
    Status, encode,
};

mod receive;

use super::impair::DelayLine;
use super::{RigCounters, RigEvent, RigOptions};
use crate::sim::SimulatedCkcm;
use crate::{Vec2, kinematics::Kinematics};
use ckcm_plant_interface::Plant;

/// Most overdue period boundaries run back to back (each with its STATE) after the loop
/// fell behind; the delay line holds 64 datagrams.
const MAX_CATCH_UP: u64 = 32;

/// The paper's trajectory centre, where the idle plant rests before its first START.
const IDLE_REST_XY: (f64, f64) = (0.3683, -0.4183);

/// An open session: what the daemon's HELLO asked and the rig granted.
#[derive(Clone, Copy, Debug)]
struct Session {
    id: u32,
    peer: SocketAddr,
    mode: Mode,
    max_missed_in_row: u16,
    period_ns: u32,
    period: Duration,
    /// The plant's step, s: `period_ns / 1e9`, correctly rounded (so 999 900 ns is the
    /// f64 0.0009999 exactly).
    dt_s: f64,
}

/// The rig: session, run, latch and plant.
pub(super) struct Machine {
    options: RigOptions,
    plant: SimulatedCkcm,
    origin: Instant,
    events: Option<SyncSender<RigEvent>>,
    session: Option<Session>,
    active: bool,
    latch: LatchReason,
    estop: bool,
    /// The sequence of the next STATE.
    next_seq: u64,
    /// The kept last STATE datagram (lockstep resends it unchanged).
    kept: [u8; MAX_DATAGRAM],
    kept_len: usize,
    q: [f64; MAX_DOF],
    q_dot: [f64; MAX_DOF],
    velocity_valid: bool,
    /// The force applied over the last period, N (already clipped).
    force: Vec2,
    holding_command: bool,
    /// Rig-clocked: the command kept for the period, and when it arrived.
    pending: Option<(Command, Instant)>,
    answered: u64,
    misses_in_row: u16,
    missed_in_run: u32,
    late_in_run: u32,
    malformed_in_session: u32,
    echo: u64,
    echo_at: Instant,
    last_heard: Instant,
    last_command: Instant,
    last_applied: Instant,
    periods_since_applied: u64,
    next_deadline: Instant,
    first_start: Option<Instant>,
    pub(super) counters: RigCounters,
}

fn mode_name(mode: Mode) -> &'static str {
    match mode {
        Mode::RigClocked => "rig-clocked",
        Mode::Lockstep => "lockstep",
    }
}

impl Machine {
    pub(super) fn new(
        options: RigOptions,
        events: Option<SyncSender<RigEvent>>,
        now: Instant,
    ) -> Result<Self, FieldErrors> {
        let mut plant = SimulatedCkcm::new(options.sim)?;
        let kinematics = Kinematics::new(options.sim.model.d_m, options.sim.legs);
        let rest = kinematics.inverse(&Vec2::new(IDLE_REST_XY.0, IDLE_REST_XY.1));
        // Only where the configured geometry has no such point does the plant stay at q = 0.
        let _ = plant.start_at_rest(&rest);
        let mut machine = Machine {
            options,
            plant,
            origin: now,
            events,
            session: None,
            active: false,
            latch: LatchReason::None,
            estop: false,
            next_seq: 0,
            kept: [0; MAX_DATAGRAM],
            kept_len: 0,
            q: [0.0; MAX_DOF],
            q_dot: [f64::NAN; MAX_DOF],
            velocity_valid: false,
            force: Vec2::zeros(),
            holding_command: false,
            pending: None,
            answered: NO_SEQUENCE,
            misses_in_row: 0,
            missed_in_run: 0,
            late_in_run: 0,
            malformed_in_session: 0,
            echo: 0,
            echo_at: now,
            last_heard: now,
            last_command: now,
            last_applied: now,
            periods_since_applied: 0,
            next_deadline: now,
            first_start: None,
            counters: RigCounters {
                state: "unconnected",
                ..RigCounters::default()
            },
        };
        machine.measure();
        Ok(machine)
    }

    /// When the first START arrived (the fault plan's times count from it).
    pub(super) fn first_start(&self) -> Option<Instant> {
        self.first_start
    }

    /// The next period boundary, for a rig-clocked session.
    pub(super) fn next_deadline(&self) -> Option<Instant> {
        match self.session {
            Some(s) if s.mode == Mode::RigClocked => Some(self.next_deadline),
            _ => None,
        }
    }

    pub(super) fn emit(&self, event: RigEvent) {
        if let Some(tx) = &self.events {
            let _ = tx.try_send(event);
        }
    }

    fn measure(&mut self) {
        let m = self.plant.measure();
        self.q[..2].copy_from_slice(m.q.as_slice());
        match m.q_dot {
            Some(v) => {
                self.q_dot[..2].copy_from_slice(v.as_slice());
                self.velocity_valid = true;
            }
            None => {
                self.q_dot = [f64::NAN; MAX_DOF];
                self.velocity_valid = false;
            }
        }
    }

    fn refresh_counters(&mut self) {
        let c = &mut self.counters;
        c.latched = self.latch != LatchReason::None;
        c.latch_reason = self.latch as u8;
        c.state = match (self.session.is_some(), c.latched, self.active) {
            (false, _, _) => "unconnected",
            (true, true, _) => "latched",
            (true, false, true) => "active",
            (true, false, false) => "idle",
        };
    }

    fn status(&self) -> Status {
        let mut bits = 0;
        if self.estop {
            bits |= Status::ESTOP;
        }
        if self.latch == LatchReason::Fault {
            bits |= Status::FAULT;
        }
        if !self.active || self.holding_command {
            bits |= Status::HOLDING;
        }
        if self.latch != LatchReason::None {
            bits |= Status::LATCHED;
        }
        if self.active {
            bits |= Status::ACTIVE;
        }
        if self.velocity_valid {
            bits |= Status::VELOCITY_VALID;
        }
        Status(bits)
    }

    /// Builds, keeps and sends the next STATE, sampled now.
    fn send_state(&mut self, now: Instant, out: &mut DelayLine) {
        self.send_state_sampled(now, now, out);
    }

    /// Builds, keeps and sends the next STATE, its plant sampled at `sampled` (a period
    /// boundary the loop may have woken a little after: the rig time is the boundary's,
    /// so a daemon's Δ rig time is the simulated plant's step, not the loop's jitter).
    fn send_state_sampled(&mut self, now: Instant, sampled: Instant, out: &mut DelayLine) {
        let Some(session) = self.session else {
            return;
        };
        let mut force = [0.0; MAX_DOF];
        force[..2].copy_from_slice(self.force.as_slice());
        // At the sending itself: `now` was read before this period's plant step.
        let hold = self.echo_at.elapsed().as_nanos();
        let state = State {
            sequence: self.next_seq,
            rig_time_ns: sampled.saturating_duration_since(self.origin).as_nanos() as u64,
            answered_sequence: self.answered,
            echo: self.echo,
            echo_hold_ns: u32::try_from(hold).unwrap_or(u32::MAX),
            status: self.status(),
            misses_in_row: self.misses_in_row,
            missed_total: self.missed_in_run,
            late_total: self.late_in_run,
            malformed_total: self.malformed_in_session,
            latch_reason: self.latch,
            q: self.q,
            q_dot: self.q_dot,
            force,
        };
        self.next_seq += 1;
        self.kept_len = encode(
            &Message::State(state),
            session.id,
            self.options.dof,
            &mut self.kept,
        );
        out.offer(now, &self.kept[..self.kept_len], session.peer);
        self.counters.states_sent += 1;
    }

    fn resend_kept(&mut self, now: Instant, out: &mut DelayLine) {
        if let (Some(session), true) = (self.session, self.kept_len > 0) {
            out.offer(now, &self.kept[..self.kept_len], session.peer);
            self.counters.states_sent += 1;
        }
    }

    /// The sequence of the last STATE sent.
    fn last_sent(&self) -> Option<u64> {
        self.next_seq.checked_sub(1)
    }

    fn is_lockstep(&self) -> bool {
        self.session.is_some_and(|s| s.mode == Mode::Lockstep)
    }

    fn count_malformed(&mut self) {
        self.counters.malformed_total += 1;
        if self.session.is_some() {
            self.malformed_in_session = self.malformed_in_session.saturating_add(1);
        }
    }

    fn latch(&mut self, reason: LatchReason, now: Instant) {
        self.latch = reason;
        self.active = false;
        self.pending = None;
        self.force = Vec2::zeros();
        self.holding_command = false;
        let latch_time_s = now
            .saturating_duration_since(self.last_applied)
            .as_secs_f64();
        self.counters.latch_after_periods = self.periods_since_applied;
        self.counters.latch_time_s = latch_time_s;
        self.emit(RigEvent::Latched {
            reason,
            after_periods: self.periods_since_applied,
            latch_time_s,
        });
        self.refresh_counters();
    }

    /// Whether the e-stop is pressed.
    pub(super) fn estop_pressed(&self) -> bool {
        self.estop
    }

    /// Presses or releases the rig's e-stop.
    pub(super) fn set_estop(&mut self, pressed: bool, now: Instant, out: &mut DelayLine) {
        self.estop = pressed;
        if pressed && self.latch != LatchReason::Estop {
            self.latch(LatchReason::Estop, now);
            if self.is_lockstep() {
                self.send_state(now, out);
            }
        }
    }

    fn clip(&self, force: &[f64; MAX_DOF]) -> Vec2 {
        let lim = self.options.force_limit_n;
        Vec2::new(
            force[0].clamp(-lim[0], lim[0]),
            force[1].clamp(-lim[1], lim[1]),
        )
    }

    /// The force a command asks for (clipped), and whether it is a hold.
    fn command_force(&self, command: &Command) -> (Vec2, bool) {
        match command.mode {
            CommandMode::Force => (self.clip(&command.force), false),
            // The simulator's "brakes": the force that balances gravity where the plant is.
            CommandMode::Hold => {
                let g = self.plant.true_model().gravity(&self.plant.state().q);
                (self.clip(&[g.x, g.y, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), true)
            }
            CommandMode::Zero => (Vec2::zeros(), false),
        }
    }

    /// One plant period under `self.force`, then a fresh measurement; a plant error
    /// latches FAULT.
    fn step_plant(&mut self, dt_s: f64, now: Instant) {
        self.plant.apply_force(&self.force);
        if self.plant.advance(dt_s).is_err() {
            self.latch(LatchReason::Fault, now);
        }
        self.measure();
    }

    /// Takes `command` as this period's: its force, the echo, the counters.
    fn apply(&mut self, command: &Command, arrived: Instant, now: Instant) {
        let (force, hold) = self.command_force(command);
        self.force = force;
        self.holding_command = hold;
        self.answered = command.state_sequence;
        self.misses_in_row = 0;
        self.set_echo(command.stamp, arrived);
        self.counters.commands_applied += 1;
        self.periods_since_applied = 0;
        self.last_applied = now;
    }

    /// Rig-clocked: runs every period boundary that is due (§5). A loop that fell behind
    /// (a loaded machine) runs the overdue boundaries back to back, each a STATE, so the
    /// miss rule counts exactly; beyond [`MAX_CATCH_UP`] of them (a stall) the rest count
    /// as misses without STATEs, and a command kept from before them is late.
    pub(super) fn tick_if_due(&mut self, now: Instant, out: &mut DelayLine) {
        let Some(session) = self.session else { return };
        if session.mode != Mode::RigClocked || now < self.next_deadline {
            return;
        }
        let behind = now.duration_since(self.next_deadline).as_nanos() / session.period.as_nanos();
        let bulk = u64::try_from(behind)
            .unwrap_or(u64::MAX)
            .saturating_sub(MAX_CATCH_UP - 1);
        if bulk > 0 {
            self.next_deadline += session.period * u32::try_from(bulk).unwrap_or(u32::MAX);
            if self.active {
                if self.pending.take().is_some() {
                    self.counters.late_total += 1;
                    self.late_in_run = self.late_in_run.saturating_add(1);
                }
                self.count_misses(bulk);
            }
        }
        while now >= self.next_deadline {
            let boundary = self.next_deadline;
            self.next_deadline += session.period;
            self.period_boundary(&session, now, boundary, out);
        }
        self.refresh_counters();
    }

    fn period_boundary(
        &mut self,
        session: &Session,
        now: Instant,
        boundary: Instant,
        out: &mut DelayLine,
    ) {
        if self.active {
            if let Some((command, arrived)) = self.pending.take() {
                self.apply(&command, arrived, now);
            } else {
                self.answered = NO_SEQUENCE;
                self.count_misses(1);
            }
            if self.misses_in_row >= session.max_missed_in_row {
                self.latch(LatchReason::MissedCommands, now);
            } else {
                self.step_plant(session.dt_s, now);
            }
        } else {
            self.answered = NO_SEQUENCE;
        }
        self.send_state_sampled(now, boundary, out);
    }

    fn count_misses(&mut self, n: u64) {
        let n16 = u16::try_from(n).unwrap_or(u16::MAX);
        self.misses_in_row = self.misses_in_row.saturating_add(n16);
        self.missed_in_run = self
            .missed_in_run
            .saturating_add(u32::try_from(n).unwrap_or(u32::MAX));
        self.counters.missed_total += n;
        self.periods_since_applied += n;
    }

    /// The session timeout (§4) and the lockstep liveness latch (§6).
    pub(super) fn check_timeouts(&mut self, now: Instant, out: &mut DelayLine) {
        let Some(session) = self.session else { return };
        if self.active {
            if session.mode == Mode::Lockstep
                && now.saturating_duration_since(self.last_command) > self.options.lockstep_liveness
            {
                self.latch(LatchReason::MissedCommands, now);
                self.send_state(now, out);
            }
        } else if now.saturating_duration_since(self.last_heard) > self.options.session_timeout {
            tracing::info!(session = session.id, "session timed out");
            self.session = None;
            self.emit(RigEvent::Closed { bye: false });
        }
        self.refresh_counters();
    }
}
