//! The idle thread of a remote rig's link: while no run holds the session it opens one
//! (a HELLO every `connect_timeout_ms`, trying the periods of `period_range_ms` after a
//! period refusal), then keeps it: KEEPALIVE every 100 ms, the idle STATEs read into the
//! view, a silent rig probed with its session's HELLO (docs/rig-protocol.md §4).

use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use ckcm_rig_protocol::Message;

use super::{LinkState, Shared};
use crate::config::RemoteConfig;

/// How often the idle session sends KEEPALIVE (docs/rig-protocol.md §4).
const KEEPALIVE_EVERY: Duration = Duration::from_millis(100);
/// An idle session with no datagram from the rig this long is probed with a HELLO of
/// the same session id (a lockstep rig is silent while idle).
const PROBE_AFTER: Duration = Duration::from_secs(1);
/// One slice of the idle thread's reading, so a run waits at most this for the session.
const IDLE_SLICE: Duration = Duration::from_millis(20);

/// The idle thread: while no run holds the session, connect (a HELLO every
/// `connect_timeout`; after a period refusal at once at the next period of the range,
/// see [`RemoteConfig::next_period_ns`]), then KEEPALIVE every 100 ms and read the idle
/// STATEs; a silent rig is probed with the same session's HELLO and marked DISCONNECTED
/// if it stays so.
pub(super) fn idle_loop(shared: &Shared, config: &RemoteConfig) {
    let connect_timeout = config.connect_timeout();
    let mut last_keepalive = Instant::now() - KEEPALIVE_EVERY;
    // The period of the first HELLO of a round of period refusals: back at it, the whole
    // range was refused, and the next HELLO waits for connect_timeout.
    let mut round_from: Option<u32> = None;
    while !shared.stop.load(Ordering::Acquire) {
        if shared.wanted.load(Ordering::Acquire) {
            std::thread::sleep(IDLE_SLICE / 4);
            continue;
        }
        let Some(mut session) = shared.take(IDLE_SLICE) else {
            continue;
        };
        if shared.running.load(Ordering::Acquire) {
            shared.put(session);
            std::thread::sleep(IDLE_SLICE);
            continue;
        }
        if session.welcome.is_none() {
            let started = Instant::now();
            let result = session.handshake(session.period_ns, connect_timeout, true, |s| {
                shared.note_state(s)
            });
            shared.note_handshake(&session, &result);
            let refused_period = session.refused_period();
            if result.is_ok() {
                round_from = None;
            } else if refused_period {
                let from = *round_from.get_or_insert(session.period_ns);
                session.period_ns = config.next_period_ns(session.period_ns);
                shared.view_mut().period_s = f64::from(session.period_ns) * 1e-9;
                if session.period_ns != from {
                    // Another period at once: a refusal answers at once.
                    shared.put(session);
                    continue;
                }
            }
            shared.put(session);
            if result.is_err() {
                // A HELLO every connect_timeout: a refusal answers at once, so the rest of
                // it is waited here (in slices, so that a run or a shutdown need not wait).
                let next = started + connect_timeout;
                while Instant::now() < next && !shared.stop.load(Ordering::Acquire) {
                    if shared.wanted.load(Ordering::Acquire) {
                        break;
                    }
                    std::thread::sleep(
                        IDLE_SLICE.min(next.saturating_duration_since(Instant::now())),
                    );
                }
            }
            continue;
        }
        if last_keepalive.elapsed() >= KEEPALIVE_EVERY {
            let stamp = session.stamp();
            session.send(&Message::Keepalive(stamp));
            last_keepalive = Instant::now();
        }
        let slice_end = Instant::now() + IDLE_SLICE;
        while let Some((message, _)) = session.recv_until(slice_end) {
            if let Message::State(s) = message {
                shared.note_state(&s);
            }
        }
        shared.view_mut().foreign_datagrams = session.malformed.foreign;
        if session
            .last_heard
            .is_none_or(|t| t.elapsed() >= PROBE_AFTER)
        {
            // A lockstep rig is silent while idle (docs/rig-protocol.md §4, "Liveness"):
            // the same session's HELLO, answered by WELCOME, tells it is still there.
            let ok = session
                .handshake(session.period_ns, connect_timeout, false, |s| {
                    shared.note_state(s)
                })
                .is_ok();
            if !ok {
                session.welcome = None;
                let mut v = shared.view_mut();
                v.state = LinkState::Disconnected;
                v.terms = None;
                v.last_error = Some(format!(
                    "the rig went silent for {} s",
                    PROBE_AFTER.as_secs()
                ));
            }
        }
        shared.put(session);
    }
}
