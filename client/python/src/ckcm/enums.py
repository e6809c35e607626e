"""The API's enums as Python `IntEnum`s, so values read back as names (`EndReason(run.end_reason)`).

Each member's value is the proto's number; `tests/test_offline.py` checks every enum
against the generated descriptor, so they cannot drift apart.
"""

from __future__ import annotations

import enum
import re
from typing import TypeVar

_E = TypeVar("_E", bound="_ProtoEnum")


class _ProtoEnum(enum.IntEnum):
    """An enum of ckcm.v1 whose members are the proto's values without their prefix."""

    @classmethod
    def proto_name(cls) -> str:
        """The enum's full name in ckcm.v1 (`Law`, `Switching.Kind`)."""
        return cls.__name__

    @classmethod
    def proto_prefix(cls) -> str:
        """The prefix of the proto's value names (`LAW_`)."""
        return re.sub(r"(?<!^)(?=[A-Z])", "_", cls.__name__).upper() + "_"

    @classmethod
    def parse(cls: type[_E], value: _E | int | str) -> _E:
        """A member from itself, its number, or its name in any common spelling.

        `"syn-tde-nftsmc"`, `"SYN_TDE_NFTSMC"`, `"LAW_SYN_TDE_NFTSMC"` and `"Syn-TDE-NFTSMC"`
        all give `Law.SYN_TDE_NFTSMC`. Anything else is a `ValueError` listing the choices.
        """
        if isinstance(value, cls):
            return value
        if isinstance(value, int) and not isinstance(value, bool):
            return cls(value)
        if isinstance(value, str):
            key = value.strip().upper().replace("-", "_").replace(" ", "_")
            prefix = cls.proto_prefix()
            if key.startswith(prefix):
                key = key[len(prefix) :]
            if key in cls.__members__:
                return cls.__members__[key]
        choices = ", ".join(m.short_name for m in cls)
        raise ValueError(f"{cls.__name__}: expected one of {choices}, got {value!r}")

    @property
    def proto_value(self) -> str:
        """The value's name in the proto (`LAW_SYN_TDE_NFTSMC`), as protobuf constructors
        take it."""
        return self.proto_prefix() + self.name

    @property
    def short_name(self) -> str:
        """The name as ckcmctl prints it: lower case with dashes (`heartbeat-lost`)."""
        return self.name.lower().replace("_", "-")


class Law(_ProtoEnum):
    """The five laws of the paper, and CUSTOM (a WebAssembly module, `ckcm.Custom`)."""

    LINEAR = 1
    TDE_LINEAR = 2
    SYN_TDE_LINEAR = 3
    SYN_TDE_SMC = 4
    SYN_TDE_NFTSMC = 5
    CUSTOM = 6

    @classmethod
    def paper(cls) -> tuple["Law", ...]:
        """The paper's five laws in its tables' order: every law that has a preset."""
        return tuple(law for law in cls if law is not cls.CUSTOM)

    @property
    def label(self) -> str:
        """The law's name in the paper (`Syn-TDE-NFTSMC`)."""
        return _LAW_LABELS[self]


_LAW_LABELS = {
    Law.LINEAR: "LINEAR",
    Law.TDE_LINEAR: "TDE-LINEAR",
    Law.SYN_TDE_LINEAR: "Syn-TDE-LINEAR",
    Law.SYN_TDE_SMC: "Syn-TDE-SMC",
    Law.SYN_TDE_NFTSMC: "Syn-TDE-NFTSMC",
    Law.CUSTOM: "custom",
}


class Clock(_ProtoEnum):
    """How a run is paced."""

    REALTIME = 1
    ACCELERATED = 2


class RigKind(_ProtoEnum):
    """Whether a rig is simulated in-process or a remote plant."""

    UNSPECIFIED = 0
    SIMULATED = 1
    REMOTE = 2


class RigState(_ProtoEnum):
    """What a rig is doing."""

    UNSPECIFIED = 0
    IDLE = 1
    RUNNING = 2
    FAULTED = 3
    ESTOPPED = 4
    STARTING = 5


class RunState(_ProtoEnum):
    """Whether a run is going, ended, or was cut by a killed daemon."""

    UNSPECIFIED = 0
    RUNNING = 1
    ENDED = 2
    INTERRUPTED = 3


class EndReason(_ProtoEnum):
    """Why a run ended."""

    UNSPECIFIED = 0
    COMPLETED = 1
    STOPPED = 2
    FAULT = 3
    SHUTDOWN = 4
    OVERFLOW = 5
    ESTOP = 6
    HEARTBEAT_LOST = 7
    LEASE_LOST = 8
    LEASE_REVOKED = 9
    LIMIT_TRIP = 10
    RECORDING_FAILED = 11
    PLANT_LINK_LOST = 12
    RIG_ESTOP = 13
    RIG_FAULT = 14
    SETPOINTS_STARVED = 15
    CONTROLLER_FAULT = 16


class HaltRule(_ProtoEnum):
    """Why a run was brought to its safe state."""

    UNSPECIFIED = 0
    NON_FINITE = 1
    LEG_LENGTH = 2
    VELOCITY = 3
    WORKSPACE = 4
    SINGULARITY = 5
    TRACKING_DIVERGENCE = 6
    SURFACE_DIVERGENCE = 7
    ESTOP = 8
    HEARTBEAT_LOST = 9
    LEASE_LOST = 10
    LEASE_REVOKED = 11
    STOPPED = 12
    SHUTDOWN = 13
    RECORDING_FAILED = 14
    SETPOINTS_STARVED = 15
    CONTROLLER_FAULT = 16


class SyncMatrix(_ProtoEnum):
    """The synchronization matrix C of (13); UNSPECIFIED is the cyclic default."""

    UNSPECIFIED = 0
    CYCLIC = 1
    TRIDIAGONAL = 2


class VelocitySource(_ProtoEnum):
    """Where the error velocity comes from; UNSPECIFIED is the measured default."""

    UNSPECIFIED = 0
    MEASURED = 1
    DIFFERENCE = 2


class SwitchingKind(_ProtoEnum):
    """The switching function of the sliding-mode laws (`Switching.Kind`)."""

    UNSPECIFIED = 0
    SIGN = 1
    SAT = 2
    TANH = 3

    @classmethod
    def proto_name(cls) -> str:
        return "Switching.Kind"

    @classmethod
    def proto_prefix(cls) -> str:
        return "KIND_"


class SampleField(_ProtoEnum):
    """Sample fields a subscriber can select."""

    UNSPECIFIED = 0
    Q_D = 1
    Q = 2
    E = 3
    E_S = 4
    E_C = 5
    S = 6
    FORCE = 7
    H_HAT = 8
    ESTIMATION_ERROR = 9
    X = 10
    X_D = 11


class LinkState(_ProtoEnum):
    """The lifecycle of a remote rig's link."""

    UNSPECIFIED = 0
    DISCONNECTED = 1
    CONNECTED = 2
    RUNNING = 3
    FAULTED = 4


class LinkMode(_ProtoEnum):
    """Who keeps time on a remote rig."""

    UNSPECIFIED = 0
    RIG_CLOCKED = 1
    LOCKSTEP = 2


class RunOrder(_ProtoEnum):
    """The order of a run listing."""

    UNSPECIFIED = 0
    OLDEST_FIRST = 1
    NEWEST_FIRST = 2


#: Every enum here, for the test that compares them with the descriptor.
ALL: tuple[type[_ProtoEnum], ...] = (
    Law,
    Clock,
    RigKind,
    RigState,
    RunState,
    EndReason,
    HaltRule,
    SyncMatrix,
    VelocitySource,
    SwitchingKind,
    SampleField,
    LinkState,
    LinkMode,
    RunOrder,
)
