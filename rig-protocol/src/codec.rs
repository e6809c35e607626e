//! Encoding a message into a datagram and checked decoding of a received one, in the
//! order docs/rig-protocol.md gives: size, magic, version, CRC, length, type, DOF, body
//! length, then the fields. A datagram that fails any check is an error value, never a
//! panic, and nothing of it is used.

use crate::message::{
    Command, CommandMode, Hello, LatchReason, Message, MessageType, Mode, Refusal, RefuseReason,
    Start, State, Status, Welcome,
};
use crate::{CRC_LEN, HEADER_LEN, Header, MAGIC, MAX_DATAGRAM, MAX_DOF, VERSION, crc32};

/// Why a received datagram was dropped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Shorter than a header and a CRC.
    #[error("datagram of {0} bytes is shorter than the 20 of a header and CRC")]
    TooShort(usize),
    /// Longer than [`MAX_DATAGRAM`].
    #[error("datagram of {0} bytes is longer than the 512 allowed")]
    TooLong(usize),
    /// The first four bytes are not "CKCM".
    #[error("not a ckcm rig datagram (bad magic)")]
    BadMagic,
    /// Another protocol version; `kind` is its type byte and `session` its session field,
    /// so that a rig can answer a HELLO with a version refusal.
    #[error("protocol version {version} (this side speaks 1)")]
    WrongVersion {
        /// The version field.
        version: u16,
        /// The type byte.
        kind: u8,
        /// The session field.
        session: u32,
    },
    /// The CRC-32 trailer does not match the bytes before it.
    #[error("CRC mismatch: trailer {carried:#010x}, computed {computed:#010x}")]
    BadCrc {
        /// In the datagram.
        carried: u32,
        /// Over its bytes.
        computed: u32,
    },
    /// The header's length field is not the datagram's size.
    #[error("length field {field} but the datagram has {actual} bytes")]
    LengthMismatch {
        /// The field.
        field: u16,
        /// Received bytes.
        actual: usize,
    },
    /// A type byte version 1 does not define.
    #[error("unknown message type {0}")]
    UnknownType(u8),
    /// DOF 0 or above [`MAX_DOF`].
    #[error("dof {0} is outside 1-8")]
    BadDof(u8),
    /// The body's size is not the one its type and DOF give.
    #[error("body of {actual} bytes, type {kind} with its dof needs {expected}")]
    BodyLength {
        /// The type byte.
        kind: u8,
        /// Needed, bytes.
        expected: usize,
        /// Received, bytes.
        actual: usize,
    },
    /// An enumerated field holds a value version 1 does not define.
    #[error("field {field}: undefined value {value}")]
    BadField {
        /// The field's name in docs/rig-protocol.md.
        field: &'static str,
        /// Its value.
        value: u64,
    },
    /// A float that must be finite is not.
    #[error("field {field}[{index}]: not finite")]
    NonFinite {
        /// The field's name.
        field: &'static str,
        /// Which joint.
        index: usize,
    },
}

/// The body size of a message type with `dof` joints.
pub fn body_len(kind: MessageType, dof: usize) -> usize {
    match kind {
        MessageType::Hello | MessageType::Welcome => 16 + 8 * dof,
        MessageType::Refuse => 16,
        MessageType::Start => 8 + 8 * dof,
        MessageType::Stop | MessageType::Reset | MessageType::Bye | MessageType::Keepalive => 8,
        MessageType::State => 56 + 24 * dof,
        MessageType::Command => 24 + 8 * dof,
    }
}

/// Little-endian writes at a moving offset.
struct Out<'a> {
    buf: &'a mut [u8; MAX_DATAGRAM],
    at: usize,
}

impl Out<'_> {
    fn bytes(&mut self, b: &[u8]) {
        self.buf[self.at..self.at + b.len()].copy_from_slice(b);
        self.at += b.len();
    }
    fn u8(&mut self, v: u8) {
        self.bytes(&[v]);
    }
    fn u16(&mut self, v: u16) {
        self.bytes(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }
    fn f64s(&mut self, v: &[f64; MAX_DOF], dof: usize) {
        for x in &v[..dof] {
            self.bytes(&x.to_le_bytes());
        }
    }
}

/// Writes `message` of session `session` with `dof` joints (clamped to 1-[`MAX_DOF`])
/// into `buf`; returns the datagram's length.
pub fn encode(message: &Message, session: u32, dof: usize, buf: &mut [u8; MAX_DATAGRAM]) -> usize {
    let dof = dof.clamp(1, MAX_DOF);
    let kind = message.kind();
    let length = HEADER_LEN + body_len(kind, dof) + CRC_LEN;
    let mut out = Out { buf, at: 0 };
    out.bytes(&MAGIC);
    out.u16(VERSION);
    out.u8(kind as u8);
    out.u8(0);
    out.u32(session);
    out.u16(length as u16);
    out.u8(dof as u8);
    out.u8(0);
    match message {
        Message::Hello(h) => {
            out.u8(h.mode as u8);
            out.u8(0);
            out.u16(h.max_missed_in_row);
            out.u32(h.period_ns);
            out.u64(h.stamp);
            out.f64s(&h.force_limit_n, dof);
        }
        Message::Welcome(w) => {
            out.u8(w.modes);
            out.u8(w.capabilities);
            out.u16(w.max_missed_in_row);
            out.u32(w.period_ns);
            out.u64(w.echo);
            out.f64s(&w.force_limit_n, dof);
        }
        Message::Refuse(r) => {
            out.u16(r.reason as u16);
            out.u16(r.rig_version);
            out.u32(0);
            out.u64(r.echo);
        }
        Message::Start(s) => {
            out.u64(s.stamp);
            out.f64s(&s.q0, dof);
        }
        Message::Stop(stamp)
        | Message::Reset(stamp)
        | Message::Bye(stamp)
        | Message::Keepalive(stamp) => out.u64(*stamp),
        Message::State(s) => {
            out.u64(s.sequence);
            out.u64(s.rig_time_ns);
            out.u64(s.answered_sequence);
            out.u64(s.echo);
            out.u32(s.echo_hold_ns);
            out.u16(s.status.0);
            out.u16(s.misses_in_row);
            out.u32(s.missed_total);
            out.u32(s.late_total);
            out.u32(s.malformed_total);
            out.u8(s.latch_reason as u8);
            out.bytes(&[0; 3]);
            out.f64s(&s.q, dof);
            out.f64s(&s.q_dot, dof);
            out.f64s(&s.force, dof);
        }
        Message::Command(c) => {
            out.u64(c.state_sequence);
            out.u64(c.stamp);
            out.u8(c.mode as u8);
            out.bytes(&[0; 7]);
            out.f64s(&c.force, dof);
        }
    }
    let crc = crc32(&out.buf[..out.at]);
    out.u32(crc);
    debug_assert_eq!(out.at, length);
    length
}

/// Little-endian reads at a moving offset of a slice whose length was checked.
struct In<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl In<'_> {
    fn take<const K: usize>(&mut self) -> [u8; K] {
        let mut b = [0; K];
        b.copy_from_slice(&self.bytes[self.at..self.at + K]);
        self.at += K;
        b
    }
    fn u8(&mut self) -> u8 {
        self.take::<1>()[0]
    }
    fn u16(&mut self) -> u16 {
        u16::from_le_bytes(self.take())
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    fn skip(&mut self, n: usize) {
        self.at += n;
    }
    /// `dof` floats, each checked finite when `finite`.
    fn f64s(
        &mut self,
        dof: usize,
        field: &'static str,
        finite: bool,
    ) -> Result<[f64; MAX_DOF], DecodeError> {
        let mut v = [0.0; MAX_DOF];
        for (index, x) in v[..dof].iter_mut().enumerate() {
            *x = f64::from_le_bytes(self.take());
            if finite && !x.is_finite() {
                return Err(DecodeError::NonFinite { field, index });
            }
        }
        Ok(v)
    }
}

/// Checks and decodes one received datagram.
pub fn decode(bytes: &[u8]) -> Result<(Header, Message), DecodeError> {
    let len = bytes.len();
    if len < HEADER_LEN + CRC_LEN {
        return Err(DecodeError::TooShort(len));
    }
    if len > MAX_DATAGRAM {
        return Err(DecodeError::TooLong(len));
    }
    if bytes[..4] != MAGIC {
        return Err(DecodeError::BadMagic);
    }
    let mut header = In { bytes, at: 4 };
    let version = header.u16();
    let kind_byte = header.u8();
    header.skip(1);
    let session = header.u32();
    if version != VERSION {
        return Err(DecodeError::WrongVersion {
            version,
            kind: kind_byte,
            session,
        });
    }
    let carried = u32::from_le_bytes(bytes[len - CRC_LEN..].try_into().expect("4 bytes"));
    let computed = crc32(&bytes[..len - CRC_LEN]);
    if carried != computed {
        return Err(DecodeError::BadCrc { carried, computed });
    }
    let length = header.u16();
    let dof_byte = header.u8();
    if length as usize != len {
        return Err(DecodeError::LengthMismatch {
            field: length,
            actual: len,
        });
    }
    let kind = MessageType::from_byte(kind_byte).ok_or(DecodeError::UnknownType(kind_byte))?;
    let dof = dof_byte as usize;
    if dof == 0 || dof > MAX_DOF {
        return Err(DecodeError::BadDof(dof_byte));
    }
    let body = len - HEADER_LEN - CRC_LEN;
    let expected = body_len(kind, dof);
    if body != expected {
        return Err(DecodeError::BodyLength {
            kind: kind_byte,
            expected,
            actual: body,
        });
    }
    let head = Header {
        version,
        kind: kind_byte,
        session,
        length,
        dof: dof_byte,
    };
    let mut r = In {
        bytes: &bytes[..len - CRC_LEN],
        at: HEADER_LEN,
    };
    let message = match kind {
        MessageType::Hello => {
            let mode = r.u8();
            let mode = Mode::from_byte(mode).ok_or(DecodeError::BadField {
                field: "mode",
                value: mode as u64,
            })?;
            r.skip(1);
            Message::Hello(Hello {
                mode,
                max_missed_in_row: r.u16(),
                period_ns: r.u32(),
                stamp: r.u64(),
                force_limit_n: r.f64s(dof, "force_limit_n", false)?,
            })
        }
        MessageType::Welcome => Message::Welcome(Welcome {
            modes: r.u8(),
            capabilities: r.u8(),
            max_missed_in_row: r.u16(),
            period_ns: r.u32(),
            echo: r.u64(),
            force_limit_n: r.f64s(dof, "force_limit_n", false)?,
        }),
        MessageType::Refuse => {
            let reason = RefuseReason::from_code(r.u16());
            let rig_version = r.u16();
            r.skip(4);
            Message::Refuse(Refusal {
                reason,
                rig_version,
                echo: r.u64(),
            })
        }
        MessageType::Start => Message::Start(Start {
            stamp: r.u64(),
            q0: r.f64s(dof, "q0", true)?,
        }),
        MessageType::Stop => Message::Stop(r.u64()),
        MessageType::Reset => Message::Reset(r.u64()),
        MessageType::Bye => Message::Bye(r.u64()),
        MessageType::Keepalive => Message::Keepalive(r.u64()),
        MessageType::State => {
            let sequence = r.u64();
            let rig_time_ns = r.u64();
            let answered_sequence = r.u64();
            let echo = r.u64();
            let echo_hold_ns = r.u32();
            let status = Status(r.u16());
            let misses_in_row = r.u16();
            let missed_total = r.u32();
            let late_total = r.u32();
            let malformed_total = r.u32();
            let latch_reason = LatchReason::from_byte(r.u8());
            r.skip(3);
            let q = r.f64s(dof, "q", true)?;
            let q_dot = r.f64s(dof, "q_dot", status.has(Status::VELOCITY_VALID))?;
            let force = r.f64s(dof, "force", true)?;
            Message::State(State {
                sequence,
                rig_time_ns,
                answered_sequence,
                echo,
                echo_hold_ns,
                status,
                misses_in_row,
                missed_total,
                late_total,
                malformed_total,
                latch_reason,
                q,
                q_dot,
                force,
            })
        }
        MessageType::Command => {
            let state_sequence = r.u64();
            let stamp = r.u64();
            let mode = r.u8();
            let mode = match mode {
                0 => CommandMode::Force,
                1 => CommandMode::Hold,
                2 => CommandMode::Zero,
                _ => {
                    return Err(DecodeError::BadField {
                        field: "mode",
                        value: mode as u64,
                    });
                }
            };
            r.skip(7);
            Message::Command(Command {
                state_sequence,
                stamp,
                mode,
                force: r.f64s(dof, "force", mode == CommandMode::Force)?,
            })
        }
    };
    Ok((head, message))
}

#[cfg(test)]
#[path = "codec_tests.rs"]
mod tests;
