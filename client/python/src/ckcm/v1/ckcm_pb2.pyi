from ckcm.v1 import common_pb2 as _common_pb2
from ckcm.v1 import rigs_pb2 as _rigs_pb2
from ckcm.v1 import safety_pb2 as _safety_pb2
from ckcm.v1 import controllers_pb2 as _controllers_pb2
from ckcm.v1 import runs_pb2 as _runs_pb2
from ckcm.v1 import telemetry_pb2 as _telemetry_pb2
from ckcm.v1 import recordings_pb2 as _recordings_pb2
from ckcm.v1 import sweeps_pb2 as _sweeps_pb2
from ckcm.v1 import tunings_pb2 as _tunings_pb2
from google.protobuf import descriptor as _descriptor
from typing import ClassVar as _ClassVar
from ckcm.v1.common_pb2 import Halt as Halt
from ckcm.v1.common_pb2 import HaltRule as HaltRule
from ckcm.v1.common_pb2 import EndReason as EndReason
from ckcm.v1.rigs_pb2 import ListRigsRequest as ListRigsRequest
from ckcm.v1.rigs_pb2 import ListRigsResponse as ListRigsResponse
from ckcm.v1.rigs_pb2 import GetRigRequest as GetRigRequest
from ckcm.v1.rigs_pb2 import EStopState as EStopState
from ckcm.v1.rigs_pb2 import LatchedFault as LatchedFault
from ckcm.v1.rigs_pb2 import Lease as Lease
from ckcm.v1.rigs_pb2 import PlantModel as PlantModel
from ckcm.v1.rigs_pb2 import Rig as Rig
from ckcm.v1.rigs_pb2 import RigLink as RigLink
from ckcm.v1.rigs_pb2 import RunLink as RunLink
from ckcm.v1.rigs_pb2 import RigKind as RigKind
from ckcm.v1.rigs_pb2 import RigState as RigState
from ckcm.v1.rigs_pb2 import LinkState as LinkState
from ckcm.v1.rigs_pb2 import LinkMode as LinkMode
from ckcm.v1.safety_pb2 import EStopRequest as EStopRequest
from ckcm.v1.safety_pb2 import EStopResponse as EStopResponse
from ckcm.v1.safety_pb2 import ResetRigRequest as ResetRigRequest
from ckcm.v1.safety_pb2 import AcquireLeaseRequest as AcquireLeaseRequest
from ckcm.v1.safety_pb2 import RetainLeaseRequest as RetainLeaseRequest
from ckcm.v1.safety_pb2 import ReleaseLeaseRequest as ReleaseLeaseRequest
from ckcm.v1.safety_pb2 import ReleaseLeaseResponse as ReleaseLeaseResponse
from ckcm.v1.controllers_pb2 import Switching as Switching
from ckcm.v1.controllers_pb2 import LinearGains as LinearGains
from ckcm.v1.controllers_pb2 import SynLinearGains as SynLinearGains
from ckcm.v1.controllers_pb2 import SmcGains as SmcGains
from ckcm.v1.controllers_pb2 import NftsmcGains as NftsmcGains
from ckcm.v1.controllers_pb2 import CustomLaw as CustomLaw
from ckcm.v1.controllers_pb2 import LawGains as LawGains
from ckcm.v1.controllers_pb2 import ControllerSpec as ControllerSpec
from ckcm.v1.controllers_pb2 import CustomParamDecl as CustomParamDecl
from ckcm.v1.controllers_pb2 import CustomDryRun as CustomDryRun
from ckcm.v1.controllers_pb2 import CustomLawInfo as CustomLawInfo
from ckcm.v1.controllers_pb2 import Controller as Controller
from ckcm.v1.controllers_pb2 import CreateControllerRequest as CreateControllerRequest
from ckcm.v1.controllers_pb2 import GetControllerRequest as GetControllerRequest
from ckcm.v1.controllers_pb2 import ListControllersRequest as ListControllersRequest
from ckcm.v1.controllers_pb2 import ListControllersResponse as ListControllersResponse
from ckcm.v1.controllers_pb2 import UpdateControllerRequest as UpdateControllerRequest
from ckcm.v1.controllers_pb2 import UpdateControllerResponse as UpdateControllerResponse
from ckcm.v1.controllers_pb2 import DeleteControllerRequest as DeleteControllerRequest
from ckcm.v1.controllers_pb2 import DeleteControllerResponse as DeleteControllerResponse
from ckcm.v1.controllers_pb2 import Law as Law
from ckcm.v1.controllers_pb2 import SyncMatrix as SyncMatrix
from ckcm.v1.controllers_pb2 import VelocitySource as VelocitySource
from ckcm.v1.runs_pb2 import Setpoint as Setpoint
from ckcm.v1.runs_pb2 import SetpointMessage as SetpointMessage
from ckcm.v1.runs_pb2 import SetpointRefusal as SetpointRefusal
from ckcm.v1.runs_pb2 import SetpointAck as SetpointAck
from ckcm.v1.runs_pb2 import HeartbeatRequest as HeartbeatRequest
from ckcm.v1.runs_pb2 import HeartbeatResponse as HeartbeatResponse
from ckcm.v1.runs_pb2 import Point as Point
from ckcm.v1.runs_pb2 import Waypoint as Waypoint
from ckcm.v1.runs_pb2 import Trajectory as Trajectory
from ckcm.v1.runs_pb2 import SimulationOptions as SimulationOptions
from ckcm.v1.runs_pb2 import StartRunRequest as StartRunRequest
from ckcm.v1.runs_pb2 import Metrics as Metrics
from ckcm.v1.runs_pb2 import LoopTiming as LoopTiming
from ckcm.v1.runs_pb2 import Run as Run
from ckcm.v1.runs_pb2 import StopRunRequest as StopRunRequest
from ckcm.v1.runs_pb2 import GetRunRequest as GetRunRequest
from ckcm.v1.runs_pb2 import ListRunsRequest as ListRunsRequest
from ckcm.v1.runs_pb2 import ListRunsResponse as ListRunsResponse
from ckcm.v1.runs_pb2 import DeleteRunRequest as DeleteRunRequest
from ckcm.v1.runs_pb2 import DeleteRunResponse as DeleteRunResponse
from ckcm.v1.runs_pb2 import WaitRunRequest as WaitRunRequest
from ckcm.v1.runs_pb2 import Clock as Clock
from ckcm.v1.runs_pb2 import RunState as RunState
from ckcm.v1.runs_pb2 import RunOrder as RunOrder
from ckcm.v1.telemetry_pb2 import SubscribeRequest as SubscribeRequest
from ckcm.v1.telemetry_pb2 import Sample as Sample
from ckcm.v1.telemetry_pb2 import SampleBatch as SampleBatch
from ckcm.v1.telemetry_pb2 import RunEnd as RunEnd
from ckcm.v1.telemetry_pb2 import TelemetryMessage as TelemetryMessage
from ckcm.v1.telemetry_pb2 import SampleField as SampleField
from ckcm.v1.recordings_pb2 import ReadRecordingRequest as ReadRecordingRequest
from ckcm.v1.recordings_pb2 import ExportCsvRequest as ExportCsvRequest
from ckcm.v1.recordings_pb2 import CsvChunk as CsvChunk
from ckcm.v1.recordings_pb2 import ExportJsonlRequest as ExportJsonlRequest
from ckcm.v1.recordings_pb2 import JsonlChunk as JsonlChunk
from ckcm.v1.recordings_pb2 import DownloadRecordingRequest as DownloadRecordingRequest
from ckcm.v1.recordings_pb2 import FileChunk as FileChunk
from ckcm.v1.sweeps_pb2 import SweepValue as SweepValue
from ckcm.v1.sweeps_pb2 import SweepValueList as SweepValueList
from ckcm.v1.sweeps_pb2 import SweepRange as SweepRange
from ckcm.v1.sweeps_pb2 import SweepIntegers as SweepIntegers
from ckcm.v1.sweeps_pb2 import SweepRandom as SweepRandom
from ckcm.v1.sweeps_pb2 import SweepAxis as SweepAxis
from ckcm.v1.sweeps_pb2 import SweepPoint as SweepPoint
from ckcm.v1.sweeps_pb2 import SweepSpec as SweepSpec
from ckcm.v1.sweeps_pb2 import StartSweepRequest as StartSweepRequest
from ckcm.v1.sweeps_pb2 import PlanSweepRequest as PlanSweepRequest
from ckcm.v1.sweeps_pb2 import SweepPlanFile as SweepPlanFile
from ckcm.v1.sweeps_pb2 import Sweep as Sweep
from ckcm.v1.sweeps_pb2 import GetSweepRequest as GetSweepRequest
from ckcm.v1.sweeps_pb2 import ListSweepsRequest as ListSweepsRequest
from ckcm.v1.sweeps_pb2 import ListSweepsResponse as ListSweepsResponse
from ckcm.v1.sweeps_pb2 import CancelSweepRequest as CancelSweepRequest
from ckcm.v1.sweeps_pb2 import SweepRow as SweepRow
from ckcm.v1.sweeps_pb2 import SweepRowBatch as SweepRowBatch
from ckcm.v1.sweeps_pb2 import WatchSweepRequest as WatchSweepRequest
from ckcm.v1.sweeps_pb2 import SweepUpdate as SweepUpdate
from ckcm.v1.sweeps_pb2 import ReadSweepResultsRequest as ReadSweepResultsRequest
from ckcm.v1.sweeps_pb2 import DownloadSweepResultsRequest as DownloadSweepResultsRequest
from ckcm.v1.sweeps_pb2 import SweepCombine as SweepCombine
from ckcm.v1.sweeps_pb2 import SweepState as SweepState
from ckcm.v1.sweeps_pb2 import SweepOutcome as SweepOutcome
from ckcm.v1.tunings_pb2 import TuneParam as TuneParam
from ckcm.v1.tunings_pb2 import TuneObjective as TuneObjective
from ckcm.v1.tunings_pb2 import StartTuningRequest as StartTuningRequest
from ckcm.v1.tunings_pb2 import TuneScore as TuneScore
from ckcm.v1.tunings_pb2 import TuneStep as TuneStep
from ckcm.v1.tunings_pb2 import Tuning as Tuning
from ckcm.v1.tunings_pb2 import GetTuningRequest as GetTuningRequest
from ckcm.v1.tunings_pb2 import ListTuningsRequest as ListTuningsRequest
from ckcm.v1.tunings_pb2 import ListTuningsResponse as ListTuningsResponse
from ckcm.v1.tunings_pb2 import CancelTuningRequest as CancelTuningRequest
from ckcm.v1.tunings_pb2 import Preset as Preset
from ckcm.v1.tunings_pb2 import GetPresetRequest as GetPresetRequest
from ckcm.v1.tunings_pb2 import ListPresetsRequest as ListPresetsRequest
from ckcm.v1.tunings_pb2 import ListPresetsResponse as ListPresetsResponse
from ckcm.v1.tunings_pb2 import DeletePresetRequest as DeletePresetRequest
from ckcm.v1.tunings_pb2 import DeletePresetResponse as DeletePresetResponse
from ckcm.v1.tunings_pb2 import TuneKind as TuneKind
from ckcm.v1.tunings_pb2 import TuningState as TuningState

DESCRIPTOR: _descriptor.FileDescriptor
HALT_RULE_UNSPECIFIED: _common_pb2.HaltRule
HALT_RULE_NON_FINITE: _common_pb2.HaltRule
HALT_RULE_LEG_LENGTH: _common_pb2.HaltRule
HALT_RULE_VELOCITY: _common_pb2.HaltRule
HALT_RULE_WORKSPACE: _common_pb2.HaltRule
HALT_RULE_SINGULARITY: _common_pb2.HaltRule
HALT_RULE_TRACKING_DIVERGENCE: _common_pb2.HaltRule
HALT_RULE_SURFACE_DIVERGENCE: _common_pb2.HaltRule
HALT_RULE_ESTOP: _common_pb2.HaltRule
HALT_RULE_HEARTBEAT_LOST: _common_pb2.HaltRule
HALT_RULE_LEASE_LOST: _common_pb2.HaltRule
HALT_RULE_LEASE_REVOKED: _common_pb2.HaltRule
HALT_RULE_STOPPED: _common_pb2.HaltRule
HALT_RULE_SHUTDOWN: _common_pb2.HaltRule
HALT_RULE_RECORDING_FAILED: _common_pb2.HaltRule
HALT_RULE_SETPOINTS_STARVED: _common_pb2.HaltRule
HALT_RULE_CONTROLLER_FAULT: _common_pb2.HaltRule
END_REASON_UNSPECIFIED: _common_pb2.EndReason
END_REASON_COMPLETED: _common_pb2.EndReason
END_REASON_STOPPED: _common_pb2.EndReason
END_REASON_FAULT: _common_pb2.EndReason
END_REASON_SHUTDOWN: _common_pb2.EndReason
END_REASON_OVERFLOW: _common_pb2.EndReason
END_REASON_ESTOP: _common_pb2.EndReason
END_REASON_HEARTBEAT_LOST: _common_pb2.EndReason
END_REASON_LEASE_LOST: _common_pb2.EndReason
END_REASON_LEASE_REVOKED: _common_pb2.EndReason
END_REASON_LIMIT_TRIP: _common_pb2.EndReason
END_REASON_RECORDING_FAILED: _common_pb2.EndReason
END_REASON_PLANT_LINK_LOST: _common_pb2.EndReason
END_REASON_RIG_ESTOP: _common_pb2.EndReason
END_REASON_RIG_FAULT: _common_pb2.EndReason
END_REASON_SETPOINTS_STARVED: _common_pb2.EndReason
END_REASON_CONTROLLER_FAULT: _common_pb2.EndReason
RIG_KIND_UNSPECIFIED: _rigs_pb2.RigKind
RIG_KIND_SIMULATED: _rigs_pb2.RigKind
RIG_KIND_REMOTE: _rigs_pb2.RigKind
RIG_STATE_UNSPECIFIED: _rigs_pb2.RigState
RIG_STATE_IDLE: _rigs_pb2.RigState
RIG_STATE_RUNNING: _rigs_pb2.RigState
RIG_STATE_FAULTED: _rigs_pb2.RigState
RIG_STATE_ESTOPPED: _rigs_pb2.RigState
RIG_STATE_STARTING: _rigs_pb2.RigState
LINK_STATE_UNSPECIFIED: _rigs_pb2.LinkState
LINK_STATE_DISCONNECTED: _rigs_pb2.LinkState
LINK_STATE_CONNECTED: _rigs_pb2.LinkState
LINK_STATE_RUNNING: _rigs_pb2.LinkState
LINK_STATE_FAULTED: _rigs_pb2.LinkState
LINK_MODE_UNSPECIFIED: _rigs_pb2.LinkMode
LINK_MODE_RIG_CLOCKED: _rigs_pb2.LinkMode
LINK_MODE_LOCKSTEP: _rigs_pb2.LinkMode
LAW_UNSPECIFIED: _controllers_pb2.Law
LAW_LINEAR: _controllers_pb2.Law
LAW_TDE_LINEAR: _controllers_pb2.Law
LAW_SYN_TDE_LINEAR: _controllers_pb2.Law
LAW_SYN_TDE_SMC: _controllers_pb2.Law
LAW_SYN_TDE_NFTSMC: _controllers_pb2.Law
LAW_CUSTOM: _controllers_pb2.Law
SYNC_MATRIX_UNSPECIFIED: _controllers_pb2.SyncMatrix
SYNC_MATRIX_CYCLIC: _controllers_pb2.SyncMatrix
SYNC_MATRIX_TRIDIAGONAL: _controllers_pb2.SyncMatrix
VELOCITY_SOURCE_UNSPECIFIED: _controllers_pb2.VelocitySource
VELOCITY_SOURCE_MEASURED: _controllers_pb2.VelocitySource
VELOCITY_SOURCE_DIFFERENCE: _controllers_pb2.VelocitySource
CLOCK_UNSPECIFIED: _runs_pb2.Clock
CLOCK_REALTIME: _runs_pb2.Clock
CLOCK_ACCELERATED: _runs_pb2.Clock
RUN_STATE_UNSPECIFIED: _runs_pb2.RunState
RUN_STATE_RUNNING: _runs_pb2.RunState
RUN_STATE_ENDED: _runs_pb2.RunState
RUN_STATE_INTERRUPTED: _runs_pb2.RunState
RUN_ORDER_UNSPECIFIED: _runs_pb2.RunOrder
RUN_ORDER_OLDEST_FIRST: _runs_pb2.RunOrder
RUN_ORDER_NEWEST_FIRST: _runs_pb2.RunOrder
SAMPLE_FIELD_UNSPECIFIED: _telemetry_pb2.SampleField
SAMPLE_FIELD_Q_D: _telemetry_pb2.SampleField
SAMPLE_FIELD_Q: _telemetry_pb2.SampleField
SAMPLE_FIELD_E: _telemetry_pb2.SampleField
SAMPLE_FIELD_E_S: _telemetry_pb2.SampleField
SAMPLE_FIELD_E_C: _telemetry_pb2.SampleField
SAMPLE_FIELD_S: _telemetry_pb2.SampleField
SAMPLE_FIELD_FORCE: _telemetry_pb2.SampleField
SAMPLE_FIELD_H_HAT: _telemetry_pb2.SampleField
SAMPLE_FIELD_ESTIMATION_ERROR: _telemetry_pb2.SampleField
SAMPLE_FIELD_X: _telemetry_pb2.SampleField
SAMPLE_FIELD_X_D: _telemetry_pb2.SampleField
SWEEP_COMBINE_PRODUCT: _sweeps_pb2.SweepCombine
SWEEP_COMBINE_ZIP: _sweeps_pb2.SweepCombine
SWEEP_STATE_UNSPECIFIED: _sweeps_pb2.SweepState
SWEEP_STATE_RUNNING: _sweeps_pb2.SweepState
SWEEP_STATE_COMPLETED: _sweeps_pb2.SweepState
SWEEP_STATE_CANCELLED: _sweeps_pb2.SweepState
SWEEP_STATE_FAILED: _sweeps_pb2.SweepState
SWEEP_STATE_INTERRUPTED: _sweeps_pb2.SweepState
SWEEP_OUTCOME_UNSPECIFIED: _sweeps_pb2.SweepOutcome
SWEEP_OUTCOME_COMPLETED: _sweeps_pb2.SweepOutcome
SWEEP_OUTCOME_HALTED: _sweeps_pb2.SweepOutcome
SWEEP_OUTCOME_FAULTED: _sweeps_pb2.SweepOutcome
SWEEP_OUTCOME_INVALID: _sweeps_pb2.SweepOutcome
TUNE_KIND_REAL: _tunings_pb2.TuneKind
TUNE_KIND_INTEGER: _tunings_pb2.TuneKind
TUNE_KIND_ODD: _tunings_pb2.TuneKind
TUNING_STATE_UNSPECIFIED: _tunings_pb2.TuningState
TUNING_STATE_RUNNING: _tunings_pb2.TuningState
TUNING_STATE_COMPLETED: _tunings_pb2.TuningState
TUNING_STATE_CANCELLED: _tunings_pb2.TuningState
TUNING_STATE_FAILED: _tunings_pb2.TuningState
TUNING_STATE_INTERRUPTED: _tunings_pb2.TuningState
