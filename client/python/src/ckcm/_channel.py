"""How a connection is made: the server URL, TLS material, the bearer token (an
interceptor adding `authorization: Bearer TOKEN` to every call) and the channel options;
shared by the sync client and the grpc.aio one. Bad options are `ValueError`s naming the
parameter, raised before anything connects."""

from __future__ import annotations

import collections
import os
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Union

import grpc
import grpc.aio

#: Where `connect()` goes without a URL (and without CKCM_SERVER): ckcmd's default.
DEFAULT_URL = "http://127.0.0.1:50051"

#: Largest reply the client decodes (gRPC's own default is 4 MiB).
MAX_RECEIVE_BYTES = 64 * 1024 * 1024

PemSource = Union[str, "os.PathLike[str]", bytes]


@dataclass(frozen=True)
class Tls:
    """TLS settings for an `https://` server; each file is a path or the PEM bytes.

    `ca_cert`: the CA that signed the daemon's certificate (None: the system's roots).
    `client_cert` and `client_key`: this client's certificate, for a daemon that verifies
    clients (both or neither). `domain`: the name the daemon's certificate must carry
    (default: the URL's host).
    """

    ca_cert: PemSource | None = None
    client_cert: PemSource | None = None
    client_key: PemSource | None = None
    domain: str | None = None


@dataclass(frozen=True)
class Target:
    """A parsed server URL."""

    #: host:port as gRPC dials it.
    address: str
    #: Whether it is `https://`.
    secure: bool


def parse_url(url: str) -> Target:
    """`http://HOST:PORT` or `https://HOST:PORT` (a trailing `/` allowed)."""
    match = re.fullmatch(r"(?i)(https?)://(\[[0-9A-Fa-f:.]+\]|[^/:\[\]]+)(?::(\d+))?/?", url.strip())
    if not match:
        raise ValueError(f"url: expected http://HOST:PORT or https://HOST:PORT, got {url!r}")
    scheme, host, port = match.groups()
    if port is None:
        raise ValueError(f"url: needs a port (ckcmd's default is 50051), got {url!r}")
    if not 0 < int(port) < 65536:
        raise ValueError(f"url: port must be 1-65535, got {port}")
    return Target(f"{host}:{port}", scheme.lower() == "https")


def _read_pem(name: str, source: PemSource, marker: str, what: str) -> bytes:
    if isinstance(source, bytes):
        pem, where = source, "the bytes given"
    else:
        where = os.fspath(source)
        try:
            with open(where, "rb") as f:
                pem = f.read()
        except OSError as e:
            raise ValueError(f"{name}: {where}: cannot read: {e.strerror or e}") from e
    if marker.encode() not in pem:
        raise ValueError(f"{name}: {where} holds no {what}")
    return pem


def credentials(target: Target, tls: Tls | None) -> grpc.ChannelCredentials | None:
    """The channel credentials (None for plaintext); ValueError naming the bad option."""
    if not target.secure:
        if tls is not None:
            raise ValueError("tls: TLS options need an https:// url")
        return None
    tls = tls or Tls()
    cert = "-----BEGIN CERTIFICATE-----"
    root = _read_pem("tls.ca_cert", tls.ca_cert, cert, "PEM certificate") if tls.ca_cert is not None else None
    if (tls.client_cert is None) != (tls.client_key is None):
        given = "tls.client_cert" if tls.client_cert is not None else "tls.client_key"
        other = "tls.client_key" if given == "tls.client_cert" else "tls.client_cert"
        raise ValueError(f"{given}: needs {other}")
    chain = key = None
    if tls.client_cert is not None and tls.client_key is not None:
        chain = _read_pem("tls.client_cert", tls.client_cert, cert, "PEM certificate")
        key = _read_pem("tls.client_key", tls.client_key, "PRIVATE KEY-----", "PEM private key")
    return grpc.ssl_channel_credentials(root_certificates=root, private_key=key, certificate_chain=chain)


def options(tls: Tls | None) -> list[tuple[str, Any]]:
    """The channel options: the reply size bound and the TLS name override."""
    opts: list[tuple[str, Any]] = [("grpc.max_receive_message_length", MAX_RECEIVE_BYTES)]
    if tls is not None and tls.domain:
        opts.append(("grpc.ssl_target_name_override", tls.domain))
    return opts


def auth_metadata(token: str | None) -> tuple[tuple[str, str], ...]:
    """The metadata every call carries: the bearer token, if any."""
    if token is None:
        return ()
    if not token or any(not (0x20 <= ord(c) < 0x7F) for c in token):
        raise ValueError("token: must be non-empty printable ASCII")
    return (("authorization", f"Bearer {token}"),)


class _CallDetails(
    collections.namedtuple(
        "_CallDetails", ("method", "timeout", "metadata", "credentials", "wait_for_ready", "compression")
    ),
    grpc.ClientCallDetails,
):
    pass


class AuthInterceptor(grpc.UnaryUnaryClientInterceptor, grpc.UnaryStreamClientInterceptor):
    """Adds the bearer token to every call of a sync channel."""

    def __init__(self, metadata: tuple[tuple[str, str], ...]) -> None:
        self._metadata = metadata

    def _with_token(self, details: grpc.ClientCallDetails) -> grpc.ClientCallDetails:
        return _CallDetails(
            details.method,
            details.timeout,
            tuple(details.metadata or ()) + self._metadata,
            details.credentials,
            getattr(details, "wait_for_ready", None),
            getattr(details, "compression", None),
        )

    def intercept_unary_unary(self, continuation: Callable[..., Any], details: Any, request: Any) -> Any:
        return continuation(self._with_token(details), request)

    def intercept_unary_stream(self, continuation: Callable[..., Any], details: Any, request: Any) -> Any:
        return continuation(self._with_token(details), request)


class _AioAuth:
    """Adds the bearer token to every call of a grpc.aio channel."""

    def __init__(self, metadata: tuple[tuple[str, str], ...]) -> None:
        self._metadata = metadata

    def _with_token(self, details: grpc.aio.ClientCallDetails) -> grpc.aio.ClientCallDetails:
        metadata = grpc.aio.Metadata(*tuple(details.metadata or ()), *self._metadata)
        return details._replace(metadata=metadata)


class AioUnaryAuth(_AioAuth, grpc.aio.UnaryUnaryClientInterceptor):
    """The token on unary calls (grpc.aio)."""

    async def intercept_unary_unary(self, continuation: Any, details: Any, request: Any) -> Any:
        return await continuation(self._with_token(details), request)


class AioStreamAuth(_AioAuth, grpc.aio.UnaryStreamClientInterceptor):
    """The token on server-streaming calls (grpc.aio)."""

    async def intercept_unary_stream(self, continuation: Any, details: Any, request: Any) -> Any:
        return await continuation(self._with_token(details), request)


def sync_channel(target: Target, tls: Tls | None, token: str | None) -> grpc.Channel:
    """A sync channel to `target` with TLS and the token as given."""
    creds = credentials(target, tls)
    opts = options(tls)
    channel = (
        grpc.secure_channel(target.address, creds, options=opts)
        if creds is not None
        else grpc.insecure_channel(target.address, options=opts)
    )
    metadata = auth_metadata(token)
    return grpc.intercept_channel(channel, AuthInterceptor(metadata)) if metadata else channel


def aio_channel(target: Target, tls: Tls | None, token: str | None) -> grpc.aio.Channel:
    """A grpc.aio channel to `target` with TLS and the token as given."""
    creds = credentials(target, tls)
    opts = options(tls)
    metadata = auth_metadata(token)
    interceptors = [AioUnaryAuth(metadata), AioStreamAuth(metadata)] if metadata else None
    if creds is not None:
        return grpc.aio.secure_channel(target.address, creds, options=opts, interceptors=interceptors)
    return grpc.aio.insecure_channel(target.address, options=opts, interceptors=interceptors)


def resolve(url: str | None, token: str | None) -> tuple[str, str | None]:
    """The URL and token to use: the arguments, else CKCM_SERVER and CKCM_TOKEN (as
    ckcmctl reads them), else the default address and no token."""
    return url or os.environ.get("CKCM_SERVER") or DEFAULT_URL, token if token is not None else os.environ.get(
        "CKCM_TOKEN"
    )
