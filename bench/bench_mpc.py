"""Model-predictive cueing (issue 15): per-solve time over an hour of flight, as a fraction of the
MPC period, fallbacks, and the optimal washout filter's step time in the same run.

The flight is the library's JSBSim flights (takeoff, turbulence with changing seeds, landing,
turn, cruise ...) joined end to end at 100 Hz until the duration is reached, through the
chain's default scaling. Timings are wall-clock on a shared machine: read them as noisy.

Usage::

    python -m bench.bench_mpc                      # an hour of flight, the default MPC
    python -m bench.bench_mpc --duration 600       # shorter
    python -m bench.bench_mpc --compare-solvers    # DAQP, OSQP, PIQP, Clarabel on 5 min
    python -m bench.bench_mpc --compare-cueing --platforms irb7600 --tuned irb7600=DIR/params.json
                                                   # MPC vs classical, optimal, tuned (docs/mpc.md)
    python -m bench.bench_mpc --rate-hz 50 --horizon 2 --solver osqp
    python -m bench.bench_mpc --worker-steps 60 --platform irb7600
                                                   # step() with the solver thread, 250 Hz, paced
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from washout.cueing import cueing_input
from washout.cueing.mpc import MPCConfig, MpcCueing
from washout.cueing.optimal import make_optimal
from washout.scaling import Scaling

from .common import machine

RATE = 100.0
DT = 1.0 / RATE
PLAN = (
    ("takeoff", 0),
    ("turbulence", 1),
    ("turn", 0),
    ("turbulence", 2),
    ("landing", 0),
    ("cruise", 0),
    ("turbulence", 3),
    ("doublet", 0),
)


def flight(seconds: float) -> np.ndarray:
    """Scaled cueing input (n, 6) at 100 Hz: library flights joined until ``seconds``."""
    from washout.scenarios import make_trace

    parts, total, i, cache = [], 0, 0, {}
    n = int(round(seconds * RATE))
    while total < n:
        name, seed = PLAN[i % len(PLAN)]
        seed += 10 * (i // len(PLAN))
        key = (name, seed if name == "turbulence" else 0)
        if key not in cache:
            tr = make_trace(name, seed=seed, rate_hz=RATE)
            if abs(tr.rate_hz - RATE) > 1e-9:
                tr = tr.resampled(RATE)
            cache[key] = Scaling()(cueing_input(tr.f, tr.w))
        parts.append(cache[key])
        total += len(cache[key])
        i += 1
    return np.vstack(parts)[:n]


def _pct(a: np.ndarray) -> tuple[float, float, float]:
    return float(np.median(a)), float(np.percentile(a, 99)), float(np.max(a))


def run_mpc(U: np.ndarray, cfg: MPCConfig, platform=None) -> dict:
    """The MPC over U; with a platform, its envelope and (default) its joint-space constraints."""
    if platform is None:
        mpc = MpcCueing(DT, cfg)
    else:
        mpc = MpcCueing(DT, cfg, platform.envelope(), platform)
    t0 = time.perf_counter()
    traj = mpc.run(U)
    wall = time.perf_counter() - t0
    st = mpc.stats
    per_solve = np.frombuffer(st.solve_times_s, dtype=float)
    nch = len(mpc.channels)
    per_period = per_solve[: len(per_solve) // nch * nch].reshape(-1, nch).sum(axis=1)
    return {
        "mpc": mpc,
        "traj": traj,
        "wall": wall,
        "per_solve": per_solve,
        "per_period": per_period,
        "stats": st.to_dict(),
    }


def owf_step_times(U: np.ndarray) -> np.ndarray:
    owf = make_optimal(DT)
    ts = np.empty(len(U))
    step = owf.step
    clock = time.perf_counter
    for k in range(len(U)):
        t0 = clock()
        step(U[k])
        ts[k] = clock() - t0
    return ts


def report(U: np.ndarray, cfg: MPCConfig, platform=None) -> None:
    hours = len(U) * DT / 3600.0
    r = run_mpc(U, cfg, platform)
    mpc = r["mpc"]
    Ts = mpc.Ts
    t_owf = owf_step_times(U)
    p_solve = _pct(r["per_solve"])
    p_period = _pct(r["per_period"])
    p_owf = _pct(t_owf)
    s = r["stats"]
    print(f"   machine: {machine()} (shared with other jobs: timings are noisy)")
    print(
        f"   flight: {len(U)} samples at {RATE:g} Hz = {len(U) * DT:.0f} s ({hours:.2f} h), library flights"
    )
    print(
        f"   MPC: {cfg.solver}, {1 / Ts:g} Hz (period {Ts * 1e3:.0f} ms), horizon {mpc.N} periods "
        f"({mpc.N * Ts:g} s), {len(mpc.blocks)} blocks, reference {mpc.params()['reference']}"
    )
    print(f"   envelope: {mpc.limits.source[:60]}; joint constraints: {mpc.params()['joint_constraints']}")
    print(
        f"   whole run (MPC batch form): {r['wall']:.1f} s wall = {r['wall'] / (len(U) * DT):.4f} x real time"
    )
    print(
        f"   per channel solve    p50 {p_solve[0] * 1e3:.3f} ms  p99 {p_solve[1] * 1e3:.3f} ms  "
        f"max {p_solve[2] * 1e3:.2f} ms  ({s['solves']} solves)"
    )
    print(
        f"   per MPC sample (4 ch) p50 {p_period[0] * 1e3:.3f} ms  p99 {p_period[1] * 1e3:.3f} ms  "
        f"max {p_period[2] * 1e3:.2f} ms"
    )
    print(
        f"      as a fraction of the period: p50 {p_period[0] / Ts:.4f}  p99 {p_period[1] / Ts:.4f}  "
        f"max {p_period[2] / Ts:.3f}   (goal: p99 < 0.5)"
    )
    print(
        f"   fallbacks: {s['fallbacks']} channel-periods (shifted {s['periods']['shifted']}, optimal "
        f"{s['periods']['optimal']}) of {sum(s['periods'].values())}; failures {s['failures']}; "
        f"max iterations {s['max_iterations']}"
    )
    print(
        f"   baseline, optimal washout filter step(): p50 {p_owf[0] * 1e6:.1f} us  p99 {p_owf[1] * 1e6:.1f} us  "
        f"max {p_owf[2] * 1e3:.2f} ms per loop sample"
    )
    ratio = p_period[0] / (mpc.nsub * p_owf[0])
    print(f"   ratio: one MPC sample's solves / the OWF's steps over the same period (p50): {ratio:.1f}")


def compare_solvers(U: np.ndarray, base: MPCConfig) -> None:
    print(f"   machine: {machine()} (shared: noisy)")
    print(f"   {len(U) * DT:.0f} s of library flights; per channel solve, warm-started where the solver can")
    print("   solver     p50 ms   p99 ms   max ms   per-sample p99 / period   fallbacks   max |pose - daqp|")
    ref = None
    for name in ("daqp", "osqp", "piqp", "clarabel"):
        cfg = MPCConfig.from_dict({"solver": name}, base)
        try:
            r = run_mpc(U, cfg)
        except Exception as exc:  # report and go on to the next solver
            print(f"   {name:9s}  failed: {exc}")
            continue
        if ref is None:
            ref = r["traj"].pose
        dev = float(np.max(np.abs(r["traj"].pose - ref)))
        p = _pct(r["per_solve"])
        pp = _pct(r["per_period"])
        print(
            f"   {name:9s}  {p[0] * 1e3:7.3f}  {p[1] * 1e3:7.3f}  {p[2] * 1e3:7.2f}   {pp[1] / r['mpc'].Ts:10.4f}"
            f"              {r['stats']['fallbacks']:6d}      {dev:.2e}"
        )


#: the MPC variants of the comparison: name -> MPC parameters
MPC_VARIANTS = {
    "mpc": None,
    "mpc-preview": {"preview": True},
    "mpc-nojoint": {"joint_constraints": False},
    # the follow weights (docs/mpc.md): 0 is the MPC on its own (the defaults before them)
    "mpc-follow0": {"w_follow": [0.0] * 6, "w_follow_vel": [0.0] * 6},
    "mpc-follow30": {"w_follow": [30.0] * 6, "w_follow_vel": [30.0] * 6},
    "mpc-follow300": {"w_follow": [300.0] * 6, "w_follow_vel": [300.0] * 6},
    # the defaults before the reference gain, the rate weights and the joint constraints
    "mpc-r2": {
        "reference_gain": [1, 1, 1, 1, 1, 1],
        "w_sensed": [1, 1, 1, 1, 1, 1],
        "w_pos": [0.5, 0.5, 0.5, 0.02, 0.02, 2.0],
        "joint_constraints": False,
    },
}


def compare_cueing(
    flights=("takeoff", "landing", "turbulence"),
    platforms=(None, "irb7600"),
    algorithms=("classical", "optimal", "tuned", "mpc", "mpc-preview", "mpc-nojoint", "mpc-follow0"),
    tuned: dict | None = None,
) -> None:
    """MPC against classical, optimal and tuned on library flights, through no platform and a
    platform: summed threshold-normalised perception error (sum over fx..r of RMSE / threshold,
    from the motion the platform achieved), per-axis correlation, envelope and safety-filter use.

    Classical and optimal run the platform's design (what ``washout run --platform NAME`` runs
    with no ``--params``), the unsized defaults through no platform.
    ``tuned``: platform name (or 'none') -> a ``washout tune`` params.json; the tuned rows are
    left out where there is none. Flights are library scenario names, ``NAME@SEED`` for another
    seed. ``below-opt``: the MPC's axes whose correlation is more than 0.05 below the optimal
    filter's on that flight (the issue's goal; needs ``optimal`` among the algorithms)."""
    from washout.cueing import make_cueing
    from washout.cueing.platform_design import resolve_params
    from washout.perception.vestibular import AXES
    from washout.pipeline import Pipeline
    from washout.platform import get_platform
    from washout.scenarios import make_trace

    print(f"   machine: {machine()}")
    def trace(spec):
        name, sep, seed = spec.rpartition("@")
        return make_trace(name, seed=int(seed)) if sep and seed.isdigit() else make_trace(spec)

    traces = {name: trace(name) for name in flights}
    print(
        "   flight      platform  algorithm     E_sum   "
        + "  ".join(f"r_{a:<4}" for a in AXES)
        + "   envelope  safety-limited  fallbacks  below-opt  wall s"
    )
    for pname in platforms:
        plat = get_platform(pname) if pname else None
        for name, tr in traces.items():
            opt_corr = None
            for alg in algorithms:
                if alg == "tuned":
                    params = (tuned or {}).get(pname or "none")
                    if params is None:
                        continue
                else:
                    # classical and optimal: the platform's design, as `washout run --platform` runs
                    params = resolve_params(alg, MPC_VARIANTS.get(alg), plat)
                cue = make_cueing(alg.split("-")[0], tr.dt, params, platform=plat)
                t0 = time.perf_counter()
                res = Pipeline(tr.dt, cue, platform=plat).run(tr)
                wall = time.perf_counter() - t0
                m = res.metrics
                E = sum(m.perception[a]["rmse"] / m.perception[a]["threshold"] for a in AXES)
                corr = {a: m.perception[a]["correlation"] for a in AXES}
                if alg == "optimal":
                    opt_corr = corr
                below = "-"
                if alg.startswith("mpc") and opt_corr is not None:
                    below = str(
                        sum(1 for a in AXES if opt_corr[a] == opt_corr[a] and corr[a] < opt_corr[a] - 0.05)
                    )
                cor = "  ".join(
                    f"{m.perception[a]['correlation']:+.2f}"
                    if m.perception[a]["correlation"] == m.perception[a]["correlation"]
                    else "  n/a"
                    for a in AXES
                )
                lim = "-" if res.platform_run is None else f"{res.platform_run.safety.samples_limited}"
                fb = cue.stats.fallbacks if alg.startswith("mpc") else "-"
                print(
                    f"   {name:11s} {pname or 'none':9s} {alg:12s} {E:7.3f}   {cor}   {str(m.envelope_ok):8s}"
                    f"  {lim:>14s}  {fb!s:>9s}  {below:>9s}  {wall:6.1f}",
                    flush=True,
                )


def worker_steps(seconds: float, platform=None) -> None:
    """``step()`` time with the solver on its worker thread (as ``washout live`` runs it): the
    library turbulence flight at 250 Hz, paced to real time, the default MPC and, in the same
    run, the MPC on its own (zero follow weights) as the baseline."""
    from washout.cueing import make_cueing
    from washout.pipeline import Pipeline
    from washout.scenarios import make_trace

    tr = make_trace("turbulence", rate_hz=250.0)
    U = Pipeline(tr.dt, make_cueing("optimal", tr.dt, None)).run(tr).u_scaled
    U = U[: int(round(seconds / tr.dt))]
    print(f"   machine: {machine()}")
    print(f"   {len(U)} samples at 250 Hz, paced; platform {getattr(platform, 'name', 'none')}")
    res = {}
    for name, params in (("default", None), ("follow0", {"w_follow": [0.0] * 6, "w_follow_vel": [0.0] * 6})):
        m = make_cueing("mpc", tr.dt, params, platform=platform)
        ts = np.empty(len(U))
        with m:
            m.start_worker()
            for k, u in enumerate(U):
                t0 = time.perf_counter()
                m.step(u)
                ts[k] = time.perf_counter() - t0
                left = tr.dt - (time.perf_counter() - t0)
                if left > 0:
                    time.sleep(left)
        t = ts[250:] * 1e6
        res[name] = np.percentile(t, 50)
        print(
            f"   {name:8s} step p50 {np.percentile(t, 50):6.0f} us  p99 {np.percentile(t, 99):6.0f} us  "
            f"max {t.max():7.0f} us   late {m.stats.failures['late']}  fallbacks {m.stats.fallbacks}"
        )
    print(f"   ratio (p50): {res['default'] / res['follow0']:.2f}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m bench.bench_mpc", description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=3600.0, help="seconds of flight (default 3600)")
    ap.add_argument("--rate-hz", type=float, default=None, help="MPC rate (default: the config's, 25)")
    ap.add_argument("--horizon", type=float, default=None, help="horizon, s (default 2)")
    ap.add_argument("--solver", default=None, help="daqp (default), osqp, piqp, clarabel")
    ap.add_argument(
        "--platform",
        default=None,
        help="timing run: the MPC for this platform (its envelope and joint-space constraints)",
    )
    ap.add_argument("--compare-solvers", action="store_true", help="compare the QP back-ends (default 300 s)")
    ap.add_argument(
        "--worker-steps",
        type=float,
        default=None,
        metavar="S",
        help="step() time with the worker thread over S seconds at 250 Hz (default MPC vs follow0)",
    )
    ap.add_argument(
        "--compare-cueing",
        action="store_true",
        help="MPC vs classical and optimal on takeoff, landing, turbulence; no platform and IRB 7600",
    )
    ap.add_argument(
        "--platforms", default="none,irb7600", help="with --compare-cueing: none, irb7600, hexapod"
    )
    ap.add_argument(
        "--flights", default="takeoff,landing,turbulence", help="with --compare-cueing: library flights"
    )
    ap.add_argument(
        "--algorithms",
        default="classical,optimal,tuned,mpc,mpc-preview,mpc-nojoint,mpc-follow0",
        help="with --compare-cueing: classical, optimal, tuned, mpc and the variants "
        + ", ".join(k for k in MPC_VARIANTS if k != "mpc"),
    )
    ap.add_argument(
        "--tuned",
        action="append",
        default=[],
        metavar="PLATFORM=PARAMS.json",
        help="with --compare-cueing: a `washout tune --platform PLATFORM` result (repeatable)",
    )
    args = ap.parse_args(sys.argv[1:] if argv is None and __name__ == "__main__" else (argv or []))
    over = {}
    if args.rate_hz is not None:
        over["rate_hz"] = args.rate_hz
    if args.horizon is not None:
        over["horizon_s"] = args.horizon
    if args.solver is not None:
        over["solver"] = args.solver
    cfg = MPCConfig.from_dict(over)
    if args.compare_cueing:
        tuned = dict(t.split("=", 1) for t in args.tuned)
        compare_cueing(
            flights=tuple(args.flights.split(",")),
            platforms=tuple(None if p == "none" else p for p in args.platforms.split(",")),
            algorithms=tuple(args.algorithms.split(",")),
            tuned=tuned,
        )
        return
    if args.compare_solvers:
        dur = args.duration if args.duration != 3600.0 else 300.0
        compare_solvers(flight(dur), cfg)
        return
    plat = None
    if args.platform:
        from washout.platform import get_platform

        plat = get_platform(args.platform)
    if args.worker_steps is not None:
        worker_steps(args.worker_steps, plat)
        return
    report(flight(args.duration), cfg, plat)


if __name__ == "__main__":
    main()
