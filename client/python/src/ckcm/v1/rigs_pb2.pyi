from ckcm.v1 import common_pb2 as _common_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class RigKind(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    RIG_KIND_UNSPECIFIED: _ClassVar[RigKind]
    RIG_KIND_SIMULATED: _ClassVar[RigKind]
    RIG_KIND_REMOTE: _ClassVar[RigKind]

class RigState(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    RIG_STATE_UNSPECIFIED: _ClassVar[RigState]
    RIG_STATE_IDLE: _ClassVar[RigState]
    RIG_STATE_RUNNING: _ClassVar[RigState]
    RIG_STATE_FAULTED: _ClassVar[RigState]
    RIG_STATE_ESTOPPED: _ClassVar[RigState]
    RIG_STATE_STARTING: _ClassVar[RigState]

class LinkState(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    LINK_STATE_UNSPECIFIED: _ClassVar[LinkState]
    LINK_STATE_DISCONNECTED: _ClassVar[LinkState]
    LINK_STATE_CONNECTED: _ClassVar[LinkState]
    LINK_STATE_RUNNING: _ClassVar[LinkState]
    LINK_STATE_FAULTED: _ClassVar[LinkState]

class LinkMode(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    LINK_MODE_UNSPECIFIED: _ClassVar[LinkMode]
    LINK_MODE_RIG_CLOCKED: _ClassVar[LinkMode]
    LINK_MODE_LOCKSTEP: _ClassVar[LinkMode]
RIG_KIND_UNSPECIFIED: RigKind
RIG_KIND_SIMULATED: RigKind
RIG_KIND_REMOTE: RigKind
RIG_STATE_UNSPECIFIED: RigState
RIG_STATE_IDLE: RigState
RIG_STATE_RUNNING: RigState
RIG_STATE_FAULTED: RigState
RIG_STATE_ESTOPPED: RigState
RIG_STATE_STARTING: RigState
LINK_STATE_UNSPECIFIED: LinkState
LINK_STATE_DISCONNECTED: LinkState
LINK_STATE_CONNECTED: LinkState
LINK_STATE_RUNNING: LinkState
LINK_STATE_FAULTED: LinkState
LINK_MODE_UNSPECIFIED: LinkMode
LINK_MODE_RIG_CLOCKED: LinkMode
LINK_MODE_LOCKSTEP: LinkMode

class ListRigsRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class ListRigsResponse(_message.Message):
    __slots__ = ("rigs",)
    RIGS_FIELD_NUMBER: _ClassVar[int]
    rigs: _containers.RepeatedCompositeFieldContainer[Rig]
    def __init__(self, rigs: _Optional[_Iterable[_Union[Rig, _Mapping]]] = ...) -> None: ...

class GetRigRequest(_message.Message):
    __slots__ = ("rig_id",)
    RIG_ID_FIELD_NUMBER: _ClassVar[int]
    rig_id: str
    def __init__(self, rig_id: _Optional[str] = ...) -> None: ...

class EStopState(_message.Message):
    __slots__ = ("by", "at_unix_s", "run_id")
    BY_FIELD_NUMBER: _ClassVar[int]
    AT_UNIX_S_FIELD_NUMBER: _ClassVar[int]
    RUN_ID_FIELD_NUMBER: _ClassVar[int]
    by: str
    at_unix_s: float
    run_id: str
    def __init__(self, by: _Optional[str] = ..., at_unix_s: _Optional[float] = ..., run_id: _Optional[str] = ...) -> None: ...

class LatchedFault(_message.Message):
    __slots__ = ("run_id", "end_reason", "halt", "fault")
    RUN_ID_FIELD_NUMBER: _ClassVar[int]
    END_REASON_FIELD_NUMBER: _ClassVar[int]
    HALT_FIELD_NUMBER: _ClassVar[int]
    FAULT_FIELD_NUMBER: _ClassVar[int]
    run_id: str
    end_reason: _common_pb2.EndReason
    halt: _common_pb2.Halt
    fault: str
    def __init__(self, run_id: _Optional[str] = ..., end_reason: _Optional[_Union[_common_pb2.EndReason, str]] = ..., halt: _Optional[_Union[_common_pb2.Halt, _Mapping]] = ..., fault: _Optional[str] = ...) -> None: ...

class Lease(_message.Message):
    __slots__ = ("lease_id", "rig_id", "holder", "timeout_s", "stale", "since_retained_s", "acquired_unix_s", "taken_over_from")
    LEASE_ID_FIELD_NUMBER: _ClassVar[int]
    RIG_ID_FIELD_NUMBER: _ClassVar[int]
    HOLDER_FIELD_NUMBER: _ClassVar[int]
    TIMEOUT_S_FIELD_NUMBER: _ClassVar[int]
    STALE_FIELD_NUMBER: _ClassVar[int]
    SINCE_RETAINED_S_FIELD_NUMBER: _ClassVar[int]
    ACQUIRED_UNIX_S_FIELD_NUMBER: _ClassVar[int]
    TAKEN_OVER_FROM_FIELD_NUMBER: _ClassVar[int]
    lease_id: str
    rig_id: str
    holder: str
    timeout_s: float
    stale: bool
    since_retained_s: float
    acquired_unix_s: float
    taken_over_from: str
    def __init__(self, lease_id: _Optional[str] = ..., rig_id: _Optional[str] = ..., holder: _Optional[str] = ..., timeout_s: _Optional[float] = ..., stale: _Optional[bool] = ..., since_retained_s: _Optional[float] = ..., acquired_unix_s: _Optional[float] = ..., taken_over_from: _Optional[str] = ...) -> None: ...

class PlantModel(_message.Message):
    __slots__ = ("m_kg", "m1_kg", "d_m", "ls_m", "viscous_n_s_per_m", "coulomb_n", "g_m_s2")
    M_KG_FIELD_NUMBER: _ClassVar[int]
    M1_KG_FIELD_NUMBER: _ClassVar[int]
    D_M_FIELD_NUMBER: _ClassVar[int]
    LS_M_FIELD_NUMBER: _ClassVar[int]
    VISCOUS_N_S_PER_M_FIELD_NUMBER: _ClassVar[int]
    COULOMB_N_FIELD_NUMBER: _ClassVar[int]
    G_M_S2_FIELD_NUMBER: _ClassVar[int]
    m_kg: float
    m1_kg: float
    d_m: float
    ls_m: float
    viscous_n_s_per_m: _containers.RepeatedScalarFieldContainer[float]
    coulomb_n: _containers.RepeatedScalarFieldContainer[float]
    g_m_s2: float
    def __init__(self, m_kg: _Optional[float] = ..., m1_kg: _Optional[float] = ..., d_m: _Optional[float] = ..., ls_m: _Optional[float] = ..., viscous_n_s_per_m: _Optional[_Iterable[float]] = ..., coulomb_n: _Optional[_Iterable[float]] = ..., g_m_s2: _Optional[float] = ...) -> None: ...

class Rig(_message.Message):
    __slots__ = ("id", "kind", "dof", "model", "leg_min_m", "leg_max_m", "force_limit_n", "substeps", "state", "active_run_id", "estop", "latched", "lease", "velocity_max_m_s", "condition_number_max", "tracking_error_max_m", "surface_max", "workspace_m", "safe_state", "hold_s", "link")
    ID_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    DOF_FIELD_NUMBER: _ClassVar[int]
    MODEL_FIELD_NUMBER: _ClassVar[int]
    LEG_MIN_M_FIELD_NUMBER: _ClassVar[int]
    LEG_MAX_M_FIELD_NUMBER: _ClassVar[int]
    FORCE_LIMIT_N_FIELD_NUMBER: _ClassVar[int]
    SUBSTEPS_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    ACTIVE_RUN_ID_FIELD_NUMBER: _ClassVar[int]
    ESTOP_FIELD_NUMBER: _ClassVar[int]
    LATCHED_FIELD_NUMBER: _ClassVar[int]
    LEASE_FIELD_NUMBER: _ClassVar[int]
    VELOCITY_MAX_M_S_FIELD_NUMBER: _ClassVar[int]
    CONDITION_NUMBER_MAX_FIELD_NUMBER: _ClassVar[int]
    TRACKING_ERROR_MAX_M_FIELD_NUMBER: _ClassVar[int]
    SURFACE_MAX_FIELD_NUMBER: _ClassVar[int]
    WORKSPACE_M_FIELD_NUMBER: _ClassVar[int]
    SAFE_STATE_FIELD_NUMBER: _ClassVar[int]
    HOLD_S_FIELD_NUMBER: _ClassVar[int]
    LINK_FIELD_NUMBER: _ClassVar[int]
    id: str
    kind: RigKind
    dof: int
    model: PlantModel
    leg_min_m: float
    leg_max_m: float
    force_limit_n: _containers.RepeatedScalarFieldContainer[float]
    substeps: int
    state: RigState
    active_run_id: str
    estop: EStopState
    latched: LatchedFault
    lease: Lease
    velocity_max_m_s: float
    condition_number_max: float
    tracking_error_max_m: float
    surface_max: float
    workspace_m: _containers.RepeatedScalarFieldContainer[float]
    safe_state: str
    hold_s: float
    link: RigLink
    def __init__(self, id: _Optional[str] = ..., kind: _Optional[_Union[RigKind, str]] = ..., dof: _Optional[int] = ..., model: _Optional[_Union[PlantModel, _Mapping]] = ..., leg_min_m: _Optional[float] = ..., leg_max_m: _Optional[float] = ..., force_limit_n: _Optional[_Iterable[float]] = ..., substeps: _Optional[int] = ..., state: _Optional[_Union[RigState, str]] = ..., active_run_id: _Optional[str] = ..., estop: _Optional[_Union[EStopState, _Mapping]] = ..., latched: _Optional[_Union[LatchedFault, _Mapping]] = ..., lease: _Optional[_Union[Lease, _Mapping]] = ..., velocity_max_m_s: _Optional[float] = ..., condition_number_max: _Optional[float] = ..., tracking_error_max_m: _Optional[float] = ..., surface_max: _Optional[float] = ..., workspace_m: _Optional[_Iterable[float]] = ..., safe_state: _Optional[str] = ..., hold_s: _Optional[float] = ..., link: _Optional[_Union[RigLink, _Mapping]] = ...) -> None: ...

class RigLink(_message.Message):
    __slots__ = ("address", "mode", "state", "rig_time_s", "status_bits", "latch_reason", "q_m", "local_address", "last_error", "sessions", "period_min_s", "period_max_s", "period_s", "max_missed_in_row", "rig_force_limit_n", "measures_velocity", "force_limit_n", "velocity_source", "foreign_datagrams")
    ADDRESS_FIELD_NUMBER: _ClassVar[int]
    MODE_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    RIG_TIME_S_FIELD_NUMBER: _ClassVar[int]
    STATUS_BITS_FIELD_NUMBER: _ClassVar[int]
    LATCH_REASON_FIELD_NUMBER: _ClassVar[int]
    Q_M_FIELD_NUMBER: _ClassVar[int]
    LOCAL_ADDRESS_FIELD_NUMBER: _ClassVar[int]
    LAST_ERROR_FIELD_NUMBER: _ClassVar[int]
    SESSIONS_FIELD_NUMBER: _ClassVar[int]
    PERIOD_MIN_S_FIELD_NUMBER: _ClassVar[int]
    PERIOD_MAX_S_FIELD_NUMBER: _ClassVar[int]
    PERIOD_S_FIELD_NUMBER: _ClassVar[int]
    MAX_MISSED_IN_ROW_FIELD_NUMBER: _ClassVar[int]
    RIG_FORCE_LIMIT_N_FIELD_NUMBER: _ClassVar[int]
    MEASURES_VELOCITY_FIELD_NUMBER: _ClassVar[int]
    FORCE_LIMIT_N_FIELD_NUMBER: _ClassVar[int]
    VELOCITY_SOURCE_FIELD_NUMBER: _ClassVar[int]
    FOREIGN_DATAGRAMS_FIELD_NUMBER: _ClassVar[int]
    address: str
    mode: LinkMode
    state: LinkState
    rig_time_s: float
    status_bits: int
    latch_reason: int
    q_m: _containers.RepeatedScalarFieldContainer[float]
    local_address: str
    last_error: str
    sessions: int
    period_min_s: float
    period_max_s: float
    period_s: float
    max_missed_in_row: int
    rig_force_limit_n: _containers.RepeatedScalarFieldContainer[float]
    measures_velocity: bool
    force_limit_n: _containers.RepeatedScalarFieldContainer[float]
    velocity_source: str
    foreign_datagrams: int
    def __init__(self, address: _Optional[str] = ..., mode: _Optional[_Union[LinkMode, str]] = ..., state: _Optional[_Union[LinkState, str]] = ..., rig_time_s: _Optional[float] = ..., status_bits: _Optional[int] = ..., latch_reason: _Optional[int] = ..., q_m: _Optional[_Iterable[float]] = ..., local_address: _Optional[str] = ..., last_error: _Optional[str] = ..., sessions: _Optional[int] = ..., period_min_s: _Optional[float] = ..., period_max_s: _Optional[float] = ..., period_s: _Optional[float] = ..., max_missed_in_row: _Optional[int] = ..., rig_force_limit_n: _Optional[_Iterable[float]] = ..., measures_velocity: _Optional[bool] = ..., force_limit_n: _Optional[_Iterable[float]] = ..., velocity_source: _Optional[str] = ..., foreign_datagrams: _Optional[int] = ...) -> None: ...

class RunLink(_message.Message):
    __slots__ = ("mode", "rtt_samples", "rtt_p50_s", "rtt_p99_s", "rtt_max_s", "states_received", "missing_states", "lost", "duplicates", "reordered", "malformed_size", "malformed_magic", "malformed_version", "malformed_crc", "malformed_layout", "stale", "rig_missed_total", "rig_late_total", "rig_malformed_total", "success_rate", "resent_commands", "local_address", "foreign")
    MODE_FIELD_NUMBER: _ClassVar[int]
    RTT_SAMPLES_FIELD_NUMBER: _ClassVar[int]
    RTT_P50_S_FIELD_NUMBER: _ClassVar[int]
    RTT_P99_S_FIELD_NUMBER: _ClassVar[int]
    RTT_MAX_S_FIELD_NUMBER: _ClassVar[int]
    STATES_RECEIVED_FIELD_NUMBER: _ClassVar[int]
    MISSING_STATES_FIELD_NUMBER: _ClassVar[int]
    LOST_FIELD_NUMBER: _ClassVar[int]
    DUPLICATES_FIELD_NUMBER: _ClassVar[int]
    REORDERED_FIELD_NUMBER: _ClassVar[int]
    MALFORMED_SIZE_FIELD_NUMBER: _ClassVar[int]
    MALFORMED_MAGIC_FIELD_NUMBER: _ClassVar[int]
    MALFORMED_VERSION_FIELD_NUMBER: _ClassVar[int]
    MALFORMED_CRC_FIELD_NUMBER: _ClassVar[int]
    MALFORMED_LAYOUT_FIELD_NUMBER: _ClassVar[int]
    STALE_FIELD_NUMBER: _ClassVar[int]
    RIG_MISSED_TOTAL_FIELD_NUMBER: _ClassVar[int]
    RIG_LATE_TOTAL_FIELD_NUMBER: _ClassVar[int]
    RIG_MALFORMED_TOTAL_FIELD_NUMBER: _ClassVar[int]
    SUCCESS_RATE_FIELD_NUMBER: _ClassVar[int]
    RESENT_COMMANDS_FIELD_NUMBER: _ClassVar[int]
    LOCAL_ADDRESS_FIELD_NUMBER: _ClassVar[int]
    FOREIGN_FIELD_NUMBER: _ClassVar[int]
    mode: LinkMode
    rtt_samples: int
    rtt_p50_s: float
    rtt_p99_s: float
    rtt_max_s: float
    states_received: int
    missing_states: int
    lost: int
    duplicates: int
    reordered: int
    malformed_size: int
    malformed_magic: int
    malformed_version: int
    malformed_crc: int
    malformed_layout: int
    stale: int
    rig_missed_total: int
    rig_late_total: int
    rig_malformed_total: int
    success_rate: float
    resent_commands: int
    local_address: str
    foreign: int
    def __init__(self, mode: _Optional[_Union[LinkMode, str]] = ..., rtt_samples: _Optional[int] = ..., rtt_p50_s: _Optional[float] = ..., rtt_p99_s: _Optional[float] = ..., rtt_max_s: _Optional[float] = ..., states_received: _Optional[int] = ..., missing_states: _Optional[int] = ..., lost: _Optional[int] = ..., duplicates: _Optional[int] = ..., reordered: _Optional[int] = ..., malformed_size: _Optional[int] = ..., malformed_magic: _Optional[int] = ..., malformed_version: _Optional[int] = ..., malformed_crc: _Optional[int] = ..., malformed_layout: _Optional[int] = ..., stale: _Optional[int] = ..., rig_missed_total: _Optional[int] = ..., rig_late_total: _Optional[int] = ..., rig_malformed_total: _Optional[int] = ..., success_rate: _Optional[float] = ..., resent_commands: _Optional[int] = ..., local_address: _Optional[str] = ..., foreign: _Optional[int] = ...) -> None: ...
