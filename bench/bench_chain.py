"""One hour of flight at 100 Hz through scaling, classical washout and both perception
evaluations (issue 2), beside a straightforward python-control ``forced_response`` baseline of
the same linear stages; and the per-sample cost of the streaming ``Pipeline.step``."""
from __future__ import annotations

import time

import control
import numpy as np

from washout.cueing import ClassicalWashout, cueing_input
from washout.perception import simulator_motion, telban_cardullo
from washout.perception.vestibular import AXES
from washout.pipeline import Pipeline
from washout.scaling import Scaling

from .common import machine, peak_memory, timed

RATE = 100.0
HOURS = 1.0


def hour_of_flight(seed: int = 0):
    """Band-limited random motion, an hour at 100 Hz (f at the head and body rates)."""
    rng = np.random.default_rng(seed)
    n = int(HOURS * 3600 * RATE)
    from scipy import signal

    b, a = signal.butter(2, 1.0 / (RATE / 2))
    f = signal.lfilter(b, a, rng.normal(size=(n, 3)) * [8.0, 4.0, 8.0], axis=0)
    f[:, 2] -= 9.81
    w = signal.lfilter(b, a, rng.normal(size=(n, 3)) * 0.3, axis=0)
    return np.arange(n) / RATE, f, w


def chain(t, f, w, ves, scaling):
    dt = 1.0 / RATE
    u = scaling(cueing_input(f, w))
    traj = ClassicalWashout(dt).run(u, t)
    fs, ws = simulator_motion(traj)
    return ves.sense(f, w, dt), ves.sense(fs, ws, dt)


def baseline(t, f, w, ves, scaling, seconds: float):
    """The same vestibular stages through control.forced_response, on the first ``seconds``."""
    n = int(seconds * RATE)
    u = np.hstack([f[:n], w[:n]])
    for i, ax in enumerate(AXES):
        control.forced_response(ves.tf(ax), t[:n], u[:, i])
        control.forced_response(ves.tf(ax), t[:n], u[:, i])  # simulator side
    return n


def main() -> None:
    t, f, w = hour_of_flight()
    ves, scaling = telban_cardullo(), Scaling()
    n = t.size
    wall, _ = timed(chain, t, f, w, ves, scaling, repeat=3)
    peak = peak_memory(chain, t, f, w, ves, scaling)
    base_s = 600.0
    t0 = time.perf_counter()
    nb = baseline(t, f, w, ves, scaling, base_s)
    base_wall = time.perf_counter() - t0
    base_rate = nb / base_wall
    print(f"machine: {machine()}")
    print(f"batch chain, {HOURS:g} h at {RATE:g} Hz ({n} samples): {wall:.3f} s, {n / wall:,.0f} samples/s, "
          f"{HOURS * 3600 / wall:,.0f}x real time, peak traced memory {peak / 2**20:.0f} MiB")
    print(f"baseline (forced_response of the 12 vestibular channels only, {base_s:g} s of flight): "
          f"{base_rate:,.0f} samples/s; the full chain is {n / wall / base_rate:.1f}x faster")
    # streaming path
    p = Pipeline(1.0 / RATE)
    for k in range(200):
        p.step(f[k], w[k])
    ts = np.empty(20000)
    for k in range(ts.size):
        t1 = time.perf_counter()
        p.step(f[k], w[k])
        ts[k] = time.perf_counter() - t1
    ts *= 1e6
    print(f"streaming Pipeline.step (scaling, classical, both perceptions): median {np.median(ts):.0f} us, "
          f"p99 {np.percentile(ts, 99):.0f} us over {ts.size} samples")
