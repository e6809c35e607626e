//! Round trips of every message, the byte layout docs/rig-protocol.md prints, and the
//! decoder's answer to 10,000s of malformed datagrams (never a panic, always an error).

use proptest::prelude::*;

use super::*;
use crate::message::{Command, CommandMode, Hello, LatchReason, Mode, Start, State, Status};
use crate::{MAX_DATAGRAM, NO_SEQUENCE};

fn state(dof: usize) -> State {
    let mut s = State {
        sequence: 41,
        rig_time_ns: 123_456_789,
        answered_sequence: 40,
        echo: 999,
        echo_hold_ns: 250_000,
        status: Status(Status::ACTIVE | Status::VELOCITY_VALID),
        misses_in_row: 0,
        missed_total: 3,
        late_total: 1,
        malformed_total: 2,
        latch_reason: LatchReason::None,
        q: [0.0; MAX_DOF],
        q_dot: [0.0; MAX_DOF],
        force: [0.0; MAX_DOF],
    };
    for i in 0..dof {
        s.q[i] = 0.4 + i as f64 * 1e-17;
        s.q_dot[i] = -0.1 * i as f64;
        s.force[i] = 12.5 / (i + 1) as f64;
    }
    s
}

fn every_message(dof: usize) -> Vec<Message> {
    let mut limits = [0.0; MAX_DOF];
    limits[..dof].fill(100.0);
    vec![
        Message::Hello(Hello {
            mode: Mode::Lockstep,
            max_missed_in_row: 20,
            period_ns: 999_900,
            stamp: 7,
            force_limit_n: limits,
        }),
        Message::Welcome(Welcome {
            modes: 3,
            capabilities: 1,
            max_missed_in_row: 20,
            period_ns: 999_900,
            echo: 7,
            force_limit_n: limits,
        }),
        Message::Refuse(Refusal {
            reason: RefuseReason::Busy,
            rig_version: 1,
            echo: 7,
        }),
        Message::Start(Start {
            stamp: 8,
            q0: state(dof).q,
        }),
        Message::Stop(9),
        Message::Reset(10),
        Message::Bye(11),
        Message::Keepalive(12),
        Message::State(state(dof)),
        Message::Command(Command {
            state_sequence: 41,
            stamp: 13,
            mode: CommandMode::Force,
            force: state(dof).force,
        }),
    ]
}

#[test]
fn every_message_round_trips_exactly() {
    for dof in 1..=MAX_DOF {
        for message in every_message(dof) {
            let mut buf = [0u8; MAX_DATAGRAM];
            let n = encode(&message, 0xDEAD_BEEF, dof, &mut buf);
            assert_eq!(n, HEADER_LEN + body_len(message.kind(), dof) + CRC_LEN);
            let (header, back) = decode(&buf[..n]).expect("decodes");
            assert_eq!(header.session, 0xDEAD_BEEF);
            assert_eq!(header.dof as usize, dof);
            assert_eq!(header.length as usize, n);
            assert_eq!(back, message, "dof {dof}");
        }
    }
}

#[test]
fn a_state_of_two_joints_has_the_documented_layout() {
    let mut buf = [0u8; MAX_DATAGRAM];
    let n = encode(&Message::State(state(2)), 1, 2, &mut buf);
    assert_eq!(n, 124);
    assert_eq!(&buf[..4], b"CKCM");
    assert_eq!(buf[4..6], [1, 0]);
    assert_eq!(buf[6], 16);
    assert_eq!(buf[8..12], [1, 0, 0, 0]);
    assert_eq!(buf[12..14], [124, 0]);
    assert_eq!(buf[14], 2);
    assert_eq!(u64::from_le_bytes(buf[16..24].try_into().unwrap()), 41);
    assert_eq!(u16::from_le_bytes(buf[52..54].try_into().unwrap()), 0x60);
    assert_eq!(f64::from_le_bytes(buf[72..80].try_into().unwrap()), 0.4);
    let crc = crc32(&buf[..120]);
    assert_eq!(u32::from_le_bytes(buf[120..124].try_into().unwrap()), crc);
}

#[test]
fn each_check_names_its_failure() {
    let mut buf = [0u8; MAX_DATAGRAM];
    let n = encode(&Message::State(state(2)), 5, 2, &mut buf);
    let good = buf[..n].to_vec();
    assert_eq!(decode(&good[..19]), Err(DecodeError::TooShort(19)));
    assert_eq!(decode(&[0u8; 513]), Err(DecodeError::TooLong(513)));
    let mut bad = good.clone();
    bad[0] = b'X';
    assert_eq!(decode(&bad), Err(DecodeError::BadMagic));
    let mut bad = good.clone();
    bad[4] = 2;
    assert_eq!(
        decode(&bad),
        Err(DecodeError::WrongVersion {
            version: 2,
            kind: 16,
            session: 5
        })
    );
    let mut bad = good.clone();
    bad[30] ^= 1;
    assert!(matches!(decode(&bad), Err(DecodeError::BadCrc { .. })));
    // A datagram cut short but with a valid CRC over what is left.
    let mut cut = good[..n - 12].to_vec();
    let crc = crc32(&cut[..cut.len() - 4]);
    let at = cut.len() - 4;
    cut[at..].copy_from_slice(&crc.to_le_bytes());
    assert_eq!(
        decode(&cut),
        Err(DecodeError::LengthMismatch {
            field: 124,
            actual: 112
        })
    );
    let reseal = |mut d: Vec<u8>| {
        let at = d.len() - 4;
        let crc = crc32(&d[..at]);
        d[at..].copy_from_slice(&crc.to_le_bytes());
        d
    };
    let mut bad = good.clone();
    bad[6] = 99;
    assert_eq!(decode(&reseal(bad)), Err(DecodeError::UnknownType(99)));
    let mut bad = good.clone();
    bad[14] = 9;
    assert_eq!(decode(&reseal(bad)), Err(DecodeError::BadDof(9)));
    let mut bad = good.clone();
    bad[14] = 3;
    assert_eq!(
        decode(&reseal(bad)),
        Err(DecodeError::BodyLength {
            kind: 16,
            expected: 128,
            actual: 104
        })
    );
    let mut bad = good.clone();
    bad[72..80].copy_from_slice(&f64::NAN.to_le_bytes());
    assert_eq!(
        decode(&reseal(bad)),
        Err(DecodeError::NonFinite {
            field: "q",
            index: 0
        })
    );
    let mut cmd = [0u8; MAX_DATAGRAM];
    let m = encode(&every_message(2)[9], 5, 2, &mut cmd);
    let mut bad = cmd[..m].to_vec();
    bad[32] = 7;
    assert_eq!(
        decode(&reseal(bad)),
        Err(DecodeError::BadField {
            field: "mode",
            value: 7
        })
    );
}

#[test]
fn velocities_need_not_be_finite_when_not_measured() {
    let mut s = state(2);
    s.status = Status(Status::ACTIVE);
    s.q_dot = [f64::NAN; MAX_DOF];
    s.answered_sequence = NO_SEQUENCE;
    let mut buf = [0u8; MAX_DATAGRAM];
    let n = encode(&Message::State(s), 1, 2, &mut buf);
    let (_, back) = decode(&buf[..n]).expect("decodes");
    let Message::State(back) = back else {
        panic!("a state")
    };
    assert!(back.q_dot[0].is_nan());
    assert_eq!(back.answered_sequence, NO_SEQUENCE);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4000, ..ProptestConfig::default() })]

    /// Random bytes: an error, never a panic (a valid datagram by chance is vanishingly rare
    /// and would need the magic, version and CRC).
    #[test]
    fn random_bytes_are_refused(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        prop_assert!(decode(&bytes).is_err());
    }

    /// A valid datagram with bytes flipped: refused (the CRC or an earlier check).
    #[test]
    fn flipped_bytes_are_refused(which in 0usize..10, dof in 1usize..=MAX_DOF,
                                 flips in proptest::collection::vec((any::<usize>(), 1u8..=255), 1..4)) {
        let message = every_message(dof)[which];
        let mut buf = [0u8; MAX_DATAGRAM];
        let n = encode(&message, 77, dof, &mut buf);
        let mut d = buf[..n].to_vec();
        for (at, x) in flips { d[at % n] ^= x; }
        // Two flips of one byte by the same mask cancel: that datagram is the valid one.
        prop_assume!(d[..] != buf[..n]);
        prop_assert!(decode(&d).is_err());
    }

    /// A valid datagram cut or extended anywhere: refused.
    #[test]
    fn resized_datagrams_are_refused(which in 0usize..10, dof in 1usize..=MAX_DOF,
                                     cut in 0usize..600, extra in proptest::collection::vec(any::<u8>(), 0..40)) {
        let message = every_message(dof)[which];
        let mut buf = [0u8; MAX_DATAGRAM];
        let n = encode(&message, 77, dof, &mut buf);
        let mut d = buf[..n].to_vec();
        if extra.is_empty() { d.truncate(cut % n); } else { d.extend_from_slice(&extra); }
        prop_assert!(decode(&d).is_err());
    }
}

#[test]
fn the_documented_hello_is_byte_for_byte() {
    let mut limits = [0.0; MAX_DOF];
    limits[..2].fill(100.0);
    let hello = Message::Hello(Hello {
        mode: Mode::Lockstep,
        max_missed_in_row: 20,
        period_ns: 1_000_000,
        stamp: 7,
        force_limit_n: limits,
    });
    let mut buf = [0u8; MAX_DATAGRAM];
    let n = encode(&hello, 0x0102_0304, 2, &mut buf);
    let hex: Vec<String> = buf[..n].iter().map(|b| format!("{b:02x}")).collect();
    // The example of docs/rig-protocol.md section 2 (its CRC computed with zlib).
    assert_eq!(
        hex.join(" "),
        "43 4b 43 4d 01 00 01 00 04 03 02 01 34 00 02 00 02 00 14 00 40 42 0f 00 07 00 00 00 \
         00 00 00 00 00 00 00 00 00 00 59 40 00 00 00 00 00 00 59 40 06 4e 0e d9"
    );
}
