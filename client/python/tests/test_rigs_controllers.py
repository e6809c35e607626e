"""Rigs, controllers and the errors of both, against a real ckcmd."""

from __future__ import annotations

import pytest

import ckcm
from ckcm import gains


def test_health_and_rigs(client: ckcm.Client) -> None:
    assert client.health() == "SERVING"
    rigs = client.list_rigs()
    assert [r.id for r in rigs] == ["sim0"]
    rig = client.get_rig("sim0")
    assert ckcm.RigKind(rig.kind) is ckcm.RigKind.SIMULATED
    assert ckcm.RigState(rig.state) is ckcm.RigState.IDLE
    assert rig.dof == 2 and list(rig.force_limit_n) == [100.0, 100.0]
    # The raw stubs share the channel.
    assert client.stubs.rigs.ListRigs(ckcm.pb.ListRigsRequest()).rigs[0].id == "sim0"


def test_the_side_listeners_announced_before_readiness_were_skipped(daemon) -> None:
    ready = next(i for i, line in enumerate(daemon.lines) if line.startswith("ckcmd listening on "))
    before = daemon.lines[:ready]
    # The fixture put both on ephemeral ports, so neither is on its default.
    metrics = [line for line in before if line.startswith("ckcmd metrics on 127.0.0.1:")]
    foxglove = [line for line in before if line.startswith("ckcmd foxglove on 127.0.0.1:")]
    assert len(metrics) == len(foxglove) == 1, daemon.lines
    assert not metrics[0].endswith(":9464") and not foxglove[0].endswith(":8765")
    assert daemon.lines[ready] == f"ckcmd listening on {daemon.address}"


def test_an_unknown_rig_is_not_found(client: ckcm.Client) -> None:
    with pytest.raises(ckcm.NotFound) as caught:
        client.get_rig("nope")
    e = caught.value
    assert e.code.name == "NOT_FOUND" and e.message == "rig `nope` not found"
    assert isinstance(e, LookupError) and e.field is None
    assert str(e) == "NOT_FOUND: rig `nope` not found"


def test_an_id_breaking_the_id_rule_names_the_field(client: ckcm.Client) -> None:
    with pytest.raises(ckcm.InvalidArgument) as caught:
        client.get_rig("x" * 200)
    assert caught.value.field == "rig_id"
    assert caught.value.violations[0].rule == "an id is at most 128 bytes, got 200 bytes"


def test_a_controller_from_a_preset(client: ckcm.Client) -> None:
    c = client.create_controller("sim0", ckcm.Law.SYN_TDE_NFTSMC)
    assert c.rig_id == "sim0" and ckcm.Law(c.law) is ckcm.Law.SYN_TDE_NFTSMC
    assert c.spec.period_s == pytest.approx(9.999e-4, abs=0)
    g = c.spec.gains.syn_tde_nftsmc
    assert c.spec.gains.WhichOneof("gains") == "syn_tde_nftsmc"
    assert len(g.mbar_kg) == 2 and g.p1 > g.q1 > 0
    assert ckcm.SwitchingKind(g.switching.kind) in (ckcm.SwitchingKind.UNSPECIFIED, ckcm.SwitchingKind.SIGN)
    # The preset by its ckcmctl name, with a switching function.
    smc = client.create_controller("sim0", "syn-tde-smc", switching=gains.switching("tanh", 0.05))
    assert ckcm.SwitchingKind(smc.spec.gains.syn_tde_smc.switching.kind) is ckcm.SwitchingKind.TANH
    assert smc.spec.gains.syn_tde_smc.switching.phi == 0.05
    assert [x.id for x in client.list_controllers("sim0")] == [c.id, smc.id]
    assert client.get_controller(c.id) == c


def test_a_controller_from_gains_and_its_update(client: ckcm.Client) -> None:
    spec = gains.spec(gains.linear(mbar_kg=[1.5, 1.5], kp=[400.0, 400.0], kd=[40.0, 40.0]), period_s=1e-3)
    c = client.create_controller("sim0", spec=spec)
    assert ckcm.Law(c.law) is ckcm.Law.LINEAR
    assert list(c.spec.gains.linear.kp) == [400.0, 400.0] and c.spec.period_s == 1e-3
    new = gains.spec(gains.linear(mbar_kg=[1.5, 1.5], kp=[900.0, 900.0], kd=[60.0, 60.0]), period_s=1e-3)
    reply = client.update_controller(c, new)
    assert not reply.applied_to_run
    assert list(client.get_controller(c.id).spec.gains.linear.kd) == [60.0, 60.0]
    client.delete_controller(c)
    with pytest.raises(ckcm.NotFound, match=rf"^NOT_FOUND: controller `{c.id}` not found$"):
        client.get_controller(c.id)


def test_bad_gains_name_each_field(client: ckcm.Client) -> None:
    preset = client.create_controller("sim0", ckcm.Law.SYN_TDE_NFTSMC).spec
    bad = ckcm.pb.ControllerSpec()
    bad.CopyFrom(preset)
    bad.gains.syn_tde_nftsmc.p1 = 18
    bad.period_s = -1.0
    with pytest.raises(ckcm.InvalidArgument) as caught:
        client.create_controller("sim0", spec=bad)
    e = caught.value
    assert isinstance(e, ValueError)
    assert "spec.gains.syn_tde_nftsmc.p1" in e.fields, e.message
    assert "spec.period_s" in e.fields, e.message
    p1 = next(v for v in e.violations if v.field == "spec.gains.syn_tde_nftsmc.p1")
    assert "got 18" in p1.rule
    # Nothing was created.
    assert client.list_controllers() == [client.list_controllers()[0]]


def test_a_preset_switching_without_its_width_names_the_field(client: ckcm.Client) -> None:
    with pytest.raises(ckcm.InvalidArgument) as caught:
        client.create_controller("sim0", ckcm.Law.SYN_TDE_SMC, switching="sat")
    assert caught.value.fields == ("preset_switching.phi",)
    assert caught.value.violations[0].rule.startswith("must be finite and > 0 with KIND_SAT or KIND_TANH")


def test_create_controller_needs_a_preset_or_a_spec(client: ckcm.Client) -> None:
    with pytest.raises(ValueError, match="give exactly one of preset"):
        client.create_controller("sim0")
    with pytest.raises(ckcm.NotFound, match="rig `sim9` not found"):
        client.create_controller("sim9", "linear")
