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

class Law(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    LAW_UNSPECIFIED: _ClassVar[Law]
    LAW_LINEAR: _ClassVar[Law]
    LAW_TDE_LINEAR: _ClassVar[Law]
    LAW_SYN_TDE_LINEAR: _ClassVar[Law]
    LAW_SYN_TDE_SMC: _ClassVar[Law]
    LAW_SYN_TDE_NFTSMC: _ClassVar[Law]

class SyncMatrix(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    SYNC_MATRIX_UNSPECIFIED: _ClassVar[SyncMatrix]
    SYNC_MATRIX_CYCLIC: _ClassVar[SyncMatrix]
    SYNC_MATRIX_TRIDIAGONAL: _ClassVar[SyncMatrix]

class VelocitySource(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    VELOCITY_SOURCE_UNSPECIFIED: _ClassVar[VelocitySource]
    VELOCITY_SOURCE_MEASURED: _ClassVar[VelocitySource]
    VELOCITY_SOURCE_DIFFERENCE: _ClassVar[VelocitySource]

class Clock(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    CLOCK_UNSPECIFIED: _ClassVar[Clock]
    CLOCK_REALTIME: _ClassVar[Clock]
    CLOCK_ACCELERATED: _ClassVar[Clock]

class RunState(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    RUN_STATE_UNSPECIFIED: _ClassVar[RunState]
    RUN_STATE_RUNNING: _ClassVar[RunState]
    RUN_STATE_ENDED: _ClassVar[RunState]
    RUN_STATE_INTERRUPTED: _ClassVar[RunState]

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

class RunOrder(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    RUN_ORDER_UNSPECIFIED: _ClassVar[RunOrder]
    RUN_ORDER_OLDEST_FIRST: _ClassVar[RunOrder]
    RUN_ORDER_NEWEST_FIRST: _ClassVar[RunOrder]

class SampleField(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    SAMPLE_FIELD_UNSPECIFIED: _ClassVar[SampleField]
    SAMPLE_FIELD_Q_D: _ClassVar[SampleField]
    SAMPLE_FIELD_Q: _ClassVar[SampleField]
    SAMPLE_FIELD_E: _ClassVar[SampleField]
    SAMPLE_FIELD_E_S: _ClassVar[SampleField]
    SAMPLE_FIELD_E_C: _ClassVar[SampleField]
    SAMPLE_FIELD_S: _ClassVar[SampleField]
    SAMPLE_FIELD_FORCE: _ClassVar[SampleField]
    SAMPLE_FIELD_H_HAT: _ClassVar[SampleField]
    SAMPLE_FIELD_ESTIMATION_ERROR: _ClassVar[SampleField]
    SAMPLE_FIELD_X: _ClassVar[SampleField]
    SAMPLE_FIELD_X_D: _ClassVar[SampleField]

class SweepCombine(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    SWEEP_COMBINE_PRODUCT: _ClassVar[SweepCombine]
    SWEEP_COMBINE_ZIP: _ClassVar[SweepCombine]

class SweepState(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    SWEEP_STATE_UNSPECIFIED: _ClassVar[SweepState]
    SWEEP_STATE_RUNNING: _ClassVar[SweepState]
    SWEEP_STATE_COMPLETED: _ClassVar[SweepState]
    SWEEP_STATE_CANCELLED: _ClassVar[SweepState]
    SWEEP_STATE_FAILED: _ClassVar[SweepState]
    SWEEP_STATE_INTERRUPTED: _ClassVar[SweepState]

class SweepOutcome(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    SWEEP_OUTCOME_UNSPECIFIED: _ClassVar[SweepOutcome]
    SWEEP_OUTCOME_COMPLETED: _ClassVar[SweepOutcome]
    SWEEP_OUTCOME_HALTED: _ClassVar[SweepOutcome]
    SWEEP_OUTCOME_FAULTED: _ClassVar[SweepOutcome]
    SWEEP_OUTCOME_INVALID: _ClassVar[SweepOutcome]

class TuneKind(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    TUNE_KIND_REAL: _ClassVar[TuneKind]
    TUNE_KIND_INTEGER: _ClassVar[TuneKind]
    TUNE_KIND_ODD: _ClassVar[TuneKind]

class TuningState(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    TUNING_STATE_UNSPECIFIED: _ClassVar[TuningState]
    TUNING_STATE_RUNNING: _ClassVar[TuningState]
    TUNING_STATE_COMPLETED: _ClassVar[TuningState]
    TUNING_STATE_CANCELLED: _ClassVar[TuningState]
    TUNING_STATE_FAILED: _ClassVar[TuningState]
    TUNING_STATE_INTERRUPTED: _ClassVar[TuningState]
RIG_KIND_UNSPECIFIED: RigKind
RIG_KIND_SIMULATED: RigKind
RIG_KIND_REMOTE: RigKind
RIG_STATE_UNSPECIFIED: RigState
RIG_STATE_IDLE: RigState
RIG_STATE_RUNNING: RigState
RIG_STATE_FAULTED: RigState
RIG_STATE_ESTOPPED: RigState
RIG_STATE_STARTING: RigState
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
LINK_STATE_UNSPECIFIED: LinkState
LINK_STATE_DISCONNECTED: LinkState
LINK_STATE_CONNECTED: LinkState
LINK_STATE_RUNNING: LinkState
LINK_STATE_FAULTED: LinkState
LINK_MODE_UNSPECIFIED: LinkMode
LINK_MODE_RIG_CLOCKED: LinkMode
LINK_MODE_LOCKSTEP: LinkMode
LAW_UNSPECIFIED: Law
LAW_LINEAR: Law
LAW_TDE_LINEAR: Law
LAW_SYN_TDE_LINEAR: Law
LAW_SYN_TDE_SMC: Law
LAW_SYN_TDE_NFTSMC: Law
SYNC_MATRIX_UNSPECIFIED: SyncMatrix
SYNC_MATRIX_CYCLIC: SyncMatrix
SYNC_MATRIX_TRIDIAGONAL: SyncMatrix
VELOCITY_SOURCE_UNSPECIFIED: VelocitySource
VELOCITY_SOURCE_MEASURED: VelocitySource
VELOCITY_SOURCE_DIFFERENCE: VelocitySource
CLOCK_UNSPECIFIED: Clock
CLOCK_REALTIME: Clock
CLOCK_ACCELERATED: Clock
RUN_STATE_UNSPECIFIED: RunState
RUN_STATE_RUNNING: RunState
RUN_STATE_ENDED: RunState
RUN_STATE_INTERRUPTED: RunState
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
RUN_ORDER_UNSPECIFIED: RunOrder
RUN_ORDER_OLDEST_FIRST: RunOrder
RUN_ORDER_NEWEST_FIRST: RunOrder
SAMPLE_FIELD_UNSPECIFIED: SampleField
SAMPLE_FIELD_Q_D: SampleField
SAMPLE_FIELD_Q: SampleField
SAMPLE_FIELD_E: SampleField
SAMPLE_FIELD_E_S: SampleField
SAMPLE_FIELD_E_C: SampleField
SAMPLE_FIELD_S: SampleField
SAMPLE_FIELD_FORCE: SampleField
SAMPLE_FIELD_H_HAT: SampleField
SAMPLE_FIELD_ESTIMATION_ERROR: SampleField
SAMPLE_FIELD_X: SampleField
SAMPLE_FIELD_X_D: SampleField
SWEEP_COMBINE_PRODUCT: SweepCombine
SWEEP_COMBINE_ZIP: SweepCombine
SWEEP_STATE_UNSPECIFIED: SweepState
SWEEP_STATE_RUNNING: SweepState
SWEEP_STATE_COMPLETED: SweepState
SWEEP_STATE_CANCELLED: SweepState
SWEEP_STATE_FAILED: SweepState
SWEEP_STATE_INTERRUPTED: SweepState
SWEEP_OUTCOME_UNSPECIFIED: SweepOutcome
SWEEP_OUTCOME_COMPLETED: SweepOutcome
SWEEP_OUTCOME_HALTED: SweepOutcome
SWEEP_OUTCOME_FAULTED: SweepOutcome
SWEEP_OUTCOME_INVALID: SweepOutcome
TUNE_KIND_REAL: TuneKind
TUNE_KIND_INTEGER: TuneKind
TUNE_KIND_ODD: TuneKind
TUNING_STATE_UNSPECIFIED: TuningState
TUNING_STATE_RUNNING: TuningState
TUNING_STATE_COMPLETED: TuningState
TUNING_STATE_CANCELLED: TuningState
TUNING_STATE_FAILED: TuningState
TUNING_STATE_INTERRUPTED: TuningState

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
    end_reason: EndReason
    halt: Halt
    fault: str
    def __init__(self, run_id: _Optional[str] = ..., end_reason: _Optional[_Union[EndReason, str]] = ..., halt: _Optional[_Union[Halt, _Mapping]] = ..., fault: _Optional[str] = ...) -> None: ...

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

class EStopRequest(_message.Message):
    __slots__ = ("rig_id", "by")
    RIG_ID_FIELD_NUMBER: _ClassVar[int]
    BY_FIELD_NUMBER: _ClassVar[int]
    rig_id: str
    by: str
    def __init__(self, rig_id: _Optional[str] = ..., by: _Optional[str] = ...) -> None: ...

class EStopResponse(_message.Message):
    __slots__ = ("rigs",)
    RIGS_FIELD_NUMBER: _ClassVar[int]
    rigs: _containers.RepeatedCompositeFieldContainer[Rig]
    def __init__(self, rigs: _Optional[_Iterable[_Union[Rig, _Mapping]]] = ...) -> None: ...

class ResetRigRequest(_message.Message):
    __slots__ = ("rig_id", "by")
    RIG_ID_FIELD_NUMBER: _ClassVar[int]
    BY_FIELD_NUMBER: _ClassVar[int]
    rig_id: str
    by: str
    def __init__(self, rig_id: _Optional[str] = ..., by: _Optional[str] = ...) -> None: ...

class AcquireLeaseRequest(_message.Message):
    __slots__ = ("rig_id", "holder", "timeout_s", "take_over")
    RIG_ID_FIELD_NUMBER: _ClassVar[int]
    HOLDER_FIELD_NUMBER: _ClassVar[int]
    TIMEOUT_S_FIELD_NUMBER: _ClassVar[int]
    TAKE_OVER_FIELD_NUMBER: _ClassVar[int]
    rig_id: str
    holder: str
    timeout_s: float
    take_over: bool
    def __init__(self, rig_id: _Optional[str] = ..., holder: _Optional[str] = ..., timeout_s: _Optional[float] = ..., take_over: _Optional[bool] = ...) -> None: ...

class RetainLeaseRequest(_message.Message):
    __slots__ = ("lease_id",)
    LEASE_ID_FIELD_NUMBER: _ClassVar[int]
    lease_id: str
    def __init__(self, lease_id: _Optional[str] = ...) -> None: ...

class ReleaseLeaseRequest(_message.Message):
    __slots__ = ("lease_id",)
    LEASE_ID_FIELD_NUMBER: _ClassVar[int]
    lease_id: str
    def __init__(self, lease_id: _Optional[str] = ...) -> None: ...

class ReleaseLeaseResponse(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class Switching(_message.Message):
    __slots__ = ("kind", "phi")
    class Kind(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        KIND_UNSPECIFIED: _ClassVar[Switching.Kind]
        KIND_SIGN: _ClassVar[Switching.Kind]
        KIND_SAT: _ClassVar[Switching.Kind]
        KIND_TANH: _ClassVar[Switching.Kind]
    KIND_UNSPECIFIED: Switching.Kind
    KIND_SIGN: Switching.Kind
    KIND_SAT: Switching.Kind
    KIND_TANH: Switching.Kind
    KIND_FIELD_NUMBER: _ClassVar[int]
    PHI_FIELD_NUMBER: _ClassVar[int]
    kind: Switching.Kind
    phi: float
    def __init__(self, kind: _Optional[_Union[Switching.Kind, str]] = ..., phi: _Optional[float] = ...) -> None: ...

class LinearGains(_message.Message):
    __slots__ = ("mbar_kg", "kp", "kd")
    MBAR_KG_FIELD_NUMBER: _ClassVar[int]
    KP_FIELD_NUMBER: _ClassVar[int]
    KD_FIELD_NUMBER: _ClassVar[int]
    mbar_kg: _containers.RepeatedScalarFieldContainer[float]
    kp: _containers.RepeatedScalarFieldContainer[float]
    kd: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, mbar_kg: _Optional[_Iterable[float]] = ..., kp: _Optional[_Iterable[float]] = ..., kd: _Optional[_Iterable[float]] = ...) -> None: ...

class SynLinearGains(_message.Message):
    __slots__ = ("mbar_kg", "kp", "kd", "alpha")
    MBAR_KG_FIELD_NUMBER: _ClassVar[int]
    KP_FIELD_NUMBER: _ClassVar[int]
    KD_FIELD_NUMBER: _ClassVar[int]
    ALPHA_FIELD_NUMBER: _ClassVar[int]
    mbar_kg: _containers.RepeatedScalarFieldContainer[float]
    kp: _containers.RepeatedScalarFieldContainer[float]
    kd: _containers.RepeatedScalarFieldContainer[float]
    alpha: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, mbar_kg: _Optional[_Iterable[float]] = ..., kp: _Optional[_Iterable[float]] = ..., kd: _Optional[_Iterable[float]] = ..., alpha: _Optional[_Iterable[float]] = ...) -> None: ...

class SmcGains(_message.Message):
    __slots__ = ("mbar_kg", "k1", "ke", "ksw", "alpha", "switching")
    MBAR_KG_FIELD_NUMBER: _ClassVar[int]
    K1_FIELD_NUMBER: _ClassVar[int]
    KE_FIELD_NUMBER: _ClassVar[int]
    KSW_FIELD_NUMBER: _ClassVar[int]
    ALPHA_FIELD_NUMBER: _ClassVar[int]
    SWITCHING_FIELD_NUMBER: _ClassVar[int]
    mbar_kg: _containers.RepeatedScalarFieldContainer[float]
    k1: _containers.RepeatedScalarFieldContainer[float]
    ke: _containers.RepeatedScalarFieldContainer[float]
    ksw: _containers.RepeatedScalarFieldContainer[float]
    alpha: _containers.RepeatedScalarFieldContainer[float]
    switching: Switching
    def __init__(self, mbar_kg: _Optional[_Iterable[float]] = ..., k1: _Optional[_Iterable[float]] = ..., ke: _Optional[_Iterable[float]] = ..., ksw: _Optional[_Iterable[float]] = ..., alpha: _Optional[_Iterable[float]] = ..., switching: _Optional[_Union[Switching, _Mapping]] = ...) -> None: ...

class NftsmcGains(_message.Message):
    __slots__ = ("mbar_kg", "p1", "q1", "p2", "q2", "k1", "k2", "k", "ksw", "alpha", "switching")
    MBAR_KG_FIELD_NUMBER: _ClassVar[int]
    P1_FIELD_NUMBER: _ClassVar[int]
    Q1_FIELD_NUMBER: _ClassVar[int]
    P2_FIELD_NUMBER: _ClassVar[int]
    Q2_FIELD_NUMBER: _ClassVar[int]
    K1_FIELD_NUMBER: _ClassVar[int]
    K2_FIELD_NUMBER: _ClassVar[int]
    K_FIELD_NUMBER: _ClassVar[int]
    KSW_FIELD_NUMBER: _ClassVar[int]
    ALPHA_FIELD_NUMBER: _ClassVar[int]
    SWITCHING_FIELD_NUMBER: _ClassVar[int]
    mbar_kg: _containers.RepeatedScalarFieldContainer[float]
    p1: int
    q1: int
    p2: int
    q2: int
    k1: _containers.RepeatedScalarFieldContainer[float]
    k2: _containers.RepeatedScalarFieldContainer[float]
    k: _containers.RepeatedScalarFieldContainer[float]
    ksw: _containers.RepeatedScalarFieldContainer[float]
    alpha: _containers.RepeatedScalarFieldContainer[float]
    switching: Switching
    def __init__(self, mbar_kg: _Optional[_Iterable[float]] = ..., p1: _Optional[int] = ..., q1: _Optional[int] = ..., p2: _Optional[int] = ..., q2: _Optional[int] = ..., k1: _Optional[_Iterable[float]] = ..., k2: _Optional[_Iterable[float]] = ..., k: _Optional[_Iterable[float]] = ..., ksw: _Optional[_Iterable[float]] = ..., alpha: _Optional[_Iterable[float]] = ..., switching: _Optional[_Union[Switching, _Mapping]] = ...) -> None: ...

class LawGains(_message.Message):
    __slots__ = ("linear", "tde_linear", "syn_tde_linear", "syn_tde_smc", "syn_tde_nftsmc")
    LINEAR_FIELD_NUMBER: _ClassVar[int]
    TDE_LINEAR_FIELD_NUMBER: _ClassVar[int]
    SYN_TDE_LINEAR_FIELD_NUMBER: _ClassVar[int]
    SYN_TDE_SMC_FIELD_NUMBER: _ClassVar[int]
    SYN_TDE_NFTSMC_FIELD_NUMBER: _ClassVar[int]
    linear: LinearGains
    tde_linear: LinearGains
    syn_tde_linear: SynLinearGains
    syn_tde_smc: SmcGains
    syn_tde_nftsmc: NftsmcGains
    def __init__(self, linear: _Optional[_Union[LinearGains, _Mapping]] = ..., tde_linear: _Optional[_Union[LinearGains, _Mapping]] = ..., syn_tde_linear: _Optional[_Union[SynLinearGains, _Mapping]] = ..., syn_tde_smc: _Optional[_Union[SmcGains, _Mapping]] = ..., syn_tde_nftsmc: _Optional[_Union[NftsmcGains, _Mapping]] = ...) -> None: ...

class ControllerSpec(_message.Message):
    __slots__ = ("gains", "period_s", "sync", "velocity", "preload_n")
    GAINS_FIELD_NUMBER: _ClassVar[int]
    PERIOD_S_FIELD_NUMBER: _ClassVar[int]
    SYNC_FIELD_NUMBER: _ClassVar[int]
    VELOCITY_FIELD_NUMBER: _ClassVar[int]
    PRELOAD_N_FIELD_NUMBER: _ClassVar[int]
    gains: LawGains
    period_s: float
    sync: SyncMatrix
    velocity: VelocitySource
    preload_n: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, gains: _Optional[_Union[LawGains, _Mapping]] = ..., period_s: _Optional[float] = ..., sync: _Optional[_Union[SyncMatrix, str]] = ..., velocity: _Optional[_Union[VelocitySource, str]] = ..., preload_n: _Optional[_Iterable[float]] = ...) -> None: ...

class Controller(_message.Message):
    __slots__ = ("id", "rig_id", "law", "spec", "active_run_id")
    ID_FIELD_NUMBER: _ClassVar[int]
    RIG_ID_FIELD_NUMBER: _ClassVar[int]
    LAW_FIELD_NUMBER: _ClassVar[int]
    SPEC_FIELD_NUMBER: _ClassVar[int]
    ACTIVE_RUN_ID_FIELD_NUMBER: _ClassVar[int]
    id: str
    rig_id: str
    law: Law
    spec: ControllerSpec
    active_run_id: str
    def __init__(self, id: _Optional[str] = ..., rig_id: _Optional[str] = ..., law: _Optional[_Union[Law, str]] = ..., spec: _Optional[_Union[ControllerSpec, _Mapping]] = ..., active_run_id: _Optional[str] = ...) -> None: ...

class CreateControllerRequest(_message.Message):
    __slots__ = ("rig_id", "preset", "spec", "tuned_preset", "preset_switching")
    RIG_ID_FIELD_NUMBER: _ClassVar[int]
    PRESET_FIELD_NUMBER: _ClassVar[int]
    SPEC_FIELD_NUMBER: _ClassVar[int]
    TUNED_PRESET_FIELD_NUMBER: _ClassVar[int]
    PRESET_SWITCHING_FIELD_NUMBER: _ClassVar[int]
    rig_id: str
    preset: Law
    spec: ControllerSpec
    tuned_preset: str
    preset_switching: Switching
    def __init__(self, rig_id: _Optional[str] = ..., preset: _Optional[_Union[Law, str]] = ..., spec: _Optional[_Union[ControllerSpec, _Mapping]] = ..., tuned_preset: _Optional[str] = ..., preset_switching: _Optional[_Union[Switching, _Mapping]] = ...) -> None: ...

class GetControllerRequest(_message.Message):
    __slots__ = ("controller_id",)
    CONTROLLER_ID_FIELD_NUMBER: _ClassVar[int]
    controller_id: str
    def __init__(self, controller_id: _Optional[str] = ...) -> None: ...

class ListControllersRequest(_message.Message):
    __slots__ = ("rig_id",)
    RIG_ID_FIELD_NUMBER: _ClassVar[int]
    rig_id: str
    def __init__(self, rig_id: _Optional[str] = ...) -> None: ...

class ListControllersResponse(_message.Message):
    __slots__ = ("controllers",)
    CONTROLLERS_FIELD_NUMBER: _ClassVar[int]
    controllers: _containers.RepeatedCompositeFieldContainer[Controller]
    def __init__(self, controllers: _Optional[_Iterable[_Union[Controller, _Mapping]]] = ...) -> None: ...

class UpdateControllerRequest(_message.Message):
    __slots__ = ("controller_id", "spec", "lease_id")
    CONTROLLER_ID_FIELD_NUMBER: _ClassVar[int]
    SPEC_FIELD_NUMBER: _ClassVar[int]
    LEASE_ID_FIELD_NUMBER: _ClassVar[int]
    controller_id: str
    spec: ControllerSpec
    lease_id: str
    def __init__(self, controller_id: _Optional[str] = ..., spec: _Optional[_Union[ControllerSpec, _Mapping]] = ..., lease_id: _Optional[str] = ...) -> None: ...

class UpdateControllerResponse(_message.Message):
    __slots__ = ("controller", "applied_to_run", "effective_tick")
    CONTROLLER_FIELD_NUMBER: _ClassVar[int]
    APPLIED_TO_RUN_FIELD_NUMBER: _ClassVar[int]
    EFFECTIVE_TICK_FIELD_NUMBER: _ClassVar[int]
    controller: Controller
    applied_to_run: bool
    effective_tick: int
    def __init__(self, controller: _Optional[_Union[Controller, _Mapping]] = ..., applied_to_run: _Optional[bool] = ..., effective_tick: _Optional[int] = ...) -> None: ...

class DeleteControllerRequest(_message.Message):
    __slots__ = ("controller_id",)
    CONTROLLER_ID_FIELD_NUMBER: _ClassVar[int]
    controller_id: str
    def __init__(self, controller_id: _Optional[str] = ...) -> None: ...

class DeleteControllerResponse(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class HeartbeatRequest(_message.Message):
    __slots__ = ("run_id",)
    RUN_ID_FIELD_NUMBER: _ClassVar[int]
    run_id: str
    def __init__(self, run_id: _Optional[str] = ...) -> None: ...

class HeartbeatResponse(_message.Message):
    __slots__ = ("window_s", "ticks_done")
    WINDOW_S_FIELD_NUMBER: _ClassVar[int]
    TICKS_DONE_FIELD_NUMBER: _ClassVar[int]
    window_s: float
    ticks_done: int
    def __init__(self, window_s: _Optional[float] = ..., ticks_done: _Optional[int] = ...) -> None: ...

class Point(_message.Message):
    __slots__ = ("x_m", "y_m")
    X_M_FIELD_NUMBER: _ClassVar[int]
    Y_M_FIELD_NUMBER: _ClassVar[int]
    x_m: float
    y_m: float
    def __init__(self, x_m: _Optional[float] = ..., y_m: _Optional[float] = ...) -> None: ...

class Waypoint(_message.Message):
    __slots__ = ("time_s", "position")
    TIME_S_FIELD_NUMBER: _ClassVar[int]
    POSITION_FIELD_NUMBER: _ClassVar[int]
    time_s: float
    position: Point
    def __init__(self, time_s: _Optional[float] = ..., position: _Optional[_Union[Point, _Mapping]] = ...) -> None: ...

class Trajectory(_message.Message):
    __slots__ = ("paper", "circle", "line", "minimum_jerk", "waypoints")
    class Paper(_message.Message):
        __slots__ = ()
        def __init__(self) -> None: ...
    class Circle(_message.Message):
        __slots__ = ("center", "radius_m", "angular_velocity_rad_s", "phase_rad")
        CENTER_FIELD_NUMBER: _ClassVar[int]
        RADIUS_M_FIELD_NUMBER: _ClassVar[int]
        ANGULAR_VELOCITY_RAD_S_FIELD_NUMBER: _ClassVar[int]
        PHASE_RAD_FIELD_NUMBER: _ClassVar[int]
        center: Point
        radius_m: float
        angular_velocity_rad_s: float
        phase_rad: float
        def __init__(self, center: _Optional[_Union[Point, _Mapping]] = ..., radius_m: _Optional[float] = ..., angular_velocity_rad_s: _Optional[float] = ..., phase_rad: _Optional[float] = ...) -> None: ...
    class Line(_message.Message):
        __slots__ = ("start", "end", "duration_s")
        START_FIELD_NUMBER: _ClassVar[int]
        END_FIELD_NUMBER: _ClassVar[int]
        DURATION_S_FIELD_NUMBER: _ClassVar[int]
        start: Point
        end: Point
        duration_s: float
        def __init__(self, start: _Optional[_Union[Point, _Mapping]] = ..., end: _Optional[_Union[Point, _Mapping]] = ..., duration_s: _Optional[float] = ...) -> None: ...
    class MinimumJerk(_message.Message):
        __slots__ = ("start", "end", "duration_s")
        START_FIELD_NUMBER: _ClassVar[int]
        END_FIELD_NUMBER: _ClassVar[int]
        DURATION_S_FIELD_NUMBER: _ClassVar[int]
        start: Point
        end: Point
        duration_s: float
        def __init__(self, start: _Optional[_Union[Point, _Mapping]] = ..., end: _Optional[_Union[Point, _Mapping]] = ..., duration_s: _Optional[float] = ...) -> None: ...
    class Waypoints(_message.Message):
        __slots__ = ("points",)
        POINTS_FIELD_NUMBER: _ClassVar[int]
        points: _containers.RepeatedCompositeFieldContainer[Waypoint]
        def __init__(self, points: _Optional[_Iterable[_Union[Waypoint, _Mapping]]] = ...) -> None: ...
    PAPER_FIELD_NUMBER: _ClassVar[int]
    CIRCLE_FIELD_NUMBER: _ClassVar[int]
    LINE_FIELD_NUMBER: _ClassVar[int]
    MINIMUM_JERK_FIELD_NUMBER: _ClassVar[int]
    WAYPOINTS_FIELD_NUMBER: _ClassVar[int]
    paper: Trajectory.Paper
    circle: Trajectory.Circle
    line: Trajectory.Line
    minimum_jerk: Trajectory.MinimumJerk
    waypoints: Trajectory.Waypoints
    def __init__(self, paper: _Optional[_Union[Trajectory.Paper, _Mapping]] = ..., circle: _Optional[_Union[Trajectory.Circle, _Mapping]] = ..., line: _Optional[_Union[Trajectory.Line, _Mapping]] = ..., minimum_jerk: _Optional[_Union[Trajectory.MinimumJerk, _Mapping]] = ..., waypoints: _Optional[_Union[Trajectory.Waypoints, _Mapping]] = ...) -> None: ...

class SimulationOptions(_message.Message):
    __slots__ = ("mass_scale", "step_force_n", "step_start_s", "sine_amplitude_n", "sine_frequency_hz", "sine_phase_rad", "noise_std_n", "position_resolution_m", "position_noise_std_m", "velocity_noise_std_m_s", "seed", "substeps", "sensor_failure_at_s")
    MASS_SCALE_FIELD_NUMBER: _ClassVar[int]
    STEP_FORCE_N_FIELD_NUMBER: _ClassVar[int]
    STEP_START_S_FIELD_NUMBER: _ClassVar[int]
    SINE_AMPLITUDE_N_FIELD_NUMBER: _ClassVar[int]
    SINE_FREQUENCY_HZ_FIELD_NUMBER: _ClassVar[int]
    SINE_PHASE_RAD_FIELD_NUMBER: _ClassVar[int]
    NOISE_STD_N_FIELD_NUMBER: _ClassVar[int]
    POSITION_RESOLUTION_M_FIELD_NUMBER: _ClassVar[int]
    POSITION_NOISE_STD_M_FIELD_NUMBER: _ClassVar[int]
    VELOCITY_NOISE_STD_M_S_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    SUBSTEPS_FIELD_NUMBER: _ClassVar[int]
    SENSOR_FAILURE_AT_S_FIELD_NUMBER: _ClassVar[int]
    mass_scale: float
    step_force_n: _containers.RepeatedScalarFieldContainer[float]
    step_start_s: float
    sine_amplitude_n: _containers.RepeatedScalarFieldContainer[float]
    sine_frequency_hz: float
    sine_phase_rad: float
    noise_std_n: _containers.RepeatedScalarFieldContainer[float]
    position_resolution_m: float
    position_noise_std_m: float
    velocity_noise_std_m_s: float
    seed: int
    substeps: int
    sensor_failure_at_s: float
    def __init__(self, mass_scale: _Optional[float] = ..., step_force_n: _Optional[_Iterable[float]] = ..., step_start_s: _Optional[float] = ..., sine_amplitude_n: _Optional[_Iterable[float]] = ..., sine_frequency_hz: _Optional[float] = ..., sine_phase_rad: _Optional[float] = ..., noise_std_n: _Optional[_Iterable[float]] = ..., position_resolution_m: _Optional[float] = ..., position_noise_std_m: _Optional[float] = ..., velocity_noise_std_m_s: _Optional[float] = ..., seed: _Optional[int] = ..., substeps: _Optional[int] = ..., sensor_failure_at_s: _Optional[float] = ...) -> None: ...

class StartRunRequest(_message.Message):
    __slots__ = ("controller_id", "trajectory", "duration_s", "clock", "simulation", "heartbeat_window_s", "lease_id")
    CONTROLLER_ID_FIELD_NUMBER: _ClassVar[int]
    TRAJECTORY_FIELD_NUMBER: _ClassVar[int]
    DURATION_S_FIELD_NUMBER: _ClassVar[int]
    CLOCK_FIELD_NUMBER: _ClassVar[int]
    SIMULATION_FIELD_NUMBER: _ClassVar[int]
    HEARTBEAT_WINDOW_S_FIELD_NUMBER: _ClassVar[int]
    LEASE_ID_FIELD_NUMBER: _ClassVar[int]
    controller_id: str
    trajectory: Trajectory
    duration_s: float
    clock: Clock
    simulation: SimulationOptions
    heartbeat_window_s: float
    lease_id: str
    def __init__(self, controller_id: _Optional[str] = ..., trajectory: _Optional[_Union[Trajectory, _Mapping]] = ..., duration_s: _Optional[float] = ..., clock: _Optional[_Union[Clock, str]] = ..., simulation: _Optional[_Union[SimulationOptions, _Mapping]] = ..., heartbeat_window_s: _Optional[float] = ..., lease_id: _Optional[str] = ...) -> None: ...

class Metrics(_message.Message):
    __slots__ = ("ticks", "aate_mm", "aase_mm", "aace_mm", "aaee_n", "rms_e_mm", "max_abs_e_mm", "max_abs_force_n", "chattering_n")
    TICKS_FIELD_NUMBER: _ClassVar[int]
    AATE_MM_FIELD_NUMBER: _ClassVar[int]
    AASE_MM_FIELD_NUMBER: _ClassVar[int]
    AACE_MM_FIELD_NUMBER: _ClassVar[int]
    AAEE_N_FIELD_NUMBER: _ClassVar[int]
    RMS_E_MM_FIELD_NUMBER: _ClassVar[int]
    MAX_ABS_E_MM_FIELD_NUMBER: _ClassVar[int]
    MAX_ABS_FORCE_N_FIELD_NUMBER: _ClassVar[int]
    CHATTERING_N_FIELD_NUMBER: _ClassVar[int]
    ticks: int
    aate_mm: _containers.RepeatedScalarFieldContainer[float]
    aase_mm: _containers.RepeatedScalarFieldContainer[float]
    aace_mm: _containers.RepeatedScalarFieldContainer[float]
    aaee_n: _containers.RepeatedScalarFieldContainer[float]
    rms_e_mm: _containers.RepeatedScalarFieldContainer[float]
    max_abs_e_mm: _containers.RepeatedScalarFieldContainer[float]
    max_abs_force_n: float
    chattering_n: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, ticks: _Optional[int] = ..., aate_mm: _Optional[_Iterable[float]] = ..., aase_mm: _Optional[_Iterable[float]] = ..., aace_mm: _Optional[_Iterable[float]] = ..., aaee_n: _Optional[_Iterable[float]] = ..., rms_e_mm: _Optional[_Iterable[float]] = ..., max_abs_e_mm: _Optional[_Iterable[float]] = ..., max_abs_force_n: _Optional[float] = ..., chattering_n: _Optional[_Iterable[float]] = ...) -> None: ...

class LoopTiming(_message.Message):
    __slots__ = ("samples", "period_error_p50_s", "period_error_p99_s", "period_error_p999_s", "period_error_max_s", "overruns", "missed_ticks")
    SAMPLES_FIELD_NUMBER: _ClassVar[int]
    PERIOD_ERROR_P50_S_FIELD_NUMBER: _ClassVar[int]
    PERIOD_ERROR_P99_S_FIELD_NUMBER: _ClassVar[int]
    PERIOD_ERROR_P999_S_FIELD_NUMBER: _ClassVar[int]
    PERIOD_ERROR_MAX_S_FIELD_NUMBER: _ClassVar[int]
    OVERRUNS_FIELD_NUMBER: _ClassVar[int]
    MISSED_TICKS_FIELD_NUMBER: _ClassVar[int]
    samples: int
    period_error_p50_s: float
    period_error_p99_s: float
    period_error_p999_s: float
    period_error_max_s: float
    overruns: int
    missed_ticks: int
    def __init__(self, samples: _Optional[int] = ..., period_error_p50_s: _Optional[float] = ..., period_error_p99_s: _Optional[float] = ..., period_error_p999_s: _Optional[float] = ..., period_error_max_s: _Optional[float] = ..., overruns: _Optional[int] = ..., missed_ticks: _Optional[int] = ...) -> None: ...

class Run(_message.Message):
    __slots__ = ("id", "rig_id", "controller_id", "law", "clock", "state", "end_reason", "fault", "ticks_done", "total_ticks", "period_s", "progress", "metrics", "timing", "telemetry_dropped", "recording_path", "started_unix_s", "realtime_elevated", "halt", "saturated_ticks", "heartbeat_window_s", "lease_id", "spec", "updates", "recording_bytes", "link", "realtime_cpus")
    ID_FIELD_NUMBER: _ClassVar[int]
    RIG_ID_FIELD_NUMBER: _ClassVar[int]
    CONTROLLER_ID_FIELD_NUMBER: _ClassVar[int]
    LAW_FIELD_NUMBER: _ClassVar[int]
    CLOCK_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    END_REASON_FIELD_NUMBER: _ClassVar[int]
    FAULT_FIELD_NUMBER: _ClassVar[int]
    TICKS_DONE_FIELD_NUMBER: _ClassVar[int]
    TOTAL_TICKS_FIELD_NUMBER: _ClassVar[int]
    PERIOD_S_FIELD_NUMBER: _ClassVar[int]
    PROGRESS_FIELD_NUMBER: _ClassVar[int]
    METRICS_FIELD_NUMBER: _ClassVar[int]
    TIMING_FIELD_NUMBER: _ClassVar[int]
    TELEMETRY_DROPPED_FIELD_NUMBER: _ClassVar[int]
    RECORDING_PATH_FIELD_NUMBER: _ClassVar[int]
    STARTED_UNIX_S_FIELD_NUMBER: _ClassVar[int]
    REALTIME_ELEVATED_FIELD_NUMBER: _ClassVar[int]
    HALT_FIELD_NUMBER: _ClassVar[int]
    SATURATED_TICKS_FIELD_NUMBER: _ClassVar[int]
    HEARTBEAT_WINDOW_S_FIELD_NUMBER: _ClassVar[int]
    LEASE_ID_FIELD_NUMBER: _ClassVar[int]
    SPEC_FIELD_NUMBER: _ClassVar[int]
    UPDATES_FIELD_NUMBER: _ClassVar[int]
    RECORDING_BYTES_FIELD_NUMBER: _ClassVar[int]
    LINK_FIELD_NUMBER: _ClassVar[int]
    REALTIME_CPUS_FIELD_NUMBER: _ClassVar[int]
    id: str
    rig_id: str
    controller_id: str
    law: Law
    clock: Clock
    state: RunState
    end_reason: EndReason
    fault: str
    ticks_done: int
    total_ticks: int
    period_s: float
    progress: float
    metrics: Metrics
    timing: LoopTiming
    telemetry_dropped: int
    recording_path: str
    started_unix_s: float
    realtime_elevated: bool
    halt: Halt
    saturated_ticks: _containers.RepeatedScalarFieldContainer[int]
    heartbeat_window_s: float
    lease_id: str
    spec: ControllerSpec
    updates: int
    recording_bytes: int
    link: RunLink
    realtime_cpus: _containers.RepeatedScalarFieldContainer[int]
    def __init__(self, id: _Optional[str] = ..., rig_id: _Optional[str] = ..., controller_id: _Optional[str] = ..., law: _Optional[_Union[Law, str]] = ..., clock: _Optional[_Union[Clock, str]] = ..., state: _Optional[_Union[RunState, str]] = ..., end_reason: _Optional[_Union[EndReason, str]] = ..., fault: _Optional[str] = ..., ticks_done: _Optional[int] = ..., total_ticks: _Optional[int] = ..., period_s: _Optional[float] = ..., progress: _Optional[float] = ..., metrics: _Optional[_Union[Metrics, _Mapping]] = ..., timing: _Optional[_Union[LoopTiming, _Mapping]] = ..., telemetry_dropped: _Optional[int] = ..., recording_path: _Optional[str] = ..., started_unix_s: _Optional[float] = ..., realtime_elevated: _Optional[bool] = ..., halt: _Optional[_Union[Halt, _Mapping]] = ..., saturated_ticks: _Optional[_Iterable[int]] = ..., heartbeat_window_s: _Optional[float] = ..., lease_id: _Optional[str] = ..., spec: _Optional[_Union[ControllerSpec, _Mapping]] = ..., updates: _Optional[int] = ..., recording_bytes: _Optional[int] = ..., link: _Optional[_Union[RunLink, _Mapping]] = ..., realtime_cpus: _Optional[_Iterable[int]] = ...) -> None: ...

class StopRunRequest(_message.Message):
    __slots__ = ("run_id", "lease_id")
    RUN_ID_FIELD_NUMBER: _ClassVar[int]
    LEASE_ID_FIELD_NUMBER: _ClassVar[int]
    run_id: str
    lease_id: str
    def __init__(self, run_id: _Optional[str] = ..., lease_id: _Optional[str] = ...) -> None: ...

class GetRunRequest(_message.Message):
    __slots__ = ("run_id",)
    RUN_ID_FIELD_NUMBER: _ClassVar[int]
    run_id: str
    def __init__(self, run_id: _Optional[str] = ...) -> None: ...

class ListRunsRequest(_message.Message):
    __slots__ = ("page_size", "page_token", "rig_id", "states", "order")
    PAGE_SIZE_FIELD_NUMBER: _ClassVar[int]
    PAGE_TOKEN_FIELD_NUMBER: _ClassVar[int]
    RIG_ID_FIELD_NUMBER: _ClassVar[int]
    STATES_FIELD_NUMBER: _ClassVar[int]
    ORDER_FIELD_NUMBER: _ClassVar[int]
    page_size: int
    page_token: str
    rig_id: str
    states: _containers.RepeatedScalarFieldContainer[RunState]
    order: RunOrder
    def __init__(self, page_size: _Optional[int] = ..., page_token: _Optional[str] = ..., rig_id: _Optional[str] = ..., states: _Optional[_Iterable[_Union[RunState, str]]] = ..., order: _Optional[_Union[RunOrder, str]] = ...) -> None: ...

class ListRunsResponse(_message.Message):
    __slots__ = ("runs", "next_page_token", "total_size")
    RUNS_FIELD_NUMBER: _ClassVar[int]
    NEXT_PAGE_TOKEN_FIELD_NUMBER: _ClassVar[int]
    TOTAL_SIZE_FIELD_NUMBER: _ClassVar[int]
    runs: _containers.RepeatedCompositeFieldContainer[Run]
    next_page_token: str
    total_size: int
    def __init__(self, runs: _Optional[_Iterable[_Union[Run, _Mapping]]] = ..., next_page_token: _Optional[str] = ..., total_size: _Optional[int] = ...) -> None: ...

class DeleteRunRequest(_message.Message):
    __slots__ = ("run_id",)
    RUN_ID_FIELD_NUMBER: _ClassVar[int]
    run_id: str
    def __init__(self, run_id: _Optional[str] = ...) -> None: ...

class DeleteRunResponse(_message.Message):
    __slots__ = ("bytes_freed",)
    BYTES_FREED_FIELD_NUMBER: _ClassVar[int]
    bytes_freed: int
    def __init__(self, bytes_freed: _Optional[int] = ...) -> None: ...

class WaitRunRequest(_message.Message):
    __slots__ = ("run_id",)
    RUN_ID_FIELD_NUMBER: _ClassVar[int]
    run_id: str
    def __init__(self, run_id: _Optional[str] = ...) -> None: ...

class SubscribeRequest(_message.Message):
    __slots__ = ("run_id", "decimation", "fields", "from_start")
    RUN_ID_FIELD_NUMBER: _ClassVar[int]
    DECIMATION_FIELD_NUMBER: _ClassVar[int]
    FIELDS_FIELD_NUMBER: _ClassVar[int]
    FROM_START_FIELD_NUMBER: _ClassVar[int]
    run_id: str
    decimation: int
    fields: _containers.RepeatedScalarFieldContainer[SampleField]
    from_start: bool
    def __init__(self, run_id: _Optional[str] = ..., decimation: _Optional[int] = ..., fields: _Optional[_Iterable[_Union[SampleField, str]]] = ..., from_start: _Optional[bool] = ...) -> None: ...

class Sample(_message.Message):
    __slots__ = ("tick", "t_s", "q_d_m", "q_m", "e_m", "e_s_m", "e_c_m", "s", "force_n", "h_hat_n", "estimation_error_n", "x_m", "x_d_m", "rtt_s", "state_missing", "rig_time_s", "rig_force_n")
    TICK_FIELD_NUMBER: _ClassVar[int]
    T_S_FIELD_NUMBER: _ClassVar[int]
    Q_D_M_FIELD_NUMBER: _ClassVar[int]
    Q_M_FIELD_NUMBER: _ClassVar[int]
    E_M_FIELD_NUMBER: _ClassVar[int]
    E_S_M_FIELD_NUMBER: _ClassVar[int]
    E_C_M_FIELD_NUMBER: _ClassVar[int]
    S_FIELD_NUMBER: _ClassVar[int]
    FORCE_N_FIELD_NUMBER: _ClassVar[int]
    H_HAT_N_FIELD_NUMBER: _ClassVar[int]
    ESTIMATION_ERROR_N_FIELD_NUMBER: _ClassVar[int]
    X_M_FIELD_NUMBER: _ClassVar[int]
    X_D_M_FIELD_NUMBER: _ClassVar[int]
    RTT_S_FIELD_NUMBER: _ClassVar[int]
    STATE_MISSING_FIELD_NUMBER: _ClassVar[int]
    RIG_TIME_S_FIELD_NUMBER: _ClassVar[int]
    RIG_FORCE_N_FIELD_NUMBER: _ClassVar[int]
    tick: int
    t_s: float
    q_d_m: _containers.RepeatedScalarFieldContainer[float]
    q_m: _containers.RepeatedScalarFieldContainer[float]
    e_m: _containers.RepeatedScalarFieldContainer[float]
    e_s_m: _containers.RepeatedScalarFieldContainer[float]
    e_c_m: _containers.RepeatedScalarFieldContainer[float]
    s: _containers.RepeatedScalarFieldContainer[float]
    force_n: _containers.RepeatedScalarFieldContainer[float]
    h_hat_n: _containers.RepeatedScalarFieldContainer[float]
    estimation_error_n: _containers.RepeatedScalarFieldContainer[float]
    x_m: _containers.RepeatedScalarFieldContainer[float]
    x_d_m: _containers.RepeatedScalarFieldContainer[float]
    rtt_s: float
    state_missing: bool
    rig_time_s: float
    rig_force_n: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, tick: _Optional[int] = ..., t_s: _Optional[float] = ..., q_d_m: _Optional[_Iterable[float]] = ..., q_m: _Optional[_Iterable[float]] = ..., e_m: _Optional[_Iterable[float]] = ..., e_s_m: _Optional[_Iterable[float]] = ..., e_c_m: _Optional[_Iterable[float]] = ..., s: _Optional[_Iterable[float]] = ..., force_n: _Optional[_Iterable[float]] = ..., h_hat_n: _Optional[_Iterable[float]] = ..., estimation_error_n: _Optional[_Iterable[float]] = ..., x_m: _Optional[_Iterable[float]] = ..., x_d_m: _Optional[_Iterable[float]] = ..., rtt_s: _Optional[float] = ..., state_missing: _Optional[bool] = ..., rig_time_s: _Optional[float] = ..., rig_force_n: _Optional[_Iterable[float]] = ...) -> None: ...

class SampleBatch(_message.Message):
    __slots__ = ("first_sequence", "samples", "lost_before", "lost_total")
    FIRST_SEQUENCE_FIELD_NUMBER: _ClassVar[int]
    SAMPLES_FIELD_NUMBER: _ClassVar[int]
    LOST_BEFORE_FIELD_NUMBER: _ClassVar[int]
    LOST_TOTAL_FIELD_NUMBER: _ClassVar[int]
    first_sequence: int
    samples: _containers.RepeatedCompositeFieldContainer[Sample]
    lost_before: int
    lost_total: int
    def __init__(self, first_sequence: _Optional[int] = ..., samples: _Optional[_Iterable[_Union[Sample, _Mapping]]] = ..., lost_before: _Optional[int] = ..., lost_total: _Optional[int] = ...) -> None: ...

class RunEnd(_message.Message):
    __slots__ = ("run", "lost_total", "delivered")
    RUN_FIELD_NUMBER: _ClassVar[int]
    LOST_TOTAL_FIELD_NUMBER: _ClassVar[int]
    DELIVERED_FIELD_NUMBER: _ClassVar[int]
    run: Run
    lost_total: int
    delivered: int
    def __init__(self, run: _Optional[_Union[Run, _Mapping]] = ..., lost_total: _Optional[int] = ..., delivered: _Optional[int] = ...) -> None: ...

class TelemetryMessage(_message.Message):
    __slots__ = ("batch", "end")
    BATCH_FIELD_NUMBER: _ClassVar[int]
    END_FIELD_NUMBER: _ClassVar[int]
    batch: SampleBatch
    end: RunEnd
    def __init__(self, batch: _Optional[_Union[SampleBatch, _Mapping]] = ..., end: _Optional[_Union[RunEnd, _Mapping]] = ...) -> None: ...

class ReadRecordingRequest(_message.Message):
    __slots__ = ("run_id",)
    RUN_ID_FIELD_NUMBER: _ClassVar[int]
    run_id: str
    def __init__(self, run_id: _Optional[str] = ...) -> None: ...

class ExportCsvRequest(_message.Message):
    __slots__ = ("run_id",)
    RUN_ID_FIELD_NUMBER: _ClassVar[int]
    run_id: str
    def __init__(self, run_id: _Optional[str] = ...) -> None: ...

class CsvChunk(_message.Message):
    __slots__ = ("data",)
    DATA_FIELD_NUMBER: _ClassVar[int]
    data: bytes
    def __init__(self, data: _Optional[bytes] = ...) -> None: ...

class ExportJsonlRequest(_message.Message):
    __slots__ = ("run_id",)
    RUN_ID_FIELD_NUMBER: _ClassVar[int]
    run_id: str
    def __init__(self, run_id: _Optional[str] = ...) -> None: ...

class JsonlChunk(_message.Message):
    __slots__ = ("data",)
    DATA_FIELD_NUMBER: _ClassVar[int]
    data: bytes
    def __init__(self, data: _Optional[bytes] = ...) -> None: ...

class DownloadRecordingRequest(_message.Message):
    __slots__ = ("run_id",)
    RUN_ID_FIELD_NUMBER: _ClassVar[int]
    run_id: str
    def __init__(self, run_id: _Optional[str] = ...) -> None: ...

class FileChunk(_message.Message):
    __slots__ = ("offset", "data", "total_bytes")
    OFFSET_FIELD_NUMBER: _ClassVar[int]
    DATA_FIELD_NUMBER: _ClassVar[int]
    TOTAL_BYTES_FIELD_NUMBER: _ClassVar[int]
    offset: int
    data: bytes
    total_bytes: int
    def __init__(self, offset: _Optional[int] = ..., data: _Optional[bytes] = ..., total_bytes: _Optional[int] = ...) -> None: ...

class SweepValue(_message.Message):
    __slots__ = ("number", "text")
    NUMBER_FIELD_NUMBER: _ClassVar[int]
    TEXT_FIELD_NUMBER: _ClassVar[int]
    number: float
    text: str
    def __init__(self, number: _Optional[float] = ..., text: _Optional[str] = ...) -> None: ...

class SweepValueList(_message.Message):
    __slots__ = ("values",)
    VALUES_FIELD_NUMBER: _ClassVar[int]
    values: _containers.RepeatedCompositeFieldContainer[SweepValue]
    def __init__(self, values: _Optional[_Iterable[_Union[SweepValue, _Mapping]]] = ...) -> None: ...

class SweepRange(_message.Message):
    __slots__ = ("first", "last", "count")
    FIRST_FIELD_NUMBER: _ClassVar[int]
    LAST_FIELD_NUMBER: _ClassVar[int]
    COUNT_FIELD_NUMBER: _ClassVar[int]
    first: float
    last: float
    count: int
    def __init__(self, first: _Optional[float] = ..., last: _Optional[float] = ..., count: _Optional[int] = ...) -> None: ...

class SweepIntegers(_message.Message):
    __slots__ = ("first", "last", "step")
    FIRST_FIELD_NUMBER: _ClassVar[int]
    LAST_FIELD_NUMBER: _ClassVar[int]
    STEP_FIELD_NUMBER: _ClassVar[int]
    first: int
    last: int
    step: int
    def __init__(self, first: _Optional[int] = ..., last: _Optional[int] = ..., step: _Optional[int] = ...) -> None: ...

class SweepRandom(_message.Message):
    __slots__ = ("low", "high", "count", "seed", "log")
    LOW_FIELD_NUMBER: _ClassVar[int]
    HIGH_FIELD_NUMBER: _ClassVar[int]
    COUNT_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    LOG_FIELD_NUMBER: _ClassVar[int]
    low: float
    high: float
    count: int
    seed: int
    log: bool
    def __init__(self, low: _Optional[float] = ..., high: _Optional[float] = ..., count: _Optional[int] = ..., seed: _Optional[int] = ..., log: _Optional[bool] = ...) -> None: ...

class SweepAxis(_message.Message):
    __slots__ = ("target", "list", "linear", "log", "integers", "random")
    TARGET_FIELD_NUMBER: _ClassVar[int]
    LIST_FIELD_NUMBER: _ClassVar[int]
    LINEAR_FIELD_NUMBER: _ClassVar[int]
    LOG_FIELD_NUMBER: _ClassVar[int]
    INTEGERS_FIELD_NUMBER: _ClassVar[int]
    RANDOM_FIELD_NUMBER: _ClassVar[int]
    target: str
    list: SweepValueList
    linear: SweepRange
    log: SweepRange
    integers: SweepIntegers
    random: SweepRandom
    def __init__(self, target: _Optional[str] = ..., list: _Optional[_Union[SweepValueList, _Mapping]] = ..., linear: _Optional[_Union[SweepRange, _Mapping]] = ..., log: _Optional[_Union[SweepRange, _Mapping]] = ..., integers: _Optional[_Union[SweepIntegers, _Mapping]] = ..., random: _Optional[_Union[SweepRandom, _Mapping]] = ...) -> None: ...

class SweepPoint(_message.Message):
    __slots__ = ("values",)
    VALUES_FIELD_NUMBER: _ClassVar[int]
    values: _containers.RepeatedCompositeFieldContainer[SweepValue]
    def __init__(self, values: _Optional[_Iterable[_Union[SweepValue, _Mapping]]] = ...) -> None: ...

class SweepSpec(_message.Message):
    __slots__ = ("controller_id", "trajectory", "duration_s", "simulation", "axes", "combine", "points")
    CONTROLLER_ID_FIELD_NUMBER: _ClassVar[int]
    TRAJECTORY_FIELD_NUMBER: _ClassVar[int]
    DURATION_S_FIELD_NUMBER: _ClassVar[int]
    SIMULATION_FIELD_NUMBER: _ClassVar[int]
    AXES_FIELD_NUMBER: _ClassVar[int]
    COMBINE_FIELD_NUMBER: _ClassVar[int]
    POINTS_FIELD_NUMBER: _ClassVar[int]
    controller_id: str
    trajectory: Trajectory
    duration_s: float
    simulation: SimulationOptions
    axes: _containers.RepeatedCompositeFieldContainer[SweepAxis]
    combine: SweepCombine
    points: _containers.RepeatedCompositeFieldContainer[SweepPoint]
    def __init__(self, controller_id: _Optional[str] = ..., trajectory: _Optional[_Union[Trajectory, _Mapping]] = ..., duration_s: _Optional[float] = ..., simulation: _Optional[_Union[SimulationOptions, _Mapping]] = ..., axes: _Optional[_Iterable[_Union[SweepAxis, _Mapping]]] = ..., combine: _Optional[_Union[SweepCombine, str]] = ..., points: _Optional[_Iterable[_Union[SweepPoint, _Mapping]]] = ...) -> None: ...

class StartSweepRequest(_message.Message):
    __slots__ = ("spec", "workers", "record_points")
    SPEC_FIELD_NUMBER: _ClassVar[int]
    WORKERS_FIELD_NUMBER: _ClassVar[int]
    RECORD_POINTS_FIELD_NUMBER: _ClassVar[int]
    spec: SweepSpec
    workers: int
    record_points: bool
    def __init__(self, spec: _Optional[_Union[SweepSpec, _Mapping]] = ..., workers: _Optional[int] = ..., record_points: _Optional[bool] = ...) -> None: ...

class PlanSweepRequest(_message.Message):
    __slots__ = ("spec", "shards")
    SPEC_FIELD_NUMBER: _ClassVar[int]
    SHARDS_FIELD_NUMBER: _ClassVar[int]
    spec: SweepSpec
    shards: int
    def __init__(self, spec: _Optional[_Union[SweepSpec, _Mapping]] = ..., shards: _Optional[int] = ...) -> None: ...

class SweepPlanFile(_message.Message):
    __slots__ = ("plan_json", "points", "shards", "digest")
    PLAN_JSON_FIELD_NUMBER: _ClassVar[int]
    POINTS_FIELD_NUMBER: _ClassVar[int]
    SHARDS_FIELD_NUMBER: _ClassVar[int]
    DIGEST_FIELD_NUMBER: _ClassVar[int]
    plan_json: str
    points: int
    shards: int
    digest: str
    def __init__(self, plan_json: _Optional[str] = ..., points: _Optional[int] = ..., shards: _Optional[int] = ..., digest: _Optional[str] = ...) -> None: ...

class Sweep(_message.Message):
    __slots__ = ("sweep_id", "state", "points", "done", "completed", "halted", "faulted", "invalid", "ticks", "workers", "axes", "digest", "controller_id", "rig_id", "created_unix_s", "ended_unix_s", "error", "recorded")
    SWEEP_ID_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    POINTS_FIELD_NUMBER: _ClassVar[int]
    DONE_FIELD_NUMBER: _ClassVar[int]
    COMPLETED_FIELD_NUMBER: _ClassVar[int]
    HALTED_FIELD_NUMBER: _ClassVar[int]
    FAULTED_FIELD_NUMBER: _ClassVar[int]
    INVALID_FIELD_NUMBER: _ClassVar[int]
    TICKS_FIELD_NUMBER: _ClassVar[int]
    WORKERS_FIELD_NUMBER: _ClassVar[int]
    AXES_FIELD_NUMBER: _ClassVar[int]
    DIGEST_FIELD_NUMBER: _ClassVar[int]
    CONTROLLER_ID_FIELD_NUMBER: _ClassVar[int]
    RIG_ID_FIELD_NUMBER: _ClassVar[int]
    CREATED_UNIX_S_FIELD_NUMBER: _ClassVar[int]
    ENDED_UNIX_S_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    RECORDED_FIELD_NUMBER: _ClassVar[int]
    sweep_id: str
    state: SweepState
    points: int
    done: int
    completed: int
    halted: int
    faulted: int
    invalid: int
    ticks: int
    workers: int
    axes: _containers.RepeatedScalarFieldContainer[str]
    digest: str
    controller_id: str
    rig_id: str
    created_unix_s: float
    ended_unix_s: float
    error: str
    recorded: bool
    def __init__(self, sweep_id: _Optional[str] = ..., state: _Optional[_Union[SweepState, str]] = ..., points: _Optional[int] = ..., done: _Optional[int] = ..., completed: _Optional[int] = ..., halted: _Optional[int] = ..., faulted: _Optional[int] = ..., invalid: _Optional[int] = ..., ticks: _Optional[int] = ..., workers: _Optional[int] = ..., axes: _Optional[_Iterable[str]] = ..., digest: _Optional[str] = ..., controller_id: _Optional[str] = ..., rig_id: _Optional[str] = ..., created_unix_s: _Optional[float] = ..., ended_unix_s: _Optional[float] = ..., error: _Optional[str] = ..., recorded: _Optional[bool] = ...) -> None: ...

class GetSweepRequest(_message.Message):
    __slots__ = ("sweep_id",)
    SWEEP_ID_FIELD_NUMBER: _ClassVar[int]
    sweep_id: str
    def __init__(self, sweep_id: _Optional[str] = ...) -> None: ...

class ListSweepsRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class ListSweepsResponse(_message.Message):
    __slots__ = ("sweeps",)
    SWEEPS_FIELD_NUMBER: _ClassVar[int]
    sweeps: _containers.RepeatedCompositeFieldContainer[Sweep]
    def __init__(self, sweeps: _Optional[_Iterable[_Union[Sweep, _Mapping]]] = ...) -> None: ...

class CancelSweepRequest(_message.Message):
    __slots__ = ("sweep_id",)
    SWEEP_ID_FIELD_NUMBER: _ClassVar[int]
    sweep_id: str
    def __init__(self, sweep_id: _Optional[str] = ...) -> None: ...

class SweepRow(_message.Message):
    __slots__ = ("index", "values", "outcome", "halt", "error", "ticks", "saturated_ticks", "metrics")
    INDEX_FIELD_NUMBER: _ClassVar[int]
    VALUES_FIELD_NUMBER: _ClassVar[int]
    OUTCOME_FIELD_NUMBER: _ClassVar[int]
    HALT_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    TICKS_FIELD_NUMBER: _ClassVar[int]
    SATURATED_TICKS_FIELD_NUMBER: _ClassVar[int]
    METRICS_FIELD_NUMBER: _ClassVar[int]
    index: int
    values: _containers.RepeatedCompositeFieldContainer[SweepValue]
    outcome: SweepOutcome
    halt: Halt
    error: str
    ticks: int
    saturated_ticks: _containers.RepeatedScalarFieldContainer[int]
    metrics: Metrics
    def __init__(self, index: _Optional[int] = ..., values: _Optional[_Iterable[_Union[SweepValue, _Mapping]]] = ..., outcome: _Optional[_Union[SweepOutcome, str]] = ..., halt: _Optional[_Union[Halt, _Mapping]] = ..., error: _Optional[str] = ..., ticks: _Optional[int] = ..., saturated_ticks: _Optional[_Iterable[int]] = ..., metrics: _Optional[_Union[Metrics, _Mapping]] = ...) -> None: ...

class SweepRowBatch(_message.Message):
    __slots__ = ("rows",)
    ROWS_FIELD_NUMBER: _ClassVar[int]
    rows: _containers.RepeatedCompositeFieldContainer[SweepRow]
    def __init__(self, rows: _Optional[_Iterable[_Union[SweepRow, _Mapping]]] = ...) -> None: ...

class WatchSweepRequest(_message.Message):
    __slots__ = ("sweep_id", "from_index")
    SWEEP_ID_FIELD_NUMBER: _ClassVar[int]
    FROM_INDEX_FIELD_NUMBER: _ClassVar[int]
    sweep_id: str
    from_index: int
    def __init__(self, sweep_id: _Optional[str] = ..., from_index: _Optional[int] = ...) -> None: ...

class SweepUpdate(_message.Message):
    __slots__ = ("sweep", "rows")
    SWEEP_FIELD_NUMBER: _ClassVar[int]
    ROWS_FIELD_NUMBER: _ClassVar[int]
    sweep: Sweep
    rows: _containers.RepeatedCompositeFieldContainer[SweepRow]
    def __init__(self, sweep: _Optional[_Union[Sweep, _Mapping]] = ..., rows: _Optional[_Iterable[_Union[SweepRow, _Mapping]]] = ...) -> None: ...

class ReadSweepResultsRequest(_message.Message):
    __slots__ = ("sweep_id",)
    SWEEP_ID_FIELD_NUMBER: _ClassVar[int]
    sweep_id: str
    def __init__(self, sweep_id: _Optional[str] = ...) -> None: ...

class DownloadSweepResultsRequest(_message.Message):
    __slots__ = ("sweep_id",)
    SWEEP_ID_FIELD_NUMBER: _ClassVar[int]
    sweep_id: str
    def __init__(self, sweep_id: _Optional[str] = ...) -> None: ...

class TuneParam(_message.Message):
    __slots__ = ("target", "low", "high", "log", "kind")
    TARGET_FIELD_NUMBER: _ClassVar[int]
    LOW_FIELD_NUMBER: _ClassVar[int]
    HIGH_FIELD_NUMBER: _ClassVar[int]
    LOG_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    target: str
    low: float
    high: float
    log: bool
    kind: TuneKind
    def __init__(self, target: _Optional[str] = ..., low: _Optional[float] = ..., high: _Optional[float] = ..., log: _Optional[bool] = ..., kind: _Optional[_Union[TuneKind, str]] = ...) -> None: ...

class TuneObjective(_message.Message):
    __slots__ = ("aate_weight", "chattering_weight", "saturation_weight", "halt_penalty")
    AATE_WEIGHT_FIELD_NUMBER: _ClassVar[int]
    CHATTERING_WEIGHT_FIELD_NUMBER: _ClassVar[int]
    SATURATION_WEIGHT_FIELD_NUMBER: _ClassVar[int]
    HALT_PENALTY_FIELD_NUMBER: _ClassVar[int]
    aate_weight: float
    chattering_weight: float
    saturation_weight: float
    halt_penalty: float
    def __init__(self, aate_weight: _Optional[float] = ..., chattering_weight: _Optional[float] = ..., saturation_weight: _Optional[float] = ..., halt_penalty: _Optional[float] = ...) -> None: ...

class StartTuningRequest(_message.Message):
    __slots__ = ("controller_id", "trajectory", "duration_s", "simulation", "params", "scenario_targets", "scenarios", "objective", "budget", "polish_share", "population", "seed", "preset_name", "workers")
    CONTROLLER_ID_FIELD_NUMBER: _ClassVar[int]
    TRAJECTORY_FIELD_NUMBER: _ClassVar[int]
    DURATION_S_FIELD_NUMBER: _ClassVar[int]
    SIMULATION_FIELD_NUMBER: _ClassVar[int]
    PARAMS_FIELD_NUMBER: _ClassVar[int]
    SCENARIO_TARGETS_FIELD_NUMBER: _ClassVar[int]
    SCENARIOS_FIELD_NUMBER: _ClassVar[int]
    OBJECTIVE_FIELD_NUMBER: _ClassVar[int]
    BUDGET_FIELD_NUMBER: _ClassVar[int]
    POLISH_SHARE_FIELD_NUMBER: _ClassVar[int]
    POPULATION_FIELD_NUMBER: _ClassVar[int]
    SEED_FIELD_NUMBER: _ClassVar[int]
    PRESET_NAME_FIELD_NUMBER: _ClassVar[int]
    WORKERS_FIELD_NUMBER: _ClassVar[int]
    controller_id: str
    trajectory: Trajectory
    duration_s: float
    simulation: SimulationOptions
    params: _containers.RepeatedCompositeFieldContainer[TuneParam]
    scenario_targets: _containers.RepeatedScalarFieldContainer[str]
    scenarios: _containers.RepeatedCompositeFieldContainer[SweepPoint]
    objective: TuneObjective
    budget: int
    polish_share: float
    population: int
    seed: int
    preset_name: str
    workers: int
    def __init__(self, controller_id: _Optional[str] = ..., trajectory: _Optional[_Union[Trajectory, _Mapping]] = ..., duration_s: _Optional[float] = ..., simulation: _Optional[_Union[SimulationOptions, _Mapping]] = ..., params: _Optional[_Iterable[_Union[TuneParam, _Mapping]]] = ..., scenario_targets: _Optional[_Iterable[str]] = ..., scenarios: _Optional[_Iterable[_Union[SweepPoint, _Mapping]]] = ..., objective: _Optional[_Union[TuneObjective, _Mapping]] = ..., budget: _Optional[int] = ..., polish_share: _Optional[float] = ..., population: _Optional[int] = ..., seed: _Optional[int] = ..., preset_name: _Optional[str] = ..., workers: _Optional[int] = ...) -> None: ...

class TuneScore(_message.Message):
    __slots__ = ("value", "aate_mm", "chattering_n", "saturated_fraction", "halted")
    VALUE_FIELD_NUMBER: _ClassVar[int]
    AATE_MM_FIELD_NUMBER: _ClassVar[int]
    CHATTERING_N_FIELD_NUMBER: _ClassVar[int]
    SATURATED_FRACTION_FIELD_NUMBER: _ClassVar[int]
    HALTED_FIELD_NUMBER: _ClassVar[int]
    value: float
    aate_mm: float
    chattering_n: float
    saturated_fraction: float
    halted: int
    def __init__(self, value: _Optional[float] = ..., aate_mm: _Optional[float] = ..., chattering_n: _Optional[float] = ..., saturated_fraction: _Optional[float] = ..., halted: _Optional[int] = ...) -> None: ...

class TuneStep(_message.Message):
    __slots__ = ("phase", "runs", "best", "step_best", "sigma")
    PHASE_FIELD_NUMBER: _ClassVar[int]
    RUNS_FIELD_NUMBER: _ClassVar[int]
    BEST_FIELD_NUMBER: _ClassVar[int]
    STEP_BEST_FIELD_NUMBER: _ClassVar[int]
    SIGMA_FIELD_NUMBER: _ClassVar[int]
    phase: str
    runs: int
    best: float
    step_best: float
    sigma: float
    def __init__(self, phase: _Optional[str] = ..., runs: _Optional[int] = ..., best: _Optional[float] = ..., step_best: _Optional[float] = ..., sigma: _Optional[float] = ...) -> None: ...

class Tuning(_message.Message):
    __slots__ = ("tuning_id", "state", "preset_name", "controller_id", "rig_id", "budget", "runs", "refused", "targets", "start", "best", "values", "history", "error", "created_unix_s", "ended_unix_s")
    TUNING_ID_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    PRESET_NAME_FIELD_NUMBER: _ClassVar[int]
    CONTROLLER_ID_FIELD_NUMBER: _ClassVar[int]
    RIG_ID_FIELD_NUMBER: _ClassVar[int]
    BUDGET_FIELD_NUMBER: _ClassVar[int]
    RUNS_FIELD_NUMBER: _ClassVar[int]
    REFUSED_FIELD_NUMBER: _ClassVar[int]
    TARGETS_FIELD_NUMBER: _ClassVar[int]
    START_FIELD_NUMBER: _ClassVar[int]
    BEST_FIELD_NUMBER: _ClassVar[int]
    VALUES_FIELD_NUMBER: _ClassVar[int]
    HISTORY_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    CREATED_UNIX_S_FIELD_NUMBER: _ClassVar[int]
    ENDED_UNIX_S_FIELD_NUMBER: _ClassVar[int]
    tuning_id: str
    state: TuningState
    preset_name: str
    controller_id: str
    rig_id: str
    budget: int
    runs: int
    refused: int
    targets: _containers.RepeatedScalarFieldContainer[str]
    start: TuneScore
    best: TuneScore
    values: _containers.RepeatedScalarFieldContainer[float]
    history: _containers.RepeatedCompositeFieldContainer[TuneStep]
    error: str
    created_unix_s: float
    ended_unix_s: float
    def __init__(self, tuning_id: _Optional[str] = ..., state: _Optional[_Union[TuningState, str]] = ..., preset_name: _Optional[str] = ..., controller_id: _Optional[str] = ..., rig_id: _Optional[str] = ..., budget: _Optional[int] = ..., runs: _Optional[int] = ..., refused: _Optional[int] = ..., targets: _Optional[_Iterable[str]] = ..., start: _Optional[_Union[TuneScore, _Mapping]] = ..., best: _Optional[_Union[TuneScore, _Mapping]] = ..., values: _Optional[_Iterable[float]] = ..., history: _Optional[_Iterable[_Union[TuneStep, _Mapping]]] = ..., error: _Optional[str] = ..., created_unix_s: _Optional[float] = ..., ended_unix_s: _Optional[float] = ...) -> None: ...

class GetTuningRequest(_message.Message):
    __slots__ = ("tuning_id",)
    TUNING_ID_FIELD_NUMBER: _ClassVar[int]
    tuning_id: str
    def __init__(self, tuning_id: _Optional[str] = ...) -> None: ...

class ListTuningsRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class ListTuningsResponse(_message.Message):
    __slots__ = ("tunings",)
    TUNINGS_FIELD_NUMBER: _ClassVar[int]
    tunings: _containers.RepeatedCompositeFieldContainer[Tuning]
    def __init__(self, tunings: _Optional[_Iterable[_Union[Tuning, _Mapping]]] = ...) -> None: ...

class CancelTuningRequest(_message.Message):
    __slots__ = ("tuning_id",)
    TUNING_ID_FIELD_NUMBER: _ClassVar[int]
    tuning_id: str
    def __init__(self, tuning_id: _Optional[str] = ...) -> None: ...

class Preset(_message.Message):
    __slots__ = ("name", "law", "spec", "tuning_id", "rig_id", "targets", "values", "start", "best", "history", "created_unix_s")
    NAME_FIELD_NUMBER: _ClassVar[int]
    LAW_FIELD_NUMBER: _ClassVar[int]
    SPEC_FIELD_NUMBER: _ClassVar[int]
    TUNING_ID_FIELD_NUMBER: _ClassVar[int]
    RIG_ID_FIELD_NUMBER: _ClassVar[int]
    TARGETS_FIELD_NUMBER: _ClassVar[int]
    VALUES_FIELD_NUMBER: _ClassVar[int]
    START_FIELD_NUMBER: _ClassVar[int]
    BEST_FIELD_NUMBER: _ClassVar[int]
    HISTORY_FIELD_NUMBER: _ClassVar[int]
    CREATED_UNIX_S_FIELD_NUMBER: _ClassVar[int]
    name: str
    law: Law
    spec: ControllerSpec
    tuning_id: str
    rig_id: str
    targets: _containers.RepeatedScalarFieldContainer[str]
    values: _containers.RepeatedScalarFieldContainer[float]
    start: TuneScore
    best: TuneScore
    history: _containers.RepeatedCompositeFieldContainer[TuneStep]
    created_unix_s: float
    def __init__(self, name: _Optional[str] = ..., law: _Optional[_Union[Law, str]] = ..., spec: _Optional[_Union[ControllerSpec, _Mapping]] = ..., tuning_id: _Optional[str] = ..., rig_id: _Optional[str] = ..., targets: _Optional[_Iterable[str]] = ..., values: _Optional[_Iterable[float]] = ..., start: _Optional[_Union[TuneScore, _Mapping]] = ..., best: _Optional[_Union[TuneScore, _Mapping]] = ..., history: _Optional[_Iterable[_Union[TuneStep, _Mapping]]] = ..., created_unix_s: _Optional[float] = ...) -> None: ...

class GetPresetRequest(_message.Message):
    __slots__ = ("name",)
    NAME_FIELD_NUMBER: _ClassVar[int]
    name: str
    def __init__(self, name: _Optional[str] = ...) -> None: ...

class ListPresetsRequest(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...

class ListPresetsResponse(_message.Message):
    __slots__ = ("presets",)
    PRESETS_FIELD_NUMBER: _ClassVar[int]
    presets: _containers.RepeatedCompositeFieldContainer[Preset]
    def __init__(self, presets: _Optional[_Iterable[_Union[Preset, _Mapping]]] = ...) -> None: ...

class DeletePresetRequest(_message.Message):
    __slots__ = ("name",)
    NAME_FIELD_NUMBER: _ClassVar[int]
    name: str
    def __init__(self, name: _Optional[str] = ...) -> None: ...

class DeletePresetResponse(_message.Message):
    __slots__ = ()
    def __init__(self) -> None: ...
