"""Optimal washout filter (OWF) by LQR: Sivan et al. (1982), Reid & Nahon (1985), Telban & Cardullo (2005).

Formulation (reference sheet, section 5). Per channel, the aircraft input u (scaled cueing
input: specific force with gravity removed from f_z, and body rate) drives the aircraft
pilot's vestibular model (states x_a); the simulator input u_s (cabin acceleration and cabin
angular rate) drives the simulator pilot's vestibular model (states x_s, including the cabin
tilt angle) and the platform states x_p = [integral of x, x, x'] (or [integral of psi, psi] for
yaw). The aircraft input is modelled as first-order shaped noise, x_n' = -gamma x_n + w,
u = x_n. With the augmented state X = [x_s; x_p; x_a; x_n] and the sensation error
e = y_s - y_a = C_e X + D_e u_s, the cost

    J = E integral( e' Q e + x_p' R_p x_p + r_tilt theta_s^2 + u_s' R u_s ) dt

is an LQR problem with cross term: Q1 = C_e' Q C_e + diag(R_p, r_tilt), N = C_e' Q D_e,
R2 = R + D_e' Q D_e. The Riccati equation A'P + PA - (PB + N) R2^-1 (B'P + N') + Q1 = 0 is solved
by scipy's ``solve_continuous_are`` and its residual checked; K = R2^-1 (B'P + N') = [K_xi, K_n].
Certainty equivalence: the shaping noise does not change K. The filter is

    xi' = (A_xi - B_xi K_xi) xi + (B_xu - B_xi K_n) u,    u_s = -K_xi xi - K_n u,

the closed-loop state space whose transfer matrix is W(s) (paper eqs. 16-17).

Channels:

- ``surge_pitch``: u = [f_x, q], u_s = [a_x, q_s], f_x,sim = a_x + g theta_s (2x2, order 14);
- ``sway_roll``: u = [f_y, p], u_s = [a_y, p_s], f_y,sim = a_y - g phi_s (2x2, order 14);
- ``heave``: u = f_z + g, u_s = a_z (1x1, order 7);
- ``yaw``: u = r, u_s = r_s, platform states [integral of psi, psi] (1x1, order 8).

The integral states make the cabin return to neutral: in the stable closed loop their
derivatives (the displacement, or the yaw angle) settle to zero under any sustained input. This
is why W_11, W_12 (and heave) have three zeros at s = 0, yaw two, and the tilt-rate entries one.
The tilt is not integrated, so a sustained tilt may remain: that is the tilt coordination the
LQR chooses, weighed against the canal error it causes.

Discrete implementation (:class:`OptimalWashout`, full or reduced): a first-order input lag
1/(tau s + 1) (``smoothing``, default 20 ms) precedes the filter so that the angular
acceleration is a proper output (the rate output has a direct feedthrough). Position,
velocity, tilt angle come from the filter's own platform states (the exact integrals of its
outputs), acceleration and rate from its outputs, angular acceleration from the exact state-space
derivative of the rate. The whole is discretised as the rest of the chain is
(:func:`washout.lti.discretize`, first-order hold), one block per channel (full) or per entry
(reduced), and run by
:class:`washout.lti.LinearStage`, so ``step``, ``run`` and explicit state agree to rounding.
The filter's outputs are used directly as Euler-angle rates (small cabin angles), like the
classical washout; what the pilot feels is then evaluated exactly elsewhere.

Default weights (:class:`OWFConfig`): see ``docs/optimal.md`` for the reasoning and the runs
that check them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import Field, asdict, dataclass, field, fields, replace
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, ClassVar

import control
import numpy as np
from scipy import linalg

from ..errors import ConfigError, DesignError
from ..lti import LinearStage
from ..motion import CabinState, CabinTrajectory
from ..perception.vestibular import VestibularModel, get_model
from ..units import G_MPS2
from ..validation import integer, number, set_fields
from . import owf_reduce as red
from .base import check_first_input
from .owf_reduce import CHANNELS, ReducedEntry, ReducedOWFCoefficients

__all__ = [
    "PairWeights",
    "HeaveWeights",
    "YawWeights",
    "OWFConfig",
    "ChannelDesign",
    "OWFDesign",
    "TiltTradeoff",
    "tilt_tradeoff",
    "settled_state",
    "solve_lqr",
    "design_owf",
    "OptimalWashout",
    "make_optimal",
    "load_config",
    "ReducedOWFCoefficients",
    "ReducedEntry",
]

#: largest relative Riccati residual accepted
RICCATI_TOL = 1e-8


# ====================================================================== configuration
class _Weights:
    """Shared validation and mapping helpers of the per-channel weight dataclasses."""

    _positive: tuple = ()
    if TYPE_CHECKING:  # every subclass is a dataclass: lets fields/replace/asdict accept it
        __dataclass_fields__: ClassVar[dict[str, Field[Any]]]

    def __post_init__(self):
        for f in fields(self):
            pos = f.name in self._positive
            where = f"{type(self).__name__}.{f.name}"
            set_fields(
                self, **{f.name: number(getattr(self, f.name), where, positive=pos, nonnegative=not pos)}
            )

    @classmethod
    def from_dict(cls, d: Mapping, base=None, channel: str = ""):
        """Override ``base`` (default: the defaults) with the keys of ``d``; unknown keys are errors."""
        where = f"optimal.{channel}" if channel else cls.__name__
        if not isinstance(d, Mapping):
            raise ConfigError(f"{where} must be a table of weights, got {d!r}")
        names = [f.name for f in fields(cls)]
        unknown = set(d) - set(names)
        if unknown:
            raise ConfigError(f"unknown {where} key(s) {sorted(unknown)}; allowed: {names}")
        try:
            return replace(base if base is not None else cls(), **dict(d))
        except ConfigError as exc:
            raise ConfigError(str(exc).replace(f"{cls.__name__}.", f"{where}.", 1)) from None

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class PairWeights(_Weights):
    """Weights of a translation/tilt pair (surge/pitch or sway/roll). SI units throughout.

    The field defaults are the reference sheet's check case (unit weights, gamma 0.5); the
    filter's documented defaults are those of :class:`OWFConfig` (:data:`DEFAULT_SURGE_PITCH`,
    :data:`DEFAULT_SWAY_ROLL`).

    Attributes
    ----------
    q_f : float
        Weight of the otolith (sensed specific force) error, (m/s^2)^-2.
    q_w : float
        Weight of the canal (sensed rate) error, (rad/s)^-2.
    r_int, r_pos, r_vel : float
        Platform-state weights on the integral of displacement (m s)^-2, the displacement m^-2
        and the velocity (m/s)^-2. ``r_int`` must be positive (it is what returns the cabin).
    r_tilt : float
        Weight of the cabin tilt angle, rad^-2.
    r_acc, r_rate : float
        Control weights on the cabin acceleration (m/s^2)^-2 and angular rate (rad/s)^-2.
    gamma_f, gamma_w : float
        Input-shaping break frequencies of the specific force and rate inputs, rad/s (the input
        model; :func:`washout.cueing.input_model.fit_input_model` fits them to flights).
    tilt_rate_max : float
        The tilt trade-off made explicit: the largest tilt rate (rad/s) the filter may reach for
        a sustained specific-force step of ``tilt_step``. When positive, :func:`design_owf`
        raises the canal-error weight ``q_w`` (the weight on the sensed rate error) by the
        smallest factor that holds the tilt rate there, at the price of a smaller sustained
        tilt (both sides are reported by :func:`tilt_tradeoff`). 0 (the default): not enforced,
        ``q_w`` is used as given.
    tilt_step : float
        Size of the reference specific-force step of the trade-off, m/s^2 (scaled input).
    """

    q_f: float = 1.0
    q_w: float = 1.0
    r_int: float = 1.0
    r_pos: float = 1.0
    r_vel: float = 1.0
    r_tilt: float = 1.0
    r_acc: float = 1.0
    r_rate: float = 1.0
    gamma_f: float = 0.5
    gamma_w: float = 0.5
    tilt_rate_max: float = 0.0
    tilt_step: float = 1.0

    _positive = ("r_int", "r_acc", "r_rate", "gamma_f", "gamma_w", "tilt_step")


@dataclass(frozen=True)
class HeaveWeights(_Weights):
    """Weights of the heave channel (see :class:`PairWeights` for the meaning and units).

    Field defaults: unit weights; the filter's defaults are :data:`DEFAULT_HEAVE`.

    Attributes
    ----------
    gain : float
        Gain of the heave channel's input, in (0, 1] (default 1): the filter is designed for,
        and reproduces, ``gain`` times the aircraft's heave specific force. Correlation does not
        depend on the size of the cue, so on a platform with little heave travel a gain below
        1 lets the sizing (:mod:`washout.cueing.sizing`) keep a bolder filter shape, which
        passes more of the slow heave, at the price of a smaller cue.
    """

    q_f: float = 1.0
    r_int: float = 1.0
    r_pos: float = 1.0
    r_vel: float = 1.0
    r_acc: float = 1.0
    gamma_f: float = 0.5
    gain: float = 1.0

    _positive = ("q_f", "r_int", "r_acc", "gamma_f", "gain")

    def __post_init__(self):
        super().__post_init__()
        if self.gain > 1.0:
            raise ConfigError(f"HeaveWeights.gain must be in (0, 1] (it never amplifies), got {self.gain!r}")


@dataclass(frozen=True)
class YawWeights(_Weights):
    """Weights of the yaw channel (field defaults: unit weights; the filter's: :data:`DEFAULT_YAW`).

    Attributes
    ----------
    q_w : float
        Canal error weight, (rad/s)^-2.
    r_int, r_angle : float
        Weights on the integral of the yaw angle (rad s)^-2 and on the angle rad^-2.
    r_rate : float
        Control weight on the cabin yaw rate, (rad/s)^-2.
    gamma_w : float
        Input-shaping break frequency, rad/s.
    """

    q_w: float = 1.0
    r_int: float = 1.0
    r_angle: float = 1.0
    r_rate: float = 1.0
    gamma_w: float = 0.5

    _positive = ("q_w", "r_int", "r_rate", "gamma_w")


#: Default weights (SI; justified in docs/optimal.md). Start: Bryson's rule, errors in units of
#: their perception thresholds (q = 1 / threshold^2), platform states and inputs in units of the
#: placeholder envelope; then each channel's multipliers were searched (Nelder-Mead) on the ten
#: built-in scenarios for the lowest threshold-normalised perception error with every scenario
#: inside 80 % of the envelope, and rounded to two significant figures. Then, by hand: the pairs'
#: rate shaping (gamma_w) and the sway acceleration weight moved to where every entry reduces to
#: the 5th-order form within 5 %; the sway displacement weights raised 1000-fold (with q_w and
#: gamma_f) and the yaw integral weight from 1.3e-5 to 1e-3, so that held inputs the scenarios do
#: not contain (a sustained side force, a standard-rate turn held for minutes) stay inside the
#: envelope too. Each change cost little perception error (docs/optimal.md).
DEFAULT_SURGE_PITCH = dict(
    q_f=35.0,
    q_w=1100.0,
    r_int=0.04,
    r_pos=26.0,
    r_vel=2.0,
    r_tilt=57.0,
    r_acc=0.29,
    r_rate=5.7,
    gamma_f=0.25,
    gamma_w=1.0,
)
DEFAULT_SWAY_ROLL = dict(
    q_f=35.0,
    q_w=600.0,
    r_int=0.6,
    r_pos=0.65,
    r_vel=0.052,
    r_tilt=1.6,
    r_acc=0.5,
    r_rate=770.0,
    gamma_f=1.0,
    gamma_w=0.25,
)
DEFAULT_HEAVE = dict(q_f=1300.0, r_int=1.0, r_pos=1000.0, r_vel=300.0, r_acc=0.028, gamma_f=0.5)
DEFAULT_YAW = dict(q_w=490.0, r_int=1.0e-3, r_angle=0.56, r_rate=5.9, gamma_w=690.0)

_CHANNEL_TYPES: dict[str, type[_Weights]] = {
    "surge_pitch": PairWeights,
    "sway_roll": PairWeights,
    "heave": HeaveWeights,
    "yaw": YawWeights,
}
_SCALAR_KEYS = ("vestibular", "smoothing", "g", "form", "order", "band")


@dataclass(frozen=True)
class OWFConfig:
    """Design parameters of the optimal washout filter; frozen and validated.

    Attributes
    ----------
    surge_pitch, sway_roll : PairWeights
        Weights of the two translation/tilt pairs.
    heave : HeaveWeights
    yaw : YawWeights
    vestibular : str
        Name of the vestibular model the design uses (``washout.perception.get_model``).
    smoothing : float
        Time constant of the input lag of the discrete implementation, s.
    g : float
        Gravity in the tilt coupling, m/s^2.
    form : {'full', 'reduced'}
        Which filter :func:`make_optimal` runs: the LQR filter itself, or its reduction to the
        paper's 5th-order entries.
    order : int
        Denominator degree of the reduced entries (the paper's 5).
    band : tuple of 2 float
        Frequency band of the reduction and of its error, rad/s.
    """

    surge_pitch: PairWeights = field(default_factory=lambda: PairWeights(**DEFAULT_SURGE_PITCH))
    sway_roll: PairWeights = field(default_factory=lambda: PairWeights(**DEFAULT_SWAY_ROLL))
    heave: HeaveWeights = field(default_factory=lambda: HeaveWeights(**DEFAULT_HEAVE))
    yaw: YawWeights = field(default_factory=lambda: YawWeights(**DEFAULT_YAW))
    vestibular: str = "telban_cardullo"
    smoothing: float = 0.02
    g: float = G_MPS2
    form: str = "full"
    order: int = 5
    band: tuple = red.BAND

    def __post_init__(self):
        for name, cls in _CHANNEL_TYPES.items():
            v = getattr(self, name)
            if not isinstance(v, cls):
                raise ConfigError(f"optimal.{name} must be a {cls.__name__} (got {type(v).__name__})")
        if not isinstance(self.vestibular, str):
            raise ConfigError(f"optimal.vestibular must be a model name, got {self.vestibular!r}")
        get_model(self.vestibular)  # raises ConfigError naming the choices
        set_fields(
            self,
            smoothing=number(self.smoothing, "optimal.smoothing", positive=True),
            g=number(self.g, "optimal.g", positive=True),
        )
        if self.form not in ("full", "reduced"):
            raise ConfigError(f"optimal.form must be 'full' or 'reduced', got {self.form!r}")
        set_fields(self, order=integer(self.order, "optimal.order", lo=3, hi=12))
        try:
            band = tuple(float(x) for x in self.band)
        except (TypeError, ValueError):
            raise ConfigError(f"optimal.band must be two frequencies in rad/s, got {self.band!r}") from None
        if len(band) != 2 or not (0 < band[0] < band[1] and math.isfinite(band[1])):
            raise ConfigError(
                f"optimal.band must be [low, high] with 0 < low < high rad/s, got {self.band!r}"
            )
        set_fields(self, band=band)

    @classmethod
    def from_dict(cls, d: Mapping, base: OWFConfig | None = None) -> OWFConfig:
        """Override ``base`` (default: the defaults) with a mapping such as a TOML ``[optimal]`` table.

        Channel tables merge key by key, so ``{"surge_pitch": {"q_w": 50}}`` changes one weight.
        Unknown keys are errors.
        """
        if not isinstance(d, Mapping):
            raise ConfigError(f"optimal configuration must be a table, got {d!r}")
        base = base if base is not None else cls()
        allowed = list(_CHANNEL_TYPES) + list(_SCALAR_KEYS)
        unknown = set(d) - set(allowed)
        if unknown:
            raise ConfigError(f"unknown optimal key(s) {sorted(unknown)}; allowed: {allowed}")
        kw: dict[str, Any] = {}
        for name, wcls in _CHANNEL_TYPES.items():
            if name in d:
                kw[name] = wcls.from_dict(d[name], getattr(base, name), name)
        for name in _SCALAR_KEYS:
            if name in d:
                kw[name] = d[name]
        return replace(base, **kw)

    def to_dict(self) -> dict:
        out = {name: getattr(self, name).to_dict() for name in _CHANNEL_TYPES}
        out.update(
            {
                "vestibular": self.vestibular,
                "smoothing": self.smoothing,
                "g": self.g,
                "form": self.form,
                "order": self.order,
                "band": list(self.band),
            }
        )
        return out


def load_config(path: str | Path, base: OWFConfig | None = None) -> OWFConfig:
    """Read OWF weights from a TOML file (an ``[optimal]`` table, or the keys at top level)."""
    from ..io import read_config

    return read_config(path, "optimal", "OWF weights file", lambda d: OWFConfig.from_dict(d, base))


# ====================================================================== LQR
def solve_lqr(
    A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, N: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, float]:
    """Continuous-time LQR with cross term, checked.

    Minimises integral(x'Qx + 2x'Nu + u'Ru) dt for x' = Ax + Bu.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    Q : ndarray, shape (n, n)
        Symmetric positive semi-definite.
    R : ndarray, shape (m, m)
        Symmetric positive definite.
    N : ndarray, shape (n, m), optional
        Cross weight (default zero).

    Returns
    -------
    P : ndarray, shape (n, n)
        Stabilising solution of A'P + PA - (PB + N) R^-1 (B'P + N') + Q = 0.
    K : ndarray, shape (m, n)
        Gain R^-1 (B'P + N'); u = -K x.
    residual : float
        Relative residual ||res||_F / (||A'P + PA||_F + ||(PB+N)R^-1(B'P+N')||_F + ||Q||_F).

    Raises
    ------
    DesignError
        If no stabilising solution exists, the residual exceeds :data:`RICCATI_TOL`, or the
        closed loop A - BK is not stable.
    """
    A, B, Q, R = (np.atleast_2d(np.asarray(x, float)) for x in (A, B, Q, R))
    N = np.zeros(B.shape) if N is None else np.atleast_2d(np.asarray(N, float))
    try:
        P = linalg.solve_continuous_are(A, B, Q, R, s=N)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(
            f"Riccati equation has no stabilising solution ({exc}); check that every "
            "integrating state is weighted and the control weights are positive"
        ) from None
    P = 0.5 * (P + P.T)
    G = B.T @ P + N.T
    K = np.linalg.solve(R, G)
    quad = G.T @ K
    res = A.T @ P + P @ A - quad + Q
    scale = np.linalg.norm(A.T @ P + P @ A) + np.linalg.norm(quad) + np.linalg.norm(Q)
    residual = float(np.linalg.norm(res) / max(scale, np.finfo(float).tiny))
    if not np.isfinite(residual) or residual > RICCATI_TOL:
        raise DesignError(f"Riccati solution inaccurate: relative residual {residual:.3g} > {RICCATI_TOL:g}")
    eig = np.linalg.eigvals(A - B @ K)
    if np.max(eig.real) >= 0:
        raise DesignError(f"LQR closed loop is not stable (pole at {eig[np.argmax(eig.real)]:.4g})")
    return P, K, residual


def _ss_arrays(tf: control.TransferFunction):
    s = control.ss(tf)
    return tuple(np.asarray(m, float) for m in (s.A, s.B, s.C, s.D))


@dataclass(frozen=True, eq=False)
class ChannelDesign:
    """The LQR design of one channel.

    Attributes
    ----------
    name : str
        'surge_pitch', 'sway_roll', 'heave' or 'yaw'.
    inputs, outputs : tuple of str
        Cueing inputs (aircraft side) and cabin DoFs (simulator side), see
        :data:`washout.cueing.owf_reduce.CHANNELS`.
    A, B : ndarray, shapes (n, n), (n, m)
        Augmented system X = [x_s; x_p; x_a; x_n], input u_s.
    Q1, N, R2 : ndarray
        State, cross and control weights of the LQR with cross term.
    P : ndarray, shape (n, n)
        Riccati solution.
    K : ndarray, shape (m, n)
        Optimal gain, u_s = -K X.
    residual : float
        Relative Riccati residual.
    filter : control.StateSpace
        The washout filter u -> u_s (states xi = [x_s; x_p; x_a], order n - m).
    W : control.TransferFunction
        Its m x m transfer matrix.
    origin_zeros : ndarray of int, shape (m, m)
        Zeros at s = 0 of each entry (structural).
    state_index : dict
        Index in xi of 'pos', 'vel' per translational output and 'angle' per rotational
        output, keyed by the cabin DoF name (e.g. ``{'x': {'pos': 6, 'vel': 7}, 'pitch': {'angle': 5}}``).
    integral_index : dict
        Index in xi of the integral state each output row integrates into (R = W / s^k).
    reduced : tuple of tuple of ReducedEntry
        The entries reduced to the paper's form.
    reduction_info : tuple of tuple of dict
        Errors of each reduction step (see :func:`washout.cueing.owf_reduce.reduce_entry`).
    """

    name: str
    inputs: tuple
    outputs: tuple
    A: np.ndarray
    B: np.ndarray
    Q1: np.ndarray
    N: np.ndarray
    R2: np.ndarray
    P: np.ndarray
    K: np.ndarray
    residual: float
    filter: control.StateSpace
    W: control.TransferFunction
    origin_zeros: np.ndarray
    state_index: Mapping
    integral_index: Mapping
    reduced: tuple = ()
    reduction_info: tuple = ()

    @property
    def reduction_errors(self) -> np.ndarray:
        """Worst relative frequency-response error of each reduced entry, shape (m, m)."""
        return np.array([[e.error for e in row] for row in self.reduced], float)

    def entry(self, i: int, j: int) -> control.StateSpace:
        """The full filter's entry W_ij as a SISO state space."""
        f = self.filter
        return control.ss(f.A, f.B[:, [j]], f.C[[i], :], f.D[[i], :][:, [j]])

    def rest(self, i: int, j: int) -> control.StateSpace:
        """R_ij(s) = W_ij(s) / s^k exactly: the transfer to the integral state of output i."""
        f = self.filter
        C = np.zeros((1, f.nstates))
        C[0, self.integral_index[self.outputs[i]]] = 1.0
        return control.ss(f.A, f.B[:, [j]], C, np.zeros((1, 1)))


class _Builder:
    """Assembles the augmented system X = [x_s; x_p; x_a; x_n] of one channel."""

    def __init__(self) -> None:
        self.blocks: list[tuple[str, int]] = []

    def add(self, name: str, n: int) -> slice:
        start = sum(b[1] for b in self.blocks)
        self.blocks.append((name, n))
        return slice(start, start + n)

    @property
    def n(self) -> int:
        return sum(b[1] for b in self.blocks)


def _design_channel(name: str, w, ves: VestibularModel, g: float) -> dict:
    """Augmented matrices and weights of one channel (before the Riccati solution)."""
    ins, outs, kinds = CHANNELS[name]
    m = len(ins)
    axis_tf = {a: ves.tf(a) for a in ins}
    models = {a: _ss_arrays(axis_tf[a]) for a in ins}  # same model on both pilots, per axis
    b = _Builder()
    # ---- x_s: simulator vestibular states, then the tilt / yaw angle where there is one
    sim = {a: b.add(f"sim_{a}", models[a][0].shape[0]) for a in ins}
    ang = {}
    for o, kind in zip(outs, kinds):
        if kind == "rotational":
            ang[o] = b.add(f"angle_{o}", 1)
    # ---- x_p: platform states
    plat = {}
    for o, kind in zip(outs, kinds):
        if kind == "translational":
            plat[o] = b.add(f"platform_{o}", 3)  # [integral of x, x, x']
    if name == "yaw":
        plat["yaw_int"] = b.add("platform_yaw_int", 1)  # integral of psi
    # ---- x_a: aircraft vestibular states; x_n: input shaping
    air = {a: b.add(f"air_{a}", models[a][0].shape[0]) for a in ins}
    noise = b.add("noise", m)
    n = b.n
    A = np.zeros((n, n))
    B = np.zeros((n, m))
    Ce = np.zeros((m, n))
    De = np.zeros((m, m))
    # simulator side: input j is u_s[j]; pair: u_s = [a, w]; heave [a]; yaw [w]
    tilt_sign = {"surge_pitch": +1.0, "sway_roll": -1.0}.get(name, 0.0)
    for j, a in enumerate(ins):
        As, Bs, Cs, Ds = models[a]
        sl = sim[a]
        A[sl, sl] = As
        B[sl, j] = Bs[:, 0]
        Ce[j, sl] = Cs[0]
        De[j, j] = Ds[0, 0]
        if a in ("fx", "fy") and tilt_sign:
            # otolith input f_sim = a + (+-g) * angle
            th = ang[outs[1]].start
            A[sl, th] += Bs[:, 0] * tilt_sign * g
            Ce[j, th] += Ds[0, 0] * tilt_sign * g
        # aircraft side
        Aa, Ba, Ca, Da = models[a]
        sa = air[a]
        A[sa, sa] = Aa
        A[sa, noise.start + j] = Ba[:, 0]
        Ce[j, sa] = -Ca[0]
        Ce[j, noise.start + j] = -Da[0, 0]
    for i, (o, kind) in enumerate(zip(outs, kinds)):
        if kind == "rotational":
            B[ang[o].start, i] = 1.0  # angle' = rate
        else:
            p = plat[o].start
            A[p, p + 1] = 1.0
            A[p + 1, p + 2] = 1.0
            B[p + 2, i] = 1.0  # x'' = a
    if name == "yaw":
        A[plat["yaw_int"].start, ang["yaw"].start] = 1.0  # (integral psi)' = psi
    gam = [w.gamma_w] if name == "yaw" else ([w.gamma_f] if name == "heave" else [w.gamma_f, w.gamma_w])
    for j in range(m):
        A[noise.start + j, noise.start + j] = -gam[j]
    # ---- weights
    qe = [w.q_w] if name == "yaw" else ([w.q_f] if name == "heave" else [w.q_f, w.q_w])
    Qe = np.diag(qe)
    Q1 = Ce.T @ Qe @ Ce
    state_w = np.zeros(n)
    if name in ("surge_pitch", "sway_roll", "heave"):
        p = plat[outs[0]]
        state_w[p] = (w.r_int, w.r_pos, w.r_vel)
    if name in ("surge_pitch", "sway_roll"):
        state_w[ang[outs[1]].start] = w.r_tilt
    if name == "yaw":
        state_w[plat["yaw_int"].start] = w.r_int
        state_w[ang["yaw"].start] = w.r_angle
    Q1 = Q1 + np.diag(state_w)
    Nx = Ce.T @ Qe @ De
    ru = [w.r_rate] if name == "yaw" else ([w.r_acc] if name == "heave" else [w.r_acc, w.r_rate])
    R2 = np.diag(ru) + De.T @ Qe @ De
    # indices in xi (xi = X without the noise states, which come last)
    state_index = {}
    integral_index = {}
    for o, kind in zip(outs, kinds):
        if kind == "translational":
            p = plat[o].start
            state_index[o] = {"pos": p + 1, "vel": p + 2}
            integral_index[o] = p  # W/s^3
        else:
            state_index[o] = {"angle": ang[o].start}
            integral_index[o] = plat["yaw_int"].start if name == "yaw" else ang[o].start
    return dict(
        A=A,
        B=B,
        Q1=0.5 * (Q1 + Q1.T),
        N=Nx,
        R2=R2,
        m=m,
        n=n,
        state_index=state_index,
        integral_index=integral_index,
    )


def _origin_zeros(name: str) -> np.ndarray:
    ins, outs, kinds = CHANNELS[name]
    k = {"translational": 3, "rotational": 2 if name == "yaw" else 1}
    return np.array([[k[kinds[i]]] * len(ins) for i in range(len(outs))], int)


@dataclass(frozen=True, eq=False)
class OWFDesign:
    """Result of :func:`design_owf`.

    Attributes
    ----------
    config : OWFConfig
    vestibular : VestibularModel
    channels : mapping of str to ChannelDesign
    design_time : float
        Wall time of the design (Riccati, W(s), reduction), s.
    """

    config: OWFConfig
    vestibular: VestibularModel
    channels: Mapping
    design_time: float
    adjustments: Mapping = field(default_factory=dict)

    @property
    def max_residual(self) -> float:
        """Largest relative Riccati residual over the channels."""
        return max(c.residual for c in self.channels.values())

    def reduced_coefficients(self) -> ReducedOWFCoefficients:
        """The reduced filter as plain coefficients (the GA chromosome; file format of owf_reduce)."""
        chans = {name: c.reduced for name, c in self.channels.items()}
        info = {
            "config": self.config.to_dict(),
            "vestibular_model": self.vestibular.name,
            "riccati_residual": {n: c.residual for n, c in self.channels.items()},
            "reduction_error": {n: c.reduction_errors.tolist() for n, c in self.channels.items()},
            "balred_error": {
                n: [[d["balred_error"] for d in row] for row in c.reduction_info]
                for n, c in self.channels.items()
            },
            "band_radps": list(self.config.band),
            "design_time_s": self.design_time,
        }
        return ReducedOWFCoefficients(chans, self.config.smoothing, info)

    def summary(self) -> dict:
        """Plain numbers for reports: residuals, reduction errors, slowest pole, design time."""
        out: dict[str, Any] = {"design_time_s": self.design_time, "channels": {}}
        for n, c in self.channels.items():
            poles = c.filter.poles()
            out["channels"][n] = {
                "order": int(c.filter.nstates),
                "riccati_residual": c.residual,
                "slowest_pole": float(np.max(poles.real)),
                "reduction_error": c.reduction_errors.tolist(),
                "balred_error": [[d["balred_error"] for d in row] for row in c.reduction_info],
            }
        out["tilt_tradeoff"] = {n: t.to_dict() for n, t in tilt_tradeoff(self).items()}
        out["adjustments"] = {n: dict(a) for n, a in self.adjustments.items()}
        return out

    def tilt_tradeoff(self) -> dict:
        """Both sides of the tilt trade-off per pair channel (see :func:`tilt_tradeoff`)."""
        return tilt_tradeoff(self)


def design_owf(
    vestibular: VestibularModel | None = None,
    config: OWFConfig | None = None,
    *,
    reduce: bool = True,
    **overrides,
) -> OWFDesign:
    """Design the optimal washout filter for all four channels.

    Parameters
    ----------
    vestibular : VestibularModel, optional
        The vestibular model of both pilots. Default: the one named by ``config.vestibular``.
    config : OWFConfig, optional
        Weights and shaping (default: the documented defaults).
    reduce : bool
        Also reduce every entry to the paper's form (default True).
    **overrides
        Keys of :class:`OWFConfig` applied on top of ``config`` (channel tables merge key by
        key), e.g. ``design_owf(surge_pitch={"q_w": 100.0})``. Unknown keys raise ConfigError.

    Returns
    -------
    OWFDesign

    Raises
    ------
    DesignError
        If a Riccati equation has no accurate stabilising solution or a reduction fails.
    """
    t0 = time.perf_counter()
    cfg = config if config is not None else OWFConfig()
    if overrides:
        cfg = OWFConfig.from_dict(overrides, cfg)
    ves = vestibular if vestibular is not None else get_model(cfg.vestibular)
    channels = {}
    adjustments = {}
    for name in CHANNELS:
        w = getattr(cfg, name)
        ch = _solve_channel(name, w, ves, cfg.g)
        if name in _PAIRS and w.tilt_rate_max > 0:
            ch, w2 = _hold_tilt_rate(name, w, ves, cfg.g, ch)
            if w2 is not w:
                adjustments[name] = MappingProxyType(
                    {"q_w_requested": w.q_w, "q_w": w2.q_w, "tilt_rate_max": w.tilt_rate_max}
                )
                cfg = replace(cfg, **{name: w2})
        m = len(ch.inputs)
        if reduce:
            ents, infos = [], []
            for i in range(m):
                row_e, row_i = [], []
                for j in range(m):
                    try:
                        e, info = red.reduce_entry(
                            ch.rest(i, j), int(ch.origin_zeros[i, j]), cfg.order, cfg.band
                        )
                    except DesignError as exc:
                        raise DesignError(
                            f"optimal washout channel '{name}' W_{i + 1}{j + 1}: {exc}"
                        ) from None
                    row_e.append(e)
                    row_i.append(info)
                ents.append(tuple(row_e))
                infos.append(tuple(row_i))
            ch = replace(ch, reduced=tuple(ents), reduction_info=tuple(infos))
        channels[name] = ch
    return OWFDesign(
        cfg, ves, MappingProxyType(channels), time.perf_counter() - t0, MappingProxyType(adjustments)
    )


_PAIRS = ("surge_pitch", "sway_roll")
#: sign of the tilt's gravity term in the simulator specific force (f_x = a_x + g theta, f_y = a_y - g phi)
_TILT_SIGN = {"surge_pitch": 1.0, "sway_roll": -1.0}
#: canal axis of each pair's tilt
_TILT_AXIS = {"surge_pitch": "q", "sway_roll": "p"}


def _solve_channel(name: str, w, ves: VestibularModel, g: float) -> ChannelDesign:
    """Riccati solution and washout filter of one channel (no reduction)."""
    d = _design_channel(name, w, ves, g)
    try:
        P, K, residual = solve_lqr(d["A"], d["B"], d["Q1"], d["R2"], d["N"])
    except DesignError as exc:
        raise DesignError(f"optimal washout channel '{name}': {exc}") from None
    m, n = d["m"], d["n"]
    nx = n - m
    Kx, Kn = K[:, :nx], K[:, nx:]
    Axi, Bxi, Bxu = d["A"][:nx, :nx], d["B"][:nx], d["A"][:nx, nx:]
    ins, outs, _ = CHANNELS[name]
    gin = float(getattr(w, "gain", 1.0))  # the heave channel's input gain (HeaveWeights.gain)
    filt = control.ss(
        Axi - Bxi @ Kx,
        (Bxu - Bxi @ Kn) * gin,
        -Kx,
        -Kn * gin,
        inputs=list(ins),
        outputs=[f"u_s_{o}" for o in outs],
        name=f"owf_{name}",
    )
    W = control.tf(filt)
    return ChannelDesign(
        name,
        ins,
        outs,
        d["A"],
        d["B"],
        d["Q1"],
        d["N"],
        d["R2"],
        P,
        K,
        residual,
        filt,
        W,
        _origin_zeros(name),
        MappingProxyType(d["state_index"]),
        MappingProxyType(d["integral_index"]),
    )


@dataclass(frozen=True)
class TiltTradeoff:
    """Both sides of a pair channel's tilt trade-off, for a sustained specific-force step.

    Attributes
    ----------
    channel : str
        'surge_pitch' or 'sway_roll'.
    step : float
        Size of the (scaled) specific-force step, m/s^2.
    peak_tilt_rate : float
        Largest cabin tilt rate of the continuous filter's step response, rad/s (the side the
        pilot may feel as rotation).
    threshold : float
        Canal threshold of the tilt axis, rad/s.
    sustained_tilt : float
        Tilt angle the filter holds once the step is sustained, rad (exact DC gain).
    sustained_cue : float
        Fraction of the step the simulator pilot feels once it is sustained:
        +-g sin(tilt) / step (the side that gives the sustained surge or sway cue).
    time_to_63 : float
        Time for the tilt to reach 63 % of its sustained value, s.
    q_w : float
        Canal-error weight of this design, (rad/s)^-2.
    """

    channel: str
    step: float
    peak_tilt_rate: float
    threshold: float
    sustained_tilt: float
    sustained_cue: float
    time_to_63: float
    q_w: float

    @property
    def below_threshold(self) -> bool:
        return self.peak_tilt_rate <= self.threshold

    def to_dict(self) -> dict:
        return {
            "step_mps2": self.step,
            "peak_tilt_rate_radps": self.peak_tilt_rate,
            "threshold_radps": self.threshold,
            "sustained_tilt_rad": self.sustained_tilt,
            "sustained_cue_fraction": self.sustained_cue,
            "time_to_63_s": self.time_to_63,
            "q_w": self.q_w,
        }


def _channel_tradeoff(
    ch: ChannelDesign,
    g: float,
    step: float,
    threshold: float,
    q_w: float,
    horizon: float = 120.0,
    dt: float = 0.01,
) -> TiltTradeoff:
    f = ch.filter
    A, B, C, D = (np.asarray(x, float) for x in (f.A, f.B, f.C, f.D))
    th = ch.state_index[ch.outputs[1]]["angle"]
    tilt_ss = float(-np.linalg.solve(A, B[:, 0])[th] * step)
    t = np.arange(0.0, horizon, dt)
    Cy = np.vstack([C[1], np.eye(A.shape[0])[th]])
    Dy = np.vstack([D[1], np.zeros(B.shape[1])])
    u = np.zeros((B.shape[1], t.size))
    u[0] = step
    y = control.forced_response(control.ss(A, B, Cy, Dy), t, u).outputs
    rate, tilt = y[0], y[1]
    reach = np.nonzero(np.abs(tilt) >= 0.63 * abs(tilt_ss))[0] if tilt_ss != 0 else np.array([], int)
    cue = _TILT_SIGN[ch.name] * g * math.sin(tilt_ss) / step
    return TiltTradeoff(
        ch.name,
        step,
        float(np.max(np.abs(rate))),
        threshold,
        tilt_ss,
        cue,
        float(t[reach[0]]) if reach.size else math.inf,
        q_w,
    )


def tilt_tradeoff(design: OWFDesign, step: float | None = None) -> dict:
    """Both sides of the tilt trade-off of each pair channel (surge/pitch, sway/roll).

    Parameters
    ----------
    design : OWFDesign
    step : float, optional
        Sustained specific-force step, m/s^2 (default: each pair's ``tilt_step``).

    Returns
    -------
    dict of str to TiltTradeoff
        The peak tilt rate reached against the canal threshold, and the sustained tilt and the
        fraction of the step it lets the pilot feel.
    """
    out = {}
    for name in _PAIRS:
        ch = design.channels[name]
        w = getattr(design.config, name)
        out[name] = _channel_tradeoff(
            ch,
            design.config.g,
            w.tilt_step if step is None else float(step),
            design.vestibular.threshold(_TILT_AXIS[name]),
            w.q_w,
        )
    return out


def _hold_tilt_rate(name: str, w, ves: VestibularModel, g: float, ch: ChannelDesign):
    """Raise q_w by the smallest factor (bisection in log, 2 % resolution) that holds the tilt
    rate of a ``tilt_step`` step at ``tilt_rate_max``. Returns (channel design, weights used)."""
    th = ves.threshold(_TILT_AXIS[name])

    def peak(c):
        return _channel_tradeoff(c, g, w.tilt_step, th, 0.0).peak_tilt_rate

    if peak(ch) <= w.tilt_rate_max:
        return ch, w
    lo, hi = 1.0, 10.0
    best = None
    for _ in range(12):  # bracket: up to 1e12 x q_w
        c = _solve_channel(name, replace(w, q_w=w.q_w * hi), ves, g)
        if peak(c) <= w.tilt_rate_max:
            best = (c, hi)
            break
        lo, hi = hi, hi * 10.0
    if best is None:
        raise DesignError(
            f"optimal washout channel '{name}': no canal weight q_w holds the tilt rate of a "
            f"{w.tilt_step:g} m/s^2 step below tilt_rate_max = {w.tilt_rate_max:g} rad/s"
        )
    while hi / lo > 1.02:
        mid = math.sqrt(lo * hi)
        c = _solve_channel(name, replace(w, q_w=w.q_w * mid), ves, g)
        if peak(c) <= w.tilt_rate_max:
            hi, best = mid, (c, mid)
        else:
            lo = mid
    c, k = best
    return c, replace(w, q_w=w.q_w * k)


# ====================================================================== discrete implementation
def settled_state(sys, u: np.ndarray) -> np.ndarray:
    """Exact steady state of a stable discrete system for a constant input: x = A x + B u.

    Solved block by block for a block-diagonal stack. Raises DesignError if a block has an
    eigenvalue at 1 (no unique steady state).
    """
    u = np.asarray(u, float)
    if sys.nstates == 0:
        return np.zeros(0)
    if sys.blocks:
        x = np.empty(sys.nstates)
        for b, si, _so, sx in sys.blocks:
            x[sx] = settled_state(b, u[si])
        return x
    M = np.eye(sys.nstates) - sys.A
    try:
        x = np.linalg.solve(M, sys.B @ u)
    except np.linalg.LinAlgError:
        raise DesignError(
            "settled start: the filter has an integrating mode (no unique steady state)"
        ) from None
    return x


def _full_channel_system(ch: ChannelDesign, tau: float):
    """Continuous realisation of a full channel with its input lag; outputs [pos, vel, acc] per DoF."""
    f = ch.filter
    A, B, C, D = (np.asarray(x, float) for x in (f.A, f.B, f.C, f.D))
    n, m = B.shape
    rows = []
    for i, o in enumerate(ch.outputs):
        idx = ch.state_index[o]
        e = np.eye(n)
        z = np.zeros(m)
        if "pos" in idx:
            rows += [(e[idx["pos"]], z, False), (e[idx["vel"]], z, False), (C[i], D[i], False)]
        else:
            rows += [(e[idx["angle"]], z, False), (C[i], D[i], False), (C[i], D[i], True)]
    return red.lagged_outputs(A, B, rows, tau)


class OptimalWashout:
    """Discrete optimal washout filter (full LQR filter or its reduced form).

    Build it with :meth:`from_design` (full or reduced) or :meth:`from_reduced` (a coefficient
    set, e.g. a genetic-algorithm candidate); the constructor takes the discrete system itself.

    Parameters
    ----------
    dt : float
        Sample interval, s.
    system : washout.cueing.owf_reduce.CabinSystem
        The discrete filter bank (one block per channel for the full filter, one per entry W_ij
        for the reduced one) with its maps from the cueing input (fx, fy, fz + g, p, q, r) and to
        the cabin's pose, vel, acc (x, y, z, roll, pitch, yaw).
    check : bool
        Refuse a discrete system with an eigenvalue on or outside the unit circle.
    form : {'full', 'reduced'}
    info : dict, optional
        What ``params()`` reports.

    Examples
    --------
    >>> owf = OptimalWashout.from_design(0.01)            # default weights, full LQR filter
    >>> s = owf.step(np.array([1.0, 0, 0, 0, 0, 0]))       # one sample of 1 m/s^2 surge
    """

    name = "optimal"

    def __init__(
        self,
        dt: float,
        system: red.CabinSystem,
        form: str = "full",
        info: Mapping | None = None,
        *,
        check: bool = True,
    ):
        if isinstance(dt, bool) or not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ConfigError(f"sample interval must be positive, got {dt!r}")
        self.dt = float(dt)
        self.form = form
        self._info = dict(info or {})
        self._cabin = system
        self._lin = LinearStage(system.system)
        self._in = system.inputs
        self._S = system.S
        self._ST = np.ascontiguousarray(system.S.T)
        self._coeffs: ReducedOWFCoefficients | None = None
        A = system.system.A
        if check and A.size:
            rho = np.max(np.abs(np.linalg.eigvals(A)))
            if rho >= 1.0:
                raise DesignError(
                    f"discrete optimal washout filter is not stable (spectral radius {rho:.6g})"
                )

    # ------------------------------------------------------------- constructors
    @classmethod
    def from_design(
        cls, dt: float, design: OWFDesign | None = None, form: str | None = None
    ) -> OptimalWashout:
        """The filter of an :class:`OWFDesign` (default: :func:`design_owf` with default weights).

        ``form`` 'full' runs the LQR filter, 'reduced' its 5th-order entries; default
        ``design.config.form``.
        """
        if design is None:
            design = design_owf(reduce=(form == "reduced"))
        form = form or design.config.form
        tau = design.config.smoothing
        if form == "full":
            blocks = [(*_full_channel_system(c, tau), c.inputs, c.outputs) for c in design.channels.values()]
            return cls(dt, red.assemble(blocks, dt), "full", {"config": design.config.to_dict()})
        if form == "reduced":
            if not all(c.reduced for c in design.channels.values()):
                design = design_owf(design.vestibular, design.config)
            return cls.from_reduced(dt, design.reduced_coefficients())
        raise ConfigError(f"optimal washout form must be 'full' or 'reduced', got {form!r}")

    @classmethod
    def from_reduced(
        cls, dt: float, coeffs: ReducedOWFCoefficients | Mapping, *, check: bool = True
    ) -> OptimalWashout:
        """A runnable filter from reduced coefficients (the GA's path; costs well under 1 ms).

        Parameters
        ----------
        dt : float
            Sample interval, s.
        coeffs : ReducedOWFCoefficients or mapping
            The coefficient set (or its JSON document).
        check : bool
            Refuse an unstable coefficient set (DesignError). Screen candidates cheaply with
            :func:`washout.cueing.owf_reduce.stability_margin` first.
        """
        if isinstance(coeffs, Mapping):
            coeffs = ReducedOWFCoefficients.from_dict(coeffs)
        if check:
            margin = red.stability_margin(coeffs)
            if margin >= 0:
                raise DesignError(
                    f"reduced optimal washout coefficients are unstable (a pole has real part "
                    f"{margin:.4g} >= 0)"
                )
        new = cls(
            dt, red.reduced_system(coeffs, dt), "reduced", {"coefficients": coeffs.to_dict()}, check=False
        )
        new._coeffs = coeffs
        return new

    # ------------------------------------------------------------- Cueing protocol
    def reset(self, u0: np.ndarray | None = None) -> None:
        """Back to rest at the neutral pose, or (``u0`` given) settled on the constant scaled input ``u0``.

        Settled start: the discrete filter bank (input lag and filter states, full or reduced)
        at the exact steady state x = A x + B u of a constant input ``u0`` (6,). The filter is
        stable, so that state is unique; there the cabin position and yaw are back at neutral
        (the zeros at s = 0) and the tilt is at the sustained value the design gives ``u0``,
        with every rate and acceleration zero: no rate cue and no cabin jump at t = 0.
        """
        if u0 is None:
            self._lin.reset()
            return
        u0 = check_first_input(u0, f"{self.name} washout reset")
        self._lin.reset(settled_state(self._lin.sys, u0[self._in]))

    @property
    def state(self) -> np.ndarray:
        """Copy of the discrete filter state (input lag, filter states), shape (nstates,)."""
        return self._lin.state

    def with_state(self, state: np.ndarray) -> OptimalWashout:
        """A copy of this filter (sharing its system) whose state is ``state``."""
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new._lin = self._lin.with_state(state)
        return new

    def params(self) -> dict:
        return {"algorithm": self.name, "form": self.form, "dt": self.dt, **self._info}

    @property
    def system(self) -> red.CabinSystem:
        """The discrete filter bank that is run and its maps (see the class docstring)."""
        return self._cabin

    @property
    def coefficients(self) -> ReducedOWFCoefficients | None:
        """The reduced coefficients this filter was built from (None for the full form)."""
        return self._coeffs

    def step(self, u: np.ndarray) -> CabinState:
        """One sample of scaled cueing input u (6,) -> cabin state (pose, vel, acc).

        One call of :func:`washout.kernels.lti.step_mapped` (input columns gathered, outputs
        summed into the cabin DoF, no temporaries); the reference code inside
        ``washout.kernels.reference()``.
        """
        u = np.asarray(u, float)
        if _compiled():
            from ..kernels import lti as klti

            if u.shape != (6,):
                u = u.reshape(6)
            m = self.__dict__.get("_kstep") or klti.mapped_plan(self)
            y = np.empty(m.nout)
            klti.step_mapped(m.meta, m.coef, self._lin._x, np.ascontiguousarray(u), m.cols, m.dest, m.work, y)
            return CabinState(y[:6], y[6:12], y[12:])
        y = self._S @ self._lin.step(u.reshape(6)[self._in])
        return CabinState(y[:6], y[6:12], y[12:])

    def predict(self, U: np.ndarray, state: np.ndarray | None = None) -> np.ndarray:
        """The filter's output over the inputs U (n, 6) from ``state`` (default: its current
        state), without advancing it: (n, 18) pose, vel, acc per sample. It only reads the
        filter, so another thread may call it while the filter runs (the MPC's worker does)."""
        U = np.asarray(U, float).reshape(-1, 6)
        Y, _ = self._lin.run(U[:, self._in], x0=self._lin.state if state is None else state)
        return Y @ self._ST

    def prediction_maps(self, rows: np.ndarray, profile: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The linear maps of :meth:`predict` at some samples: for the inputs U = profile * u
        (``profile`` (n, 6), u (6,)) and a start state x, ``predict(U, x)[rows]`` equals
        ``Mx @ x + Mu @ u``; Mx (len(rows), 18, nstates), Mu (len(rows), 18, 6), ``rows``
        increasing sample indices below n. From the state-space matrices: the state's powers at
        the rows only and one forced recursion of six columns, instead of a simulation per unit
        state and input."""
        sys = self._lin.sys
        A, B, C, D = sys.A, sys.B, sys.C, sys.D
        out = self._ST.T  # (18, noutputs)
        rows = np.asarray(rows, int)
        nx = A.shape[0]
        Mx = np.empty((len(rows), 18, nx))
        Mu = np.empty((len(rows), 18, 6))
        sel = np.eye(6)[self._in]  # system inputs from the cueing input
        X = np.zeros((nx, 6))  # forced state for unit inputs
        P = np.linalg.matrix_power(A, int(rows[0])) if nx else A
        r, step_pow, last = 0, None, int(rows[0])
        for k in range(int(rows[-1]) + 1):
            E = sel * profile[k][None, :]  # (ninputs, 6): sample k's input for each unit u
            if k == rows[r]:
                if r:
                    d = k - last
                    if step_pow is None or step_pow[0] != d:
                        step_pow = (d, np.linalg.matrix_power(A, d))
                    P = step_pow[1] @ P
                    last = k
                Mx[r] = out @ (C @ P)
                Mu[r] = out @ (C @ X + D @ E)
                r += 1
            X = A @ X + B @ E
        return Mx, Mu

    def run(self, U: np.ndarray, t: np.ndarray | None = None) -> CabinTrajectory:
        """Whole trace: U (n, 6) scaled cueing input -> CabinTrajectory (the state is advanced).

        One call of :func:`washout.kernels.lti.run_mapped` (input columns gathered and outputs
        summed into the cabin DoF in sub-blocks, no full-length temporaries); the reference code
        below inside ``washout.kernels.reference()``.
        """
        U = np.asarray(U, float).reshape(-1, 6)
        if _compiled():
            from ..kernels import lti as klti

            m = self.__dict__.get("_kstep") or klti.mapped_plan(self)
            Y = np.empty((U.shape[0], m.nout))
            x = self._lin.state
            klti.run_mapped(m.meta, m.coef, np.ascontiguousarray(U), m.cols, m.dest, x, Y)
            self._lin.reset(x)
            if t is None:
                t = self.dt * np.arange(U.shape[0])
            return CabinTrajectory(np.asarray(t, float), Y[:, :6], Y[:, 6:12], Y[:, 12:])
        Y, xend = self._lin.run(U[:, self._in])
        Y = Y @ self._ST
        self._lin.reset(xend)
        if t is None:
            t = self.dt * np.arange(U.shape[0])
        return CabinTrajectory(np.asarray(t, float), Y[:, :6], Y[:, 6:12], Y[:, 12:])


def _compiled() -> bool:
    from ..kernels import compiled

    return compiled()


# ====================================================================== factory
def make_optimal(dt: float, params: str | Path | Mapping | None = None, *, platform=None) -> OptimalWashout:
    """The optimal washout filter for :func:`washout.cueing.make_cueing`.

    Parameters
    ----------
    dt : float
        Sample interval, s.
    params : None, mapping or path
        None: the default weights, full LQR filter. A mapping: either OWF weights (keys of
        :class:`OWFConfig`, optionally under ``optimal``) or a reduced-coefficient document
        (``"format": "washout-owf-reduced"``). A path: a TOML weights file, or the JSON
        written by ``washout design optimal`` (run in reduced form from its coefficients).
    platform : Platform, optional
        Unused (the weights fix the design; the registry passes it to every factory).
    """
    if params is None:
        return OptimalWashout.from_design(dt, design_owf(reduce=False), "full")
    if isinstance(params, Mapping):
        if params.get("format") == red.FORMAT:
            return OptimalWashout.from_reduced(dt, ReducedOWFCoefficients.from_dict(params))
        d = params.get("optimal", params)
        cfg = OWFConfig.from_dict(d)
        return OptimalWashout.from_design(dt, design_owf(config=cfg, reduce=cfg.form == "reduced"))
    path = Path(params)
    if path.suffix.lower() == ".json":
        return OptimalWashout.from_reduced(dt, ReducedOWFCoefficients.load(path))
    if path.suffix.lower() == ".toml":
        cfg = load_config(path)
        return OptimalWashout.from_design(dt, design_owf(config=cfg, reduce=cfg.form == "reduced"))
    raise ConfigError(
        f"{path}: optimal washout parameters must be a .toml weights file or a .json design "
        "file written by 'washout design optimal'"
    )
