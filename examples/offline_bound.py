"""How close does a cueing algorithm get to the best motion the platform could give?

The offline optimum (washout.evaluation.bound) knows the whole flight in advance; an algorithm
does not. Both are judged by the same chain (Pipeline.judge), through the IRB 7600.

Run: python examples/offline_bound.py [OUT_DIR]
"""
import sys
from pathlib import Path

from washout import OfflineConfig, Pipeline, make_trace, offline_optimum
from washout.cueing.platform_design import resolve_params
from washout.platform import get_platform

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/offline_bound")
trace = make_trace("pitch_doublet")  # synthetic, 20 s at 100 Hz
robot = get_platform("irb7600")

# the optimal washout filter sized for the robot (what `washout run --platform irb7600
# --cueing optimal` runs)
params = resolve_params("optimal", None, robot)
algo = Pipeline(trace.dt, "optimal", platform=robot, params=params).run(trace)

# the offline optimum of the same flight through the same robot, judged the same way
judge = Pipeline(trace.dt, None, platform=robot)
prep = judge.prepare(trace)
best = offline_optimum(prep.u_scaled, prep.trace.dt, judge.limits, judge.vestibular, OfflineConfig(), platform=robot)
bound = judge.judge(prep, best.cabin)

print(f"{'axis':5s} {'optimal filter':>15s} {'offline optimum':>16s}   (correlation; RMSE m/s^2 or rad/s)")
for ax in ("fx", "fy", "fz", "p", "q", "r"):
    a, b = algo.metrics.perception[ax], bound.metrics.perception[ax]
    if a["correlation"] == a["correlation"]:  # axes the flight moves (else the correlation is nan)
        print(f"{ax:5s} {a['correlation']:+6.2f} {a['rmse']:8.4f} {b['correlation']:+7.2f} {b['rmse']:8.4f}")
print(f"offline optimum: {best.iterations} programmes, solver {best.status}; "
      f"{bound.platform_run.safety.summary()}")

from washout.report.figures import plot_perception  # noqa: E402

plot_perception(bound, out / "offline_perception.png", title="pitch doublet, offline optimum")
plot_perception(algo, out / "optimal_perception.png", title="pitch doublet, optimal washout")
print(f"figures: {out}/")
