"""Tokens and TLS: a daemon configured with bearer tokens and a TLS certificate (made
here with `cryptography`), reached with `connect(url, token, tls=Tls(...))`."""

from __future__ import annotations

import datetime
import ipaddress
import pathlib

import grpc
import pytest
from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

import ckcm

from .conftest import start_daemon

OPERATOR = "operator-token-0123456789abcdef"
VIEWER = "viewer-token-0123456789abcdef"
TOKENS = f"""
[[auth.tokens]]
name = "alice"
role = "operator"
token = "{OPERATOR}"

[[auth.tokens]]
name = "dash"
role = "viewer"
token = "{VIEWER}"
"""


def test_tokens_and_roles(tmp_path: pathlib.Path) -> None:
    daemon = start_daemon(tmp_path, TOKENS)
    try:
        # Health needs no token, so connecting works; the first real call does not.
        with ckcm.connect(daemon.url) as anonymous:
            with pytest.raises(ckcm.Unauthenticated, match="missing bearer token"):
                anonymous.list_rigs()
        with ckcm.connect(daemon.url, token="not-a-known-token-000") as stranger:
            with pytest.raises(ckcm.Unauthenticated, match="unknown token"):
                stranger.list_rigs()
        with ckcm.connect(daemon.url, token=VIEWER) as viewer:
            assert [r.id for r in viewer.list_rigs()] == ["sim0"]
            with pytest.raises(ckcm.PermissionDenied, match="token `dash` has role viewer"):
                viewer.create_controller("sim0", ckcm.Law.LINEAR)
        with ckcm.connect(daemon.url, token=OPERATOR) as operator:
            controller = operator.create_controller("sim0", ckcm.Law.SYN_TDE_NFTSMC)
            # A REALTIME run lives on the heartbeat thread's calls: they carry the token too.
            run = operator.start_run(controller, duration_s=1.5, clock=ckcm.Clock.REALTIME)
            samples = sum(1 for _ in run.follow())
            assert samples > 0 and run.end_reason is ckcm.EndReason.COMPLETED
            assert run.heartbeat is not None and run.heartbeat.failures == 0 and run.heartbeat.beats >= 1
            with operator.acquire_lease("sim0") as lease:
                assert lease.info.holder == "alice", "the token's name is the holder"
    finally:
        assert daemon.stop() == 0


def _name(cn: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)])


def _certificate(
    subject: str, key: ec.EllipticCurvePrivateKey, issuer: tuple[str, ec.EllipticCurvePrivateKey] | None, **kind: bool
) -> x509.Certificate:
    now = datetime.datetime.now(datetime.timezone.utc)
    issuer_name, issuer_key = (subject, key) if issuer is None else issuer
    builder = (
        x509.CertificateBuilder()
        .subject_name(_name(subject))
        .issuer_name(_name(issuer_name))
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=1))
        .add_extension(x509.BasicConstraints(ca=kind.get("ca", False), path_length=None), critical=True)
    )
    if kind.get("server"):
        builder = builder.add_extension(
            x509.SubjectAlternativeName([x509.DNSName("localhost"), x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]),
            critical=False,
        ).add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH]), critical=False)
    if kind.get("client"):
        builder = builder.add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.CLIENT_AUTH]), critical=False)
    if kind.get("ca"):
        builder = builder.add_extension(
            x509.KeyUsage(False, False, False, False, False, True, True, False, False), critical=True
        )
    return builder.sign(issuer_key, hashes.SHA256())


def _write(path: pathlib.Path, cert: x509.Certificate, key: ec.EllipticCurvePrivateKey) -> None:
    path.with_suffix(".pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    path.with_suffix(".key").write_bytes(
        key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption())
    )


def test_tls_with_a_client_certificate(tmp_path: pathlib.Path) -> None:
    ca_key, server_key, client_key, other_key = (ec.generate_private_key(ec.SECP256R1()) for _ in range(4))
    ca = _certificate("ckcm test CA", ca_key, None, ca=True)
    _write(tmp_path / "ca", ca, ca_key)
    _write(tmp_path / "server", _certificate("ckcmd", server_key, ("ckcm test CA", ca_key), server=True), server_key)
    _write(tmp_path / "client", _certificate("pytest", client_key, ("ckcm test CA", ca_key), client=True), client_key)
    other = _certificate("another CA", other_key, None, ca=True)
    _write(tmp_path / "other", other, other_key)
    config = f"""
[tls]
cert_path = "{tmp_path / "server.pem"}"
key_path = "{tmp_path / "server.key"}"
client_ca_path = "{tmp_path / "ca.pem"}"
"""
    credentials = grpc.ssl_channel_credentials(
        (tmp_path / "ca.pem").read_bytes(),
        (tmp_path / "client.key").read_bytes(),
        (tmp_path / "client.pem").read_bytes(),
    )
    daemon = start_daemon(tmp_path, config, credentials=credentials)
    try:
        url = f"https://{daemon.address}"
        tls = ckcm.Tls(
            ca_cert=tmp_path / "ca.pem", client_cert=tmp_path / "client.pem", client_key=tmp_path / "client.key"
        )
        with ckcm.connect(url, tls=tls) as client:
            assert [r.id for r in client.list_rigs()] == ["sim0"]
        # The certificate names localhost too: the name override is used to check it.
        by_name = ckcm.Tls(
            ca_cert=(tmp_path / "ca.pem").read_bytes(),
            client_cert=(tmp_path / "client.pem").read_bytes(),
            client_key=(tmp_path / "client.key").read_bytes(),
            domain="localhost",
        )
        with ckcm.connect(url, tls=by_name) as client:
            assert client.health() == "SERVING"
        # No client certificate: the daemon refuses the handshake.
        with pytest.raises(ckcm.Unavailable, match=f"cannot reach {url}"):
            ckcm.connect(url, tls=ckcm.Tls(ca_cert=tmp_path / "ca.pem"), connect_timeout_s=3.0)
        # A CA that did not sign the daemon's certificate: this client refuses it.
        wrong = ckcm.Tls(
            ca_cert=tmp_path / "other.pem", client_cert=tmp_path / "client.pem", client_key=tmp_path / "client.key"
        )
        with pytest.raises(ckcm.Unavailable, match=f"cannot reach {url}"):
            ckcm.connect(url, tls=wrong, connect_timeout_s=3.0)
        # Plaintext against the TLS port fails too.
        with pytest.raises(ckcm.Unavailable):
            ckcm.connect(f"http://{daemon.address}", connect_timeout_s=3.0)
    finally:
        assert daemon.stop() == 0
