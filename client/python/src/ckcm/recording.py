"""A run's recording read through the daemon (RecordingService): its samples as
protobuf messages, numpy arrays or a pandas DataFrame, the CSV and JSON Lines exports,
and the MCAP file itself."""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from typing import IO, TYPE_CHECKING, Any, Union

import grpc

from .errors import CkcmError, from_rpc_error
from .samples import SampleArrays
from .v1 import ckcm_pb2 as pb

if TYPE_CHECKING:
    import pandas as pd

    from .client import Client

Destination = Union[str, "os.PathLike[str]", IO[bytes]]


class Recording:
    """The recording of one ended (or INTERRUPTED) run; each read is one stream from the
    daemon, read as it is consumed (a going run's recording is FailedPrecondition)."""

    def __init__(self, client: Client, run_id: str) -> None:
        self._client = client
        #: The run whose recording this is.
        self.run_id = run_id

    def _stream(self, method: Callable[..., Any], request: Any) -> Iterator[Any]:
        try:
            yield from method(request)
        except grpc.RpcError as e:
            raise from_rpc_error(e) from None

    def batches(self) -> Iterator[pb.SampleBatch]:
        """The recorded samples in batches (of 256), in tick order."""
        return self._stream(self._client.stubs.recordings.ReadRecording, pb.ReadRecordingRequest(run_id=self.run_id))

    def samples(self) -> Iterator[pb.Sample]:
        """Every recorded sample, in tick order."""
        for batch in self.batches():
            yield from batch.samples

    def to_numpy(self) -> SampleArrays:
        """Every sample as arrays, exactly the recorded doubles. Memory: 209 bytes a
        sample on a 2-DOF rig (2 × that while the batches are joined): 0.75 GB for an
        hour at 1 kHz; iterate `batches()` to hold less."""
        return SampleArrays.concatenate(SampleArrays.from_batch(b) for b in self.batches())

    def to_pandas(self) -> pd.DataFrame:
        """Every sample as a DataFrame with the CSV export's columns."""
        return self.to_numpy().to_pandas()

    def _write(self, chunks: Iterator[Any], out: Destination) -> int:
        written = 0
        if hasattr(out, "write"):
            for chunk in chunks:
                out.write(chunk.data)
                written += len(chunk.data)
            return written
        with open(out, "wb") as f:
            for chunk in chunks:
                f.write(chunk.data)
                written += len(chunk.data)
        return written

    def export_csv(self, out: Destination) -> int:
        """Writes the CSV export (header, then a line per tick) to a path or a binary
        file; returns the bytes written."""
        chunks = self._stream(self._client.stubs.recordings.ExportCsv, pb.ExportCsvRequest(run_id=self.run_id))
        return self._write(chunks, out)

    def export_jsonl(self, out: Destination) -> int:
        """Writes the JSON Lines export (events and samples in tick order) to a path or a
        binary file; returns the bytes written."""
        chunks = self._stream(self._client.stubs.recordings.ExportJsonl, pb.ExportJsonlRequest(run_id=self.run_id))
        return self._write(chunks, out)

    def download(self, path: str | os.PathLike[str]) -> int:
        """Writes the MCAP file to `path` (which must not exist): into `path.part` first,
        renamed once every announced byte arrived in order, so a cut transfer never
        leaves a file that looks whole. Returns the bytes written."""
        path = os.fspath(path)
        if os.path.exists(path):
            raise FileExistsError(f"path: {path} exists; choose a new file name")
        part = path + ".part"
        chunks = self._stream(
            self._client.stubs.recordings.DownloadRecording, pb.DownloadRecordingRequest(run_id=self.run_id)
        )
        written, total = 0, None
        try:
            with open(part, "xb") as f:
                for chunk in chunks:
                    if chunk.offset != written:
                        raise CkcmError(
                            grpc.StatusCode.DATA_LOSS,
                            f"the daemon sent bytes at offset {chunk.offset} after {written} bytes; try again",
                        )
                    total = chunk.total_bytes
                    f.write(chunk.data)
                    written += len(chunk.data)
                if total is not None and total != written:
                    raise CkcmError(
                        grpc.StatusCode.DATA_LOSS, f"the transfer ended after {written} of {total} bytes; try again"
                    )
                f.flush()
                os.fsync(f.fileno())
            os.replace(part, path)
        except BaseException:
            if os.path.exists(part):
                os.remove(part)
            raise
        return written
