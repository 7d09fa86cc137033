"""Benchmark of the platform stage: IK + safety filter over an hour at 100 Hz, and the
per-sample streaming path, beside a numerical-IK baseline in the same run.

    python -m bench platform          (part of ``make bench``)

Prints a table; ``main()`` also returns the numbers as a dict.
"""
from __future__ import annotations

import time

import numpy as np

RATE_HZ = 100.0
HOUR_S = 3600.0


def washout_like_trajectory(n: int, dt: float, seed: int = 2024) -> np.ndarray:
    """A cabin trajectory shaped like washout output, from rest: per DoF six slow sinusoids
    (0.005-0.2 Hz) with peaks of about 0.3 m (x, y), 0.2 m (z), 8 deg (roll, pitch) and
    10 deg (yaw), plus a short recentring step every ten minutes. Seeded."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    deg = np.pi / 180
    peak = np.array([0.3, 0.3, 0.2, 8 * deg, 8 * deg, 10 * deg])
    pose = np.zeros((n, 6))
    for j in range(6):
        f = rng.uniform(0.005, 0.2, 6)
        ph = rng.uniform(0, 2 * np.pi, 6)
        a = rng.uniform(0.5, 1.0, 6)
        a *= peak[j] / a.sum()
        for fk, pk, ak in zip(f, ph, a):
            pose[:, j] += ak * (np.cos(pk) - np.cos(2 * np.pi * fk * t + pk))
    # a few discontinuities (a re-centring command every 10 min), which the filter must smooth
    for k in range(1, int(t[-1] // 600) + 1):
        i = int(k * 600 / dt)
        pose[i:, 0] -= 0.05
    return pose


def _numerical_ik(robot, pose6, q_prev):
    """Baseline: scipy least-squares on the head-pose residual, warm-started at q_prev."""
    from scipy.optimize import least_squares

    target = pose6

    def resid(q):
        p = robot.forward(q[None])[0]
        d = p - target
        d[3:] = (d[3:] + np.pi) % (2 * np.pi) - np.pi
        return d

    sol = least_squares(resid, q_prev, method="lm", xtol=1e-12, ftol=1e-12, gtol=1e-12)
    return sol.x


def main(hours: float = 1.0, stream_samples: int = 20000, baseline_samples: int = 1000,
         repeats: int = 3) -> dict:
    from washout.platform import get_platform
    from washout.platform.base import IK_OUT_OF_RANGE

    from .common import machine

    dt = 1.0 / RATE_HZ
    n = int(round(hours * HOUR_S * RATE_HZ))
    robot = get_platform("irb7600")
    robot.envelope()
    pose = washout_like_trajectory(n, dt)
    t = np.arange(n) * dt

    # ------------------------------------------------------------------ batch
    ik_s, filt_s, drive_s = [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        target, status = robot.inverse(pose)
        t1 = time.perf_counter()
        f = robot.safety_filter(dt)
        f.run(target, status <= IK_OUT_OF_RANGE)
        t2 = time.perf_counter()
        ik_s.append(t1 - t0)
        filt_s.append(t2 - t1)
        t3 = time.perf_counter()
        run = robot.drive(t, pose)
        drive_s.append(time.perf_counter() - t3)
    limited = run.safety.samples_limited

    # the same hour, disturbed: 60 dropouts of 0.5 s (NaN) and 60 spikes of 0.3 m for 1 s
    rng = np.random.default_rng(5)
    disturbed = pose.copy()
    for k in rng.choice(n - 200, 60, replace=False):
        disturbed[k:k + 50] = np.nan
    for k in rng.choice(n - 200, 60, replace=False):
        disturbed[k:k + 100, rng.integers(0, 3)] += 0.3
    t0 = time.perf_counter()
    run_d = robot.drive(t, disturbed)
    disturbed_s = time.perf_counter() - t0
    fk_err = float(np.max(np.abs(run.achieved_pose - pose)[np.all(run.actuators == run.target, axis=1)]))

    # ------------------------------------------------------------------ streaming
    s = robot.streamer(dt)
    for k in range(200):                              # warm-up
        s.step(pose[k])
    s.reset()
    m = min(stream_samples, n)
    lat = np.empty(m)
    clock = time.perf_counter
    for k in range(m):
        a = clock()
        s.step(pose[k])
        lat[k] = clock() - a
    lat_us = lat * 1e6

    # ------------------------------------------------------------------ baseline
    fb = robot.safety_filter(dt)
    qn = robot.neutral_actuators.copy()
    mb = min(baseline_samples, n)
    blat = np.empty(mb)
    for k in range(mb):
        a = clock()
        qn = _numerical_ik(robot, pose[k], qn)
        qc = fb.step(qn, True)
        robot.forward(np.array(qc)[None])
        blat[k] = clock() - a
    blat_us = blat * 1e6

    res = {
        "machine": f"{machine()}, numpy {np.__version__}",
        "poses": n,
        "batch_ik_s": min(ik_s), "batch_filter_s": min(filt_s),
        "batch_ik_plus_filter_s": min(a + b for a, b in zip(ik_s, filt_s)),
        "batch_drive_s": min(drive_s),
        "samples_limited": int(limited),
        "disturbed_drive_s": disturbed_s, "disturbed_samples_limited": int(run_d.safety.samples_limited),
        "fk_ik_max_error": fk_err,
        "stream_p50_us": float(np.percentile(lat_us, 50)), "stream_p99_us": float(np.percentile(lat_us, 99)),
        "stream_max_us": float(lat_us.max()),
        "baseline_p50_us": float(np.percentile(blat_us, 50)), "baseline_p99_us": float(np.percentile(blat_us, 99)),
        "baseline_hour_estimate_s": float(np.mean(blat)) * n,
    }
    res["ratio_p50"] = res["baseline_p50_us"] / res["stream_p50_us"]
    res["ratio_p99"] = res["baseline_p99_us"] / res["stream_p99_us"]
    res["ratio_batch"] = res["baseline_hour_estimate_s"] / res["batch_ik_plus_filter_s"]

    print(f"platform benchmark (irb7600), {res['machine']}")
    print(f"  batch, {n} poses ({hours:g} h at {RATE_HZ:g} Hz), best of {repeats}:")
    print(f"    IK + branch choice      {res['batch_ik_s']:.3f} s")
    print(f"    safety filter           {res['batch_filter_s']:.3f} s")
    print(f"    IK + safety filter      {res['batch_ik_plus_filter_s']:.3f} s   (target < 2 s)")
    print(f"    drive (IK+filter+FK)    {res['batch_drive_s']:.3f} s   "
          f"[{limited} samples limited, FK(IK) error {fk_err:.1e}]")
    print(f"    disturbed hour, drive   {disturbed_s:.3f} s   "
          f"[{res['disturbed_samples_limited']} samples limited: limited samples take the streaming path]")
    print(f"  streaming, per sample (IK, branch choice, safety filter, FK), {m} samples:")
    print(f"    p50 {res['stream_p50_us']:.1f} us   p99 {res['stream_p99_us']:.1f} us   "
          f"max {res['stream_max_us']:.0f} us   (target p99 < 200 us)")
    print(f"  baseline: scipy least_squares IK (warm start) + the same filter + FK, {mb} samples:")
    print(f"    p50 {res['baseline_p50_us']:.1f} us   p99 {res['baseline_p99_us']:.1f} us   "
          f"(an hour: ~{res['baseline_hour_estimate_s']:.0f} s)")
    print(f"  ratio baseline / analytic: p50 x{res['ratio_p50']:.1f}, p99 x{res['ratio_p99']:.1f}, "
          f"hour batch x{res['ratio_batch']:.0f}")
    return res


if __name__ == "__main__":
    main()
