"""Builders of a controller's gains and options (`ckcm.v1.LawGains`,
`ckcm.v1.ControllerSpec`) for `Client.create_controller(rig, spec=...)`.

Every vector has one entry per joint. Nothing is checked here: the daemon validates the
whole spec and names each field that breaks a rule (`InvalidArgument.violations`).
"""

from __future__ import annotations

from collections.abc import Sequence

from .enums import SwitchingKind, SyncMatrix, VelocitySource
from .v1 import ckcm_pb2 as pb

#: The control period of Table 2's presets, s (= the TDE delay L).
PAPER_PERIOD_S = 9.999e-4

Vector = Sequence[float]


def switching(kind: SwitchingKind | str = SwitchingKind.SIGN, phi: float = 0.0) -> pb.Switching:
    """The switching function of a sliding-mode law: sign(s), or sat/tanh(s/phi)."""
    return pb.Switching(kind=SwitchingKind.parse(kind).proto_value, phi=phi)


def linear(mbar_kg: Vector, kp: Vector, kd: Vector) -> pb.LawGains:
    """LINEAR (A1): PD, no time-delay estimation."""
    return pb.LawGains(linear=pb.LinearGains(mbar_kg=mbar_kg, kp=kp, kd=kd))


def tde_linear(mbar_kg: Vector, kp: Vector, kd: Vector) -> pb.LawGains:
    """TDE-LINEAR (A2): TDE + PD on joint errors."""
    return pb.LawGains(tde_linear=pb.LinearGains(mbar_kg=mbar_kg, kp=kp, kd=kd))


def syn_tde_linear(mbar_kg: Vector, kp: Vector, kd: Vector, alpha: Vector) -> pb.LawGains:
    """Syn-TDE-LINEAR (A3): TDE + PD on cross-coupling errors."""
    return pb.LawGains(syn_tde_linear=pb.SynLinearGains(mbar_kg=mbar_kg, kp=kp, kd=kd, alpha=alpha))


def syn_tde_smc(
    mbar_kg: Vector,
    k1: Vector,
    ke: Vector,
    ksw: Vector,
    alpha: Vector,
    switching: pb.Switching | None = None,
) -> pb.LawGains:
    """Syn-TDE-SMC (A4): TDE + sliding mode on cross-coupling errors (Table 2's K is `ke`)."""
    return pb.LawGains(
        syn_tde_smc=pb.SmcGains(mbar_kg=mbar_kg, k1=k1, ke=ke, ksw=ksw, alpha=alpha, switching=switching)
    )


def syn_tde_nftsmc(
    mbar_kg: Vector,
    p1: int,
    q1: int,
    p2: int,
    q2: int,
    k1: Vector,
    k2: Vector,
    k: Vector,
    ksw: Vector,
    alpha: Vector,
    switching: pb.Switching | None = None,
) -> pb.LawGains:
    """Syn-TDE-NFTSMC, (15), (20), (21); p/q positive odd integers with 1 < p/q < 2."""
    return pb.LawGains(
        syn_tde_nftsmc=pb.NftsmcGains(
            mbar_kg=mbar_kg,
            p1=p1,
            q1=q1,
            p2=p2,
            q2=q2,
            k1=k1,
            k2=k2,
            k=k,
            ksw=ksw,
            alpha=alpha,
            switching=switching,
        )
    )


def spec(
    gains: pb.LawGains,
    period_s: float = PAPER_PERIOD_S,
    sync: SyncMatrix | str = SyncMatrix.CYCLIC,
    velocity: VelocitySource | str = VelocitySource.MEASURED,
    preload_n: Vector = (),
) -> pb.ControllerSpec:
    """Everything a controller runs with: the gains, the period, C, the velocity source
    and the force taken as applied before t = 0."""
    return pb.ControllerSpec(
        gains=gains,
        period_s=period_s,
        sync=SyncMatrix.parse(sync).proto_value,
        velocity=VelocitySource.parse(velocity).proto_value,
        preload_n=preload_n,
    )
