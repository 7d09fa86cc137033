"""Platform-aware sizing of the cueing designs (issue 13, item 1): use the workspace of the platform.

The default weights and parameters were chosen against the placeholder envelope
(``washout.platform.limits.default_limits()``). For a real platform the design is sized to its
own envelope (``platform.envelope()``) in two steps:

1. **Bryson rescale** (optimal washout only): every platform-state and control weight is a
   1 / limit^2 weight of the placeholder, so it is multiplied by (placeholder limit / platform
   limit)^2 of the DoF it weighs: displacement and its integral by the position range, velocity
   by the speed limit, cabin acceleration by the acceleration limit, tilt and yaw angle by the
   angle range, angular-rate inputs by the angular speed limit.
2. **Sizing** on training flights: one factor k per group scales it (the optimal washout's
   r_* weights per channel, the classical washout's high-pass frequencies per DoF; the groups
   are decoupled, so all are bisected at once in log k) so that the group's largest envelope use
   over the flights (position, velocity and acceleration of its DoFs against the envelope, as
   the cueing commands them) is ``target`` (default 0.75: inside the issue's 60-90 % of the
   binding limit). A group whose boldest factor stays below target keeps it (a DoF the flights
   barely move: classical 4x lower frequencies, optimal 10x lighter weights than the Bryson
   rescale, for cueing inputs the size of the default scaling's (a weaker scaling lowers the
   optimal floor with the square of its inputs' size: :func:`factor_floor`); bolder designs,
   sized on coordinated flights, ran away under held inputs those flights lack, such as a
   sustained side force); a group that
   cannot get under target even at the most conservative factor is reported above target.

The result records the factor, the use per flight and the binding limit. The envelope is the
platform's combined-motion box (``Platform.envelope()``); drive the result through the platform
(``washout run --platform NAME``) to count safety interventions.

The classical washout also gets a gain per DoF on its high-pass input (:func:`size_classical`).
The optimal washout's platform design (:func:`platform_optimal`, what ``washout run --platform
NAME --cueing optimal`` runs) adds three choices made on the training flights
(:data:`TRAINING`): the input model fitted to their spectrum (:func:`choose_input_model`), the
tilt trade-off of each pair (:func:`choose_tilt_tradeoff`) and the heave input gain
(:func:`size_optimal_heave`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ConfigError

if TYPE_CHECKING:
    from .classical import ClassicalConfig
    from .optimal import OWFConfig, OWFDesign

__all__ = [
    "envelope_use",
    "SizingResult",
    "size_optimal",
    "size_classical",
    "classical_toml",
    "DOFS",
    "TRAINING",
    "training_traces",
]

DOFS = ("x", "y", "z", "roll", "pitch", "yaw")

#: the training flights of a platform design: the library's cruise, turn and doublet, a
#: turbulence encounter flown with three other seeds than the library's turbulence flight (11-13; that
#: flight, seed 6, is held out with takeoff and landing), and the synthetic surge step and
#: coordinated turn (a sustained surge and a held bank the library's training flights lack)
TRAINING = (
    "cruise",
    "turn",
    "doublet",
    "turbulence@11",
    "turbulence@12",
    "turbulence@13",
    "surge_step",
    "coordinated_turn",
)


def training_traces(specs: Iterable[str]) -> list:
    """The traces of training-flight specs: a scenario name (or .toml), or ``NAME@SEED`` for a
    JSBSim scenario flown with another turbulence seed. Each trace is named by its spec."""
    from ..scenarios import make_trace

    out = []
    for spec in specs:
        name, sep, seed = str(spec).rpartition("@")
        if not sep:
            name, seed = str(spec), ""
        if seed and not seed.isdigit():
            raise ConfigError(f"training flight {spec!r}: the seed after '@' must be a whole number")
        tr = make_trace(name, seed=int(seed) if seed else None)
        out.append(replace(tr, name=str(spec)))
    return out


def _ranges(env):
    pos = np.minimum(np.abs(np.asarray(env.pose_min, float)), np.abs(np.asarray(env.pose_max, float)))
    return pos, np.asarray(env.vel_max, float), np.asarray(env.acc_max, float)


def envelope_use(traj, env) -> tuple[float, str]:
    """Largest use of the envelope by a cabin trajectory.

    Parameters
    ----------
    traj : CabinTrajectory
        pose, vel, acc of shape (n, 6).
    env : PlatformLimits
        pose_min, pose_max, vel_max, acc_max (6,).

    Returns
    -------
    use : float
        max over DoFs and samples of |pose| / range (the nearer side), |vel| / vel_max and
        |acc| / acc_max.
    binding : str
        Which limit, e.g. 'z position' or 'pitch velocity'.
    """
    pos, vel, acc = _ranges(env)
    best, where = -1.0, ""
    for arr, lim, kind in (
        (traj.pose, pos, "position"),
        (traj.vel, vel, "velocity"),
        (traj.acc, acc, "acceleration"),
    ):
        u = np.max(np.abs(np.asarray(arr, float)), axis=0) / lim
        i = int(np.argmax(u))
        if u[i] > best:
            best, where = float(u[i]), f"{DOFS[i]} {kind}"
    return best, where


@dataclass(frozen=True, eq=False)
class SizingResult:
    """Result of :func:`size_optimal` / :func:`size_classical`.

    Attributes
    ----------
    config : OWFConfig or ClassicalConfig
        The sized configuration.
    factor : mapping of str to float
        The factor k of step 2 per sizing group (optimal: per channel, on its r_* weights;
        classical: per DoF, on its high-pass frequencies).
    use : mapping of str to float
        Largest envelope use per training flight.
    binding : mapping of str to str
        The binding limit per flight.
    target : float
        The use aimed at.
    design : OWFDesign or None
        The optimal washout design of ``config`` (None for the classical washout).
    """

    config: OWFConfig | ClassicalConfig
    factor: Mapping[str, float]
    use: Mapping
    binding: Mapping
    target: float
    design: OWFDesign | None = None

    def to_dict(self) -> dict:
        return {
            "factor": dict(self.factor),
            "target_use": self.target,
            "use": dict(self.use),
            "binding": dict(self.binding),
            "config": self.config.to_dict(),
        }


def _check(traces, target):
    traces = list(traces)
    if not traces:
        raise ConfigError("sizing needs at least one training flight")
    if not (isinstance(target, (int, float)) and 0 < target <= 1):
        raise ConfigError(f"sizing target use must be in (0, 1], got {target!r}")
    return traces


def per_dof_use(traj, env, kinds: tuple = ("pose", "vel", "acc")) -> np.ndarray:
    """Largest use per DoF (6,): max of |pose| / range, |vel| / vel_max, |acc| / acc_max (those
    of ``kinds``)."""
    pos, vel, acc = _ranges(env)
    lims = {"pose": pos, "vel": vel, "acc": acc}
    return np.max(
        np.vstack([np.max(np.abs(np.asarray(getattr(traj, k), float)), axis=0) / lims[k] for k in kinds]),
        axis=0,
    )


def _bisect_groups(evaluate, groups, target, lo, hi, iters=14):
    """Bisection in log k for every group at once (``lo``: one boldest factor, or one per group).

    ``evaluate(k)`` (k: one factor per group) returns the use per DoF (6,), decreasing in each
    group's own factor; group g owns the DoFs ``groups[g]``. Returns the factors at which every
    group's use is at most ``target`` (``hi`` if even that is not enough: reported, not hidden).
    """
    ng = len(groups)
    llo = np.log(np.broadcast_to(np.asarray(lo, float), (ng,))).copy()
    lhi = np.full(ng, math.log(hi))
    u_lo = evaluate(np.exp(llo))
    done = np.array([np.max(u_lo[list(g)]) <= target for g in groups])  # even the boldest fits
    for _ in range(iters):
        mid = 0.5 * (llo + lhi)
        k = np.where(done, np.exp(llo), np.exp(mid))
        u = evaluate(k)
        for gi, g in enumerate(groups):
            if done[gi]:
                continue
            if np.max(u[list(g)]) > target:
                llo[gi] = mid[gi]
            else:
                lhi[gi] = mid[gi]
    return np.where(done, np.exp(llo), np.exp(lhi))


# ----------------------------------------------------------------------------- optimal washout
_PAIR_DOFS = {"surge_pitch": (0, 4), "sway_roll": (1, 3)}


def bryson_rescale(cfg, env, reference=None):
    """Platform-state and control weights of ``cfg`` moved from ``reference`` (default: the
    placeholder envelope) to ``env`` by (reference limit / platform limit)^2 per DoF."""
    from ..platform.limits import default_limits

    ref = reference if reference is not None else default_limits()
    pr, vr, ar = _ranges(ref)
    pp, vp, ap = _ranges(env)
    sp, sv, sa = (pr / pp) ** 2, (vr / vp) ** 2, (ar / ap) ** 2
    out = {}
    for name, (t, r) in _PAIR_DOFS.items():
        w = getattr(cfg, name)
        out[name] = replace(
            w,
            r_int=w.r_int * sp[t],
            r_pos=w.r_pos * sp[t],
            r_vel=w.r_vel * sv[t],
            r_acc=w.r_acc * sa[t],
            r_tilt=w.r_tilt * sp[r],
            r_rate=w.r_rate * sv[r],
        )
    h = cfg.heave
    out["heave"] = replace(
        h, r_int=h.r_int * sp[2], r_pos=h.r_pos * sp[2], r_vel=h.r_vel * sv[2], r_acc=h.r_acc * sa[2]
    )
    y = cfg.yaw
    out["yaw"] = replace(y, r_int=y.r_int * sp[5], r_angle=y.r_angle * sp[5], r_rate=y.r_rate * sv[5])
    return replace(cfg, **out)


_CHANNEL_GROUPS = {"surge_pitch": (0, 4), "sway_roll": (1, 3), "heave": (2,), "yaw": (5,)}


def _scale_r(cfg, k):
    """Every r_* weight of channel c multiplied by k[c] (k: one factor per channel, in
    :data:`_CHANNEL_GROUPS` order)."""
    out = {}
    for kc, name in zip(np.atleast_1d(k) * np.ones(len(_CHANNEL_GROUPS)), _CHANNEL_GROUPS):
        w = getattr(cfg, name)
        out[name] = replace(w, **{f: getattr(w, f) * float(kc) for f in w.to_dict() if f.startswith("r_")})
    return replace(cfg, **out)


#: issue 13's correlation targets, the reference of the tilt trade-off choice
TARGETS = {"fx": 0.90, "fy": 0.85, "fz": 0.60, "p": 0.50, "q": 0.60, "r": 0.90}
#: multipliers of the pairs' canal-error weight q_w tried by :func:`choose_tilt_tradeoff`
Q_W_GRID = (1.0, 1.5, 2.0, 3.0, 5.0, 8.0)
#: an axis counts in the trade-off score when the aircraft pilot's sensed signal varies by at
#: least this fraction of its threshold (the tuning objective's default active_fraction)
ACTIVE_FRACTION = 0.1
_PAIR_AXES = {"surge_pitch": ("fx", "q"), "sway_roll": ("fy", "p")}


@dataclass(frozen=True, eq=False)
class TradeoffChoice:
    """The tilt trade-off chosen per pair by :func:`choose_tilt_tradeoff`.

    Attributes
    ----------
    multiplier : mapping of str to float
        The chosen q_w multiplier per pair.
    table : mapping of str to list of dict
        Per pair and multiplier: the mean correlation of the specific-force axis and of the rate
        axis over the training flights where both are active, and the score (mean over those
        flights of the worse of the two margins against :data:`TARGETS`).
    """

    multiplier: Mapping[str, float]
    table: Mapping[str, list]

    def to_dict(self) -> dict:
        return {"q_w_multiplier": dict(self.multiplier), "table": {k: list(v) for k, v in self.table.items()}}


def choose_tilt_tradeoff(
    env, traces: Iterable, config=None, *, scaling=None, grid: tuple = Q_W_GRID, vestibular=None
) -> TradeoffChoice:
    """Choose, per translation/tilt pair, how much of the sustained specific-force cue to trade
    for the rate cue (issue 13 item 5), on training flights.

    The canal-error weight ``q_w`` of each pair (the weight on the sensed pitch or roll rate
    error) is multiplied by each value of ``grid``; a larger weight holds the tilt (and the false
    rate cue it makes) down, at the price of less sustained surge or sway. Each candidate is the
    Bryson-rescaled design (:func:`bryson_rescale`, not yet sized) run on the training flights;
    the score of a multiplier is the mean, over the flights on which both axes of the pair are
    active (aircraft-side sensed std at least :data:`ACTIVE_FRACTION` of the threshold, as in the
    tuning objective), of the worse of the two
    correlation margins against :data:`TARGETS` (fx and q for surge/pitch, fy and p for
    sway/roll). The best score wins (the smaller multiplier on a tie); the pairs are decoupled,
    so both are chosen from the same runs. Correlation does not depend on the cue's size, so the
    choice holds for the sized design up to the shape change of the sizing factor.
    """
    from ..perception.vestibular import AXES, get_model
    from ..pipeline import Pipeline
    from ..scaling import Scaling
    from .optimal import OptimalWashout, OWFConfig, design_owf

    traces = _check(traces, 0.5)
    scaling = scaling if scaling is not None else Scaling()
    base = bryson_rescale(config if config is not None else OWFConfig(), env)
    ves = vestibular if vestibular is not None else get_model(base.vestibular)
    th = np.asarray(ves.thresholds, float)
    preps = []
    for tr in traces:
        pipe = Pipeline(tr.dt, None, scaling=scaling, vestibular=ves)
        preps.append((tr, pipe, pipe.prepare(tr)))
    rows: dict = {name: [] for name in _PAIR_AXES}
    for m in grid:
        cfg = replace(
            base,
            **{
                name: replace(getattr(base, name), q_w=getattr(base, name).q_w * float(m))
                for name in _PAIR_AXES
            },
        )
        d = design_owf(ves, cfg, reduce=False)
        cors = []
        for tr, pipe, prep in preps:
            cue = OptimalWashout.from_design(tr.dt, d, "full")
            cue.reset(prep.u_scaled[0])
            _, _, sim = pipe.sense_cabin(cue.run(prep.u_scaled, prep.trace.t))
            ac = prep.sensed_aircraft
            c: dict[str, float] = {}  # nan: the axis is not active on this flight
            for k, ax in enumerate(AXES):
                sa, ss = np.std(ac[:, k]), np.std(sim[:, k])
                if sa < ACTIVE_FRACTION * th[k]:
                    c[ax] = math.nan
                else:
                    c[ax] = float(np.corrcoef(ac[:, k], sim[:, k])[0, 1]) if ss > 0 else 0.0
            cors.append(c)
        for name, (fa, wa) in _PAIR_AXES.items():
            both = [c for c in cors if math.isfinite(c[fa]) and math.isfinite(c[wa])]
            if both:
                score = float(np.mean([min(c[fa] - TARGETS[fa], c[wa] - TARGETS[wa]) for c in both]))
                mf, mw = float(np.mean([c[fa] for c in both])), float(np.mean([c[wa] for c in both]))
            else:
                score, mf, mw = -math.inf, math.nan, math.nan
            rows[name].append(
                {"q_w_multiplier": float(m), fa: mf, wa: mw, "score": score, "flights": len(both)}
            )
    choice = {}
    for name, r in rows.items():
        best = max(range(len(r)), key=lambda i: (r[i]["score"], -r[i]["q_w_multiplier"]))
        choice[name] = r[best]["q_w_multiplier"] if math.isfinite(r[best]["score"]) else 1.0
    return TradeoffChoice(MappingProxyType(choice), MappingProxyType(rows))


#: heave input gains tried by :func:`size_optimal_heave`
HEAVE_GAIN_GRID = (1.0, 0.5, 0.25)
#: a smaller heave gain must raise the training flights' mean fz correlation by more than this
HEAVE_GAIN_MARGIN = 0.02


def _sensed_correlations(design, traces, scaling, ves) -> list[dict]:
    """Per training flight, the correlation per active axis (nan: inactive) of the full filter."""
    from ..perception.vestibular import AXES
    from ..pipeline import Pipeline
    from .optimal import OptimalWashout

    th = np.asarray(ves.thresholds, float)
    out = []
    for tr in traces:
        pipe = Pipeline(tr.dt, None, scaling=scaling, vestibular=ves)
        prep = pipe.prepare(tr)
        cue = OptimalWashout.from_design(tr.dt, design, "full")
        cue.reset(prep.u_scaled[0])
        _, _, sim = pipe.sense_cabin(cue.run(prep.u_scaled, prep.trace.t))
        ac = prep.sensed_aircraft
        c: dict[str, float] = {}
        for k, ax in enumerate(AXES):
            if np.std(ac[:, k]) < ACTIVE_FRACTION * th[k]:
                c[ax] = math.nan
            else:
                c[ax] = float(np.corrcoef(ac[:, k], sim[:, k])[0, 1]) if np.std(sim[:, k]) > 0 else 0.0
        out.append(c)
    return out


def size_optimal_heave(
    env, traces: Iterable, config=None, *, target: float = 0.75, scaling=None, grid: tuple = HEAVE_GAIN_GRID
) -> tuple[SizingResult, list]:
    """:func:`size_optimal` for each heave input gain of ``grid`` (``HeaveWeights.gain``), keeping
    the one with the best mean fz correlation on the training flights (a smaller gain only when
    it gains more than :data:`HEAVE_GAIN_MARGIN`).

    A platform with little heave travel sizes the heave weights to a shape that washes out
    fast; a lower gain leaves room for a bolder shape, which passes more of the slow heave (a
    higher correlation) in a smaller cue. Returns the chosen result and the table (gain, heave
    sizing factor, mean fz correlation, mean sensed fz std of the simulator pilot).
    """
    from ..perception.vestibular import get_model
    from ..scaling import Scaling
    from .optimal import OWFConfig

    traces = _check(traces, target)
    scaling = scaling if scaling is not None else Scaling()
    base = config if config is not None else OWFConfig()
    ves = get_model(base.vestibular)
    table, best = [], None
    for gain in grid:
        cfg = replace(base, heave=replace(base.heave, gain=float(gain)))
        res = size_optimal(env, traces, cfg, target=target, scaling=scaling)
        cors = [
            c["fz"] for c in _sensed_correlations(res.design, traces, scaling, ves) if math.isfinite(c["fz"])
        ]
        score = float(np.mean(cors)) if cors else -math.inf
        table.append({"gain": float(gain), "heave_factor": float(res.factor["heave"]), "fz": score})
        if best is None or score > best[0] + HEAVE_GAIN_MARGIN:
            best = (score, res)
    assert best is not None
    return best[1], table


def choose_input_model(env, traces: Iterable, config=None, *, scaling=None) -> tuple:
    """The input model fitted to the training flights (issue 13 item 4), kept when it helps.

    :func:`washout.cueing.input_model.fit_input_model` fits the LQR's input-shaping break
    frequencies per channel to the training flights' spectrum; the fitted model replaces the
    configured one when the Bryson-rescaled design with it has the higher mean correlation over
    the six axes on those flights (mean per axis over the flights where the axis is active).
    Returns (config, info) with the fitted breaks and both means.
    """
    from ..perception.vestibular import AXES, get_model
    from ..scaling import Scaling
    from .input_model import fit_input_model
    from .optimal import OWFConfig, design_owf

    traces = _check(traces, 0.5)
    scaling = scaling if scaling is not None else Scaling()
    base = config if config is not None else OWFConfig()
    fit = fit_input_model(traces)
    fitted = OWFConfig.from_dict(fit.as_config(), base)
    ves = get_model(base.vestibular)

    def mean_corr(cfg) -> float:
        cors = _sensed_correlations(
            design_owf(ves, bryson_rescale(cfg, env), reduce=False), traces, scaling, ves
        )
        per = [[c[a] for c in cors if math.isfinite(c[a])] for a in AXES]
        return float(np.mean([np.mean(v) for v in per if v]))

    before, after = mean_corr(base), mean_corr(fitted)
    info = {
        "gamma": {k: v for k, v in fit.gamma.items()},
        "mean_correlation_configured": before,
        "mean_correlation_fitted": after,
        "adopted": bool(after > before),
    }
    return (fitted if after > before else base), info


def platform_optimal(
    env,
    traces: Iterable,
    config=None,
    *,
    target: float = 0.75,
    input_model: bool = True,
    tradeoff: bool = True,
    scaling=None,
) -> tuple[SizingResult, dict]:
    """The optimal washout designed for a platform on training flights: the input model
    (:func:`choose_input_model`), the tilt trade-off (:func:`choose_tilt_tradeoff`), then the
    sizing with the heave gain (:func:`size_optimal_heave`), all with the cueing input scaled by
    ``scaling`` (default: the default scaling). Returns the sized result and what each step
    chose (``input_model``, ``tilt_tradeoff_choice``, ``heave_gain_choice``)."""
    from .optimal import OWFConfig

    traces = _check(traces, target)
    cfg = config if config is not None else OWFConfig()
    info: dict = {"input_model": None, "tilt_tradeoff_choice": None}
    if input_model:
        cfg, info["input_model"] = choose_input_model(env, traces, cfg, scaling=scaling)
    if tradeoff:
        choice = choose_tilt_tradeoff(env, traces, cfg, scaling=scaling)
        cfg = apply_tradeoff(cfg, choice)
        info["tilt_tradeoff_choice"] = choice.to_dict()
    sized, info["heave_gain_choice"] = size_optimal_heave(env, traces, cfg, target=target, scaling=scaling)
    return sized, info


def apply_tradeoff(config, choice: TradeoffChoice):
    """``config`` with each pair's q_w multiplied by the chosen multiplier."""
    return replace(
        config,
        **{
            name: replace(getattr(config, name), q_w=getattr(config, name).q_w * float(m))
            for name, m in choice.multiplier.items()
        },
    )


#: boldest and most conservative factor of the optimal washout's sizing on the r_* weights, for
#: cueing inputs the size of the default scaling's (module docstring; :func:`factor_floor`)
OPTIMAL_FACTOR_RANGE = (0.1, 1e5)


def factor_floor(traces: Iterable, scaling) -> np.ndarray:
    """The boldest sizing factor per channel (:data:`_CHANNEL_GROUPS` order) for ``scaling``.

    :data:`OPTIMAL_FACTOR_RANGE`'s 0.1 holds for inputs the size of the default scaling's. A
    weaker scaling (e.g. ``cue_gain``) makes the same filter move the cabin less, so the sizing
    needs lighter weights to use the same envelope: the floor is lowered by the square of the
    ratio rho of the RMS of the scaled inputs to the default scaling's over ``traces`` (the
    largest ratio among the channel's inputs the flights move; rho capped at 1, so a stronger
    scaling keeps 0.1; a channel the flights never move keeps 0.1).
    An LQR whose input is scaled by rho and whose control weights by rho^2 moves the cabin by
    the same amount for the same shape, so the floor stands for the same boldness.
    """
    from ..scaling import Scaling
    from .base import cueing_input

    ref = Scaling()
    num = np.zeros(6)
    den = np.zeros(6)
    for tr in traces:
        u = cueing_input(tr.f, tr.w)
        num += np.sum(scaling(u) ** 2, axis=0)
        den += np.sum(ref(u) ** 2, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = np.sqrt(num / den)  # nan where the flights never move an input: it says nothing
    out = []
    for dofs in _CHANNEL_GROUPS.values():
        # a channel's DoF indices are its input columns (x/fx 0, y/fy 1, z/fz 2, roll/p 3, ...)
        r = rho[list(dofs)]
        r = r[np.isfinite(r)]
        out.append(OPTIMAL_FACTOR_RANGE[0] * (max(min(1.0, float(r.max())), 1e-6) ** 2 if r.size else 1.0))
    return np.array(out)


def size_optimal(
    env, traces: Iterable, config=None, *, target: float = 0.75, scaling=None, iters: int = 14
) -> SizingResult:
    """Size the optimal washout's weights to an envelope on training flights (module docstring).

    Parameters
    ----------
    env : PlatformLimits
        The platform's envelope (``platform.envelope()``).
    traces : iterable of Trace
        Training flights (not the ones the result is judged on).
    config : OWFConfig, optional
        Starting weights (default: the documented defaults).
    target : float
        Largest envelope use to aim at, in (0, 1].
    scaling : Scaling, optional
        Scaling of the cueing input (default: the default scaling).
    iters : int
        Bisection steps (each one design and one run per flight); 14 resolve k to 1 %.

    Returns
    -------
    SizingResult
    """
    from ..scaling import Scaling
    from .base import cueing_input
    from .optimal import OptimalWashout, OWFConfig, design_owf

    traces = _check(traces, target)
    scaling = scaling if scaling is not None else Scaling()
    base = bryson_rescale(config if config is not None else OWFConfig(), env)
    inputs = [(tr, scaling(cueing_input(tr.f, tr.w))) for tr in traces]
    runs = {}

    def run(k):
        key = tuple(np.round(np.log(k), 12))
        if key not in runs:
            d = design_owf(config=_scale_r(base, k), reduce=False)
            res = []
            for tr, U in inputs:
                owf = OptimalWashout.from_design(tr.dt, d, "full")
                owf.reset(U[0])
                traj = owf.run(U, tr.t)
                res.append((per_dof_use(traj, env), envelope_use(traj, env)))
            runs[key] = res
        return runs[key]

    groups = list(_CHANNEL_GROUPS.values())
    k = _bisect_groups(
        lambda k: np.max([u for u, _ in run(k)], axis=0),
        groups,
        target,
        factor_floor(traces, scaling),
        OPTIMAL_FACTOR_RANGE[1],
        iters=iters,
    )
    cfg = _scale_r(base, k)
    res = run(k)
    names = [str(getattr(tr, "name", f"trace{i}")) for i, (tr, _) in enumerate(inputs)]
    factors = MappingProxyType({c: float(x) for c, x in zip(_CHANNEL_GROUPS, k)})
    return SizingResult(
        cfg,
        factors,
        MappingProxyType({n: e[0] for n, (_, e) in zip(names, res)}),
        MappingProxyType({n: e[1] for n, (_, e) in zip(names, res)}),
        float(target),
        design_owf(config=cfg),
    )


# ----------------------------------------------------------------------------- classical washout
#: share of the target use of roll and pitch the sustained tilt may take (the rest is left to the
#: rotational high-pass riding on it)
TILT_SHARE = 0.6


def size_classical(
    env, traces: Iterable, config=None, *, target: float = 0.75, scaling=None, iters: int = 10
) -> SizingResult:
    """Size the classical washout to an envelope on training flights.

    Per DoF two knobs: a factor k in [0.25, 20] on its high-pass frequencies (translational
    ``hp_omega`` and ``hp_break`` of x, y, z; rotational ``rot_omega`` of roll, pitch, yaw;
    displacement falls roughly as 1/k^2, velocity as 1/k) and a gain in (0, 1] on the high-pass
    input (``hp_gain``, ``rot_gain``: a high-pass passes fast motion unchanged, so only a gain
    keeps the onset acceleration inside the limit). In four steps:

    1. the tilt coordination is bounded to the platform: ``tilt_max`` at most
       :data:`TILT_SHARE` x ``target`` of the roll and pitch range, its rate and acceleration
       limits at most that share of the angular speed and acceleration limits;
    2. k is bisected per DoF (gain 1) so that position and velocity use are ``target``;
    3. the gain is lowered where the total use (position, velocity, acceleration) at that k is
       still above ``target`` (fixed-point, the tilt part is not scaled by it);
    4. k is bisected again with those gains (a lower gain leaves room for less washout), and
       the gains are checked once more.

    The result's ``factor`` holds ``k_<dof>`` and ``gain_<dof>`` per DoF.
    """
    from ..scaling import Scaling
    from .base import cueing_input
    from .classical import ClassicalConfig, ClassicalWashout

    traces = _check(traces, target)
    scaling = scaling if scaling is not None else Scaling()
    base = config if config is not None else ClassicalConfig()
    pos, vel, acc = _ranges(env)
    share = TILT_SHARE * target
    base = replace(
        base,
        tilt_max=float(min(base.tilt_max, share * min(pos[3], pos[4]))),
        tilt_rate_limit=float(min(base.tilt_rate_limit, share * min(vel[3], vel[4]))),
        tilt_acc_limit=float(min(base.tilt_acc_limit, share * min(acc[3], acc[4]))),
    )
    inputs = [(tr, scaling(cueing_input(tr.f, tr.w))) for tr in traces]

    def cfg_of(k, gain):
        k = np.asarray(k, float) * np.ones(6)
        gain = np.asarray(gain, float) * np.ones(6)
        return replace(
            base,
            hp_omega=tuple(w * f for w, f in zip(base.hp_omega, k[:3])),
            hp_break=tuple(w * f for w, f in zip(base.hp_break, k[:3])),
            rot_omega=tuple(w * f for w, f in zip(base.rot_omega, k[3:])),
            hp_gain=tuple(float(a * b) for a, b in zip(base.hp_gain, gain[:3])),
            rot_gain=tuple(float(a * b) for a, b in zip(base.rot_gain, gain[3:])),
        )

    runs: dict = {}

    def run(k, gain):
        key = tuple(np.round(np.log(np.concatenate([k * np.ones(6), gain * np.ones(6)])), 12))
        if key not in runs:
            c = cfg_of(k, gain)
            res = []
            for tr, U in inputs:
                cw = ClassicalWashout(tr.dt, c)
                cw.reset(U[0])
                traj = cw.run(U, tr.t)
                res.append((per_dof_use(traj, env), per_dof_use(traj, env, kinds=("pose", "vel"))))
            runs[key] = res
        return runs[key]

    def use(k, gain, which=0):
        return np.max([r[which] for r in run(k, gain)], axis=0)

    groups = [(i,) for i in range(6)]
    gain = np.ones(6)
    k = _bisect_groups(lambda k: use(k, gain, 1), groups, target, 0.25, 20.0, iters=iters)
    gain = _fit_gain(lambda g: use(k, g), gain, target)
    k = _bisect_groups(lambda k: use(k, gain), groups, target, 0.25, 20.0, iters=iters)
    gain = _fit_gain(lambda g: use(k, g), gain, target)
    names = [str(getattr(tr, "name", f"trace{i}")) for i, (tr, _) in enumerate(inputs)]
    cfg = cfg_of(k, gain)
    trajs = []
    for tr, U in inputs:
        cw = ClassicalWashout(tr.dt, cfg)
        cw.reset(U[0])
        trajs.append(envelope_use(cw.run(U, tr.t), env))
    factors = {f"k_{d}": float(x) for d, x in zip(DOFS, k)}
    factors.update({f"gain_{d}": float(x) for d, x in zip(DOFS, gain)})
    return SizingResult(
        cfg,
        MappingProxyType(factors),
        MappingProxyType({n: e[0] for n, e in zip(names, trajs)}),
        MappingProxyType({n: e[1] for n, e in zip(names, trajs)}),
        float(target),
    )


def _fit_gain(evaluate, gain, target, iters: int = 8):
    """Lower each DoF's gain (never raise it) until ``evaluate(gain)`` (use per DoF, (6,)) is at
    most ``target``: fixed-point steps gain *= target / use, which is exact for the linear part
    of the motion and conservative where a fixed part (the tilt) rides on it."""
    gain = np.array(gain, float)
    for _ in range(iters):
        u = evaluate(gain)
        over = u > target * (1 + 1e-9)
        if not over.any():
            break
        gain = np.where(over, gain * np.clip(target / np.maximum(u, 1e-300), 0.05, 1.0) * 0.995, gain)
    return gain


def classical_toml(cfg, header: str = "") -> str:
    """A ``[classical]`` TOML table of a ClassicalConfig (what ``--cueing classical --params`` reads)."""

    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(float(v))

    lines = [f"# {line}" for line in header.splitlines()] + ["[classical]"]
    lines += [f"{k} = {val(v)}" for k, v in cfg.to_dict().items()]
    return "\n".join(lines) + "\n"
