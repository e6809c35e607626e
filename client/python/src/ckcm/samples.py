"""Telemetry and recorded samples as numpy arrays (one array per field, one row per
tick) and as a pandas DataFrame with the columns of the daemon's CSV export.

numpy and pandas are optional extras (`pip install ckcm[numpy]`, `ckcm[pandas]`): they
are imported when a conversion is first asked for, and their absence is an ImportError
saying which extra to install.
"""

from __future__ import annotations

import itertools
import operator
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any

from .v1 import ckcm_pb2 as pb

if TYPE_CHECKING:
    import numpy as np
    import pandas as pd

#: The per-joint (or x, y) vector fields of `ckcm.v1.Sample`, in CSV order.
VECTOR_FIELDS: tuple[str, ...] = (
    "q_d_m",
    "q_m",
    "e_m",
    "e_s_m",
    "e_c_m",
    "s",
    "force_n",
    "h_hat_n",
    "estimation_error_n",
    "x_m",
    "x_d_m",
)
#: Remote rigs only: optional per-sample values (NaN where absent) and a flag.
LINK_FIELDS: tuple[str, ...] = ("rtt_s", "state_missing", "rig_time_s")
#: Every array of a `SampleArrays`.
ALL_FIELDS: tuple[str, ...] = ("tick", "t_s", *VECTOR_FIELDS, *LINK_FIELDS)


def numpy() -> Any:
    """The numpy module, or an ImportError naming the extra that brings it."""
    try:
        import numpy as np
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("this needs numpy: pip install 'ckcm[numpy]'") from e
    return np


def pandas() -> Any:
    """The pandas module, or an ImportError naming the extra that brings it."""
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("this needs pandas: pip install 'ckcm[pandas]'") from e
    return pd


def csv_columns(field: str, width: int) -> list[str]:
    """The CSV export's column names of a vector field (`e_m` → `e1_m`, `e2_m`;
    `x_m` → `x_m`, `y_m`)."""
    if field in ("x_m", "x_d_m") and width == 2:
        return ["x_m", "y_m"] if field == "x_m" else ["x_d_m", "y_d_m"]
    if field.endswith(("_m", "_n")):
        return [f"{field[:-2]}{j + 1}{field[-2:]}" for j in range(width)]
    return [f"{field}{j + 1}" for j in range(width)]


def _matrix(samples: Sequence[pb.Sample], field: str) -> np.ndarray:
    np = numpy()
    # map + attrgetter, not generator expressions: 3-4 times faster on upb messages.
    get = operator.attrgetter(field)
    lengths = list(map(len, map(get, samples)))
    width = max(lengths, default=0)
    n = len(samples)
    if all(k == width for k in lengths):
        flat = itertools.chain.from_iterable(map(get, samples))
        return np.fromiter(flat, dtype=np.float64, count=n * width).reshape(n, width)
    # Rows of unequal length (a field not filled on every tick): NaN-padded.
    out = np.full((n, width), np.nan)
    for i, values in enumerate(map(get, samples)):
        out[i, : len(values)] = values
    return out


class SampleArrays:
    """Samples as arrays: `tick` (uint64, N), `t_s` (N), each vector field (N × its
    width: 2 on the 2-DOF rig, 0 for a field the law does not compute or the
    subscription did not select), and `rtt_s`, `rig_time_s` (N, NaN where absent) and
    `state_missing` (bool, N) of remote rigs.

    `first_sequence` and `lost_before` are the batch's (SampleBatch); after
    `concatenate` they are the first part's sequence and the sum of the losses.
    """

    tick: np.ndarray
    t_s: np.ndarray
    q_d_m: np.ndarray
    q_m: np.ndarray
    e_m: np.ndarray
    e_s_m: np.ndarray
    e_c_m: np.ndarray
    s: np.ndarray
    force_n: np.ndarray
    h_hat_n: np.ndarray
    estimation_error_n: np.ndarray
    x_m: np.ndarray
    x_d_m: np.ndarray
    rtt_s: np.ndarray
    state_missing: np.ndarray
    rig_time_s: np.ndarray

    def __init__(self, arrays: dict[str, np.ndarray], first_sequence: int = 0, lost_before: int = 0) -> None:
        missing = [f for f in ALL_FIELDS if f not in arrays]
        if missing:
            raise ValueError(f"SampleArrays: missing arrays {missing}")
        for name in ALL_FIELDS:
            setattr(self, name, arrays[name])
        self.first_sequence = first_sequence
        self.lost_before = lost_before

    @classmethod
    def from_samples(cls, samples: Sequence[pb.Sample], first_sequence: int = 0, lost_before: int = 0) -> SampleArrays:
        """The arrays of `samples` (protobuf `Sample`s), values copied exactly."""
        np = numpy()
        n = len(samples)
        arrays = {
            "tick": np.fromiter(map(operator.attrgetter("tick"), samples), dtype=np.uint64, count=n),
            "t_s": np.fromiter(map(operator.attrgetter("t_s"), samples), dtype=np.float64, count=n),
        }
        for field in VECTOR_FIELDS:
            arrays[field] = _matrix(samples, field)
        for field in ("rtt_s", "rig_time_s"):
            arrays[field] = np.fromiter(
                (getattr(s, field) if s.HasField(field) else np.nan for s in samples), dtype=np.float64, count=n
            )
        arrays["state_missing"] = np.fromiter(map(operator.attrgetter("state_missing"), samples), dtype=bool, count=n)
        return cls(arrays, first_sequence, lost_before)

    @classmethod
    def from_batch(cls, batch: pb.SampleBatch) -> SampleArrays:
        """The arrays of one `SampleBatch`, with its sequence and losses."""
        return cls.from_samples(batch.samples, batch.first_sequence, batch.lost_before)

    @classmethod
    def concatenate(cls, parts: Iterable[SampleArrays]) -> SampleArrays:
        """One set of arrays from several in order (e.g. the batches of a stream)."""
        np = numpy()
        parts = list(parts)
        if not parts:
            return cls.from_samples([])
        arrays = {}
        for field in ALL_FIELDS:
            pieces = [getattr(p, field) for p in parts]
            if pieces[0].ndim == 2:
                # A field empty in one batch and filled in another cannot be stacked.
                width = max(p.shape[1] for p in pieces)
                pieces = [p if p.shape[1] == width else _pad(np, p, width) for p in pieces]
            arrays[field] = np.concatenate(pieces)
        return cls(arrays, parts[0].first_sequence, sum(p.lost_before for p in parts))

    def __len__(self) -> int:
        return int(self.tick.shape[0])

    def __getitem__(self, field: str) -> np.ndarray:
        if field not in ALL_FIELDS:
            raise KeyError(field)
        return getattr(self, field)

    def as_dict(self) -> dict[str, np.ndarray]:
        """Every array by field name."""
        return {f: getattr(self, f) for f in ALL_FIELDS}

    def to_pandas(self) -> pd.DataFrame:
        """A DataFrame with the CSV export's columns (`tick`, `t_s`, `q_d1_m`, …, `y_d_m`);
        a field the law does not compute is NaN; `rtt_s`, `state_missing` and
        `rig_time_s` are added when the samples come from a remote rig."""
        np = numpy()
        pd = pandas()
        dof = self.q_m.shape[1] if self.q_m.shape[1] else 2
        columns: dict[str, Any] = {"tick": self.tick, "t_s": self.t_s}
        for field in VECTOR_FIELDS:
            values = getattr(self, field)
            width = 2 if field in ("x_m", "x_d_m") else dof
            if values.shape[1] != width:
                values = _pad(np, values, width)
            for j, name in enumerate(csv_columns(field, width)):
                columns[name] = values[:, j]
        if len(self) and not np.all(np.isnan(self.rig_time_s)):
            for field in LINK_FIELDS:
                columns[field] = getattr(self, field)
        return pd.DataFrame(columns)


def _pad(np: Any, values: np.ndarray, width: int) -> np.ndarray:
    out = np.full((values.shape[0], width), np.nan)
    k = min(width, values.shape[1])
    out[:, :k] = values[:, :k]
    return out
