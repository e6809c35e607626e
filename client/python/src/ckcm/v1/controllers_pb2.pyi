from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class Law(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    LAW_UNSPECIFIED: _ClassVar[Law]
    LAW_LINEAR: _ClassVar[Law]
    LAW_TDE_LINEAR: _ClassVar[Law]
    LAW_SYN_TDE_LINEAR: _ClassVar[Law]
    LAW_SYN_TDE_SMC: _ClassVar[Law]
    LAW_SYN_TDE_NFTSMC: _ClassVar[Law]
    LAW_CUSTOM: _ClassVar[Law]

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
LAW_UNSPECIFIED: Law
LAW_LINEAR: Law
LAW_TDE_LINEAR: Law
LAW_SYN_TDE_LINEAR: Law
LAW_SYN_TDE_SMC: Law
LAW_SYN_TDE_NFTSMC: Law
LAW_CUSTOM: Law
SYNC_MATRIX_UNSPECIFIED: SyncMatrix
SYNC_MATRIX_CYCLIC: SyncMatrix
SYNC_MATRIX_TRIDIAGONAL: SyncMatrix
VELOCITY_SOURCE_UNSPECIFIED: VelocitySource
VELOCITY_SOURCE_MEASURED: VelocitySource
VELOCITY_SOURCE_DIFFERENCE: VelocitySource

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

class CustomLaw(_message.Message):
    __slots__ = ("module", "params", "fuel_per_tick")
    class ParamsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: float
        def __init__(self, key: _Optional[str] = ..., value: _Optional[float] = ...) -> None: ...
    MODULE_FIELD_NUMBER: _ClassVar[int]
    PARAMS_FIELD_NUMBER: _ClassVar[int]
    FUEL_PER_TICK_FIELD_NUMBER: _ClassVar[int]
    module: bytes
    params: _containers.ScalarMap[str, float]
    fuel_per_tick: int
    def __init__(self, module: _Optional[bytes] = ..., params: _Optional[_Mapping[str, float]] = ..., fuel_per_tick: _Optional[int] = ...) -> None: ...

class LawGains(_message.Message):
    __slots__ = ("linear", "tde_linear", "syn_tde_linear", "syn_tde_smc", "syn_tde_nftsmc", "custom")
    LINEAR_FIELD_NUMBER: _ClassVar[int]
    TDE_LINEAR_FIELD_NUMBER: _ClassVar[int]
    SYN_TDE_LINEAR_FIELD_NUMBER: _ClassVar[int]
    SYN_TDE_SMC_FIELD_NUMBER: _ClassVar[int]
    SYN_TDE_NFTSMC_FIELD_NUMBER: _ClassVar[int]
    CUSTOM_FIELD_NUMBER: _ClassVar[int]
    linear: LinearGains
    tde_linear: LinearGains
    syn_tde_linear: SynLinearGains
    syn_tde_smc: SmcGains
    syn_tde_nftsmc: NftsmcGains
    custom: CustomLaw
    def __init__(self, linear: _Optional[_Union[LinearGains, _Mapping]] = ..., tde_linear: _Optional[_Union[LinearGains, _Mapping]] = ..., syn_tde_linear: _Optional[_Union[SynLinearGains, _Mapping]] = ..., syn_tde_smc: _Optional[_Union[SmcGains, _Mapping]] = ..., syn_tde_nftsmc: _Optional[_Union[NftsmcGains, _Mapping]] = ..., custom: _Optional[_Union[CustomLaw, _Mapping]] = ...) -> None: ...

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

class CustomParamDecl(_message.Message):
    __slots__ = ("name", "default", "min", "max")
    NAME_FIELD_NUMBER: _ClassVar[int]
    DEFAULT_FIELD_NUMBER: _ClassVar[int]
    MIN_FIELD_NUMBER: _ClassVar[int]
    MAX_FIELD_NUMBER: _ClassVar[int]
    name: str
    default: float
    min: float
    max: float
    def __init__(self, name: _Optional[str] = ..., default: _Optional[float] = ..., min: _Optional[float] = ..., max: _Optional[float] = ...) -> None: ...

class CustomDryRun(_message.Message):
    __slots__ = ("duration_s", "ticks", "trajectory", "aate_mm", "max_abs_force_n")
    DURATION_S_FIELD_NUMBER: _ClassVar[int]
    TICKS_FIELD_NUMBER: _ClassVar[int]
    TRAJECTORY_FIELD_NUMBER: _ClassVar[int]
    AATE_MM_FIELD_NUMBER: _ClassVar[int]
    MAX_ABS_FORCE_N_FIELD_NUMBER: _ClassVar[int]
    duration_s: float
    ticks: int
    trajectory: str
    aate_mm: _containers.RepeatedScalarFieldContainer[float]
    max_abs_force_n: float
    def __init__(self, duration_s: _Optional[float] = ..., ticks: _Optional[int] = ..., trajectory: _Optional[str] = ..., aate_mm: _Optional[_Iterable[float]] = ..., max_abs_force_n: _Optional[float] = ...) -> None: ...

class CustomLawInfo(_message.Message):
    __slots__ = ("module_sha256", "module_size_bytes", "declared_params", "params", "fuel_per_tick", "dry_run")
    class ParamsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: float
        def __init__(self, key: _Optional[str] = ..., value: _Optional[float] = ...) -> None: ...
    MODULE_SHA256_FIELD_NUMBER: _ClassVar[int]
    MODULE_SIZE_BYTES_FIELD_NUMBER: _ClassVar[int]
    DECLARED_PARAMS_FIELD_NUMBER: _ClassVar[int]
    PARAMS_FIELD_NUMBER: _ClassVar[int]
    FUEL_PER_TICK_FIELD_NUMBER: _ClassVar[int]
    DRY_RUN_FIELD_NUMBER: _ClassVar[int]
    module_sha256: str
    module_size_bytes: int
    declared_params: _containers.RepeatedCompositeFieldContainer[CustomParamDecl]
    params: _containers.ScalarMap[str, float]
    fuel_per_tick: int
    dry_run: CustomDryRun
    def __init__(self, module_sha256: _Optional[str] = ..., module_size_bytes: _Optional[int] = ..., declared_params: _Optional[_Iterable[_Union[CustomParamDecl, _Mapping]]] = ..., params: _Optional[_Mapping[str, float]] = ..., fuel_per_tick: _Optional[int] = ..., dry_run: _Optional[_Union[CustomDryRun, _Mapping]] = ...) -> None: ...

class Controller(_message.Message):
    __slots__ = ("id", "rig_id", "law", "spec", "active_run_id", "custom")
    ID_FIELD_NUMBER: _ClassVar[int]
    RIG_ID_FIELD_NUMBER: _ClassVar[int]
    LAW_FIELD_NUMBER: _ClassVar[int]
    SPEC_FIELD_NUMBER: _ClassVar[int]
    ACTIVE_RUN_ID_FIELD_NUMBER: _ClassVar[int]
    CUSTOM_FIELD_NUMBER: _ClassVar[int]
    id: str
    rig_id: str
    law: Law
    spec: ControllerSpec
    active_run_id: str
    custom: CustomLawInfo
    def __init__(self, id: _Optional[str] = ..., rig_id: _Optional[str] = ..., law: _Optional[_Union[Law, str]] = ..., spec: _Optional[_Union[ControllerSpec, _Mapping]] = ..., active_run_id: _Optional[str] = ..., custom: _Optional[_Union[CustomLawInfo, _Mapping]] = ...) -> None: ...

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
