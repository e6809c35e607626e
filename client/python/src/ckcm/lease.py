"""A rig's lease as an object: its id (pass the lease to `start_run`, `stop_run`,
`update_controller`), retention by a background thread, and release."""

from __future__ import annotations

from typing import TYPE_CHECKING

import grpc

from . import _requests
from .keepalive import KeepAlive
from .v1 import ckcm_pb2 as pb

if TYPE_CHECKING:
    from .client import Client


class Lease:
    """A lease held on a rig. As a context manager, leaving the block stops its
    retention and releases it."""

    def __init__(self, client: Client, info: pb.Lease) -> None:
        self._client = client
        #: The lease as the daemon last described it.
        self.info = info
        #: The retention thread, if one was started.
        self.keepalive: KeepAlive | None = None

    @property
    def lease_id(self) -> str:
        """The credential commands on the rig carry."""
        return self.info.lease_id

    @property
    def rig_id(self) -> str:
        """The leased rig."""
        return self.info.rig_id

    def __repr__(self) -> str:
        return f"<Lease {self.lease_id} on {self.rig_id} held by {self.info.holder}>"

    def retain(self) -> pb.Lease:
        """Keeps it alive once (FailedPrecondition once it has gone stale)."""
        self.info = self._client.call(
            self._client.stubs.safety.RetainLease, pb.RetainLeaseRequest(lease_id=self.lease_id)
        )
        return self.info

    def start_keep_alive(self) -> KeepAlive:
        """Retains it every quarter of its timeout on a thread, until `release()`."""
        if self.keepalive is not None and self.keepalive.is_alive():
            return self.keepalive
        stub = self._client.stubs.safety
        request = pb.RetainLeaseRequest(lease_id=self.lease_id)
        timeout_s = self.info.timeout_s

        def send() -> grpc.Future:
            return stub.RetainLease.future(request, timeout=timeout_s)

        self.keepalive = self._client.keep_alive(
            f"ckcm-lease-{self.lease_id}", send, _requests.keepalive_interval_s(timeout_s)
        )
        return self.keepalive

    def release(self) -> None:
        """Gives the lease back, then stops its retention (FailedPrecondition while a run
        started under it is going: the lease is kept, and so is its retention)."""
        self._client.call(self._client.stubs.safety.ReleaseLease, pb.ReleaseLeaseRequest(lease_id=self.lease_id))
        if self.keepalive is not None:
            self.keepalive.stop()

    def __enter__(self) -> Lease:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
