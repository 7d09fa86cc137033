"""Grid search behind the classical-washout defaults (docs/classical.md).

For each parameter set: the summed threshold-normalised perception RMSE over the six axes on
each synthetic scenario, divided by that of a simulator that does not move (< 1 is better than
no motion), and whether the cabin stayed in the placeholder envelope.

Run: .venv/bin/python tools/classical_grid.py
"""
import itertools

import numpy as np

from washout.cueing import ClassicalConfig, ClassicalWashout
from washout.evaluation import perception_metrics
from washout.perception import telban_cardullo
from washout.pipeline import run_chain
from washout.scenarios import make_trace

ves = telban_cardullo()
traces = {n: make_trace(n) for n in ("surge_step", "pitch_doublet", "roll_sine", "coordinated_turn")}


def score(metrics):
    return sum(metrics[a]["rmse"] / ves.threshold(a) for a in metrics)


still = {}
for name, tr in traces.items():
    rest = ves.sense(np.tile([0, 0, -9.81], (tr.n, 1)), np.zeros((tr.n, 3)), tr.dt)
    still[name] = score(perception_metrics(tr.t, ves.sense(tr.f, tr.w, tr.dt), rest, ves))

print("rot_omega gravity_comp hp_omega tilt_omega envelope_ok ratios(surge, doublet, roll, turn) sum")
for ro, gc, hp, tw in itertools.product([0.3, 0.5, 1.0], [True, False], [1.5, 2.5], [1.5, 3.0]):
    cfg = ClassicalConfig(rot_omega=(ro,) * 3, gravity_compensation=gc, hp_omega=(hp, hp, 4.0), tilt_omega=tw)
    ok, row = True, []
    for name, tr in traces.items():
        m = run_chain(tr, ClassicalWashout(tr.dt, cfg)).metrics
        ok &= m.envelope_ok
        row.append(round(score(m.perception) / still[name], 3))
    print(ro, gc, hp, tw, ok, row, round(sum(row), 3))
