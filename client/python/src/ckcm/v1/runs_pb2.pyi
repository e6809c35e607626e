from ckcm.v1 import common_pb2 as _common_pb2
from ckcm.v1 import rigs_pb2 as _rigs_pb2
from ckcm.v1 import controllers_pb2 as _controllers_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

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

class RunOrder(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    RUN_ORDER_UNSPECIFIED: _ClassVar[RunOrder]
    RUN_ORDER_OLDEST_FIRST: _ClassVar[RunOrder]
    RUN_ORDER_NEWEST_FIRST: _ClassVar[RunOrder]
CLOCK_UNSPECIFIED: Clock
CLOCK_REALTIME: Clock
CLOCK_ACCELERATED: Clock
RUN_STATE_UNSPECIFIED: RunState
RUN_STATE_RUNNING: RunState
RUN_STATE_ENDED: RunState
RUN_STATE_INTERRUPTED: RunState
RUN_ORDER_UNSPECIFIED: RunOrder
RUN_ORDER_OLDEST_FIRST: RunOrder
RUN_ORDER_NEWEST_FIRST: RunOrder

class Setpoint(_message.Message):
    __slots__ = ("t_s", "position_m", "velocity_m_s", "acceleration_m_s2")
    T_S_FIELD_NUMBER: _ClassVar[int]
    POSITION_M_FIELD_NUMBER: _ClassVar[int]
    VELOCITY_M_S_FIELD_NUMBER: _ClassVar[int]
    ACCELERATION_M_S2_FIELD_NUMBER: _ClassVar[int]
    t_s: float
    position_m: _containers.RepeatedScalarFieldContainer[float]
    velocity_m_s: _containers.RepeatedScalarFieldContainer[float]
    acceleration_m_s2: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, t_s: _Optional[float] = ..., position_m: _Optional[_Iterable[float]] = ..., velocity_m_s: _Optional[_Iterable[float]] = ..., acceleration_m_s2: _Optional[_Iterable[float]] = ...) -> None: ...

class SetpointMessage(_message.Message):
    __slots__ = ("run_id", "lease_id", "points", "end")
    RUN_ID_FIELD_NUMBER: _ClassVar[int]
    LEASE_ID_FIELD_NUMBER: _ClassVar[int]
    POINTS_FIELD_NUMBER: _ClassVar[int]
    END_FIELD_NUMBER: _ClassVar[int]
    run_id: str
    lease_id: str
    points: _containers.RepeatedCompositeFieldContainer[Setpoint]
    end: bool
    def __init__(self, run_id: _Optional[str] = ..., lease_id: _Optional[str] = ..., points: _Optional[_Iterable[_Union[Setpoint, _Mapping]]] = ..., end: _Optional[bool] = ...) -> None: ...

class SetpointRefusal(_message.Message):
    __slots__ = ("index", "field", "rule")
    INDEX_FIELD_NUMBER: _ClassVar[int]
    FIELD_FIELD_NUMBER: _ClassVar[int]
    RULE_FIELD_NUMBER: _ClassVar[int]
    index: int
    field: str
    rule: str
    def __init__(self, index: _Optional[int] = ..., field: _Optional[str] = ..., rule: _Optional[str] = ...) -> None: ...

class SetpointAck(_message.Message):
    __slots__ = ("sequence", "accepted", "refused", "buffer_depth", "buffer_capacity", "newest_t_s", "playback_t_s", "accepted_total", "refused_total")
    SEQUENCE_FIELD_NUMBER: _ClassVar[int]
    ACCEPTED_FIELD_NUMBER: _ClassVar[int]
    REFUSED_FIELD_NUMBER: _ClassVar[int]
    BUFFER_DEPTH_FIELD_NUMBER: _ClassVar[int]
    BUFFER_CAPACITY_FIELD_NUMBER: _ClassVar[int]
    NEWEST_T_S_FIELD_NUMBER: _ClassVar[int]
    PLAYBACK_T_S_FIELD_NUMBER: _ClassVar[int]
    ACCEPTED_TOTAL_FIELD_NUMBER: _ClassVar[int]
    REFUSED_TOTAL_FIELD_NUMBER: _ClassVar[int]
    sequence: int
    accepted: int
    refused: _containers.RepeatedCompositeFieldContainer[SetpointRefusal]
    buffer_depth: int
    buffer_capacity: int
    newest_t_s: float
    playback_t_s: float
    accepted_total: int
    refused_total: int
    def __init__(self, sequence: _Optional[int] = ..., accepted: _Optional[int] = ..., refused: _Optional[_Iterable[_Union[SetpointRefusal, _Mapping]]] = ..., buffer_depth: _Optional[int] = ..., buffer_capacity: _Optional[int] = ..., newest_t_s: _Optional[float] = ..., playback_t_s: _Optional[float] = ..., accepted_total: _Optional[int] = ..., refused_total: _Optional[int] = ...) -> None: ...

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
    __slots__ = ("paper", "circle", "line", "minimum_jerk", "waypoints", "streamed")
    class Interpolation(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
        __slots__ = ()
        INTERPOLATION_UNSPECIFIED: _ClassVar[Trajectory.Interpolation]
        INTERPOLATION_CUBIC: _ClassVar[Trajectory.Interpolation]
        INTERPOLATION_LINEAR: _ClassVar[Trajectory.Interpolation]
    INTERPOLATION_UNSPECIFIED: Trajectory.Interpolation
    INTERPOLATION_CUBIC: Trajectory.Interpolation
    INTERPOLATION_LINEAR: Trajectory.Interpolation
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
    class Streamed(_message.Message):
        __slots__ = ("lookahead_s", "max_gap_s", "interpolation", "start", "first_point_timeout_s")
        LOOKAHEAD_S_FIELD_NUMBER: _ClassVar[int]
        MAX_GAP_S_FIELD_NUMBER: _ClassVar[int]
        INTERPOLATION_FIELD_NUMBER: _ClassVar[int]
        START_FIELD_NUMBER: _ClassVar[int]
        FIRST_POINT_TIMEOUT_S_FIELD_NUMBER: _ClassVar[int]
        lookahead_s: float
        max_gap_s: float
        interpolation: Trajectory.Interpolation
        start: Point
        first_point_timeout_s: float
        def __init__(self, lookahead_s: _Optional[float] = ..., max_gap_s: _Optional[float] = ..., interpolation: _Optional[_Union[Trajectory.Interpolation, str]] = ..., start: _Optional[_Union[Point, _Mapping]] = ..., first_point_timeout_s: _Optional[float] = ...) -> None: ...
    PAPER_FIELD_NUMBER: _ClassVar[int]
    CIRCLE_FIELD_NUMBER: _ClassVar[int]
    LINE_FIELD_NUMBER: _ClassVar[int]
    MINIMUM_JERK_FIELD_NUMBER: _ClassVar[int]
    WAYPOINTS_FIELD_NUMBER: _ClassVar[int]
    STREAMED_FIELD_NUMBER: _ClassVar[int]
    paper: Trajectory.Paper
    circle: Trajectory.Circle
    line: Trajectory.Line
    minimum_jerk: Trajectory.MinimumJerk
    waypoints: Trajectory.Waypoints
    streamed: Trajectory.Streamed
    def __init__(self, paper: _Optional[_Union[Trajectory.Paper, _Mapping]] = ..., circle: _Optional[_Union[Trajectory.Circle, _Mapping]] = ..., line: _Optional[_Union[Trajectory.Line, _Mapping]] = ..., minimum_jerk: _Optional[_Union[Trajectory.MinimumJerk, _Mapping]] = ..., waypoints: _Optional[_Union[Trajectory.Waypoints, _Mapping]] = ..., streamed: _Optional[_Union[Trajectory.Streamed, _Mapping]] = ...) -> None: ...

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
    law: _controllers_pb2.Law
    clock: Clock
    state: RunState
    end_reason: _common_pb2.EndReason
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
    halt: _common_pb2.Halt
    saturated_ticks: _containers.RepeatedScalarFieldContainer[int]
    heartbeat_window_s: float
    lease_id: str
    spec: _controllers_pb2.ControllerSpec
    updates: int
    recording_bytes: int
    link: _rigs_pb2.RunLink
    realtime_cpus: _containers.RepeatedScalarFieldContainer[int]
    def __init__(self, id: _Optional[str] = ..., rig_id: _Optional[str] = ..., controller_id: _Optional[str] = ..., law: _Optional[_Union[_controllers_pb2.Law, str]] = ..., clock: _Optional[_Union[Clock, str]] = ..., state: _Optional[_Union[RunState, str]] = ..., end_reason: _Optional[_Union[_common_pb2.EndReason, str]] = ..., fault: _Optional[str] = ..., ticks_done: _Optional[int] = ..., total_ticks: _Optional[int] = ..., period_s: _Optional[float] = ..., progress: _Optional[float] = ..., metrics: _Optional[_Union[Metrics, _Mapping]] = ..., timing: _Optional[_Union[LoopTiming, _Mapping]] = ..., telemetry_dropped: _Optional[int] = ..., recording_path: _Optional[str] = ..., started_unix_s: _Optional[float] = ..., realtime_elevated: _Optional[bool] = ..., halt: _Optional[_Union[_common_pb2.Halt, _Mapping]] = ..., saturated_ticks: _Optional[_Iterable[int]] = ..., heartbeat_window_s: _Optional[float] = ..., lease_id: _Optional[str] = ..., spec: _Optional[_Union[_controllers_pb2.ControllerSpec, _Mapping]] = ..., updates: _Optional[int] = ..., recording_bytes: _Optional[int] = ..., link: _Optional[_Union[_rigs_pb2.RunLink, _Mapping]] = ..., realtime_cpus: _Optional[_Iterable[int]] = ...) -> None: ...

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
