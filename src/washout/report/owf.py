"""Figures of the optimal washout filter: Bode plots of every W_ij, full LQR filter against its
reduction to the paper's 5th-order form (eq. 18), with the reduction band marked."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..cueing import owf_reduce as red  # noqa: E402

_UNITS_IN = {"fx": "m/s$^2$", "fy": "m/s$^2$", "fz": "m/s$^2$", "p": "rad/s", "q": "rad/s", "r": "rad/s"}
_OUT_NAME = {"x": "$a_x$", "y": "$a_y$", "z": "$a_z$", "roll": "$p_s$", "pitch": "$q_s$", "yaw": "$r_s$"}


def plot_owf_bode(design, out_dir: str | Path, w: np.ndarray | None = None) -> list[Path]:
    """Write one Bode figure per channel, ``owf_<channel>.png``, into ``out_dir``.

    Parameters
    ----------
    design : washout.cueing.optimal.OWFDesign
        A design with its reduced entries (``design_owf(reduce=True)``).
    out_dir : str or Path
        Folder for the figures (created).
    w : ndarray, shape (k,), optional
        Frequencies, rad/s (default 1e-3 to 1e3, 600 points).

    Returns
    -------
    list of Path
        The files written.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    w = np.logspace(-3, 3, 600) if w is None else np.asarray(w, float)
    lo, hi = design.config.band
    paths = []
    for name, ch in design.channels.items():
        m = len(ch.inputs)
        fig, axs = plt.subplots(2 * m, m, figsize=(5.2 * m, 3.1 * 2 * m), squeeze=False, sharex=True)
        for i in range(m):
            for j in range(m):
                full = red._ss_response(ch.entry(i, j), w)
                ax_m, ax_p = axs[2 * i, j], axs[2 * i + 1, j]
                ax_m.loglog(w, np.abs(full), lw=1.8, label="LQR W(s)")
                ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(full))), lw=1.8)
                if ch.reduced:
                    e = ch.reduced[i][j]
                    r = e(1j * w)
                    ax_m.loglog(w, np.abs(r), ls="--", lw=1.3,
                                label=f"reduced, {e.order}th order, s$^{e.origin_zeros}$ kept "
                                      f"(max err {100 * e.error:.2g}%)")
                    ax_p.semilogx(w, np.degrees(np.unwrap(np.angle(r))), ls="--", lw=1.3)
                for ax in (ax_m, ax_p):
                    ax.axvspan(lo, hi, color="0.93", zorder=0)
                    ax.grid(True, which="both", lw=0.3)
                ax_m.set_title(f"W$_{{{i + 1}{j + 1}}}$: {ch.inputs[j]} [{_UNITS_IN[ch.inputs[j]]}] "
                               f"$\\to$ {_OUT_NAME[ch.outputs[i]]}", fontsize=10)
                ax_m.set_ylabel("gain")
                ax_p.set_ylabel("phase [deg]")
                ax_m.legend(fontsize=7, loc="best")
        for j in range(m):
            axs[-1, j].set_xlabel("frequency [rad/s]")
        fig.suptitle(f"optimal washout filter, {name} (shaded: reduction band {lo:g}-{hi:g} rad/s)", fontsize=11)
        fig.tight_layout()
        path = out_dir / f"owf_{name}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        paths.append(path)
    return paths


# ----------------------------------------------------------------------------- comparison
class NoMotion:
    """A cueing algorithm that keeps the cabin at neutral: the reference of "no motion at all"."""

    name = "none"

    def __init__(self, dt: float):
        self.dt = float(dt)

    def reset(self) -> None:
        pass

    def step(self, u):
        from ..motion import CabinState

        z = np.zeros(6)
        return CabinState(z, z.copy(), z.copy())

    def run(self, U, t=None):
        from ..motion import CabinTrajectory

        n = np.asarray(U).shape[0]
        t = self.dt * np.arange(n) if t is None else np.asarray(t, float)
        z = np.zeros((n, 6))
        return CabinTrajectory(t, z, z.copy(), z.copy())

    @property
    def state(self):
        return None

    def with_state(self, state):
        return self

    def params(self) -> dict:
        return {"algorithm": self.name}


def perception_error(metrics) -> float:
    """Threshold-normalised perception error: sqrt(sum over the six axes of (RMSE / threshold)^2).

    The root-sum-square of the per-axis RMS errors, each in units of its perception threshold;
    with threshold-normalised weights it is the perception part of the LQR's own cost.
    """
    p = metrics.perception
    return float(np.sqrt(sum((v["rmse"] / v["threshold"]) ** 2 for v in p.values())))


def compare(scenarios, algorithms=("none", "classical", "optimal", "optimal-reduced"), design=None) -> list[dict]:
    """Run scenarios through the chain with several cueing algorithms; one row per pair.

    Parameters
    ----------
    scenarios : iterable of str
        Scenario names (``washout.scenarios.make_trace``).
    algorithms : iterable of str
        'none' (cabin held at neutral), 'classical', 'optimal' (full LQR filter, default
        weights) and 'optimal-reduced' (its 5th-order reduction).
    design : OWFDesign, optional
        The OWF design to use (default: ``design_owf()``).

    Returns
    -------
    list of dict
        Per row: scenario, algorithm, perception (RMSE, correlation per axis), the
        threshold-normalised perception error, the paper's objective, platform usage (largest
        |displacement| per DoF), whether the envelope held and the largest fraction of any
        envelope limit (displacement, velocity or acceleration, any DoF) that was used.
    """
    from ..cueing import ClassicalWashout
    from ..cueing.optimal import OptimalWashout, design_owf
    from ..pipeline import run_chain
    from ..platform.limits import default_limits
    from ..scenarios import make_trace

    design = design if design is not None else design_owf()
    rows = []
    for name in scenarios:
        tr = make_trace(name)
        for alg in algorithms:
            if alg == "none":
                cue = NoMotion(tr.dt)
            elif alg == "classical":
                cue = ClassicalWashout(tr.dt)
            elif alg == "optimal":
                cue = OptimalWashout.from_design(tr.dt, design, "full")
            elif alg == "optimal-reduced":
                cue = OptimalWashout.from_design(tr.dt, design, "reduced")
            else:
                from ..errors import ConfigError

                raise ConfigError(f"unknown algorithm '{alg}' for the comparison")
            res = run_chain(tr, cue)
            m = res.metrics
            lim = default_limits()
            cab = res.achieved
            frac = max(float(np.max(np.abs(cab.pose) / lim.half_range)),
                       float(np.max(np.abs(cab.vel) / lim.vel_max)),
                       float(np.max(np.abs(cab.acc) / lim.acc_max)))
            rows.append({
                "scenario": name, "algorithm": alg,
                "rmse": {a: v["rmse"] for a, v in m.perception.items()},
                "correlation": {a: v["correlation"] for a, v in m.perception.items()},
                "perception_error": perception_error(m),
                "objective": m.objective,
                "usage": {d: v["max_abs"] for d, v in m.platform.items()},
                "envelope_ok": m.envelope_ok,
                "envelope_fraction": frac,
            })
    return rows


def comparison_markdown(rows: list[dict]) -> str:
    """The comparison rows as a Markdown table (RMSE in m/s^2 and deg/s, usage in m and deg)."""
    from ..units import DEG

    head = ("| scenario | cueing | E (thr.) | objective | RMSE fx / fy / fz [m/s^2] | RMSE p / q / r [deg/s] "
            "| corr fx / fy / p / q | max x / y / z [m] | max roll / pitch / yaw [deg] | envelope |")
    sep = "|" + " --- |" * 10
    out = [head, sep]

    def c(v):
        return "-" if v is None or not np.isfinite(v) else f"{v:.2f}"

    for r in rows:
        e, k, u = r["rmse"], r["correlation"], r["usage"]
        out.append(
            f"| {r['scenario']} | {r['algorithm']} | {r['perception_error']:.2f} | {r['objective']:.1f} "
            f"| {e['fx']:.3f} / {e['fy']:.3f} / {e['fz']:.3f} "
            f"| {e['p'] / DEG:.2f} / {e['q'] / DEG:.2f} / {e['r'] / DEG:.2f} "
            f"| {c(k['fx'])} / {c(k['fy'])} / {c(k['p'])} / {c(k['q'])} "
            f"| {u['x']:.2f} / {u['y']:.2f} / {u['z']:.2f} "
            f"| {u['roll'] / DEG:.1f} / {u['pitch'] / DEG:.1f} / {u['yaw'] / DEG:.1f} "
            f"| {'ok' if r['envelope_ok'] else 'EXCEEDED'} |")
    return "\n".join(out)


def summary_markdown(rows: list[dict]) -> str:
    """One line per scenario: perception error E of each algorithm, and the envelope use."""
    algs = list(dict.fromkeys(r["algorithm"] for r in rows))
    by = {(r["scenario"], r["algorithm"]): r for r in rows}
    scen = list(dict.fromkeys(r["scenario"] for r in rows))
    head = "| scenario | " + " | ".join(f"E {a}" for a in algs) + " | " + \
        " | ".join(f"envelope used, {a}" for a in algs if a != "none") + " |"
    out = [head, "|" + " --- |" * (1 + len(algs) + len([a for a in algs if a != "none"]))]
    for sname in scen:
        cells = [f"{by[(sname, a)]['perception_error']:.3f}" for a in algs]
        use = []
        for a in algs:
            if a != "none":
                r = by[(sname, a)]
                use.append(f"{100 * r['envelope_fraction']:.0f} %" + ("" if r["envelope_ok"] else " EXCEEDED"))
        out.append(f"| {sname} | " + " | ".join(cells) + " | " + " | ".join(use) + " |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    """``python -m washout.report.owf [--summary] [SCENARIO ...]``: print the comparison (Markdown).

    Default scenarios: cruise, turn, doublet. ``--summary``: one line per scenario (perception
    error of each algorithm and the share of the envelope used) instead of the full table.
    """
    import sys

    args = list(argv if argv is not None else sys.argv[1:])
    summary = "--summary" in args
    names = [a for a in args if a != "--summary"] or ["cruise", "turn", "doublet"]
    rows = compare(names)
    print(summary_markdown(rows) if summary else comparison_markdown(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
