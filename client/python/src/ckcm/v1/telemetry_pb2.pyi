from ckcm.v1 import runs_pb2 as _runs_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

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
    __slots__ = ("tick", "t_s", "q_d_m", "q_m", "e_m", "e_s_m", "e_c_m", "s", "force_n", "h_hat_n", "estimation_error_n", "x_m", "x_d_m", "rtt_s", "state_missing", "rig_time_s", "rig_force_n", "setpoint_depth", "setpoint_newest_age_s")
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
    SETPOINT_DEPTH_FIELD_NUMBER: _ClassVar[int]
    SETPOINT_NEWEST_AGE_S_FIELD_NUMBER: _ClassVar[int]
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
    setpoint_depth: int
    setpoint_newest_age_s: float
    def __init__(self, tick: _Optional[int] = ..., t_s: _Optional[float] = ..., q_d_m: _Optional[_Iterable[float]] = ..., q_m: _Optional[_Iterable[float]] = ..., e_m: _Optional[_Iterable[float]] = ..., e_s_m: _Optional[_Iterable[float]] = ..., e_c_m: _Optional[_Iterable[float]] = ..., s: _Optional[_Iterable[float]] = ..., force_n: _Optional[_Iterable[float]] = ..., h_hat_n: _Optional[_Iterable[float]] = ..., estimation_error_n: _Optional[_Iterable[float]] = ..., x_m: _Optional[_Iterable[float]] = ..., x_d_m: _Optional[_Iterable[float]] = ..., rtt_s: _Optional[float] = ..., state_missing: _Optional[bool] = ..., rig_time_s: _Optional[float] = ..., rig_force_n: _Optional[_Iterable[float]] = ..., setpoint_depth: _Optional[int] = ..., setpoint_newest_age_s: _Optional[float] = ...) -> None: ...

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
    run: _runs_pb2.Run
    lost_total: int
    delivered: int
    def __init__(self, run: _Optional[_Union[_runs_pb2.Run, _Mapping]] = ..., lost_total: _Optional[int] = ..., delivered: _Optional[int] = ...) -> None: ...

class TelemetryMessage(_message.Message):
    __slots__ = ("batch", "end")
    BATCH_FIELD_NUMBER: _ClassVar[int]
    END_FIELD_NUMBER: _ClassVar[int]
    batch: SampleBatch
    end: RunEnd
    def __init__(self, batch: _Optional[_Union[SampleBatch, _Mapping]] = ..., end: _Optional[_Union[RunEnd, _Mapping]] = ...) -> None: ...
