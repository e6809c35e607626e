"""Custom control laws: a WebAssembly module of your own (ckcm-law ABI 1,
docs/custom-laws.md) with the values of the parameters it declares, for
`Client.create_controller(rig, ckcm.Custom(...))` and `Client.update_controller`.

The daemon compiles the module, checks the parameters against what it declares and
dry-runs it on the rig's simulation twin before it creates anything; every refusal names
the rule (`InvalidArgument`) or the tick and the fault (`FailedPrecondition`).
"""

from __future__ import annotations

import os
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass, field

from .gains import PAPER_PERIOD_S
from .v1 import ckcm_pb2 as pb

#: The largest module the daemon takes, bytes (1 MiB).
MAX_MODULE_BYTES = 1 << 20


def _module_bytes(module: bytes | bytearray | memoryview | str | os.PathLike[str]) -> bytes:
    if isinstance(module, (bytes, bytearray, memoryview)):
        return bytes(module)
    if isinstance(module, (str, os.PathLike)):
        return pathlib.Path(module).read_bytes()
    raise TypeError(f"module: bytes or a path to a .wasm file, got {type(module).__name__}")


@dataclass(frozen=True)
class Custom:
    """A custom law: `module` (the .wasm bytes, or a path to the file), `params` (name →
    value; an absent one takes the module's declared default), `fuel_per_tick` (the
    per-tick budget; None: the daemon's default) and the control period `period_s`."""

    module: bytes
    params: Mapping[str, float] = field(default_factory=dict)
    fuel_per_tick: int | None = None
    period_s: float = PAPER_PERIOD_S

    def __init__(
        self,
        module: bytes | bytearray | memoryview | str | os.PathLike[str],
        params: Mapping[str, float] | None = None,
        fuel_per_tick: int | None = None,
        period_s: float = PAPER_PERIOD_S,
    ) -> None:
        if fuel_per_tick is not None and (not isinstance(fuel_per_tick, int) or fuel_per_tick < 1):
            raise ValueError(f"fuel_per_tick: a whole number ≥ 1 (or None for the daemon's default), got {fuel_per_tick!r}")
        object.__setattr__(self, "module", _module_bytes(module))
        object.__setattr__(self, "params", dict(params or {}))
        object.__setattr__(self, "fuel_per_tick", fuel_per_tick)
        object.__setattr__(self, "period_s", float(period_s))

    def law_gains(self, *, with_module: bool = True) -> pb.LawGains:
        """The `LawGains` of this law; `with_module=False` leaves the module out (an
        update that keeps the controller's module and changes its parameters)."""
        return pb.LawGains(
            custom=pb.CustomLaw(
                module=self.module if with_module else b"",
                params={name: float(value) for name, value in self.params.items()},
                fuel_per_tick=self.fuel_per_tick or 0,
            )
        )

    def spec(self, *, with_module: bool = True) -> pb.ControllerSpec:
        """The whole `ControllerSpec` (sync and velocity at their defaults)."""
        return pb.ControllerSpec(gains=self.law_gains(with_module=with_module), period_s=self.period_s)


def params_update(
    controller: pb.Controller, params: Mapping[str, float], fuel_per_tick: int | None = None
) -> pb.ControllerSpec:
    """The spec that changes a custom controller's parameters (and fuel), keeping its
    module: the controller's spec with `params` merged in, `module` empty."""
    if controller.law != pb.LAW_CUSTOM:
        raise ValueError(f"controller {controller.id}: not a custom law")
    spec = pb.ControllerSpec()
    spec.CopyFrom(controller.spec)
    custom = spec.gains.custom
    custom.module = b""
    for name, value in params.items():
        custom.params[name] = float(value)
    if fuel_per_tick is not None:
        custom.fuel_per_tick = fuel_per_tick
    return spec
