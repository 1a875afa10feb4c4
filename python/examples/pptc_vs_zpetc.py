"""PPTC against ZPETC on stage-case8 in the 2-DOF loop: the tracking error at the samples and
the feedforward inputs, plotted with matplotlib if it is installed (else the figures printed).

    python python/examples/pptc_vs_zpetc.py [out.png]
"""

import sys

import numpy as np

import nmp

runs = {m: nmp.simulate("stage-case8", m, ts=400e-6) for m in ("pptc", "zpetc")}
for m, out in runs.items():
    x = out["metrics"]
    print(f"{m:6} max |e| at the samples {x['max_error_samples']:.3e} m, "
          f"at the frames {x['max_error_frames']:.3e} m, max |u| {x['max_abs_input']:.1f}")

try:
    import matplotlib

    matplotlib.use("Agg" if len(sys.argv) > 1 else matplotlib.get_backend())
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: pip install matplotlib for the plot")
    sys.exit(0)

fig, (ax_e, ax_u) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
for m, out in runs.items():
    tr = out["trace"]
    ax_e.plot(tr["t"], tr["error"] * 1e6, label=m)
    ax_u.plot(tr["t"], tr["u_ff"], label=m)
ax_e.set_ylabel("error r - y [µm]")
ax_u.set_ylabel("feedforward input u_ff")
ax_u.set_xlabel("t [s]")
ax_e.set_title("stage-case8, default step, Ts = 400 µs, PID feedback")
ax_e.legend()
ax_e.grid(True)
ax_u.grid(True)
ax_e.set_xlim(np.min(runs["pptc"]["trace"]["t"]), 0.15)
fig.tight_layout()
if len(sys.argv) > 1:
    fig.savefig(sys.argv[1], dpi=120)
    print(f"wrote {sys.argv[1]}")
else:
    plt.show()
