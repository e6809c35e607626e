"""ckcm: the Python client of ckcmd, the controller daemon for closed-kinematic-chain
manipulators.

    import ckcm

    with ckcm.connect("http://127.0.0.1:50051") as client:
        controller = client.create_controller("sim0", ckcm.Law.SYN_TDE_NFTSMC)
        run = client.start_run(controller, ckcm.trajectory.paper(), duration_s=2.0)
        ended = run.wait()
        print(ckcm.EndReason(ended.end_reason).name, list(ended.metrics.aate_mm))

The generated stubs are `ckcm.v1.ckcm_pb2` (messages, also as `ckcm.pb`) and
`ckcm.v1.ckcm_pb2_grpc` (services); `ckcm.aio` is the same client on grpc.aio.
docs/python.md describes every helper.
"""

from . import custom, gains, sweeps, trajectory
from ._channel import DEFAULT_URL, Tls
from .client import Client, Stubs, connect
from .custom import Custom
from .enums import (
    Clock,
    EndReason,
    HaltRule,
    Law,
    LinkMode,
    LinkState,
    RigKind,
    RigState,
    RunOrder,
    RunState,
    SampleField,
    SwitchingKind,
    SyncMatrix,
    VelocitySource,
)
from .errors import (
    Cancelled,
    CkcmError,
    DeadlineExceeded,
    FailedPrecondition,
    FieldViolation,
    Internal,
    InvalidArgument,
    NotFound,
    OutOfRange,
    PermissionDenied,
    ResourceExhausted,
    Unauthenticated,
    Unavailable,
)
from .keepalive import KeepAlive
from .lease import Lease
from .recording import Recording
from .run import ArrayFollow, Follow, Run
from .samples import SampleArrays
from .setpoints import Refusal, Setpoint, Streamed, StreamSummary
from .v1 import ckcm_pb2 as pb

__version__ = "0.1.0"

__all__ = [
    "DEFAULT_URL",
    "ArrayFollow",
    "Cancelled",
    "CkcmError",
    "Client",
    "Clock",
    "Custom",
    "DeadlineExceeded",
    "EndReason",
    "FailedPrecondition",
    "FieldViolation",
    "Follow",
    "HaltRule",
    "Internal",
    "InvalidArgument",
    "KeepAlive",
    "Law",
    "Lease",
    "LinkMode",
    "LinkState",
    "NotFound",
    "OutOfRange",
    "PermissionDenied",
    "Recording",
    "Refusal",
    "ResourceExhausted",
    "RigKind",
    "RigState",
    "Run",
    "RunOrder",
    "RunState",
    "SampleArrays",
    "SampleField",
    "Setpoint",
    "StreamSummary",
    "Streamed",
    "Stubs",
    "SwitchingKind",
    "SyncMatrix",
    "Tls",
    "Unauthenticated",
    "Unavailable",
    "VelocitySource",
    "connect",
    "custom",
    "gains",
    "pb",
    "sweeps",
    "trajectory",
]
