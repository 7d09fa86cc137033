"""``washout bound``: the offline optimum of a flight through a platform, judged like ``run``."""

from __future__ import annotations

import argparse
import time

from .run import _progress, add_chain_args, add_input_args


def register(sub) -> None:
    p = sub.add_parser(
        "bound",
        help="the best motion any cueing could give a flight known in advance (offline optimum)",
        description="Solve for the cabin motion that best reproduces the whole flight, knowing "
        "all of it, inside the platform's envelope (and its actuator limits), then judge it "
        "exactly as 'washout run' judges a cueing algorithm: the same files, figures and "
        "metrics. An upper estimate of the fidelity any algorithm can reach (docs/fidelity.md).",
    )
    add_input_args(p)
    p.add_argument(
        "--params",
        metavar="FILE",
        help="TOML with an [offline] table: step, gain, weights (6 numbers or a table by axis), "
        "margin, free_offset, iterations, joint_constraints, joint_margin, end (neutral | rest)",
    )
    add_chain_args(p, out_default="out/bound")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..evaluation.bound import OfflineConfig, load_config, offline_optimum
    from ..perception.vestibular import get_model
    from ..pipeline import Pipeline
    from .run import chain_setup, write_results

    t0 = time.perf_counter()
    cfg = load_config(args.params) if args.params else OfflineConfig()
    folder, trace, label, platform, scaling, limits = chain_setup(args, args.params)
    pipe = Pipeline(
        trace.dt,
        None,
        scaling=scaling,
        vestibular=get_model(args.vestibular),
        platform=platform,
        limits=limits,
    )
    prep = pipe.prepare(trace)
    _progress(
        f"[2/4] offline optimum ({prep.trace.n} samples, step {cfg.step:g} s, {cfg.iterations} programmes)"
        + (f" through {args.platform}" if platform else "")
    )
    opt = offline_optimum(prep.u_scaled, prep.trace.dt, pipe.limits, pipe.vestibular, cfg, platform=platform)
    _progress(f"      solver: {opt.status}; last tilt change {opt.change:.2g} rad")
    res = pipe.judge(prep, opt.cabin)
    params = {
        **cfg.to_dict(),
        "iterations_done": opt.iterations,
        "last_change_rad": opt.change,
        "solver_status": opt.status,
        "joint_constraints_applied": opt.joint_constraints,
    }
    write_results(args, folder, res, pipe, label, "offline-optimum", params, scaling, t0)
    return 0
