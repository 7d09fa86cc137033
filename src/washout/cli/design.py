"""``washout design optimal``: design the LQR optimal washout filter and write its reduced form.

    washout design optimal [--params weights.toml] [--dt S] --out owf.json [--plot DIR]

Solves the Riccati equations of the four channels, forms W(s), reduces every entry to the
paper's 5th-order form and writes the coefficients (the file ``washout run --cueing optimal
--params owf.json`` and the genetic algorithm read). Prints the Riccati residuals and the
reduction errors.
"""
from __future__ import annotations

import argparse
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("design", help="design a cueing filter (optimal washout by LQR)",
                       description="Design the optimal washout filter (LQR) and write its reduced "
                                   "5th-order coefficients as JSON.")
    p.add_argument("algorithm", choices=("optimal",), help="what to design (only 'optimal')")
    p.add_argument("--params", metavar="FILE", help="TOML file of OWF weights ([optimal] table); "
                                                    "default: the documented defaults")
    p.add_argument("--dt", type=float, default=0.01, metavar="S",
                   help="sample interval the filter is checked at and recorded for (default 0.01 s)")
    p.add_argument("--out", required=True, metavar="FILE", help="JSON file to write (e.g. owf.json)")
    p.add_argument("--plot", metavar="DIR", help="also write Bode figures of every W_ij into DIR")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..cueing.optimal import OptimalWashout, OWFConfig, design_owf, load_config
    from ..errors import ConfigError

    if not (args.dt > 0):
        raise ConfigError(f"--dt must be a positive number of seconds, got {args.dt}")
    cfg = load_config(args.params) if args.params else OWFConfig()
    design = design_owf(config=cfg)
    coeffs = design.reduced_coefficients()
    # both discrete forms must build (and be stable) at the requested sample interval
    OptimalWashout.from_design(args.dt, design, "full")
    OptimalWashout.from_reduced(args.dt, coeffs)
    info = dict(coeffs.design)
    info["dt_s"] = args.dt
    info["weights_file"] = str(args.params) if args.params else None
    coeffs = type(coeffs)(coeffs.channels, coeffs.smoothing, info)
    out = Path(args.out)
    coeffs.save(out)
    summary = design.summary()
    print(f"optimal washout filter designed in {summary['design_time_s'] * 1e3:.0f} ms "
          f"(reduction band {cfg.band[0]:g}-{cfg.band[1]:g} rad/s)")
    print(f"{'channel':12s} {'order':>5s} {'Riccati res.':>12s}  worst relative reduction error per W_ij")
    for name, c in summary["channels"].items():
        errs = "  ".join(f"W{i + 1}{j + 1} {100 * e:.2f}%" for i, row in enumerate(c["reduction_error"])
                         for j, e in enumerate(row))
        print(f"{name:12s} {c['order']:5d} {c['riccati_residual']:12.2e}  {errs}")
    print(f"wrote {out}")
    if args.plot:
        from ..report.owf import plot_owf_bode

        for pth in plot_owf_bode(design, args.plot):
            print(f"wrote {pth}")
    return 0
