"""Optimal washout filter (issue 4): design time (Riccati, W(s), reduction, all channels), an hour
at 100 Hz through the full and the reduced filter beside the classical washout in the same run,
the genetic algorithm's per-candidate cost (coefficients -> filter -> 60 s at 100 Hz), and the
per-sample cost of ``step``."""
from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
from scipy import signal

from washout.cueing import ClassicalWashout, cueing_input
from washout.cueing.optimal import OptimalWashout, design_owf
from washout.scaling import Scaling

from .common import machine, timed

RATE = 100.0
DT = 1.0 / RATE


def flight(seconds: float, seed: int = 0) -> np.ndarray:
    """Scaled cueing input (n, 6) of band-limited random motion."""
    rng = np.random.default_rng(seed)
    n = int(seconds * RATE)
    b, a = signal.butter(2, 1.0 / (RATE / 2))
    f = signal.lfilter(b, a, rng.normal(size=(n, 3)) * [8.0, 4.0, 8.0], axis=0)
    f[:, 2] -= 9.81
    w = signal.lfilter(b, a, rng.normal(size=(n, 3)) * 0.3, axis=0)
    return Scaling()(cueing_input(f, w))


def _run(cue, U):
    cue.reset()
    return cue.run(U)


def _step_us(cue, U, n=5000):
    cue.reset()
    for k in range(200):
        cue.step(U[k])
    ts = np.empty(n)
    for k in range(n):
        t0 = time.perf_counter()
        cue.step(U[k])
        ts[k] = time.perf_counter() - t0
    return float(np.median(ts) * 1e6), float(np.percentile(ts, 99) * 1e6)


def ga_candidate(design=None, U60=None, label: str = "") -> None:
    """Print the cost of one GA candidate: coefficients -> discrete filter -> 60 s at 100 Hz."""
    design = design if design is not None else design_owf()
    U60 = U60 if U60 is not None else flight(60.0)
    coeffs = design.reduced_coefficients()

    def candidate():
        return OptimalWashout.from_reduced(DT, coeffs).run(U60)

    t_build, _ = timed(OptimalWashout.from_reduced, DT, coeffs, repeat=20)
    t_cand, _ = timed(candidate, repeat=20)
    print(f"GA candidate (coefficients -> filter -> 60 s at {RATE:g} Hz), {label}: {t_cand * 1e3:.2f} ms "
          f"(of which building the filter {t_build * 1e3:.2f} ms)")


def main() -> None:
    print(f"machine: {machine()}")
    t_design, design = timed(design_owf, repeat=3)
    t_lqr, _ = timed(design_owf, reduce=False, repeat=3)
    errs = max(float(np.max(c.reduction_errors)) for c in design.channels.values())
    print(f"design, all four channels: {t_design * 1e3:.0f} ms (Riccati + W(s) alone {t_lqr * 1e3:.0f} ms); "
          f"max Riccati residual {design.max_residual:.1e}, worst reduction error {100 * errs:.2f}%")

    U = flight(3600.0)
    cw = ClassicalWashout(DT)
    full = OptimalWashout.from_design(DT, design, "full")
    reduced = OptimalWashout.from_design(DT, design, "reduced")
    t_c, _ = timed(_run, cw, U, repeat=3)
    t_f, _ = timed(_run, full, U, repeat=3)
    t_r, _ = timed(_run, reduced, U, repeat=3)
    n = U.shape[0]
    print(f"one hour at {RATE:g} Hz ({n} samples), batch run, best of 3:")
    print(f"  classical washout      {t_c:7.3f} s  ({n / t_c:,.0f} samples/s)")
    print(f"  optimal, full LQR      {t_f:7.3f} s  ({n / t_f:,.0f} samples/s), ratio to classical {t_f / t_c:.2f}")
    print(f"  optimal, reduced       {t_r:7.3f} s  ({n / t_r:,.0f} samples/s), ratio to classical {t_r / t_c:.2f}")

    ga_candidate(design, U[: int(60 * RATE)], "this process")
    # the tuner's worker processes run with one BLAS thread (washout.tuning._threads); measure there too
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    code = "from bench.bench_optimal import ga_candidate; ga_candidate(label='one BLAS thread')"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    print(out.stdout.strip() or out.stderr.strip().splitlines()[-1])
    for label, cue in (("classical", cw), ("optimal full", full), ("optimal reduced", reduced)):
        med, p99 = _step_us(cue, U)
        print(f"step() {label:16s} median {med:5.1f} us, 99th percentile {p99:5.1f} us")


if __name__ == "__main__":
    main()
