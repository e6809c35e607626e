//! What each received datagram does to the rig (docs/rig-protocol.md §3-§6): the checks'
//! outcome, the handshake and its refusals, START, STOP, RESET, BYE, KEEPALIVE and COMMAND.

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use ckcm_rig_protocol::{
    Command, DecodeError, Hello, LatchReason, MAX_DATAGRAM, MAX_DOF, Message, Mode, NO_SEQUENCE,
    Refusal, RefuseReason, VERSION, Welcome, decode, encode,
};

use super::{Machine, Session, mode_name};
use crate::Vec2;
use crate::rig::RigEvent;
use crate::rig::impair::DelayLine;
use ckcm_plant_interface::Plant;

impl Machine {
    /// Handles one received datagram.
    pub(in crate::rig) fn receive(
        &mut self,
        now: Instant,
        bytes: &[u8],
        from: SocketAddr,
        out: &mut DelayLine,
    ) {
        let (header, message) = match decode(bytes) {
            Ok(decoded) => decoded,
            Err(DecodeError::WrongVersion {
                kind: 1, session, ..
            }) => {
                self.count_malformed();
                self.refuse(now, session, 0, RefuseReason::Version, from, out);
                return;
            }
            Err(_) => {
                self.count_malformed();
                return;
            }
        };
        if let Message::Hello(hello) = message {
            if usize::from(header.dof) != self.options.dof {
                self.refuse(
                    now,
                    header.session,
                    hello.stamp,
                    RefuseReason::Dof,
                    from,
                    out,
                );
            } else {
                self.hello(now, header.session, &hello, from, out);
            }
            self.refresh_counters();
            return;
        }
        let current = self.session.map(|s| s.id);
        let from_daemon = !matches!(
            message,
            Message::Welcome(_) | Message::Refuse(_) | Message::State(_)
        );
        if usize::from(header.dof) != self.options.dof
            || !from_daemon
            || current != Some(header.session)
        {
            self.count_malformed();
            return;
        }
        self.last_heard = now;
        match message {
            Message::Start(start) => self.start(now, start.stamp, &start.q0, out),
            Message::Stop(stamp) => {
                self.set_echo(stamp, now);
                self.stop_run();
                if self.is_lockstep() {
                    self.send_state(now, out);
                }
            }
            Message::Reset(stamp) => {
                self.set_echo(stamp, now);
                self.reset();
                if self.is_lockstep() {
                    self.send_state(now, out);
                }
            }
            Message::Bye(_) => {
                self.stop_run();
                self.session = None;
                self.emit(RigEvent::Closed { bye: true });
            }
            Message::Keepalive(stamp) => self.set_echo(stamp, now),
            Message::Command(command) => self.command(now, &command, out),
            Message::Hello(_) | Message::Welcome(_) | Message::Refuse(_) | Message::State(_) => {}
        }
        self.refresh_counters();
    }

    pub(super) fn set_echo(&mut self, stamp: u64, now: Instant) {
        self.echo = stamp;
        self.echo_at = now;
    }

    fn refuse(
        &mut self,
        now: Instant,
        session: u32,
        echo: u64,
        reason: RefuseReason,
        to: SocketAddr,
        out: &mut DelayLine,
    ) {
        let refusal = Refusal {
            reason,
            rig_version: VERSION,
            echo,
        };
        let mut buf = [0u8; MAX_DATAGRAM];
        let len = encode(
            &Message::Refuse(refusal),
            session,
            self.options.dof,
            &mut buf,
        );
        out.offer(now, &buf[..len], to);
        self.counters.refused += 1;
    }

    fn hello(
        &mut self,
        now: Instant,
        id: u32,
        hello: &Hello,
        from: SocketAddr,
        out: &mut DelayLine,
    ) {
        let limits = &hello.force_limit_n[..self.options.dof];
        let reason = if !self.options.modes.supports(hello.mode) {
            Some(RefuseReason::Mode)
        } else if !(self.options.period_range_ns[0]..=self.options.period_range_ns[1])
            .contains(&hello.period_ns)
        {
            Some(RefuseReason::Period)
        } else if !limits.iter().all(|l| l.is_finite() && *l > 0.0) {
            Some(RefuseReason::ForceLimit)
        } else if hello.max_missed_in_row == 0 {
            Some(RefuseReason::Other)
        } else if self.active && self.session.is_some_and(|s| s.id != id) {
            Some(RefuseReason::Busy)
        } else {
            None
        };
        if let Some(reason) = reason {
            self.refuse(now, id, hello.stamp, reason, from, out);
            return;
        }
        self.set_echo(hello.stamp, now);
        self.last_heard = now;
        let session = match self.session {
            Some(s) if s.id == id => s,
            _ => {
                let s = Session {
                    id,
                    peer: from,
                    mode: hello.mode,
                    max_missed_in_row: hello
                        .max_missed_in_row
                        .min(self.options.max_missed_in_row_cap),
                    period_ns: hello.period_ns,
                    period: Duration::from_nanos(u64::from(hello.period_ns)),
                    dt_s: f64::from(hello.period_ns) / 1e9,
                };
                self.session = Some(s);
                self.active = false;
                self.next_seq = 0;
                self.kept_len = 0;
                self.malformed_in_session = 0;
                self.next_deadline = now + s.period;
                self.counters.sessions += 1;
                self.emit(RigEvent::Session {
                    session: id,
                    peer: from,
                    mode: s.mode,
                    period_ns: s.period_ns,
                    max_missed_in_row: s.max_missed_in_row,
                });
                tracing::info!(session = id, %from, mode = mode_name(s.mode), period_ns = s.period_ns, "session opened");
                s
            }
        };
        let welcome = Welcome {
            modes: self.options.modes.bits(),
            capabilities: u8::from(self.plant.measures_velocity()),
            max_missed_in_row: session.max_missed_in_row,
            period_ns: session.period_ns,
            echo: hello.stamp,
            force_limit_n: {
                let mut l = [0.0; MAX_DOF];
                l[..2].copy_from_slice(&self.options.force_limit_n);
                l
            },
        };
        let mut buf = [0u8; MAX_DATAGRAM];
        let len = encode(&Message::Welcome(welcome), id, self.options.dof, &mut buf);
        out.offer(now, &buf[..len], session.peer);
        if session.mode == Mode::Lockstep && self.kept_len == 0 {
            self.send_state(now, out);
        }
    }

    fn start(&mut self, now: Instant, stamp: u64, q0: &[f64; MAX_DOF], out: &mut DelayLine) {
        let Some(session) = self.session else { return };
        if self.latch != LatchReason::None {
            self.send_state(now, out);
            return;
        }
        if self.active {
            self.counters.duplicates += 1;
            if session.mode == Mode::Lockstep {
                self.resend_kept(now, out);
            }
            return;
        }
        self.set_echo(stamp, now);
        self.first_start.get_or_insert(now);
        self.next_seq = 0;
        self.misses_in_row = 0;
        self.missed_in_run = 0;
        self.late_in_run = 0;
        self.pending = None;
        self.answered = NO_SEQUENCE;
        self.force = Vec2::zeros();
        self.holding_command = false;
        self.last_command = now;
        self.last_applied = now;
        self.periods_since_applied = 0;
        if self.plant.start_at_rest(&Vec2::new(q0[0], q0[1])).is_err() {
            tracing::warn!(q0 = ?&q0[..2], "START: the plant cannot rest there; latched FAULT");
            self.latch(LatchReason::Fault, now);
            self.send_state(now, out);
            return;
        }
        self.active = true;
        self.measure();
        self.emit(RigEvent::Start {
            session: session.id,
        });
        self.next_deadline = now + session.period;
        self.send_state(now, out);
    }

    fn stop_run(&mut self) {
        if self.active {
            self.active = false;
            self.emit(RigEvent::Stop);
        }
        self.pending = None;
        self.force = Vec2::zeros();
        self.holding_command = false;
        self.answered = NO_SEQUENCE;
    }

    fn reset(&mut self) {
        if self.latch == LatchReason::None || (self.latch == LatchReason::Estop && self.estop) {
            return;
        }
        self.latch = LatchReason::None;
        self.misses_in_row = 0;
        self.emit(RigEvent::Reset);
    }

    fn command(&mut self, now: Instant, command: &Command, out: &mut DelayLine) {
        let Some(session) = self.session else { return };
        self.last_command = now;
        let last = self.last_sent();
        if !self.active {
            self.counters.late_total += 1;
            self.late_in_run = self.late_in_run.saturating_add(1);
            if session.mode == Mode::Lockstep {
                self.resend_kept(now, out);
            }
            return;
        }
        let seq = command.state_sequence;
        if Some(seq) == last {
            if session.mode == Mode::Lockstep {
                self.apply(command, now, now);
                self.step_plant(session.dt_s, now);
                self.send_state(now, out);
            } else {
                match self.pending {
                    None => self.pending = Some((*command, now)),
                    Some((kept, _)) => {
                        self.counters.duplicates += 1;
                        if command.stamp > kept.stamp {
                            self.pending = Some((*command, now));
                        }
                    }
                }
            }
        } else if session.mode == Mode::Lockstep
            && last.is_some_and(|l| seq.checked_add(1) == Some(l))
        {
            self.counters.duplicates += 1;
            self.resend_kept(now, out);
        } else if session.mode == Mode::RigClocked && last.is_some_and(|l| seq > l) {
            self.count_malformed();
        } else {
            self.counters.late_total += 1;
            self.late_in_run = self.late_in_run.saturating_add(1);
        }
    }
}
