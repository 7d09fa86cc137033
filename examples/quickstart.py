"""Quickstart: a built-in scenario through classical washout, in a few lines of the Python API.

Run: python examples/quickstart.py [OUT_DIR]
"""
import sys
from pathlib import Path

from washout import Pipeline, make_trace

out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/quickstart")
trace = make_trace("surge_step")                  # 30 s, 100 Hz, synthetic
result = Pipeline(trace.dt, "classical").run(trace)
m = result.metrics
print(f"envelope held: {m.envelope_ok}; surge RMSE {m.perception['fx']['rmse']:.3f} m/s^2, "
      f"correlation {m.perception['fx']['correlation']:.2f}")
print(f"largest surge displacement {m.platform['x']['max_abs']:.3f} m, tilt {m.platform['pitch']['max_abs']:.3f} rad")

from washout.report.figures import plot_perception  # noqa: E402

plot_perception(result, out / "perception.png", title="surge step, classical washout")
print(f"figure: {out / 'perception.png'}")
