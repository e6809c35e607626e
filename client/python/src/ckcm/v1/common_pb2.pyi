from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class HaltRule(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    HALT_RULE_UNSPECIFIED: _ClassVar[HaltRule]
    HALT_RULE_NON_FINITE: _ClassVar[HaltRule]
    HALT_RULE_LEG_LENGTH: _ClassVar[HaltRule]
    HALT_RULE_VELOCITY: _ClassVar[HaltRule]
    HALT_RULE_WORKSPACE: _ClassVar[HaltRule]
    HALT_RULE_SINGULARITY: _ClassVar[HaltRule]
    HALT_RULE_TRACKING_DIVERGENCE: _ClassVar[HaltRule]
    HALT_RULE_SURFACE_DIVERGENCE: _ClassVar[HaltRule]
    HALT_RULE_ESTOP: _ClassVar[HaltRule]
    HALT_RULE_HEARTBEAT_LOST: _ClassVar[HaltRule]
    HALT_RULE_LEASE_LOST: _ClassVar[HaltRule]
    HALT_RULE_LEASE_REVOKED: _ClassVar[HaltRule]
    HALT_RULE_STOPPED: _ClassVar[HaltRule]
    HALT_RULE_SHUTDOWN: _ClassVar[HaltRule]
    HALT_RULE_RECORDING_FAILED: _ClassVar[HaltRule]
    HALT_RULE_SETPOINTS_STARVED: _ClassVar[HaltRule]
    HALT_RULE_CONTROLLER_FAULT: _ClassVar[HaltRule]

class EndReason(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    END_REASON_UNSPECIFIED: _ClassVar[EndReason]
    END_REASON_COMPLETED: _ClassVar[EndReason]
    END_REASON_STOPPED: _ClassVar[EndReason]
    END_REASON_FAULT: _ClassVar[EndReason]
    END_REASON_SHUTDOWN: _ClassVar[EndReason]
    END_REASON_OVERFLOW: _ClassVar[EndReason]
    END_REASON_ESTOP: _ClassVar[EndReason]
    END_REASON_HEARTBEAT_LOST: _ClassVar[EndReason]
    END_REASON_LEASE_LOST: _ClassVar[EndReason]
    END_REASON_LEASE_REVOKED: _ClassVar[EndReason]
    END_REASON_LIMIT_TRIP: _ClassVar[EndReason]
    END_REASON_RECORDING_FAILED: _ClassVar[EndReason]
    END_REASON_PLANT_LINK_LOST: _ClassVar[EndReason]
    END_REASON_RIG_ESTOP: _ClassVar[EndReason]
    END_REASON_RIG_FAULT: _ClassVar[EndReason]
    END_REASON_SETPOINTS_STARVED: _ClassVar[EndReason]
    END_REASON_CONTROLLER_FAULT: _ClassVar[EndReason]
HALT_RULE_UNSPECIFIED: HaltRule
HALT_RULE_NON_FINITE: HaltRule
HALT_RULE_LEG_LENGTH: HaltRule
HALT_RULE_VELOCITY: HaltRule
HALT_RULE_WORKSPACE: HaltRule
HALT_RULE_SINGULARITY: HaltRule
HALT_RULE_TRACKING_DIVERGENCE: HaltRule
HALT_RULE_SURFACE_DIVERGENCE: HaltRule
HALT_RULE_ESTOP: HaltRule
HALT_RULE_HEARTBEAT_LOST: HaltRule
HALT_RULE_LEASE_LOST: HaltRule
HALT_RULE_LEASE_REVOKED: HaltRule
HALT_RULE_STOPPED: HaltRule
HALT_RULE_SHUTDOWN: HaltRule
HALT_RULE_RECORDING_FAILED: HaltRule
HALT_RULE_SETPOINTS_STARVED: HaltRule
HALT_RULE_CONTROLLER_FAULT: HaltRule
END_REASON_UNSPECIFIED: EndReason
END_REASON_COMPLETED: EndReason
END_REASON_STOPPED: EndReason
END_REASON_FAULT: EndReason
END_REASON_SHUTDOWN: EndReason
END_REASON_OVERFLOW: EndReason
END_REASON_ESTOP: EndReason
END_REASON_HEARTBEAT_LOST: EndReason
END_REASON_LEASE_LOST: EndReason
END_REASON_LEASE_REVOKED: EndReason
END_REASON_LIMIT_TRIP: EndReason
END_REASON_RECORDING_FAILED: EndReason
END_REASON_PLANT_LINK_LOST: EndReason
END_REASON_RIG_ESTOP: EndReason
END_REASON_RIG_FAULT: EndReason
END_REASON_SETPOINTS_STARVED: EndReason
END_REASON_CONTROLLER_FAULT: EndReason

class Halt(_message.Message):
    __slots__ = ("rule", "tick", "trigger_tick", "joint", "value", "bound", "description", "requested_unix_s")
    RULE_FIELD_NUMBER: _ClassVar[int]
    TICK_FIELD_NUMBER: _ClassVar[int]
    TRIGGER_TICK_FIELD_NUMBER: _ClassVar[int]
    JOINT_FIELD_NUMBER: _ClassVar[int]
    VALUE_FIELD_NUMBER: _ClassVar[int]
    BOUND_FIELD_NUMBER: _ClassVar[int]
    DESCRIPTION_FIELD_NUMBER: _ClassVar[int]
    REQUESTED_UNIX_S_FIELD_NUMBER: _ClassVar[int]
    rule: HaltRule
    tick: int
    trigger_tick: int
    joint: int
    value: float
    bound: float
    description: str
    requested_unix_s: float
    def __init__(self, rule: _Optional[_Union[HaltRule, str]] = ..., tick: _Optional[int] = ..., trigger_tick: _Optional[int] = ..., joint: _Optional[int] = ..., value: _Optional[float] = ..., bound: _Optional[float] = ..., description: _Optional[str] = ..., requested_unix_s: _Optional[float] = ...) -> None: ...
