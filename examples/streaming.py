"""Streaming: feed the chain one sample at a time, as a real-time loop does, and check it
against the batch run of the same trace.

Run: python examples/streaming.py
"""
import numpy as np

from washout import Pipeline, make_trace

trace = make_trace("coordinated_turn", duration=10.0)
batch = Pipeline(trace.dt).run(trace)

live = Pipeline(trace.dt)
poses = []
for f, w in zip(trace.f, trace.w):          # one sample per control cycle
    out = live.step(f, w)
    poses.append(out.cabin.pose)
diff = np.max(np.abs(np.array(poses) - batch.cabin.pose))
print(f"{trace.n} samples streamed; largest difference from the batch run: {diff:.2e}")
assert diff < 1e-9
