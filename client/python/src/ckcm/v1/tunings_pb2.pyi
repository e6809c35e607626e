from ckcm.v1 import controllers_pb2 as _controllers_pb2
from ckcm.v1 import runs_pb2 as _runs_pb2
from ckcm.v1 import sweeps_pb2 as _sweeps_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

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
TUNE_KIND_REAL: TuneKind
TUNE_KIND_INTEGER: TuneKind
TUNE_KIND_ODD: TuneKind
TUNING_STATE_UNSPECIFIED: TuningState
TUNING_STATE_RUNNING: TuningState
TUNING_STATE_COMPLETED: TuningState
TUNING_STATE_CANCELLED: TuningState
TUNING_STATE_FAILED: TuningState
TUNING_STATE_INTERRUPTED: TuningState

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
    trajectory: _runs_pb2.Trajectory
    duration_s: float
    simulation: _runs_pb2.SimulationOptions
    params: _containers.RepeatedCompositeFieldContainer[TuneParam]
    scenario_targets: _containers.RepeatedScalarFieldContainer[str]
    scenarios: _containers.RepeatedCompositeFieldContainer[_sweeps_pb2.SweepPoint]
    objective: TuneObjective
    budget: int
    polish_share: float
    population: int
    seed: int
    preset_name: str
    workers: int
    def __init__(self, controller_id: _Optional[str] = ..., trajectory: _Optional[_Union[_runs_pb2.Trajectory, _Mapping]] = ..., duration_s: _Optional[float] = ..., simulation: _Optional[_Union[_runs_pb2.SimulationOptions, _Mapping]] = ..., params: _Optional[_Iterable[_Union[TuneParam, _Mapping]]] = ..., scenario_targets: _Optional[_Iterable[str]] = ..., scenarios: _Optional[_Iterable[_Union[_sweeps_pb2.SweepPoint, _Mapping]]] = ..., objective: _Optional[_Union[TuneObjective, _Mapping]] = ..., budget: _Optional[int] = ..., polish_share: _Optional[float] = ..., population: _Optional[int] = ..., seed: _Optional[int] = ..., preset_name: _Optional[str] = ..., workers: _Optional[int] = ...) -> None: ...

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
    law: _controllers_pb2.Law
    spec: _controllers_pb2.ControllerSpec
    tuning_id: str
    rig_id: str
    targets: _containers.RepeatedScalarFieldContainer[str]
    values: _containers.RepeatedScalarFieldContainer[float]
    start: TuneScore
    best: TuneScore
    history: _containers.RepeatedCompositeFieldContainer[TuneStep]
    created_unix_s: float
    def __init__(self, name: _Optional[str] = ..., law: _Optional[_Union[_controllers_pb2.Law, str]] = ..., spec: _Optional[_Union[_controllers_pb2.ControllerSpec, _Mapping]] = ..., tuning_id: _Optional[str] = ..., rig_id: _Optional[str] = ..., targets: _Optional[_Iterable[str]] = ..., values: _Optional[_Iterable[float]] = ..., start: _Optional[_Union[TuneScore, _Mapping]] = ..., best: _Optional[_Union[TuneScore, _Mapping]] = ..., history: _Optional[_Iterable[_Union[TuneStep, _Mapping]]] = ..., created_unix_s: _Optional[float] = ...) -> None: ...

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
