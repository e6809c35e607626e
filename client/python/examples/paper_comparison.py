"""The paper's comparison through ckcmd: the five laws with Table 2's gains along (52),
ACCELERATED; prints each law's AATE and draws |e1|, |e2| of all five into one figure."""

import argparse

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import ckcm  # noqa: E402

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--server", help="http://HOST:PORT (default: CKCM_SERVER, else 127.0.0.1:50051)")
parser.add_argument("--duration", type=float, default=20.0, help="run length, s (the paper's: 20)")
parser.add_argument("--out", default="paper-comparison.png", help="the figure's file")
args = parser.parse_args()

fig, axes = plt.subplots(2, 1, sharex=True, figsize=(9, 6), constrained_layout=True)
with ckcm.connect(args.server) as client:
    for law in ckcm.Law.paper():
        controller = client.create_controller("sim0", law)
        run = client.start_run(controller, ckcm.trajectory.paper(), args.duration)
        aate = run.wait().metrics.aate_mm
        print(f"{law.label:15} AATE {aate[0]:.4e} mm, {aate[1]:.4e} mm")
        data = run.recording().to_numpy()
        for j, ax in enumerate(axes):
            ax.semilogy(data.t_s[1:], abs(data.e_m[1:, j]) * 1e3, label=law.label, lw=0.7)
        client.delete_controller(controller)
for j, ax in enumerate(axes):
    ax.set_ylabel(f"|e{j + 1}| (mm)")
axes[0].legend(ncol=3, fontsize="small")
axes[1].set_xlabel("t (s)")
fig.savefig(args.out, dpi=120)
print(f"wrote {args.out}")
