//! The ckcm rig protocol, version 1: the datagrams ckcmd and a rig exchange over UDP,
//! their fixed little-endian layouts, and their encoding and checked decoding. The
//! normative text is docs/rig-protocol.md; this crate is its Rust implementation, shared
//! by ckcmd (the daemon side) and `ckcm-plant` (the rig side). Nothing here allocates,
//! blocks or reads a clock: messages are `Copy` with fixed-size arrays of [`MAX_DOF`].

mod codec;
mod crc;
mod message;

pub use codec::{DecodeError, decode, encode};
pub use crc::crc32;
pub use message::{
    Command, CommandMode, Hello, LatchReason, Message, MessageType, Mode, Refusal, RefuseReason,
    Stamp, Start, State, Status, Welcome,
};

/// The first four bytes of every datagram: ASCII "CKCM" (0x4D434B43 read as a
/// little-endian u32).
pub const MAGIC: [u8; 4] = *b"CKCM";
/// The protocol version this crate speaks.
pub const VERSION: u16 = 1;
/// Most joints a datagram can carry.
pub const MAX_DOF: usize = 8;
/// Bytes of the header that starts every datagram.
pub const HEADER_LEN: usize = 16;
/// Bytes of the CRC-32 trailer.
pub const CRC_LEN: usize = 4;
/// Largest datagram of version 1 (a STATE of [`MAX_DOF`] joints is 268 bytes); a receiver
/// drops anything longer unread.
pub const MAX_DATAGRAM: usize = 512;
/// `answered_sequence` of a STATE when no command was applied in the period it closes.
pub const NO_SEQUENCE: u64 = u64::MAX;

/// The header's fields after the magic: what a receiver checks before the body.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Header {
    /// Protocol version of the sender.
    pub version: u16,
    /// The message type byte.
    pub kind: u8,
    /// Session id chosen by the daemon in its HELLO; every later datagram of the session,
    /// both ways, carries it.
    pub session: u32,
    /// Total datagram length, header and CRC included.
    pub length: u16,
    /// Joints of the arrays in the body.
    pub dof: u8,
}
