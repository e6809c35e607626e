"""Custom laws (WebAssembly modules) from Python: `ckcm.Custom` requests offline, and
against a real ckcmd the example PD module (`target/custom-laws/pd.wasm`, built by
`examples/custom-laws/build.sh`) created, described, run, updated, and refused with
clear errors when its parameters or bytes are wrong."""

from __future__ import annotations

import hashlib
import pathlib

import pytest

import ckcm

REPO = pathlib.Path(__file__).resolve().parents[3]

#: The smallest WebAssembly module: valid, but it exports nothing.
EMPTY_MODULE = b"\x00asm\x01\x00\x00\x00"


def example(name: str) -> pathlib.Path:
    """The example module `name`, or a failure saying how to build it."""
    path = REPO / "target" / "custom-laws" / f"{name}.wasm"
    if not path.is_file():
        pytest.fail(f"no {path}: run scripts/test --setup-only (examples/custom-laws/build.sh)", pytrace=False)
    return path


def test_a_custom_law_builds_its_spec_from_bytes_or_a_path(tmp_path: pathlib.Path) -> None:
    wasm = tmp_path / "law.wasm"
    wasm.write_bytes(EMPTY_MODULE)
    for module in (EMPTY_MODULE, bytearray(EMPTY_MODULE), wasm, str(wasm)):
        law = ckcm.Custom(module, params={"kp": 3}, fuel_per_tick=5000)
        spec = law.spec()
        assert spec.gains.WhichOneof("gains") == "custom"
        assert spec.gains.custom.module == EMPTY_MODULE
        assert dict(spec.gains.custom.params) == {"kp": 3.0}
        assert spec.gains.custom.fuel_per_tick == 5000
        assert spec.period_s == ckcm.gains.PAPER_PERIOD_S
    assert ckcm.Custom(EMPTY_MODULE).spec(with_module=False).gains.custom.module == b""
    assert ckcm.Custom(EMPTY_MODULE).spec().gains.custom.fuel_per_tick == 0
    with pytest.raises(ValueError, match=r"fuel_per_tick: a whole number ≥ 1"):
        ckcm.Custom(EMPTY_MODULE, fuel_per_tick=0)
    with pytest.raises(TypeError, match=r"module: bytes or a path"):
        ckcm.Custom(3)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"a ckcm.Custom law takes no spec"):
        ckcm._requests.create_controller("sim0", ckcm.Custom(EMPTY_MODULE), ckcm.pb.ControllerSpec(), None)
    request = ckcm._requests.create_controller("sim0", ckcm.Custom(EMPTY_MODULE), None, None)
    assert request.rig_id == "sim0" and request.spec.gains.custom.module == EMPTY_MODULE
    assert ckcm.Law.parse("custom") is ckcm.Law.CUSTOM and ckcm.Law.CUSTOM.label == "custom"


def test_the_example_pd_module_is_created_described_run_and_updated(client: ckcm.Client) -> None:
    path = example("pd")
    controller = client.create_controller("sim0", ckcm.Custom(path, params={"kd": 25.0}))
    assert ckcm.Law(controller.law) is ckcm.Law.CUSTOM
    info = controller.custom
    assert info.module_sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert info.module_size_bytes == path.stat().st_size
    assert [(d.name, d.default) for d in info.declared_params] == [("kp", 770.4), ("kd", 20.0)]
    assert dict(info.params) == {"kp": 770.4, "kd": 25.0}
    assert info.dry_run.ticks == 1000 and info.dry_run.trajectory == "paper"
    assert controller.spec.gains.custom.module == b"", "the bytes are never echoed"
    assert client.get_controller(controller.id) == controller

    run = client.start_run(controller, ckcm.trajectory.paper(), duration_s=1.0)
    ended = run.wait()
    assert ckcm.EndReason(ended.end_reason) is ckcm.EndReason.COMPLETED, ended.fault
    assert ended.ticks_done == 1000 and all(e > 0 for e in ended.metrics.aate_mm)

    reply = client.update_controller(controller, ckcm.custom.params_update(controller, {"kp": 500.0}))
    assert not reply.applied_to_run
    assert dict(reply.controller.custom.params) == {"kp": 500.0, "kd": 25.0}
    assert reply.controller.custom.module_sha256 == info.module_sha256
    client.delete_controller(controller)
    assert client.list_controllers() == []


def test_wrong_parameters_and_modules_are_refused_naming_the_field(client: ckcm.Client) -> None:
    path = example("pd")
    with pytest.raises(ckcm.InvalidArgument) as caught:
        client.create_controller("sim0", ckcm.Custom(path, params={"kq": 1.0, "kd": -1.0}))
    e = caught.value
    assert set(e.fields) == {"spec.gains.custom.params.kq", "spec.gains.custom.params.kd"}, e
    assert "not declared by the module (it declares: kp, kd)" in str(e)
    with pytest.raises(ckcm.InvalidArgument, match=r"spec.gains.custom.module: missing export `memory`"):
        client.create_controller("sim0", ckcm.Custom(EMPTY_MODULE))
    with pytest.raises(ckcm.InvalidArgument, match=r"spec.gains.custom.module: not a valid WebAssembly binary"):
        client.create_controller("sim0", ckcm.Custom(b"\x00asm\x01\x00\x00\x00\xff"))
    assert client.list_controllers() == []
