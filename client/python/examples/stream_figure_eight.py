"""Streams a figure-eight to a `streamed` run from Python: starts a REALTIME run on sim0
with `ckcm.Streamed()`, then sends one point every 1/--rate s, each a little before its
time on the run's clock (`--lead`), from a generator that sleeps between points, as a
planner or a teleoperation device would. Prints what the daemon accepted and refused and
how the run tracked.

The figure-eight (a lemniscate of Gerono) is centred on the streamed run's default start
point, where the end-effector waits at rest, so the path begins there."""

import argparse
import math
import time

import ckcm

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--server", help="http://HOST:PORT (default: CKCM_SERVER, else 127.0.0.1:50051)")
parser.add_argument("--duration", type=float, default=20.0, help="length of the path, s")
parser.add_argument("--rate", type=float, default=100.0, help="points per second")
parser.add_argument("--amplitude", type=float, default=0.03, help="half-width of the eight, m")
parser.add_argument("--period", type=float, default=5.0, help="time of one eight, s")
parser.add_argument("--lead", type=float, default=0.05, help="send each point this long before its time, s")
parser.add_argument("--clock", default="realtime", help="realtime, or accelerated (the stream paces the run)")
args = parser.parse_args()

START = (0.3683, -0.4683)


def figure_eight(t: float) -> tuple[float, float]:
    w = 2 * math.pi / args.period
    return START[0] + args.amplitude * math.sin(w * t), START[1] + 0.5 * args.amplitude * math.sin(2 * w * t)


def points(run: ckcm.Run):
    """(t, x, y) at --rate, each yielded --lead before its time (REALTIME), or at once."""
    n = int(round(args.duration * args.rate))
    t0 = run.info.started_unix_s
    for k in range(1, n + 1):
        t = k / args.rate
        if run.clock is ckcm.Clock.REALTIME:
            delay = t0 + t - args.lead - time.time()
            if delay > 0:
                time.sleep(delay)
        yield (t, *figure_eight(t))


with ckcm.connect(args.server) as client:
    controller = client.create_controller("sim0", ckcm.Law.SYN_TDE_NFTSMC)
    # The run may last a little past the last point's time (lookahead, settling).
    run = client.start_run(
        controller, ckcm.Streamed(lookahead_s=0.02), duration_s=args.duration + 1.0, clock=args.clock
    )
    summary = run.stream(points(run))
    for r in summary.refused:
        print(f"refused point {r.index} (t = {r.t_s:.3f} s): {r.field}: {r.rule}")
    ended = run.wait()
    aate = ", ".join(f"{v:.4f}" for v in ended.metrics.aate_mm)
    print(
        f"{run.id} ended {ckcm.EndReason(ended.end_reason).name}: "
        f"{summary.accepted} points accepted, {len(summary.refused)} refused; AATE {aate} mm"
    )
