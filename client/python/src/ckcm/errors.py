"""gRPC failures as Python exceptions: one class per status code, each carrying the code,
the daemon's message and, for INVALID_ARGUMENT, the fields it names.

The daemon reports a field breaking a rule as INVALID_ARGUMENT whose message is
`field: rule`, several joined by `; ` (`spec.gains.syn_tde_nftsmc.p1: must be a positive
odd integer, got 18`); it sends no structured error details, so the fields are parsed
from that text.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import grpc

# A field path as the daemon writes it: names joined by dots, with [index] parts.
_FIELD = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*|\[\d+\])*): (.*)$", re.S)


@dataclass(frozen=True)
class FieldViolation:
    """One field of a request and the rule its value broke."""

    field: str
    rule: str


def parse_violations(message: str) -> tuple[FieldViolation, ...]:
    """The `field: rule` parts of an INVALID_ARGUMENT message, in order.

    A part that does not start with a field path belongs to the rule before it (a rule
    may itself contain `; `); a message that starts with no field gives none.
    """
    violations: list[FieldViolation] = []
    for part in message.split("; "):
        match = _FIELD.match(part)
        if match:
            violations.append(FieldViolation(match.group(1), match.group(2)))
        elif violations:
            last = violations.pop()
            violations.append(FieldViolation(last.field, f"{last.rule}; {part}"))
    return tuple(violations)


class CkcmError(Exception):
    """A call the daemon (or the transport) refused: `code`, `message`, `violations`."""

    def __init__(
        self,
        code: grpc.StatusCode,
        message: str,
        violations: tuple[FieldViolation, ...] = (),
    ) -> None:
        super().__init__(message)
        #: The gRPC status code.
        self.code = code
        #: The daemon's message (gRPC's status details).
        self.message = message
        #: The fields an INVALID_ARGUMENT names, with their rules (empty otherwise).
        self.violations = violations

    @property
    def field(self) -> str | None:
        """The first field named (`duration_s`), or None."""
        return self.violations[0].field if self.violations else None

    @property
    def fields(self) -> tuple[str, ...]:
        """Every field named, in the message's order."""
        return tuple(v.field for v in self.violations)

    def __str__(self) -> str:
        return f"{self.code.name}: {self.message}"

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.code.name}, {self.message!r})"


class InvalidArgument(CkcmError, ValueError):
    """A request field broke a rule (`field` says which)."""


class NotFound(CkcmError, LookupError):
    """No rig, controller, run or lease has that id."""


class FailedPrecondition(CkcmError):
    """The rig or run is not in a state that allows it (busy, e-stopped, leased, ended)."""


class ResourceExhausted(CkcmError):
    """A cap was reached (accelerated runs at once, free space of the data dir)."""


class Unavailable(CkcmError, ConnectionError):
    """The daemon cannot be reached, or is shutting down."""


class Unauthenticated(CkcmError):
    """No token, or a token the daemon does not know."""


class PermissionDenied(CkcmError, PermissionError):
    """The token's role may not call this method (a viewer calling an operator's)."""


class DeadlineExceeded(CkcmError, TimeoutError):
    """The call's timeout passed before the answer came."""


class OutOfRange(CkcmError, ValueError):
    """A value out of range (a request larger than `server.max_message_bytes`)."""


class Cancelled(CkcmError):
    """The call was cancelled (by this client)."""


class Internal(CkcmError):
    """The daemon failed in a way it did not expect."""


_BY_CODE: dict[grpc.StatusCode, type[CkcmError]] = {
    grpc.StatusCode.INVALID_ARGUMENT: InvalidArgument,
    grpc.StatusCode.NOT_FOUND: NotFound,
    grpc.StatusCode.FAILED_PRECONDITION: FailedPrecondition,
    grpc.StatusCode.RESOURCE_EXHAUSTED: ResourceExhausted,
    grpc.StatusCode.UNAVAILABLE: Unavailable,
    grpc.StatusCode.UNAUTHENTICATED: Unauthenticated,
    grpc.StatusCode.PERMISSION_DENIED: PermissionDenied,
    grpc.StatusCode.DEADLINE_EXCEEDED: DeadlineExceeded,
    grpc.StatusCode.OUT_OF_RANGE: OutOfRange,
    grpc.StatusCode.CANCELLED: Cancelled,
    grpc.StatusCode.INTERNAL: Internal,
}


def error_for(code: grpc.StatusCode, message: str) -> CkcmError:
    """The exception of a status: its class by code, fields parsed for INVALID_ARGUMENT."""
    violations = parse_violations(message) if code == grpc.StatusCode.INVALID_ARGUMENT else ()
    return _BY_CODE.get(code, CkcmError)(code, message, violations)


def from_rpc_error(error: grpc.RpcError) -> CkcmError:
    """The exception for a failed call of grpcio (sync or aio)."""
    code = error.code() if hasattr(error, "code") else grpc.StatusCode.UNKNOWN
    details = error.details() if hasattr(error, "details") else None
    return error_for(code or grpc.StatusCode.UNKNOWN, details or str(error))
