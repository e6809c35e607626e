from ckcm.v1 import common_pb2 as _common_pb2
from ckcm.v1 import runs_pb2 as _runs_pb2
from ckcm.v1 import recordings_pb2 as _recordings_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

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
    trajectory: _runs_pb2.Trajectory
    duration_s: float
    simulation: _runs_pb2.SimulationOptions
    axes: _containers.RepeatedCompositeFieldContainer[SweepAxis]
    combine: SweepCombine
    points: _containers.RepeatedCompositeFieldContainer[SweepPoint]
    def __init__(self, controller_id: _Optional[str] = ..., trajectory: _Optional[_Union[_runs_pb2.Trajectory, _Mapping]] = ..., duration_s: _Optional[float] = ..., simulation: _Optional[_Union[_runs_pb2.SimulationOptions, _Mapping]] = ..., axes: _Optional[_Iterable[_Union[SweepAxis, _Mapping]]] = ..., combine: _Optional[_Union[SweepCombine, str]] = ..., points: _Optional[_Iterable[_Union[SweepPoint, _Mapping]]] = ...) -> None: ...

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
    halt: _common_pb2.Halt
    error: str
    ticks: int
    saturated_ticks: _containers.RepeatedScalarFieldContainer[int]
    metrics: _runs_pb2.Metrics
    def __init__(self, index: _Optional[int] = ..., values: _Optional[_Iterable[_Union[SweepValue, _Mapping]]] = ..., outcome: _Optional[_Union[SweepOutcome, str]] = ..., halt: _Optional[_Union[_common_pb2.Halt, _Mapping]] = ..., error: _Optional[str] = ..., ticks: _Optional[int] = ..., saturated_ticks: _Optional[_Iterable[int]] = ..., metrics: _Optional[_Union[_runs_pb2.Metrics, _Mapping]] = ...) -> None: ...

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
