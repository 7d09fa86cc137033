"""``washout compare``: cueing algorithms side by side on scenarios, as a Markdown table."""

from __future__ import annotations

import argparse


def register(sub) -> None:
    from ..comparison import DEFAULT_ALGORITHMS, DEFAULT_SCENARIOS

    p = sub.add_parser(
        "compare",
        help="compare cueing algorithms on scenarios (Markdown table)",
        description="Run each scenario through the chain with each cueing algorithm and print "
        "the perception errors, the paper's objective and the envelope use.",
    )
    p.add_argument(
        "scenarios",
        nargs="*",
        metavar="SCENARIO",
        help=f"scenario names or .toml files (default: {' '.join(DEFAULT_SCENARIOS)})",
    )
    p.add_argument(
        "--cueing",
        metavar="A,B,...",
        default=",".join(DEFAULT_ALGORITHMS),
        help="algorithms: none, optimal-reduced or any registered cueing algorithm "
        f"(default: {','.join(DEFAULT_ALGORITHMS)})",
    )
    p.add_argument(
        "--platform",
        metavar="NAME",
        help="drive the cabin through this platform model (classical and optimal: the designs sized for it)",
    )
    p.add_argument(
        "--summary",
        action="store_true",
        help="one line per scenario (perception error of each algorithm, envelope use)",
    )
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from ..comparison import DEFAULT_SCENARIOS, compare, comparison_markdown, summary_markdown

    platform = None
    algorithms = [a.strip() for a in args.cueing.split(",") if a.strip()]
    params = {}
    if args.platform:
        from ..cueing.platform_design import resolve_params
        from ..platform import get_platform
        from .run import _progress

        platform = get_platform(args.platform)
        # the classical and optimal washout sized for the platform (as `washout run --platform NAME`)
        params = {a: resolve_params(a, None, platform, notice=_progress) for a in algorithms}
        params = {a: p for a, p in params.items() if p is not None}
    rows = compare(args.scenarios or list(DEFAULT_SCENARIOS), algorithms, platform=platform, params=params)
    print(summary_markdown(rows) if args.summary else comparison_markdown(rows))
    return 0
