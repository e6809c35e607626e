from ckcm.v1 import rigs_pb2 as _rigs_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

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
    rigs: _containers.RepeatedCompositeFieldContainer[_rigs_pb2.Rig]
    def __init__(self, rigs: _Optional[_Iterable[_Union[_rigs_pb2.Rig, _Mapping]]] = ...) -> None: ...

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
