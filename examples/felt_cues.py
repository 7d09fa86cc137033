"""Correlation against felt cues: what a smaller cue gain buys, and what it costs.

Correlation does not depend on the size of a cue. A design for smaller cues therefore follows
more of the slow motion inside the same envelope and correlates better, while the pilot feels
less. The felt-cue fraction of the metrics measures the second half: of the samples on which
the aircraft pilot feels a cue on an axis, the share on which the simulator pilot feels it too,
with its sign (docs/fidelity.md, "Correlation against felt cues").

Run: python examples/felt_cues.py [OUT_DIR]
"""
import math
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from washout import Pipeline, make_trace
from washout.cueing.platform_design import DesignSpec, platform_params
from washout.platform import get_platform
from washout.scaling import Scaling

AXES = ("fx", "fy", "fz", "p", "q", "r")
out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/felt_cues")
robot = get_platform("irb7600")
flight = make_trace("turbulence")  # the library's turbulence flight: no design trains on it

rows = {}
for gain in (1.0, 0.25):
    scaling = Scaling().with_cue_gain(gain)  # every scaled cue times `gain`
    # the optimal washout sized for the robot and for this scaling, here on three training flights
    # (`washout run --platform irb7600 --scaling FILE` sizes on eight, and caches the design)
    spec = DesignSpec(("turbulence@11", "turbulence@12", "surge_step"), scaling=scaling)
    params = platform_params("optimal", robot, spec)
    res = Pipeline(flight.dt, "optimal", scaling=scaling, platform=robot, params=params).run(flight)
    m = res.metrics.perception
    rows[gain] = ([m[a]["correlation"] for a in AXES], [m[a]["felt_cue_fraction"] for a in AXES])
    print(f"cue gain {gain:g}: {res.platform_run.safety.summary()}")

felt_by_aircraft = {a: m[a]["aircraft_cue_fraction"] for a in AXES}
print(f"{'axis':5s} {'aircraft feels':>15s}   {'correlation at 1, 0.25':>22s}   {'felt-cue fraction at 1, 0.25':>28s}")
for i, a in enumerate(AXES):
    (c1, f1), (c2, f2) = ((rows[g][0][i], rows[g][1][i]) for g in (1.0, 0.25))
    felt = "   (none felt)" if math.isnan(f1) else f"{f1:13.2f} {f2:6.2f}"
    print(f"{a:5s} {100 * felt_by_aircraft[a]:13.0f} %   {c1:14.2f} {c2:6.2f}   {felt}")
# what the example shows, checked: the smaller gain correlates better and is felt less
assert np.nanmean(rows[0.25][0]) > np.nanmean(rows[1.0][0])
assert np.nansum(rows[0.25][1]) < np.nansum(rows[1.0][1])

fig, axs = plt.subplots(1, 2, figsize=(9, 3.4), constrained_layout=True)
x = np.arange(len(AXES))
for k, (gain, colour) in enumerate(((1.0, "tab:blue"), (0.25, "tab:orange"))):
    cor, felt = rows[gain]
    axs[0].bar(x + (k - 0.5) * 0.38, cor, 0.38, color=colour, label=f"cue gain {gain:g}")
    axs[1].bar(x + (k - 0.5) * 0.38, np.nan_to_num(felt), 0.38, color=colour, label=f"cue gain {gain:g}")
for ax, title in zip(axs, ("correlation with the aircraft pilot's sensation", "felt-cue fraction")):
    ax.set_xticks(x, AXES)
    ax.set_title(title, fontsize=10)
    ax.set_ylim(-0.2 if ax is axs[0] else 0, 1.05)
    ax.grid(axis="y", alpha=0.3)
axs[1].legend(fontsize=8)
fig.suptitle("IRB 7600, optimal washout sized per cue gain, library turbulence flight", fontsize=10)
out.mkdir(parents=True, exist_ok=True)
fig.savefig(out / "felt_cues.png", dpi=120)
print(f"wrote {out / 'felt_cues.png'}")
