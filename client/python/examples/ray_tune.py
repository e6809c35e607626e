"""Tunes a law's gains with Ray Tune and Optuna's CMA-ES sampler, each trial a closed-loop
ACCELERATED run on a simulated rig of one of several ckcmd replicas, driven through the
`ckcm` client; prints the best gains and writes every trial as JSON.

    python ray_tune.py --spawn 2 --ckcmd-binary target/release/ckcmd --law linear \
        --samples 64 --duration 2 --workers 2 --out tuned.json

The replicas are the daemons named by --ckcmd, then the --spawn ones, which this script
starts on ephemeral ports and stops at the end.

The objective of a run that completed is

    mean_j AATE_j (mm) + chattering_weight * mean_j chattering_j (N)
                       + saturation_weight * saturated ticks / ticks

and a run that halted (a limit trip, a fault) scores halt_objective * (2 - progress),
above every completed run and better the further it got. The first trial is Table 2's
preset, so the best found is never worse than the paper's gains. Each gain is one value
for every joint, as Table 2 gives them, searched on a log scale; the sliding-mode
exponents p/q of Syn-TDE-NFTSMC are drawn as an index into the odd pairs with
1 < p/q < 2 (see `nftsmc_exponent`), so every sampled point is a valid controller.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import logging
import math
import os
import pathlib
import secrets
import selectors
import shutil
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from typing import Any

from google.protobuf import json_format

import ckcm
from ckcm import pb

#: Odd denominators q = 3, 5, ..., 2 * MAX_Q_INDEX + 1 of the NFTSMC exponents.
MAX_Q_INDEX = 10
READY = "ckcmd listening on "
OBJECT_STORE_BYTES = 128 * 2**20
START_DEADLINE_S = 30.0

# name -> (low, high) of a log-uniform gain, one value for every joint. The ranges span
# about two decades either side of Table 2's gains.
LINEAR_SPACE = {"mbar_kg": (0.01, 10.0), "kp": (10.0, 1e6), "kd": (1.0, 1e4)}
SPACES: dict[ckcm.Law, dict[str, tuple[float, float]]] = {
    ckcm.Law.LINEAR: LINEAR_SPACE,
    ckcm.Law.TDE_LINEAR: LINEAR_SPACE,
    ckcm.Law.SYN_TDE_LINEAR: {**LINEAR_SPACE, "alpha": (0.05, 5.0)},
    ckcm.Law.SYN_TDE_SMC: {
        "mbar_kg": (0.01, 1.0),
        "k1": (1e-3, 10.0),
        "ke": (0.1, 1e3),
        "ksw": (0.05, 500.0),
        "alpha": (0.05, 5.0),
    },
    ckcm.Law.SYN_TDE_NFTSMC: {
        "mbar_kg": (0.01, 1.0),
        "k1": (0.25, 2500.0),
        "k2": (0.05, 500.0),
        "k": (1e-3, 10.0),
        "ksw": (0.15, 1500.0),
        "alpha": (0.05, 5.0),
    },
}
# The width of sat/tanh switching, tuned when --switching is not sign.
PHI_RANGE = (1e-4, 1.0)
LAW_FIELD = {
    ckcm.Law.LINEAR: "linear",
    ckcm.Law.TDE_LINEAR: "tde_linear",
    ckcm.Law.SYN_TDE_LINEAR: "syn_tde_linear",
    ckcm.Law.SYN_TDE_SMC: "syn_tde_smc",
    ckcm.Law.SYN_TDE_NFTSMC: "syn_tde_nftsmc",
}
SLIDING = (ckcm.Law.SYN_TDE_SMC, ckcm.Law.SYN_TDE_NFTSMC)


# -- the search space ------------------------------------------------------------------


def nftsmc_exponent(q_index: int, p_fraction: float) -> tuple[int, int]:
    """The exponent pair (p, q) of a sampled (index, fraction): q = 2 * q_index + 1, and
    p the odd integer in (q, 2q) that `p_fraction` in [0, 1] picks out of the q_index of
    them, so 1 < p/q < 2 and both are odd for every input."""
    q_index = min(max(int(q_index), 1), MAX_Q_INDEX)
    q = 2 * q_index + 1
    # p = q + 2i for i = 1..q_index are the odd integers strictly between q and 2q.
    i = 1 + min(q_index - 1, max(0, math.floor(p_fraction * q_index)))
    return q + 2 * i, q


def nftsmc_sample(p: int, q: int) -> tuple[int, float]:
    """The (index, fraction) that `nftsmc_exponent` maps to (p, q): the middle of its bin."""
    q_index = (q - 1) // 2
    return q_index, ((p - q) // 2 - 0.5) / q_index


def param_space(law: ckcm.Law, switching: str) -> dict[str, Any]:
    """Tune's search space for `law`: log-uniform gains, NFTSMC's exponent indices, and
    φ when the switching has a width."""
    from ray import tune

    space: dict[str, Any] = {name: tune.loguniform(lo, hi) for name, (lo, hi) in SPACES[law].items()}
    if law is ckcm.Law.SYN_TDE_NFTSMC:
        for n in ("1", "2"):
            space[f"q{n}_index"] = tune.randint(1, MAX_Q_INDEX + 1)
            space[f"p{n}_fraction"] = tune.uniform(0.0, 1.0)
    if law in SLIDING and switching != "sign":
        space["phi"] = tune.loguniform(*PHI_RANGE)
    return space


def preset_params(preset: pb.ControllerSpec, law: ckcm.Law, switching: str) -> dict[str, float]:
    """The point of the search space that is the daemon's preset for `law` (Table 2)."""
    gains = json_format.MessageToDict(getattr(preset.gains, LAW_FIELD[law]), preserving_proto_field_name=True)
    params: dict[str, float] = {name: float(gains[name][0]) for name in SPACES[law]}
    if law is ckcm.Law.SYN_TDE_NFTSMC:
        for n in ("1", "2"):
            params[f"q{n}_index"], params[f"p{n}_fraction"] = nftsmc_sample(int(gains[f"p{n}"]), int(gains[f"q{n}"]))
    if law in SLIDING and switching != "sign":
        params["phi"] = 0.01
    return params


def gains_of(law: ckcm.Law, params: dict[str, float], dof: int, switching: str) -> dict[str, Any]:
    """The gains of a sampled point, as the JSON of `ckcm.v1.LawGains` (for
    `json_format.ParseDict`): each gain repeated over the `dof` joints."""
    gains: dict[str, Any] = {name: [float(params[name])] * dof for name in SPACES[law]}
    if law is ckcm.Law.SYN_TDE_NFTSMC:
        for n in ("1", "2"):
            gains[f"p{n}"], gains[f"q{n}"] = nftsmc_exponent(int(params[f"q{n}_index"]), params[f"p{n}_fraction"])
    if law in SLIDING:
        kind = ckcm.SwitchingKind.parse(switching).proto_value
        gains["switching"] = {"kind": kind, "phi": float(params["phi"])} if switching != "sign" else {"kind": kind}
    return {LAW_FIELD[law]: gains}


# -- one trial -------------------------------------------------------------------------


@dataclass(frozen=True)
class Settings:
    """What every trial is run and scored with."""

    law: str
    switching: str
    duration_s: float
    seed: int
    chattering_weight: float
    saturation_weight: float
    halt_objective: float
    token: str | None


@dataclass(frozen=True)
class Slot:
    """One simulated rig of one replica: a trial holds it alone while its run goes."""

    url: str
    rig_id: str
    dof: int


def mean(values: Sequence[float]) -> float:
    """The mean over joints (NaN for none: a run halted before its first tick)."""
    return sum(values) / len(values) if values else math.nan


def evaluate(slot: Slot, params: dict[str, float], settings: Settings) -> dict[str, Any]:
    """Runs one trial on `slot`: a controller with the point's gains, an ACCELERATED run
    of `duration_s` along (52), its metrics and objective. A run that halts is scored, and
    the rig latched by it is reset; the controller is deleted in every case."""
    law = ckcm.Law.parse(settings.law)
    gains = gains_of(law, params, slot.dof, settings.switching)
    spec = ckcm.gains.spec(json_format.ParseDict(gains, pb.LawGains()))
    with ckcm.connect(slot.url, settings.token) as client:
        controller = client.create_controller(slot.rig_id, spec=spec)
        try:
            run = client.start_run(
                controller,
                ckcm.trajectory.paper(),
                duration_s=settings.duration_s,
                clock=ckcm.Clock.ACCELERATED,
                simulation=pb.SimulationOptions(seed=settings.seed),
            )
            try:
                ended = run.wait(timeout_s=60.0 + 10.0 * settings.duration_s)
            except BaseException:
                # A run must not outlive its trial (nor keep its controller from deletion).
                run.stop()
                raise
            end_reason = ckcm.EndReason(ended.end_reason)
            if end_reason is not ckcm.EndReason.COMPLETED:
                rig = client.get_rig(slot.rig_id)
                # Only the latch this run left: an e-stop or another run's fault is a person's to clear.
                if ckcm.RigState(rig.state) is ckcm.RigState.FAULTED and rig.latched.run_id == ended.id:
                    client.reset_rig(slot.rig_id, by="ray_tune.py")
        finally:
            client.delete_controller(controller)
    metrics = ended.metrics
    aate, chattering = mean(metrics.aate_mm), mean(metrics.chattering_n)
    saturated = sum(ended.saturated_ticks) / max(1, ended.ticks_done * len(ended.saturated_ticks))
    halted = end_reason is not ckcm.EndReason.COMPLETED
    if halted:
        objective = settings.halt_objective * (2.0 - ended.ticks_done / ended.total_ticks)
    else:
        objective = aate + settings.chattering_weight * chattering + settings.saturation_weight * saturated
    return {
        "objective": objective,
        "halted": halted,
        "end_reason": end_reason.name,
        "halt": ended.halt.description if halted else "",
        "aate_mm": list(metrics.aate_mm),
        "chattering_n": list(metrics.chattering_n),
        "saturated_fraction": saturated,
        "ticks": ended.ticks_done,
        "total_ticks": ended.total_ticks,
        "gains": gains,
        "run_id": ended.id,
        "replica": slot.url,
        "rig_id": slot.rig_id,
    }


# -- replicas --------------------------------------------------------------------------


def define_pool() -> Any:
    """The Ray actor that hands out the slots: a trial takes a free one (waiting if there
    is none) and gives it back, so no rig ever gets two runs at once and the slots are
    used in turn (first free, first taken)."""
    import ray

    @ray.remote(num_cpus=0)
    class SlotPool:
        def __init__(self, slots: list[Slot]) -> None:
            self.free: asyncio.Queue[Slot] = asyncio.Queue()
            for slot in slots:
                self.free.put_nowait(slot)

        async def acquire(self) -> Slot:
            return await self.free.get()

        async def release(self, slot: Slot) -> None:
            self.free.put_nowait(slot)

    return SlotPool


def trial(config: dict[str, float], pool: Any, settings: Settings) -> None:
    """Tune's trainable: one evaluation on a slot of the pool, reported once."""
    import ray
    from ray import tune

    slot = ray.get(pool.acquire.remote())
    try:
        result = evaluate(slot, config, settings)
    finally:
        ray.get(pool.release.remote(slot))
    tune.report(result)


class Replica:
    """A ckcmd started by this script on an ephemeral port (`--spawn`); its standard input
    is a pipe this process holds, so with `--exit-on-stdin-eof` it cannot outlive it."""

    def __init__(self, binary: str, data_dir: pathlib.Path, log_path: pathlib.Path) -> None:
        env = {k: v for k, v in os.environ.items() if not k.startswith("CKCM")}
        # The side listeners on ephemeral ports, so replicas do not collide on the defaults.
        env.update({"CKCM__METRICS__LISTEN": "127.0.0.1:0", "CKCM__FOXGLOVE__LISTEN": "127.0.0.1:0"})
        args = [binary, "--listen", "127.0.0.1:0", "--data-dir", str(data_dir), "--exit-on-stdin-eof"]
        self.log_path = log_path
        with open(log_path, "wb") as log:
            self.process = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=log, env=env)
        try:
            self.url = "http://" + self._readiness(time.monotonic() + START_DEADLINE_S)
            self._wait_serving()
        except BaseException:
            self.stop()
            raise

    def _readiness(self, deadline: float) -> str:
        assert self.process.stdout is not None
        fd = self.process.stdout.fileno()
        buffered = b""
        with selectors.DefaultSelector() as selector:
            selector.register(fd, selectors.EVENT_READ)
            while (left := deadline - time.monotonic()) > 0:
                if not selector.select(left):
                    continue
                chunk = os.read(fd, 4096)
                if not chunk:
                    raise RuntimeError(f"ckcmd exited {self.process.wait(10)} before it was ready; see {self.log_path}")
                buffered += chunk
                while b"\n" in buffered:
                    line, buffered = buffered.split(b"\n", 1)
                    if line.decode().startswith(READY):
                        # Whatever it prints later is read and dropped, so a full pipe
                        # can never block it (its log goes to stderr, the log file).
                        threading.Thread(target=self._drain, args=(fd,), daemon=True).start()
                        return line.decode()[len(READY) :].split()[0]
        raise RuntimeError(f"ckcmd printed no readiness line within {START_DEADLINE_S} s; see {self.log_path}")

    @staticmethod
    def _drain(fd: int) -> None:
        os.set_blocking(fd, True)
        while os.read(fd, 4096):
            pass

    def _wait_serving(self) -> None:
        from grpc_health.v1 import health_pb2

        with ckcm.connect(self.url, connect_timeout_s=START_DEADLINE_S) as client:
            stream = client.stubs.health.Watch(health_pb2.HealthCheckRequest(), timeout=START_DEADLINE_S)
            for reply in stream:
                if reply.status == health_pb2.HealthCheckResponse.SERVING:
                    stream.cancel()
                    return
        raise RuntimeError(f"{self.url}: the health stream ended before SERVING")

    def stop(self) -> int:
        """Closes its stdin (it shuts down as on SIGTERM), waits up to 20 s, else kills it."""
        if self.process.poll() is None:
            assert self.process.stdin is not None
            self.process.stdin.close()
            try:
                self.process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=10)
        return self.process.returncode


@contextmanager
def spawned(count: int, binary: str, root: pathlib.Path) -> Iterator[list[Replica]]:
    """`count` local replicas with their data dirs under `root`, stopped on leaving."""
    replicas: list[Replica] = []
    try:
        for i in range(count):
            (root / f"replica-{i}").mkdir(parents=True, exist_ok=True)
            replicas.append(Replica(binary, root / f"replica-{i}" / "data", root / f"replica-{i}" / "ckcmd.log"))
        yield replicas
    finally:
        for replica in replicas:
            code = replica.stop()
            if code != 0:
                print(f"warning: {replica.url} exited {code}; see {replica.log_path}", file=sys.stderr)


def discover_slots(urls: Sequence[str], token: str | None, rig_id: str | None) -> list[Slot]:
    """Every simulated rig (or the one named `rig_id`) of every replica, in order."""
    slots = []
    for url in urls:
        with ckcm.connect(url, token) as client:
            rigs = [
                r
                for r in client.list_rigs()
                if ckcm.RigKind(r.kind) is ckcm.RigKind.SIMULATED and rig_id in (None, r.id)
            ]
        if not rigs:
            what = f"no simulated rig {rig_id!r}" if rig_id else "no simulated rig"
            raise SystemExit(f"--ckcmd {url}: the replica has {what}")
        slots += [Slot(url, r.id, r.dof) for r in rigs]
    return slots


# -- the search ------------------------------------------------------------------------


def quiet_ray() -> None:
    """Ray and Tune as a library: no usage report (this machine reaches no one), no
    progress tables, no loggers of their own, and a session token made here rather than
    written to ~/.ray."""
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")
    os.environ.setdefault("TUNE_DISABLE_AUTO_CALLBACK_LOGGERS", "1")
    if "RAY_AUTH_TOKEN" not in os.environ and "RAY_AUTH_TOKEN_PATH" not in os.environ:
        os.environ["RAY_AUTH_TOKEN"] = secrets.token_hex(32)


def tune_gains(args: argparse.Namespace, urls: Sequence[str], scratch: pathlib.Path) -> dict[str, Any]:
    """Runs the search on a local Ray and returns the report written to --out."""
    quiet_ray()
    import optuna
    import ray
    from ray import tune
    from ray.tune.search.optuna import OptunaSearch

    law = ckcm.Law.parse(args.law)
    slots = discover_slots(urls, args.token, args.rig)
    if args.workers > len(slots):
        print(f"note: {args.workers} workers share {len(slots)} rigs; trials wait for a free one", file=sys.stderr)
    with ckcm.connect(slots[0].url, args.token) as client:
        preset = client.create_controller(slots[0].rig_id, law)
        client.delete_controller(preset)
    settings = Settings(
        law=law.name,
        switching=args.switching,
        duration_s=args.duration,
        seed=args.seed,
        chattering_weight=args.chattering_weight,
        saturation_weight=args.saturation_weight,
        halt_objective=args.halt_objective,
        token=args.token,
    )
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    # CMA-ES with margin keeps the integer exponent indices of NFTSMC from collapsing
    # onto one value; Optuna flags the argument as experimental, which is no news here.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        sampler = optuna.samplers.CmaEsSampler(
            seed=args.seed, with_margin=law is ckcm.Law.SYN_TDE_NFTSMC, warn_independent_sampling=False
        )
    search = OptunaSearch(
        sampler=sampler,
        metric="objective",
        mode="min",
        points_to_evaluate=[preset_params(preset.spec, law, args.switching)],
    )
    started = time.monotonic()
    ray.init(
        num_cpus=args.workers,
        include_dashboard=False,
        # The object store only carries the settings and the results: a small fixed
        # size rather than Ray's default of 30 % of the machine's memory.
        object_store_memory=OBJECT_STORE_BYTES,
        _temp_dir=str(scratch / "ray"),
        logging_level=logging.ERROR,
        log_to_driver=False,
    )
    ray_start_s = time.monotonic() - started
    try:
        pool = define_pool().remote(slots)
        tuner = tune.Tuner(
            tune.with_parameters(trial, pool=pool, settings=settings),
            param_space=param_space(law, args.switching),
            tune_config=tune.TuneConfig(
                search_alg=search, num_samples=args.samples, max_concurrent_trials=args.workers, reuse_actors=True
            ),
            run_config=tune.RunConfig(name="ckcm", storage_path=str(scratch / "tune"), verbose=0),
        )
        fit_started = time.monotonic()
        grid = tuner.fit()
        fit_s = time.monotonic() - fit_started
    finally:
        ray.shutdown()
    wall_s = time.monotonic() - started
    trials: list[dict[str, Any]] = []
    errors: list[dict[str, Any]] = []
    # The grid keeps Tune's trial order, which is the order the searcher proposed them.
    for index in range(len(grid)):
        result = grid[index]
        if result.error is not None:
            errors.append({"index": index, "params": result.config, "error": str(result.error)})
            continue
        metrics = result.metrics or {}
        keep = {k: metrics[k] for k in TRIAL_KEYS}
        trials.append({"index": index, "trial_id": metrics["trial_id"], "params": result.config, **keep})
    best = min(trials, key=lambda t: t["objective"]) if trials else None
    runs_per_replica = {url: sum(t["replica"] == url for t in trials) for url in urls}
    return {
        "law": law.name,
        "switching": args.switching,
        "settings": {k: v for k, v in asdict(settings).items() if k != "token"},
        "samples": args.samples,
        "workers": args.workers,
        "replicas": list(urls),
        "runs_per_replica": runs_per_replica,
        # ray.init to ray.shutdown; of it, Ray's start and the search itself.
        "wall_s": wall_s,
        "ray_start_s": ray_start_s,
        "fit_s": fit_s,
        "best": best,
        "trials": trials,
        "errors": errors,
    }


TRIAL_KEYS = (
    "objective",
    "halted",
    "end_reason",
    "halt",
    "aate_mm",
    "chattering_n",
    "saturated_fraction",
    "ticks",
    "total_ticks",
    "gains",
    "run_id",
    "replica",
    "rig_id",
)


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument(
        "--ckcmd", action="append", default=[], metavar="URL", help="a replica, http://HOST:PORT (repeatable)"
    )
    parser.add_argument(
        "--spawn", type=int, metavar="N", help="start N local ckcmd replicas on ephemeral ports as well"
    )
    parser.add_argument("--ckcmd-binary", default="ckcmd", help="the ckcmd that --spawn starts (default: on PATH)")
    parser.add_argument("--token", default=os.environ.get("CKCM_TOKEN"), help="bearer token (default: CKCM_TOKEN)")
    parser.add_argument("--rig", help="the simulated rig of each replica to use (default: every simulated rig)")
    parser.add_argument(
        "--law", default="linear", help="linear, tde-linear, syn-tde-linear, syn-tde-smc, syn-tde-nftsmc"
    )
    parser.add_argument("--switching", default="sign", choices=("sign", "sat", "tanh"), help="of the sliding-mode laws")
    parser.add_argument("--samples", type=int, default=32, help="trials (the first is Table 2's preset)")
    parser.add_argument("--duration", type=float, default=2.0, help="simulated run per trial, s")
    parser.add_argument("--seed", type=int, default=0, help="the sampler's seed and every run's simulation seed")
    parser.add_argument("--workers", type=int, default=2, help="trials going at once (Ray's CPUs)")
    parser.add_argument("--chattering-weight", type=float, default=0.1, help="mm of objective per N of chattering")
    parser.add_argument("--saturation-weight", type=float, default=10.0, help="mm of objective per saturated fraction")
    parser.add_argument(
        "--halt-objective", type=float, default=1000.0, help="a halted run scores this x (2 - progress)"
    )
    parser.add_argument("--out", help="write the report (every trial, the best) here as JSON")
    parser.add_argument("--data-dir", help="with --spawn: keep the replicas' data dirs here (default: removed)")
    args = parser.parse_args(argv)
    if not args.ckcmd and not args.spawn:
        parser.error("no replicas: give --ckcmd URL (repeatable), --spawn N, or both")
    try:
        ckcm.Law.parse(args.law)
    except ValueError as e:
        parser.error(f"--law: {e}")
    for name, value, low in (
        ("--samples", args.samples, 1),
        ("--workers", args.workers, 1),
        ("--spawn", args.spawn, 1),
    ):
        if value is not None and value < low:
            parser.error(f"{name}: must be at least {low}, got {value}")
    if not (math.isfinite(args.duration) and args.duration > 0):
        parser.error(f"--duration: must be finite and > 0, got {args.duration}")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    scratch = pathlib.Path(tempfile.mkdtemp(prefix="ckcm-tune-"))
    try:
        root = pathlib.Path(args.data_dir) if args.data_dir else scratch / "replicas"
        with spawned(args.spawn or 0, args.ckcmd_binary, root) as replicas:
            report = tune_gains(args, [*args.ckcmd, *(r.url for r in replicas)], scratch)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    best = report["best"]
    print(
        f"{len(report['trials'])} trials of {report['law']} in {report['wall_s']:.1f} s on "
        f"{len(report['replicas'])} replicas ({report['workers']} workers), {len(report['errors'])} failed"
    )
    print(f"  Ray started in {report['ray_start_s']:.1f} s, the search took {report['fit_s']:.1f} s")
    if best is not None:
        gains = next(iter(best["gains"].values()))
        shown = ", ".join(f"{k}={v[0] if isinstance(v, list) else v}" for k, v in gains.items())
        print(f"best: trial {best['index']} objective {best['objective']:.6g} ({shown})")
        aate = ", ".join(f"{v:.4g} mm" for v in best["aate_mm"])
        print(f"  AATE {aate}; run {best['run_id']} on {best['replica']}")
    for error in report["errors"]:
        print(f"trial {error['index']} failed: {error['error']}", file=sys.stderr)
    if args.out:
        pathlib.Path(args.out).write_text(json.dumps(report, indent=2) + "\n")
        print(f"wrote {args.out}")
    return 0 if best is not None and not report["errors"] else 1


if __name__ == "__main__":
    sys.exit(main())
