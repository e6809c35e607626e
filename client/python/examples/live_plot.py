"""A live plot of a REALTIME run: starts one on sim0 (or follows --run RUN), draws e and
the force of the last --window seconds as the samples come, and writes the last frame
to --out. The heartbeat the run needs is sent for as long as this follows it."""

import argparse
import collections
import time

import matplotlib.pyplot as plt

import ckcm

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--server", help="http://HOST:PORT (default: CKCM_SERVER, else 127.0.0.1:50051)")
parser.add_argument("--run", help="follow this going run instead of starting one")
parser.add_argument("--law", default="syn-tde-nftsmc", help="the law of a run started here")
parser.add_argument("--duration", type=float, default=10.0, help="length of a run started here, s")
parser.add_argument("--decimation", type=int, default=10, help="one tick in N (10: 100 Hz at 1 kHz)")
parser.add_argument("--window", type=float, default=5.0, help="seconds shown")
parser.add_argument("--out", help="write the last frame to this file")
args = parser.parse_args()

# Without a display (the Agg backend) nothing is shown; the frames are still drawn.
shown = "agg" not in plt.get_backend().lower()
fig, (ax_e, ax_f) = plt.subplots(2, 1, sharex=True, figsize=(9, 6), constrained_layout=True)
lines_e = [ax_e.plot([], [], lw=0.8, label=f"e{j + 1}")[0] for j in range(2)]
lines_f = [ax_f.plot([], [], lw=0.8, label=f"force {j + 1}")[0] for j in range(2)]
ax_e.set_ylabel("e (mm)")
ax_f.set_ylabel("force (N)")
ax_f.set_xlabel("t (s)")
ax_e.legend(loc="upper right")
ax_f.legend(loc="upper right")
if shown:
    plt.ion()
    plt.show()

with ckcm.connect(args.server) as client:
    if args.run:
        run = client.run(args.run)
        if run.info.heartbeat_window_s > 0 and run.state is ckcm.RunState.RUNNING:
            run.start_heartbeat()
    else:
        controller = client.create_controller("sim0", args.law)
        run = client.start_run(controller, duration_s=args.duration, clock=ckcm.Clock.REALTIME)
    # The last --window seconds of samples: memory stays bounded however long the run.
    keep = max(1, int(args.window / (run.info.period_s * args.decimation)))
    t, e, f = (collections.deque(maxlen=keep) for _ in range(3))

    def redraw() -> None:
        for j in range(2):
            lines_e[j].set_data(t, [row[j] * 1e3 for row in e])
            lines_f[j].set_data(t, [row[j] for row in f])
        for ax in (ax_e, ax_f):
            ax.relim()
            ax.autoscale_view()
        fig.canvas.draw_idle()
        if shown:
            fig.canvas.flush_events()

    drawn = 0.0
    # A run started here is followed from its tick 0; another from where it is now.
    follow = run.follow_arrays(decimation=args.decimation, fields=["e", "force"], from_start=not args.run)
    for batch in follow:
        t.extend(batch.t_s)
        e.extend(batch.e_m)
        f.extend(batch.force_n)
        # At most 10 frames a second; a slow frame costs this client samples, never the run.
        if time.monotonic() - drawn >= 0.1:
            redraw()
            drawn = time.monotonic()
    redraw()
    print(f"{run.id} ended {run.end_reason.name}: {len(t)} samples shown, {follow.lost_total} lost")
if args.out:
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")
