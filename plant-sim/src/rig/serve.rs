//! The rig's thread: one UDP socket, the two delay lines of the fault plan, the period
//! clock (absolute deadlines: sleep in the socket's read timeout, then spin the last
//! [`SPIN`]), the injected stall, crash and e-stop. Fixed buffers only.

use std::net::{SocketAddr, UdpSocket};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::SyncSender;
use std::time::{Duration, Instant};

use super::impair::{DelayLine, SLOT_BYTES};
use super::machine::Machine;
use super::{RigCounters, RigEvent, RigOptions, Shared};

/// The last part of a wait spent spinning on a non-blocking socket rather than asleep,
/// so a period boundary is met within microseconds: poll(2)'s timer wakes a normal
/// thread up to its 50 µs timer slack late. (Longer spins cost more than they buy: on
/// 2 cores a rig, a relay and a daemon spinning 200 µs each starved the kernel's packet
/// processing.)
pub const SPIN: Duration = Duration::from_micros(60);
/// Longest sleep, so a stop request is seen promptly.
const MAX_WAIT: Duration = Duration::from_millis(10);

/// Waits on a socket until `wake`, one datagram at most per call. A socket read timeout
/// is counted in scheduler ticks (4 ms at HZ = 250), so a wait with a precise end (a
/// period boundary, a delay-line release) blocks in `poll(2)`, whose timeout is a
/// nanosecond high-resolution timer and which a datagram ends at once, until [`SPIN`]
/// before `wake`, then spins on non-blocking reads (a timer may wake ~50 µs late); a wait
/// without one (lockstep, no session) blocks in the read.
pub struct Waiter {
    nonblocking: bool,
}

impl Default for Waiter {
    fn default() -> Self {
        Waiter::new()
    }
}

impl Waiter {
    /// A waiter for a socket in blocking mode.
    pub fn new() -> Self {
        Waiter { nonblocking: false }
    }

    fn set_nonblocking(&mut self, socket: &UdpSocket, on: bool) -> bool {
        if on != self.nonblocking {
            if socket.set_nonblocking(on).is_err() {
                return false;
            }
            self.nonblocking = on;
        }
        true
    }

    /// One receive attempt, waiting no later than `wake`; `precise` when `wake` must be
    /// met within microseconds.
    pub fn recv(
        &mut self,
        socket: &UdpSocket,
        wake: Instant,
        precise: bool,
        buf: &mut [u8],
    ) -> Option<(usize, SocketAddr)> {
        let left = wake.saturating_duration_since(Instant::now());
        if !precise && !left.is_zero() {
            if !self.set_nonblocking(socket, false) || socket.set_read_timeout(Some(left)).is_err()
            {
                return None;
            }
            return socket.recv_from(buf).ok();
        }
        if !self.set_nonblocking(socket, true) {
            return None;
        }
        match socket.recv_from(buf) {
            Ok(got) => Some(got),
            // WouldBlock; or an ICMP port unreachable from a peer that went away.
            Err(_) => {
                let sleep = left.saturating_sub(SPIN);
                if sleep.is_zero() {
                    std::hint::spin_loop();
                    return None;
                }
                let timeout = rustix::event::Timespec {
                    tv_sec: sleep.as_secs() as i64,
                    tv_nsec: i64::from(sleep.subsec_nanos()),
                };
                let mut fds = [rustix::event::PollFd::new(
                    socket,
                    rustix::event::PollFlags::IN,
                )];
                // Woken by a datagram: read it now rather than on the next call.
                match rustix::event::poll(&mut fds, Some(&timeout)) {
                    Ok(n) if n > 0 => socket.recv_from(buf).ok(),
                    _ => None,
                }
            }
        }
    }
}

/// Gives the calling thread SCHED_FIFO priority `priority` (1-99).
///
/// # Errors
/// The priority is out of range, or the kernel refused (no CAP_SYS_NICE, RLIMIT_RTPRIO).
pub fn elevate_current_thread(priority: u8) -> Result<(), String> {
    use thread_priority::{
        RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue, ThreadSchedulePolicy,
        set_thread_priority_and_policy, thread_native_id,
    };
    let value = ThreadPriorityValue::try_from(priority).map_err(|e| e.to_string())?;
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(value),
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    )
    .map_err(|e| format!("{e:?}"))
}

/// Serves until the handle asks to stop, or the injected crash; the final counters.
pub(super) fn serve(
    socket: UdpSocket,
    options: RigOptions,
    events: Option<SyncSender<RigEvent>>,
    shared: Arc<Shared>,
) -> RigCounters {
    if options.realtime_priority > 0
        && let Err(e) = elevate_current_thread(options.realtime_priority)
    {
        tracing::warn!(priority = options.realtime_priority, error = %e, "cannot run the rig at SCHED_FIFO; it runs at normal priority and may miss periods under load");
    }
    let start = Instant::now();
    let Ok(mut rig) = Machine::new(options, events, start) else {
        // bind() validated the options, so this cannot happen.
        return RigCounters::default();
    };
    let plan = options.faults;
    let mut inbound = DelayLine::new(plan.incoming, plan.seed ^ 0x1111_1111_1111_1111);
    let mut outbound = DelayLine::new(plan.outgoing, plan.seed ^ 0x2222_2222_2222_2222);
    let mut waiter = Waiter::new();
    let mut buf = [0u8; SLOT_BYTES];
    let mut recv_buf = [0u8; SLOT_BYTES];
    let (mut stall_done, mut estop_done) = (false, false);
    let mut stall_until: Option<Instant> = None;
    while !shared.stop.load(Ordering::Relaxed) {
        let now = Instant::now();
        if let Some(t0) = rig.first_start() {
            if plan.crash_after.is_some_and(|d| now >= t0 + d) {
                tracing::warn!("injected crash: the rig stops, no BYE");
                rig.emit(RigEvent::Crashed);
                publish(&shared, &rig.counters);
                return rig.counters;
            }
            if !estop_done && plan.estop_after.is_some_and(|d| now >= t0 + d) {
                estop_done = true;
                tracing::warn!("injected e-stop");
                shared.estop.store(true, Ordering::SeqCst);
            }
            if let (false, Some((after, hold))) = (stall_done, plan.stall)
                && now >= t0 + after
            {
                stall_done = true;
                tracing::warn!(?hold, "injected stall");
                stall_until = Some(now + hold);
            }
        }
        let asked = shared.stall_ns.swap(0, Ordering::SeqCst);
        if asked > 0 {
            stall_until = Some(now + Duration::from_nanos(asked));
        }
        if let Some(until) = stall_until {
            if now < until {
                std::thread::sleep((until - now).min(MAX_WAIT));
                continue;
            }
            stall_until = None;
        }
        let pressed = shared.estop.load(Ordering::SeqCst);
        if pressed != rig.estop_pressed() {
            rig.set_estop(pressed, now, &mut outbound);
        }
        rig.tick_if_due(now, &mut outbound);
        rig.check_timeouts(now, &mut outbound);
        while let Some((len, from)) = inbound.pop_due(now, &mut buf) {
            rig.receive(now, &buf[..len], from, &mut outbound);
        }
        // Before sending, so counters read after a reply are at least that new.
        publish(&shared, &rig.counters);
        let sent_at = Instant::now();
        while let Some((len, to)) = outbound.pop_due(sent_at, &mut buf) {
            // A send error (no route, a full buffer) is a lost datagram, as on the wire.
            let _ = socket.send_to(&buf[..len], to);
        }
        let precise = rig.next_deadline().is_some()
            || inbound.next_release().is_some()
            || outbound.next_release().is_some();
        let wake = [
            rig.next_deadline(),
            inbound.next_release(),
            outbound.next_release(),
            Some(now + MAX_WAIT),
        ]
        .into_iter()
        .flatten()
        .min()
        .unwrap_or(now + MAX_WAIT);
        if let Some((len, from)) = waiter.recv(&socket, wake, precise, &mut recv_buf) {
            inbound.offer(Instant::now(), &recv_buf[..len], from);
        }
    }
    publish(&shared, &rig.counters);
    rig.counters
}

/// Copies the counters for the handle, never waiting on it.
fn publish(shared: &Shared, counters: &RigCounters) {
    if let Ok(mut c) = shared.counters.try_lock() {
        *c = *counters;
    }
}
