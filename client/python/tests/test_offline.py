"""What needs no daemon: the checked-in stubs are current, the enums equal the proto's,
error messages parse into their fields, and bad connection options are refused before
anything connects."""

from __future__ import annotations

import importlib.util
import pathlib
import socket

import grpc
import pytest

import ckcm
from ckcm import enums, errors
from ckcm.v1 import ckcm_pb2 as pb

PACKAGE = pathlib.Path(__file__).resolve().parents[1]


def load_generator():
    spec = importlib.util.spec_from_file_location("generate_stubs", PACKAGE / "tools" / "generate_stubs.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_checked_in_stubs_equal_a_fresh_generation(tmp_path: pathlib.Path) -> None:
    generator = load_generator()
    written = generator.generate(tmp_path)
    assert [p.relative_to(tmp_path).as_posix() for p in written] == list(generator.GENERATED)
    for path in written:
        name = path.relative_to(tmp_path).as_posix()
        checked_in = PACKAGE / "src" / name
        assert checked_in.read_bytes() == path.read_bytes(), (
            f"{checked_in} is not what proto/ generates now: run `make -C client/python stubs`"
        )


def test_ckcm_pb2_and_ckcm_pb2_grpc_hold_every_file_of_the_package() -> None:
    from ckcm.v1 import ckcm_pb2_grpc, sweeps_pb2, telemetry_pb2

    # One name from each end of the split: the umbrella modules re-export them all.
    assert pb.Sample is telemetry_pb2.Sample
    assert pb.SweepSpec is sweeps_pb2.SweepSpec
    assert pb.END_REASON_COMPLETED == 1
    for service in ("Rig", "Safety", "Controller", "Run", "Telemetry", "Recording", "Sweep", "Tuning"):
        assert hasattr(ckcm_pb2_grpc, f"{service}ServiceStub"), service


def test_the_package_ships_its_type_information() -> None:
    installed = pathlib.Path(ckcm.__file__).parent
    assert (installed / "py.typed").is_file()
    assert (installed / "v1" / "ckcm_pb2.pyi").is_file()


def test_every_enum_matches_the_descriptor() -> None:
    # The package is several files (ckcm_pb2 imports them all): look names up in the pool.
    pool = pb.DESCRIPTOR.pool
    for enum in enums.ALL:
        name = enum.proto_name()
        if "." in name:
            outer, inner = name.split(".")
            descriptor = pool.FindMessageTypeByName(f"ckcm.v1.{outer}").enum_types_by_name[inner]
        else:
            descriptor = pool.FindEnumTypeByName(f"ckcm.v1.{name}")
        proto = {v.name[len(enum.proto_prefix()) :]: v.number for v in descriptor.values}
        ours = {m.name: m.value for m in enum}
        # Law and Clock leave UNSPECIFIED out: it is never a value to send.
        if "UNSPECIFIED" not in ours:
            proto.pop("UNSPECIFIED")
        assert ours == proto, name


def test_enum_names_parse_in_every_spelling() -> None:
    for text in ("syn-tde-nftsmc", "SYN_TDE_NFTSMC", "LAW_SYN_TDE_NFTSMC", "Syn-TDE-NFTSMC", 5):
        assert ckcm.Law.parse(text) is ckcm.Law.SYN_TDE_NFTSMC
    assert ckcm.Clock.parse("realtime") is ckcm.Clock.REALTIME
    assert ckcm.SwitchingKind.parse("KIND_TANH") is ckcm.SwitchingKind.TANH
    assert ckcm.EndReason(7).short_name == "heartbeat-lost"
    with pytest.raises(ValueError, match=r"Law: expected one of linear, tde-linear, .* got 'pid'"):
        ckcm.Law.parse("pid")


def test_invalid_argument_messages_parse_into_fields() -> None:
    message = (
        "spec.gains.syn_tde_nftsmc.p1: must be a positive odd integer, got 18; "
        "spec.gains.syn_tde_nftsmc.k1[1]: must be finite and > 0, got -1"
    )
    e = errors.error_for(grpc.StatusCode.INVALID_ARGUMENT, message)
    assert isinstance(e, ckcm.InvalidArgument) and isinstance(e, ValueError)
    assert e.fields == ("spec.gains.syn_tde_nftsmc.p1", "spec.gains.syn_tde_nftsmc.k1[1]")
    assert e.violations[0].rule == "must be a positive odd integer, got 18"
    assert str(e) == f"INVALID_ARGUMENT: {message}"
    # A rule that contains "; " stays whole; a message without a field names none.
    e = errors.error_for(
        grpc.StatusCode.INVALID_ARGUMENT,
        "simulation.mass_scale: rig `lab` is a remote rig; simulation overrides apply only to a simulated rig",
    )
    assert e.violations == (
        ckcm.FieldViolation(
            "simulation.mass_scale", "rig `lab` is a remote rig; simulation overrides apply only to a simulated rig"
        ),
    )
    e = errors.error_for(grpc.StatusCode.INVALID_ARGUMENT, "the message is not valid protobuf: bad tag")
    assert e.field is None and e.violations == ()
    # Only INVALID_ARGUMENT names fields.
    e = errors.error_for(grpc.StatusCode.FAILED_PRECONDITION, "holder: rig `sim0` is leased")
    assert isinstance(e, ckcm.FailedPrecondition) and e.field is None


def test_codes_map_to_exception_classes() -> None:
    cases = {
        grpc.StatusCode.NOT_FOUND: (ckcm.NotFound, LookupError),
        grpc.StatusCode.DEADLINE_EXCEEDED: (ckcm.DeadlineExceeded, TimeoutError),
        grpc.StatusCode.UNAVAILABLE: (ckcm.Unavailable, ConnectionError),
        grpc.StatusCode.PERMISSION_DENIED: (ckcm.PermissionDenied, PermissionError),
        grpc.StatusCode.DATA_LOSS: (ckcm.CkcmError, ckcm.CkcmError),
    }
    for code, (cls, builtin) in cases.items():
        e = errors.error_for(code, "m")
        assert type(e) is cls and isinstance(e, builtin) and e.code == code and e.message == "m"


@pytest.mark.parametrize(
    ("url", "message"),
    [
        ("127.0.0.1:50051", r"url: expected http://HOST:PORT or https://HOST:PORT, got '127.0.0.1:50051'"),
        ("ftp://127.0.0.1:50051", r"url: expected http://HOST:PORT"),
        ("http://127.0.0.1", r"url: needs a port \(ckcmd's default is 50051\)"),
        ("http://127.0.0.1:70000", r"url: port must be 1-65535, got 70000"),
    ],
)
def test_bad_urls_are_refused_naming_the_url(url: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ckcm.connect(url)


def test_bad_tls_options_are_refused_naming_the_option(tmp_path: pathlib.Path) -> None:
    with pytest.raises(ValueError, match=r"^tls: TLS options need an https:// url$"):
        ckcm.connect("http://127.0.0.1:1", tls=ckcm.Tls(ca_cert=b"x"))
    with pytest.raises(ValueError, match=r"^tls.ca_cert: .*/missing.pem: cannot read: No such file"):
        ckcm.connect("https://127.0.0.1:1", tls=ckcm.Tls(ca_cert=tmp_path / "missing.pem"))
    not_pem = tmp_path / "ca.txt"
    not_pem.write_text("hello")
    with pytest.raises(ValueError, match=r"^tls.ca_cert: .*/ca.txt holds no PEM certificate$"):
        ckcm.connect("https://127.0.0.1:1", tls=ckcm.Tls(ca_cert=not_pem))
    with pytest.raises(ValueError, match=r"^tls.client_cert: needs tls.client_key$"):
        ckcm.connect("https://127.0.0.1:1", tls=ckcm.Tls(client_cert=b"-----BEGIN CERTIFICATE-----"))
    with pytest.raises(ValueError, match=r"^token: must be non-empty printable ASCII$"):
        ckcm.connect("http://127.0.0.1:1", token="line\nbreak")


def test_nothing_listening_is_unavailable_naming_the_url() -> None:
    # A port that was just free: bound, then closed (nothing listens there now).
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    url = f"http://127.0.0.1:{port}"
    with pytest.raises(ckcm.Unavailable, match=rf"^UNAVAILABLE: cannot reach {url}: ") as caught:
        ckcm.connect(url, connect_timeout_s=2.0)
    assert isinstance(caught.value, ConnectionError)


def test_builders_fill_the_messages() -> None:
    t = ckcm.trajectory.line((0.3, -0.45), (0.35, -0.4), duration_s=1.5)
    assert (t.line.start.x_m, t.line.end.y_m, t.line.duration_s) == (0.3, -0.4, 1.5)
    with pytest.raises(ValueError, match=r"^start: expected \(x, y\) in metres"):
        ckcm.trajectory.line((0.3,), (0.35, -0.4))
    w = ckcm.trajectory.waypoints([(0.0, (0.36, -0.42)), (1.0, (0.37, -0.41))])
    assert [p.time_s for p in w.waypoints.points] == [0.0, 1.0]
    spec = ckcm.gains.spec(
        ckcm.gains.syn_tde_smc([1, 1], [10, 10], [20, 20], [0.1, 0.1], [1, 1], ckcm.gains.switching("sat", 0.01)),
        period_s=1e-3,
        sync="tridiagonal",
    )
    assert spec.gains.WhichOneof("gains") == "syn_tde_smc"
    assert spec.gains.syn_tde_smc.switching.kind == ckcm.SwitchingKind.SAT
    assert spec.sync == ckcm.SyncMatrix.TRIDIAGONAL and spec.velocity == ckcm.VelocitySource.MEASURED
