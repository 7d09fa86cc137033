"""Compiled evaluation of one GA candidate's cabin motion on one scenario (terms I-VI).

Replaces the NumPy chain of ``CandidateEvaluator.scenario_terms``
(:func:`washout.tuning.objective.envelope_excess`, ``enforce_envelope``, ``sense_cabin``,
``sensed_deviation``, ``objective_terms``: some thirty full-length passes and temporaries per
candidate) by :func:`scenario_terms`: the envelope use, the saturated motion, the simulator
pilot's head motion and vestibular recursion (:mod:`washout.kernels.lti`) and the six terms'
sums in a few passes over one candidate's samples. Means and standard deviations are taken as
NumPy takes them along the sample axis (sequential sums, two passes for the deviations), so
the terms equal the reference's to rounding (tests/test_kernels.py: 1e-12).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit
from .lti import run as _lti_run
from .perception import _head

__all__ = ["scenario_terms", "ScenarioPlan"]


@njit
def _terms(pose, vel, acc, lim, meta, coef, settle, g, kz, ac_dev, th, active, out):  # pragma: no cover
    """Terms I-VI into ``out`` (6,); returns the envelope excess (inf: not finite, ``out`` untouched).

    ``lim`` (4, 6): pose_min, pose_max, vel_max, acc_max. ``settle`` (nstates, 6): the map from
    the first sensed input to the vestibular stage's steady state.
    """
    n = pose.shape[0]
    lo, hi, vmax, amax = lim[0], lim[1], lim[2], lim[3]
    use = 0.0
    bad = False
    for k in range(n):
        for j in range(6):
            a = max(pose[k, j] / hi[j], pose[k, j] / lo[j])
            b = abs(vel[k, j]) / vmax[j]
            c = abs(acc[k, j]) / amax[j]
            if not (math.isfinite(a) and math.isfinite(b) and math.isfinite(c)):
                bad = True
            use = max(use, a, b, c)
    if bad or n == 0:
        return math.inf
    P = np.empty((n, 6))
    V = np.empty((n, 6))
    A = np.empty((n, 6))
    for k in range(n):
        for j in range(6):
            P[k, j] = min(max(pose[k, j], lo[j]), hi[j])
            V[k, j] = min(max(vel[k, j], -vmax[j]), vmax[j])
            A[k, j] = min(max(acc[k, j], -amax[j]), amax[j])
    Us = np.empty((n, 6))
    for k in range(n):
        _head(P[k], V[k], A[k], g, Us[k], 0)
    ns = settle.shape[0]
    x = np.empty(ns)
    for i in range(ns):
        s = 0.0
        for j in range(6):
            s += settle[i, j] * Us[0, j]
        x[i] = s
    S = np.empty((n, 6))
    _lti_run(meta, coef, Us, x, S, x)
    off = kz * (-g)
    for k in range(n):
        S[k, 2] -= off
    # sums along the samples, per axis
    se = np.zeros(6)
    sae = np.zeros(6)
    suse = np.zeros(6)
    sv = np.zeros(6)
    sa = np.zeros(6)
    sac = np.zeros(6)
    ssim = np.zeros(6)
    nfalse = np.zeros(6)
    for k in range(n):
        for j in range(6):
            s_kj = S[k, j]
            a_kj = ac_dev[k, j]
            if abs(s_kj) > th[j] and (abs(a_kj) <= th[j] or np.sign(s_kj) != np.sign(a_kj)):
                nfalse[j] += 1.0
            e = S[k, j] - ac_dev[k, j]
            se[j] += e
            sae[j] += abs(e)
            suse[j] += max(P[k, j] / hi[j], P[k, j] / lo[j])
            sv[j] += abs(V[k, j])
            sa[j] += abs(A[k, j])
            sac[j] += ac_dev[k, j]
            ssim[j] += S[k, j]
    me = se / n
    mac = sac / n
    msim = ssim / n
    sq = np.zeros(6)
    num = np.zeros(6)
    aa = np.zeros(6)
    ss = np.zeros(6)
    for k in range(n):
        for j in range(6):
            d = (S[k, j] - ac_dev[k, j]) - me[j]
            sq[j] += d * d
            da = ac_dev[k, j] - mac[j]
            ds = S[k, j] - msim[j]
            num[j] += da * ds
            aa[j] += da * da
            ss[j] += ds * ds
    t_perc = 0.0
    t_var = 0.0
    t_disp = 0.0
    t_mot = 0.0
    for j in range(6):
        t_perc += (sae[j] / n) / th[j]
        t_var += math.sqrt(sq[j] / n) / th[j]
        t_disp += suse[j] / n
        t_mot += 0.5 * ((sv[j] / n) / vmax[j] + (sa[j] / n) / amax[j])
    cnt = 0
    t_cor = 0.0
    for j in range(6):
        if active[j]:
            cnt += 1
            if math.sqrt(ss[j]) <= 1e-12 * math.sqrt(aa[j]):
                rho = 0.0
            else:
                rho = num[j] / math.sqrt(aa[j] * ss[j])
            t_cor += 1.0 - min(max(rho, -1.0), 1.0)
    out[0] = t_perc / 6
    out[1] = t_disp / 6
    out[2] = t_var / 6
    out[3] = t_cor / cnt if cnt else 0.0
    out[4] = t_mot / 6
    t_false = 0.0
    for j in range(6):
        t_false += nfalse[j] / n
    out[5] = t_false / 6
    return use - 1.0


class ScenarioPlan:
    """One scenario's constant inputs of :func:`_terms` (built once per evaluator and scenario)."""

    __slots__ = ("lim", "meta", "coef", "settle", "g", "kz", "ac_dev", "th", "active")

    def __init__(self, evaluator, k: int, g: float):
        from .lti import pack

        sc = evaluator.scenarios[k]
        stage = evaluator._stages[round(sc.dt, 12)]
        lim = evaluator.limits
        self.lim = np.ascontiguousarray(
            np.array([lim.pose_min, lim.pose_max, lim.vel_max, lim.acc_max], float)
        )
        self.meta, self.coef = pack(stage.sys)
        n = stage.sys.nstates
        # steady state x = A x + B u: least squares (min-norm) as LinearStage.steady_state, as a map of u
        self.settle = np.ascontiguousarray(np.linalg.pinv(np.eye(n) - stage.sys.A) @ stage.sys.B)
        self.g = float(g)
        self.kz = float(evaluator.vestibular.otolith[2].K)
        self.ac_dev = np.ascontiguousarray(sc.ac_dev, float)
        self.th = np.ascontiguousarray(evaluator.thresholds, float)
        self.active = np.ascontiguousarray(np.asarray(sc.active, bool))


def scenario_terms(evaluator, pose, vel, acc, k: int, g: float):
    """(terms (6,), envelope excess) of one cabin motion on scenario ``k`` of a
    ``CandidateEvaluator``; NaN terms and ``inf`` when the motion is not finite."""
    plans = evaluator.__dict__.setdefault("_kplans", {})
    plan = plans.get(k)
    if plan is None:
        plan = plans[k] = ScenarioPlan(evaluator, k, g)
    out = np.full(6, np.nan)
    exc = _terms(
        np.ascontiguousarray(pose, float),
        np.ascontiguousarray(vel, float),
        np.ascontiguousarray(acc, float),
        plan.lim,
        plan.meta,
        plan.coef,
        plan.settle,
        plan.g,
        plan.kz,
        plan.ac_dev,
        plan.th,
        plan.active,
        out,
    )
    return out, float(exc)
