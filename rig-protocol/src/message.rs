//! The messages of the rig protocol as plain `Copy` values: what each datagram type
//! carries, with its joint arrays fixed at [`MAX_DOF`] and a `dof` saying how many are
//! used.

use crate::MAX_DOF;

/// The message type byte of the header.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum MessageType {
    /// Daemon → rig: opens a session.
    Hello = 1,
    /// Rig → daemon: accepts it.
    Welcome = 2,
    /// Rig → daemon: refuses it, with a reason.
    Refuse = 3,
    /// Daemon → rig: begin a run (commands accepted from now on).
    Start = 4,
    /// Daemon → rig: end the run, back to idle.
    Stop = 5,
    /// Daemon → rig: clear a latched safe state.
    Reset = 6,
    /// Daemon → rig: close the session.
    Bye = 7,
    /// Daemon → rig: the session is alive (sent while connected and idle).
    Keepalive = 8,
    /// Rig → daemon: one sample of the rig.
    State = 16,
    /// Daemon → rig: the force answering one STATE.
    Command = 17,
}

impl MessageType {
    /// The type of a header's type byte, if version 1 defines it.
    pub fn from_byte(byte: u8) -> Option<Self> {
        use MessageType::*;
        Some(match byte {
            1 => Hello,
            2 => Welcome,
            3 => Refuse,
            4 => Start,
            5 => Stop,
            6 => Reset,
            7 => Bye,
            8 => Keepalive,
            16 => State,
            17 => Command,
            _ => return None,
        })
    }
}

/// Who keeps time in a session.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Mode {
    /// The rig sends STATE k every period on its own clock; the daemon answers within the
    /// period (a real rig).
    RigClocked = 1,
    /// The rig advances only when COMMAND k arrives (a remote simulator).
    Lockstep = 2,
}

impl Mode {
    /// The mode of a mode byte.
    pub fn from_byte(byte: u8) -> Option<Self> {
        match byte {
            1 => Some(Mode::RigClocked),
            2 => Some(Mode::Lockstep),
            _ => None,
        }
    }

    /// Its bit in WELCOME's `modes` mask.
    pub fn bit(self) -> u8 {
        1 << (self as u8 - 1)
    }
}

/// What a COMMAND asks the actuators for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum CommandMode {
    /// Apply `force`.
    Force = 0,
    /// Hold the current position with the rig's own brakes or position loop.
    Hold = 1,
    /// Zero force.
    Zero = 2,
}

/// Why a rig refused a HELLO.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u16)]
pub enum RefuseReason {
    /// The HELLO's protocol version is not one the rig speaks.
    Version = 1,
    /// The rig has another number of joints.
    Dof = 2,
    /// The rig does not support the asked mode.
    Mode = 3,
    /// The rig cannot run at the asked period.
    Period = 4,
    /// Another session is running on the rig.
    Busy = 5,
    /// A force limit is not finite and > 0, or above what the rig allows.
    ForceLimit = 6,
    /// Any other reason.
    Other = 7,
}

impl RefuseReason {
    /// The reason of a reason code (unknown codes read as [`RefuseReason::Other`]).
    pub fn from_code(code: u16) -> Self {
        use RefuseReason::*;
        match code {
            1 => Version,
            2 => Dof,
            3 => Mode,
            4 => Period,
            5 => Busy,
            6 => ForceLimit,
            _ => Other,
        }
    }

    /// In words.
    pub fn describe(self) -> &'static str {
        match self {
            RefuseReason::Version => "protocol version not supported",
            RefuseReason::Dof => "number of joints differs",
            RefuseReason::Mode => "mode not supported",
            RefuseReason::Period => "period not supported",
            RefuseReason::Busy => "another session is running",
            RefuseReason::ForceLimit => "force limit not accepted",
            RefuseReason::Other => "refused",
        }
    }
}

/// Why a rig latched its safe state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum LatchReason {
    /// Not latched.
    None = 0,
    /// `max_missed_in_row` periods in a row without a command (rig-clocked), or the
    /// lockstep liveness timeout.
    MissedCommands = 1,
    /// The rig's emergency stop.
    Estop = 2,
    /// The rig's own fault.
    Fault = 3,
}

impl LatchReason {
    /// The reason of a latch byte (unknown codes read as [`LatchReason::Fault`]).
    pub fn from_byte(byte: u8) -> Self {
        match byte {
            0 => LatchReason::None,
            1 => LatchReason::MissedCommands,
            2 => LatchReason::Estop,
            _ => LatchReason::Fault,
        }
    }
}

/// The status bits of a STATE.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Status(pub u16);

impl Status {
    /// The rig's emergency stop is pressed.
    pub const ESTOP: u16 = 1 << 0;
    /// The rig reports a fault of its own.
    pub const FAULT: u16 = 1 << 1;
    /// A limit of the rig's own (travel, force) is reached.
    pub const LIMIT: u16 = 1 << 2;
    /// The rig is holding (brakes or its own position loop), not applying commanded force.
    pub const HOLDING: u16 = 1 << 3;
    /// The rig has latched its safe state; only RESET clears it.
    pub const LATCHED: u16 = 1 << 4;
    /// A run is active: commands are applied.
    pub const ACTIVE: u16 = 1 << 5;
    /// `q_dot` holds measured velocities.
    pub const VELOCITY_VALID: u16 = 1 << 6;
    /// Bits version 1 defines; a receiver ignores the others.
    pub const DEFINED: u16 = (1 << 7) - 1;

    /// Whether every bit of `bits` is set.
    pub fn has(self, bits: u16) -> bool {
        self.0 & bits == bits
    }
}

/// The daemon's send time of a datagram, ns on its own monotonic clock, echoed back by the
/// rig so the daemon can measure round trips without comparing clocks across hosts.
pub type Stamp = u64;

/// HELLO: what the daemon asks of the rig.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hello {
    /// Who keeps time.
    pub mode: Mode,
    /// Periods in a row without a command before a rig-clocked rig latches.
    pub max_missed_in_row: u16,
    /// Control period, ns.
    pub period_ns: u32,
    /// Send time.
    pub stamp: Stamp,
    /// The daemon's force limit per joint, N.
    pub force_limit_n: [f64; MAX_DOF],
}

/// WELCOME: what the rig will do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Welcome {
    /// Modes the rig supports, [`Mode::bit`] each.
    pub modes: u8,
    /// Bit 0: the rig measures velocities.
    pub capabilities: u8,
    /// The miss rule the rig applies.
    pub max_missed_in_row: u16,
    /// The period the rig runs at, ns.
    pub period_ns: u32,
    /// The HELLO's stamp.
    pub echo: Stamp,
    /// The rig's own force limit per joint, N.
    pub force_limit_n: [f64; MAX_DOF],
}

/// REFUSE: why not.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Refusal {
    /// The reason.
    pub reason: RefuseReason,
    /// The protocol version the rig speaks.
    pub rig_version: u16,
    /// The HELLO's stamp.
    pub echo: Stamp,
}

/// START: begin a run from rest at `q0` (a simulator places its plant there; a real rig
/// may ignore it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Start {
    /// Send time.
    pub stamp: Stamp,
    /// Start position per joint, m.
    pub q0: [f64; MAX_DOF],
}

/// STATE: one sample of the rig.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    /// Sequence number, 0 at the first STATE after START, +1 per STATE.
    pub sequence: u64,
    /// The rig's monotonic time, ns (never compared with the daemon's clock).
    pub rig_time_ns: u64,
    /// The sequence the command applied during the period this STATE closes answered, or
    /// [`crate::NO_SEQUENCE`].
    pub answered_sequence: u64,
    /// The stamp of the last daemon datagram the rig acted on.
    pub echo: Stamp,
    /// Rig time from that datagram's arrival to this STATE's sending, ns.
    pub echo_hold_ns: u32,
    /// Status bits.
    pub status: Status,
    /// Periods in a row without a command.
    pub misses_in_row: u16,
    /// Periods without a command since START.
    pub missed_total: u32,
    /// Commands dropped as late (answering an older STATE) since START.
    pub late_total: u32,
    /// Datagrams dropped as malformed, wrong CRC, wrong version or wrong session, since
    /// the session began.
    pub malformed_total: u32,
    /// Why the rig latched, if it did.
    pub latch_reason: LatchReason,
    /// Positions, m.
    pub q: [f64; MAX_DOF],
    /// Velocities, m/s (valid with [`Status::VELOCITY_VALID`]).
    pub q_dot: [f64; MAX_DOF],
    /// Forces applied over the period this STATE closes, N.
    pub force: [f64; MAX_DOF],
}

/// COMMAND: the answer to one STATE.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Command {
    /// The STATE it answers.
    pub state_sequence: u64,
    /// Send time.
    pub stamp: Stamp,
    /// What to apply.
    pub mode: CommandMode,
    /// Force per joint, N (used with [`CommandMode::Force`]).
    pub force: [f64; MAX_DOF],
}

/// One datagram's message.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Message {
    /// HELLO.
    Hello(Hello),
    /// WELCOME.
    Welcome(Welcome),
    /// REFUSE.
    Refuse(Refusal),
    /// START.
    Start(Start),
    /// STOP, with its send time.
    Stop(Stamp),
    /// RESET, with its send time.
    Reset(Stamp),
    /// BYE, with its send time.
    Bye(Stamp),
    /// KEEPALIVE, with its send time.
    Keepalive(Stamp),
    /// STATE.
    State(State),
    /// COMMAND.
    Command(Command),
}

impl Message {
    /// Its type.
    pub fn kind(&self) -> MessageType {
        match self {
            Message::Hello(_) => MessageType::Hello,
            Message::Welcome(_) => MessageType::Welcome,
            Message::Refuse(_) => MessageType::Refuse,
            Message::Start(_) => MessageType::Start,
            Message::Stop(_) => MessageType::Stop,
            Message::Reset(_) => MessageType::Reset,
            Message::Bye(_) => MessageType::Bye,
            Message::Keepalive(_) => MessageType::Keepalive,
            Message::State(_) => MessageType::State,
            Message::Command(_) => MessageType::Command,
        }
    }
}
