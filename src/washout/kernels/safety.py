"""Compiled path-preserving safety filter: the streaming step and the batch run.

Replaces :meth:`washout.platform.safety.SafetyFilter.step` (the reference: Python floats,
tuples and a deque of vertices, about 20 us per limited sample) and
:meth:`~washout.platform.safety.SafetyFilter.run` (vectorised pass-through on blocks, every
other sample handed to the Python step) by :func:`step` and :func:`run`: the same decisions and
arithmetic, operation for operation (the filter's rules are documented in
:mod:`washout.platform.safety`), on fixed arrays: no allocation in the cycle, the limited
path in the same compiled code as the free one. ``run`` is the streaming step in a loop, so
batch and streaming agree to the last bit.

Data (all float64; packed and unpacked by the Python object, which keeps the reference state
as the interchange form: ``state``, ``with_state``, ``report``):

``C`` constants (:data:`NC`): ranges, per-step limits, neutral, timers, mode.
``S`` state (:data:`NS`): output, last displacement, reference, mode flags, the pending target,
the effective range, the last sample's outputs and the report accumulators; the path queue's
head and length.
``P`` path queue (``cap``, 16), a ring buffer: vertex point (0-5), reference (6-12), tag (13),
command point (14), sample index (15). Its length is bounded by the filter's own rules (at most
``MAX_LAG_S`` of samples plus one: older parts are short-cut); ``cap`` = that bound + 8.
``K`` keep-out parameters (:func:`washout.kernels.ik.keepout_params`), used when ``C[HASKO]``.
``W`` scratch (:data:`NW`).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import njit
from .ik import path_ok as _ko_path_ok
from .ik import point_ok as _ko_point_ok

__all__ = ["step", "run", "NC", "NS", "NW"]

# flags (washout.platform.safety)
POSITION, SPEED, ACCELERATION, KEEP_OUT, HOLD, RECOVER, ENVELOPE = 1, 2, 4, 8, 16, 32, 64
_END = 1 << 15
CMD, MODIFIED, REJOIN = 0, 1, 2
WALK_SEGMENTS = 64
BISECT_STEPS = 12
END_DECEL = 0.5
CORNER_ETA = 0.5

# ---- C layout
C_LO, C_HI, C_HLO, C_HHI, C_SV, C_U, C_INVU, C_VMAX, C_AMAX, C_Q0, C_NREF = (6 * i for i in range(11))
C_SMAX, C_OOR, C_FAULTN, C_STALLN, C_LAGN, C_CLIP, C_HASKO, C_DT, C_SMX = range(66, 75)
NC = 75
# ---- S layout
S_Q, S_D, S_REF = 0, 6, 12
S_KOWN, S_ONPATH, S_GAP, S_HOMING, S_PEND = 19, 20, 21, 22, 23
S_PV, S_PR, S_PC, S_PK = 24, 30, 37, 38
S_STAT, S_CSIG, S_INVR, S_STALL = 39, 40, 41, 42
S_LOE, S_HIE, S_WIDE = 43, 49, 55
S_FLAGS, S_OONP, S_LAG = 56, 57, 58
S_NS, S_NLIM, S_CNT, S_VIOL, S_CORR, S_MAXLAG = 59, 60, 61, 68, 86, 92
S_PHEAD, S_PLEN = 93, 94
S_TPREV, S_CVEL = 95, 101  # the last target, the command's last step (6 each)
NS = 107
# ---- W layout (scratch)
W_KO = 0  # 128: keep-out scratch
W_LOB, W_HIB, W_PT, W_QN, W_E, W_A, W_B, W_C, W_T, W_REF = (128 + 8 * i for i in range(10))
W_TGT, W_V, W_ROW, W_NR = 216, 224, 232, 248  # target (6), vertex (6), path row (16), ref (7)
W_REL = 256  # (WALK_SEGMENTS, 6)
W_LN = W_REL + 6 * WALK_SEGMENTS  # WALK_SEGMENTS + 1
W_CUM = W_LN + WALK_SEGMENTS + 2  # WALK_SEGMENTS + 2
W_DIR = W_CUM + WALK_SEGMENTS + 3  # 6: the last direction
W_CI = W_DIR + 6  # corner vertex indices, WALK_SEGMENTS + 1
W_CV = W_CI + WALK_SEGMENTS + 2  # corner speeds
W_DIRS = W_CV + WALK_SEGMENTS + 2  # segment directions, (WALK_SEGMENTS + 2, 6)
W_SEGS = W_DIRS + 6 * (WALK_SEGMENTS + 2)  # indices of the segments of non-zero length
NW = W_SEGS + WALK_SEGMENTS + 2
# lookahead bookkeeping stored in W
W_NLN = W_KO + 120  # number of segment lengths
W_NCO = W_KO + 121  # number of corners
W_TOT = W_KO + 122
W_FAR = W_KO + 123


# --------------------------------------------------------------------------- helpers
@njit
def _pmax(a, b):  # pragma: no cover - compiled
    """Python's ``max(a, b)``."""
    return b if b > a else a


@njit
def _pmin(a, b):  # pragma: no cover - compiled
    """Python's ``min(a, b)``."""
    return b if b < a else a


@njit
def brake_factor(sigma):  # pragma: no cover - compiled
    if sigma <= 1.0:
        return 0.0
    n = -np.floor(-sigma) - 1.0
    return n - n * (n + 1.0) * 0.5 / sigma


@njit
def _row(C, S, P, j):  # pragma: no cover - compiled
    """Ring-buffer row of path vertex ``j`` (0 = the next)."""
    cap = P.shape[0]
    return (int(S[S_PHEAD]) + j) % cap


@njit
def _popleft(S, P):  # pragma: no cover - compiled
    S[S_PHEAD] = (int(S[S_PHEAD]) + 1) % P.shape[0]
    S[S_PLEN] -= 1


@njit
def _push(S, P, v, ref, tag, cmdpt, k):  # pragma: no cover - compiled
    n = int(S[S_PLEN])
    cap = P.shape[0]
    if n >= cap:
        raise ValueError("safety filter path queue overflow")
    r = P[(int(S[S_PHEAD]) + n) % cap]
    for i in range(6):
        r[i] = v[i]
    for i in range(7):
        r[6 + i] = ref[i]
    r[13] = tag
    r[14] = 1.0 if cmdpt else 0.0
    r[15] = k
    S[S_PLEN] = n + 1


@njit
def _clear(S):  # pragma: no cover - compiled
    S[S_PHEAD] = 0.0
    S[S_PLEN] = 0.0


@njit
def _inside(C, t):  # pragma: no cover - compiled
    for i in range(6):
        if not C[C_LO + i] <= t[i] <= C[C_HI + i]:
            return False
    return True


@njit
def _same(C, a, b):  # pragma: no cover - compiled
    for i in range(6):
        if abs(a[i] - b[i]) * C[C_INVU + i] > 1e-9:
            return False
    return True


@njit
def _stop_ok(C, S, K, W, q, D, qn, use_lrem, j, tau, exact=True):  # pragma: no cover - compiled
    """``SafetyFilter._stop_ok``; ``qn`` the point after the step; the path left is the
    lookahead in ``W`` from (segment ``j``, fraction ``tau``) when ``use_lrem``.

    ``exact`` False: only whether the result is 0 matters (the bisection), so the cheap test
    of the path left goes before the keep-out check (the same truth value).
    """
    sig = 0.0
    for i in range(6):
        a = abs(D[i]) * C[C_INVU + i]
        if a > sig:
            sig = a
    f = brake_factor(sig)
    for i in range(6):
        e = qn[i] + D[i] * f
        if e < S[S_LOE + i] or e > S[S_HIE + i]:
            return POSITION
    if use_lrem and not exact and _lrem_fails(S, W, sig, j, tau):
        return _END
    if C[C_HASKO] != 0.0:
        E = W[W_E : W_E + 6]
        for i in range(6):
            E[i] = D[i] * f
        if not _ko_path_ok(K, q, qn, E, W[W_KO : W_KO + 120]):
            return KEEP_OUT
    if use_lrem and exact and _lrem_fails(S, W, sig, j, tau):
        return _END
    return 0


@njit
def _lrem_fails(S, W, sig, j, tau):  # pragma: no cover - compiled
    """Could a stop from normalised speed ``sig`` not be made within the path left (corners
    and the end of the path, from segment ``j`` fraction ``tau``)?"""
    ln = W[W_LN:]
    cum = W[W_CUM:]
    t = tau if tau <= 1.0 else 1.0  # min(tau, 1.0)
    base = cum[j] + t * ln[j]
    nco = int(W[W_NCO])
    for c in range(nco):
        m = int(W[W_CI + c])
        if m >= j:
            if _end_fails(sig, W[W_CV + c], cum[m + 1] - base):
                return True
    if W[W_FAR] == 0.0:
        if _end_fails(sig, S[S_CSIG], W[W_TOT] - base):
            return True
    return False


@njit
def _end_fails(sig, cap, dist):  # pragma: no cover - compiled
    e = sig - cap - 1.0
    if e > 0.0:
        sr = e / END_DECEL
        if END_DECEL * sr * brake_factor(sr) + e > dist * (1.0 + 1e-9) + 1e-12:
            return True
    return False


@njit
def _passes(C, S, K, W, q, d, t):  # pragma: no cover - compiled
    for i in range(6):
        D = t[i] - q[i]
        if D > C[C_SV + i] or D < -C[C_SV + i] or D - d[i] > C[C_U + i] or d[i] - D > C[C_U + i]:
            return False
    Dv = W[W_A : W_A + 6]
    for i in range(6):
        Dv[i] = t[i] - q[i]
    return _stop_ok(C, S, K, W, q, Dv, t, False, 0, 0.0) == 0


@njit
def _go_neutral(C, S, P, W, k):  # pragma: no cover - compiled
    _clear(S)
    ref = W[W_NR : W_NR + 7]
    for i in range(6):
        ref[i] = C[C_NREF + i]
    ref[6] = k
    _push(S, P, C[C_Q0 : C_Q0 + 6], ref, REJOIN, False, k)
    S[S_HOMING] = 1.0
    S[S_STALL] = 0.0


@njit
def _append(C, S, P, v, ref, tag, cmdpt, k):  # pragma: no cover - compiled
    """``SafetyFilter._append``."""
    S[S_STAT] = 0.0
    if tag == CMD and not cmdpt:
        tag = MODIFIED
    n = int(S[S_PLEN])
    q = S[S_Q : S_Q + 6]
    if n:
        last = P[_row(C, S, P, n - 1)]
        if _same(C, v, last[0:6]):
            S[S_STAT] = 1.0
            for i in range(6):
                last[i] = v[i]
            for i in range(7):
                last[6 + i] = ref[i]
            last[14] = 1.0 if (last[14] != 0.0 and cmdpt) else 0.0
            last[15] = k
            return
        if tag == CMD and last[14] == 0.0:
            tag = MODIFIED
        cs = abs(v[0] - last[0]) * C[C_INVU]
        for i in range(1, 6):
            cs = _pmax(cs, abs(v[i] - last[i]) * C[C_INVU + i])
        S[S_CSIG] = cs
    else:
        if _same(C, v, q):
            S[S_STAT] = 1.0
            for i in range(7):
                S[S_REF + i] = ref[i]
            S[S_KOWN] = k
            on = S[S_ONPATH] != 0.0
            S[S_ONPATH] = 1.0 if (cmdpt and (on or tag != REJOIN)) else 0.0
            return
        if tag == CMD and S[S_ONPATH] == 0.0:
            tag = MODIFIED
        if tag == REJOIN:
            S[S_CSIG] = 0.0
        else:
            cs = abs(v[0] - q[0]) * C[C_INVU]
            for i in range(1, 6):
                cs = _pmax(cs, abs(v[i] - q[i]) * C[C_INVU + i])
            S[S_CSIG] = cs
    _push(S, P, v, ref, tag, cmdpt, k)


@njit
def _tangent_brake(C, S, q, d, out):  # pragma: no cover - compiled
    sig = 0.0
    for i in range(6):
        a = abs(d[i]) * C[C_INVU + i]
        if a > sig:
            sig = a
    S[S_ONPATH] = 0.0
    if sig <= 1.0:
        for i in range(6):
            out[i] = q[i]
        return
    s = 1.0 - 1.0 / sig
    for i in range(6):
        out[i] = q[i] + d[i] * s


@njit
def _point(W, j, tau, out):  # pragma: no cover - compiled
    """``SafetyFilter._point``: the displacement to fraction ``tau`` of segment ``j``."""
    rel = W[W_REL:]
    if tau >= 1.0:
        for i in range(6):
            out[i] = rel[6 * j + i]
        return
    for i in range(6):
        a = rel[6 * (j - 1) + i] if j > 0 else 0.0
        out[i] = a + tau * (rel[6 * j + i] - a)


@njit
def _extend_end(C, S, P, K, W, q, lo_b, hi_b, out):  # pragma: no cover - compiled
    """``SafetyFilter._extend_end``; True (and ``out``) when there is such a point."""
    n = int(S[S_PLEN])
    E = P[_row(C, S, P, n - 1)]
    Sv = P[_row(C, S, P, n - 2)] if n >= 2 else S[S_Q : S_Q + 6]
    t0, t1 = 0.0, math.inf
    Dd = W[W_B : W_B + 6]
    Aa = W[W_C : W_C + 6]
    for i in range(6):
        Dd[i] = E[i] - Sv[i]
        Aa[i] = E[i] - q[i]
    for i in range(6):
        Di, Ai = Dd[i], Aa[i]
        if Di > 0.0:
            ta, tb = (lo_b[i] - Ai) / Di, (hi_b[i] - Ai) / Di
        elif Di < 0.0:
            ta, tb = (hi_b[i] - Ai) / Di, (lo_b[i] - Ai) / Di
        else:
            if lo_b[i] <= Ai <= hi_b[i]:
                continue
            return False
        t0 = _pmax(t0, ta)
        t1 = _pmin(t1, tb)
    if not t0 <= t1 or t0 > 1e6:
        return False
    c = W[W_T : W_T + 6]
    for i in range(6):
        c[i] = Aa[i] + t0 * Dd[i]
    if _stop_here(C, S, K, W, q, c):
        return False
    for i in range(6):
        out[i] = q[i] + c[i]
    return True


@njit
def _stop_at(C, S, K, W, q, D, j, tau, exact):  # pragma: no cover - compiled
    """``_stop_ok(q, D, lrem(j, tau))`` with ``qn = q + D``."""
    qn = W[W_QN : W_QN + 6]
    for i in range(6):
        qn[i] = q[i] + D[i]
    return _stop_ok(C, S, K, W, q, D, qn, True, j, tau, exact)


@njit
def _stop_here(C, S, K, W, q, D):  # pragma: no cover - compiled
    """``_stop_ok(q, D)`` with ``qn = q + D`` and the whole lookahead left (no path position)."""
    qn = W[W_QN : W_QN + 6]
    for i in range(6):
        qn[i] = q[i] + D[i]
    return _stop_ok(C, S, K, W, q, D, qn, False, 0, 0.0)


_RETRY = 1 << 14


@njit
def _advance(C, S, P, K, W, q, d, final, out):  # pragma: no cover - compiled
    """``SafetyFilter._advance``: the next point into ``out``; returns the flags (a second
    walk after :func:`_skip_passed` re-anchored the path)."""
    r = _walk(C, S, P, K, W, q, d, final, out, True)
    if r == _RETRY:
        r = _walk(C, S, P, K, W, q, d, final, out, False)
    return r


@njit
def _skip_passed(C, S, P, W, q):  # pragma: no cover - compiled
    """``SafetyFilter._skip_passed``: drop the vertices the cabin has passed, off the path."""
    plen = int(S[S_PLEN])
    n = plen if plen < WALK_SEGMENTS + 1 else WALK_SEGMENTS + 1
    if n < 2:
        return False
    iu = C[C_INVU : C_INVU + 6]
    v0 = P[_row(C, S, P, 0)]
    best_d2 = 0.0
    for i in range(6):
        best_d2 = best_d2 + (q[i] - v0[i]) * (q[i] - v0[i]) * (iu[i] * iu[i])
    best_j, best_tau = -1, 0.0
    for j in range(n - 1):
        A = P[_row(C, S, P, j)]
        B = P[_row(C, S, P, j + 1)]
        den = 0.0
        num = 0.0
        for i in range(6):
            Di = B[i] - A[i]
            w2 = iu[i] * iu[i]
            den = den + Di * Di * w2
            num = num + (q[i] - A[i]) * Di * w2
        if not den > 0.0:
            continue
        tau = _pmin(_pmax(num / den, 0.0), 1.0)
        d2 = 0.0
        for i in range(6):
            e = q[i] - A[i] - tau * (B[i] - A[i])
            d2 = d2 + e * e * (iu[i] * iu[i])
        span = abs(B[0] - A[0]) * iu[0]
        for i in range(1, 6):
            span = _pmax(span, abs(B[i] - A[i]) * iu[i])
        if d2 < best_d2 and tau * span > 1e-9:
            best_d2, best_j, best_tau = d2, j, tau
    if best_j < 0:
        return False
    ref_a = W[W_REF : W_REF + 7]
    k_a = 0.0
    for _ in range(best_j + 1):
        v = P[_row(C, S, P, 0)]
        for i in range(7):
            ref_a[i] = v[6 + i]
        k_a = v[15]
        _popleft(S, P)
    v = P[_row(C, S, P, 0)]
    for i in range(7):
        S[S_REF + i] = ref_a[i] + best_tau * (v[6 + i] - ref_a[i])
    S[S_KOWN] = k_a + best_tau * (v[15] - k_a)
    v[13] = REJOIN
    S[S_ONPATH] = 0.0
    return True


@njit
def _closing(h, u):  # pragma: no cover - compiled
    """``washout.platform.safety._closing``: the largest step towards a point ``h`` away that
    can still brake (falling by ``u`` per step) to a stop on it."""
    n0 = float(math.floor((math.sqrt(8.0 * h / u + 1.0) - 1.0) * 0.5))
    nm = n0 - 1.0 if n0 - 1.0 > 0.0 else 0.0
    g0 = h / (n0 + 1.0) + u * n0 * 0.5
    g1 = h / (n0 + 2.0) + u * (n0 + 1.0) * 0.5
    gm = h / (nm + 1.0) + u * nm * 0.5
    g = g0 if g0 < g1 else g1
    return g if g < gm else gm


@njit
def _track(C, S, P, K, W, q, d, lo_b, hi_b, final, out):  # pragma: no cover - compiled
    """``SafetyFilter._track`` into ``out``; False where it does not apply."""
    iu = C[C_INVU : C_INVU + 6]
    sg = 0.0
    for i in range(6):
        a = abs(d[i]) * iu[i]
        if i == 0 or a > sg:
            sg = a
    left = 0.5 * sg * (sg + 1.0)
    plen = int(S[S_PLEN])
    for m in range(plen):
        vq = P[_row(C, S, P, m)]
        x = 0.0
        for i in range(6):
            pv = q[i] if m == 0 else P[_row(C, S, P, m - 1)][i]
            y = abs(vq[i] - pv) * iu[i]
            if i == 0 or y > x:
                x = y
        left -= x
        if left <= 0.0:
            return False
    E = P[_row(C, S, P, plen - 1)]
    c = W[W_T : W_T + 6]
    for i in range(6):
        cv = 0.0 if final else S[S_CVEL + i]
        e = E[i] - cv - q[i]
        h = abs(e)
        w = _closing(h, END_DECEL * C[C_U + i]) if h > 0.0 else 0.0
        x = cv + w if e > 0.0 else cv - w
        c[i] = _pmin(_pmax(x, lo_b[i]), hi_b[i])
    if _stop_here(C, S, K, W, q, c):
        return False
    for i in range(6):
        out[i] = q[i] + c[i]
    return True


@njit
def _aim(C, rel, nseg, d, out):  # pragma: no cover - compiled
    """``SafetyFilter._aim``: the point a braking distance along the walked path, into ``out``."""
    iu = C[C_INVU : C_INVU + 6]
    sg = abs(d[0]) * iu[0]
    for i in range(1, 6):
        sg = _pmax(sg, abs(d[i]) * iu[i])
    left = 0.5 * sg * (sg + 1.0)
    for i in range(6):
        out[i] = rel[i]
    for m in range(nseg - 1):
        a0 = 6 * m
        b0 = 6 * (m + 1)
        L = abs(rel[b0] - rel[a0]) * iu[0]
        for i in range(1, 6):
            L = _pmax(L, abs(rel[b0 + i] - rel[a0 + i]) * iu[i])
        if L > 0.0 and L >= left:
            f = left / L
            for i in range(6):
                out[i] = rel[a0 + i] + f * (rel[b0 + i] - rel[a0 + i])
            return
        left -= L
        for i in range(6):
            out[i] = rel[b0 + i]


@njit
def _walk(C, S, P, K, W, q, d, final, out, reanchor):  # pragma: no cover - compiled
    """One walk of :func:`_advance` (``_RETRY`` after a re-anchoring)."""
    lo_b = W[W_LOB : W_LOB + 6]
    hi_b = W[W_HIB : W_HIB + 6]
    for i in range(6):
        lo_b[i] = _pmax(d[i] - C[C_U + i], -C[C_SV + i])
        hi_b[i] = _pmin(d[i] + C[C_U + i], C[C_SV + i])
    plen = int(S[S_PLEN])
    nseg = plen if plen < WALK_SEGMENTS else WALK_SEGMENTS
    rel = W[W_REL:]
    A = W[W_A : W_A + 6]
    for i in range(6):
        A[i] = 0.0
    have_entry = False
    e_j, e_t = 0, 0.0
    have_best = False
    b_j, b_t = 0, 0.0
    bind = 0
    for j in range(nseg):
        vq = P[_row(C, S, P, j)]
        for i in range(6):
            rel[6 * j + i] = vq[i] - q[i]
        t0, t1, b1 = 0.0, 1.0, 0
        empty = False
        for i in range(6):
            a = A[i]
            Bi = rel[6 * j + i]
            Dl = Bi - a
            if Dl > 0.0:
                ta = (lo_b[i] - a) / Dl
                tb = (hi_b[i] - a) / Dl
                hit_speed = hi_b[i] == C[C_SV + i]
            elif Dl < 0.0:
                ta = (hi_b[i] - a) / Dl
                tb = (lo_b[i] - a) / Dl
                hit_speed = lo_b[i] == -C[C_SV + i]
            else:
                if lo_b[i] <= a <= hi_b[i]:
                    continue
                empty = True
                break
            if ta > t0:
                t0 = ta
            if tb < t1:
                t1 = tb
                b1 = SPEED if hit_speed else ACCELERATION
        if not empty and t0 <= t1:
            if not have_entry:
                have_entry = True
                e_j, e_t = j, t0
            have_best = True
            b_j, b_t = j, t1
            if t1 < 1.0:
                bind = b1
                break
        elif have_entry:
            break
        for i in range(6):
            A[i] = rel[6 * j + i]
    if not have_best:
        moving = False
        for i in range(6):
            if d[i] != 0.0:
                moving = True
        if reanchor and plen and moving and _skip_passed(C, S, P, W, q):
            return _RETRY
        if plen and moving:
            if _extend_end(C, S, P, K, W, q, lo_b, hi_b, out):
                S[S_ONPATH] = 0.0
                return ACCELERATION
            if _track(C, S, P, K, W, q, d, lo_b, hi_b, final, out):
                S[S_ONPATH] = 0.0
                return ACCELERATION
            B0 = W[W_B : W_B + 6]
            _aim(C, rel, nseg, d, B0)
            num = 0.0
            den = 0.0
            for i in range(6):
                w2 = C[C_INVU + i] * C[C_INVU + i]
                num = num + B0[i] * d[i] * w2
                den = den + B0[i] * B0[i] * w2
            tau = _pmin(_pmax(num / den, 0.0), 1.0) if den > 0.0 else 0.0
            c = W[W_T : W_T + 6]
            for i in range(6):
                c[i] = _pmin(_pmax(tau * B0[i], lo_b[i]), hi_b[i])
            if not _stop_here(C, S, K, W, q, c):
                S[S_ONPATH] = 0.0
                for i in range(6):
                    out[i] = q[i] + c[i]
                return ACCELERATION
        _tangent_brake(C, S, q, d, out)
        return ACCELERATION if moving else 0
    if b_t >= 1.0 and b_j == plen - 1 and not bind:
        bind = 0
    elif not bind:
        bind = SPEED
    if final:
        S[S_CSIG] = 0.0
    # look ahead: segment lengths (normalised max-norm), corners
    inv_u = C[C_INVU : C_INVU + 6]
    ln = W[W_LN:]
    cum = W[W_CUM:]
    prev = W[W_B : W_B + 6]
    Bn = W[W_C : W_C + 6]
    for i in range(6):
        prev[i] = 0.0
    tot = 0.0
    far = False
    nln = 0
    nco = 0
    nnz = 0
    cum[0] = 0.0
    for m in range(plen):
        vq = P[_row(C, S, P, m)]
        x = 0.0
        for i in range(6):
            Bn[i] = (vq[i] - q[i]) * inv_u[i]
            y = abs(Bn[i] - prev[i])
            if i == 0 or y > x:
                x = y
        ln[m] = x
        cum[m + 1] = cum[m] + x
        nln = m + 1
        if x > 0.0:
            # direction dl / x
            for i in range(6):
                W[W_DIRS + 6 * m + i] = (Bn[i] - prev[i]) / x
            W[W_SEGS + nnz] = m
            nnz += 1
        tot += x
        for i in range(6):
            prev[i] = Bn[i]
        if (tot > C[C_SMAX] and m > b_j) or m >= WALK_SEGMENTS:
            far = True
            break
    # corners (SafetyFilter._advance): the cap at the end of segment a is min over later
    # segments b of max(span, CORNER_ETA / turn(a, b)), while the span is below it
    smx = C[C_SMX]
    for ia in range(nnz - 1):
        a = int(W[W_SEGS + ia])
        cap = math.inf
        for ib in range(ia + 1, nnz):
            b = int(W[W_SEGS + ib])
            span = cum[b] - cum[a + 1]
            if span >= cap or span >= smx:
                break
            turn = 0.0
            for i in range(6):
                tv = abs(W[W_DIRS + 6 * b + i] - W[W_DIRS + 6 * a + i])
                if i == 0 or tv > turn:
                    turn = tv
            if turn > 1e-12:
                cc = CORNER_ETA / turn
                if span > cc:
                    cc = span
                if cc < cap:
                    cap = cc
        if cap < math.inf:
            W[W_CI + nco] = a
            W[W_CV + nco] = cap
            nco += 1
    W[W_NLN] = nln
    W[W_NCO] = nco
    W[W_TOT] = tot
    W[W_FAR] = 1.0 if far else 0.0
    pt = W[W_PT : W_PT + 6]
    _point(W, b_j, b_t, pt)
    why = _stop_at(C, S, K, W, q, pt, b_j, b_t, True)
    if why:
        bind = (bind or SPEED) if why == _END else why
        lo_s = e_j + e_t
        hi_s = b_j + b_t
        _point(W, e_j, e_t, pt)
        w_lo = _stop_at(C, S, K, W, q, pt, e_j, e_t, True)
        if w_lo and w_lo != _END:
            _tangent_brake(C, S, q, d, out)
            return w_lo
        good = lo_s
        if not w_lo:
            for _ in range(BISECT_STEPS):
                mid = 0.5 * (good + hi_s)
                j = int(mid)
                if j > b_j:
                    j = b_j
                _point(W, j, mid - j, pt)
                if _stop_at(C, S, K, W, q, pt, j, mid - j, False):
                    hi_s = mid
                else:
                    good = mid
        j = int(good)
        if j > b_j:
            j = b_j
        b_j, b_t = j, good - j
        _point(W, b_j, b_t, pt)
    # consume the path up to the new point, carry the reference along
    ref_a = W[W_REF : W_REF + 7]
    for i in range(7):
        ref_a[i] = S[S_REF + i]
    k_a = S[S_KOWN]
    cur_on = S[S_ONPATH] != 0.0
    for _ in range(b_j):
        v = P[_row(C, S, P, 0)]
        for i in range(7):
            ref_a[i] = v[6 + i]
        k_a = v[15]
        cur_on = v[14] != 0.0
        _popleft(S, P)
    v = P[_row(C, S, P, 0)]
    tag = v[13]
    if b_t >= 1.0:
        _popleft(S, P)
        for i in range(6):
            out[i] = v[i]
        for i in range(7):
            S[S_REF + i] = v[6 + i]
        S[S_KOWN] = v[15]
        S[S_ONPATH] = v[14]
    else:
        for i in range(6):
            out[i] = q[i] + pt[i]
        for i in range(7):
            S[S_REF + i] = ref_a[i] + b_t * (v[6 + i] - ref_a[i])
        S[S_KOWN] = k_a + b_t * (v[15] - k_a)
        S[S_ONPATH] = 1.0 if (tag == CMD and cur_on) else 0.0
    if tag == REJOIN:
        bind |= RECOVER
    return bind


@njit
def _bring_inside(C, S, P, t, out):  # pragma: no cover - compiled
    if C[C_CLIP] != 0.0:
        for i in range(6):
            lo, hi = C[C_LO + i], C[C_HI + i]
            out[i] = lo if t[i] < lo else (hi if t[i] > hi else t[i])
        return
    n = int(S[S_PLEN])
    p = P[_row(C, S, P, n - 1)] if n else S[S_Q : S_Q + 6]
    tau = 1.0
    for i in range(6):
        lo, hi = C[C_LO + i], C[C_HI + i]
        dlt = t[i] - p[i]
        if t[i] > hi and dlt > 0.0:
            tau = _pmin(tau, _pmax(hi - p[i], 0.0) / dlt)
        elif t[i] < lo and dlt < 0.0:
            tau = _pmin(tau, _pmax(lo - p[i], 0.0) / -dlt)
    for i in range(6):
        out[i] = _pmin(_pmax(p[i] + tau * (t[i] - p[i]), C[C_LO + i]), C[C_HI + i])


@njit
def step(C, S, P, K, W, target, valid, ref, has_ref, upstream_on, out):  # pragma: no cover - compiled
    """Filter one target (``SafetyFilter.step``) into ``out`` (6); the state updated in place.

    ``ref`` (7) is the reference of the target when ``has_ref`` (else the target and this
    sample's index); after the call ``S`` holds the flags, on-path flag, reference and lag.
    """
    k = S[S_NS]
    S[S_NS] = k + 1.0
    t = W[W_TGT : W_TGT + 6]
    for i in range(6):
        t[i] = target[i]
    q = S[S_Q : S_Q + 6]
    d = S[S_D : S_D + 6]
    if valid:
        for i in range(6):
            if not (-math.inf < t[i] < math.inf):
                valid = False
    r = W[W_REF + 8 : W_REF + 15]
    if has_ref:
        for i in range(7):
            r[i] = ref[i]
    elif valid:
        for i in range(6):
            r[i] = t[i]
        r[6] = k
    if (
        valid
        and S[S_PLEN] == 0.0
        and S[S_GAP] == 0.0
        and S[S_HOMING] == 0.0
        and S[S_WIDE] == 0.0
        and _inside(C, t)
        and _passes(C, S, K, W, q, d, t)
    ):
        for i in range(6):
            d[i] = t[i] - q[i]
            q[i] = t[i]
            out[i] = t[i]
            S[S_CVEL + i] = t[i] - S[S_TPREV + i]
            S[S_TPREV + i] = t[i]
        for i in range(7):
            S[S_REF + i] = r[i]
        S[S_KOWN] = k
        on = 1.0 if upstream_on else 0.0
        S[S_ONPATH] = on
        S[S_INVR] = 0.0
        S[S_STALL] = 0.0
        S[S_FLAGS] = 0.0
        S[S_OONP] = on
        S[S_LAG] = 0.0
        return
    _limited_step(C, S, P, K, W, k, q, d, t, valid, r, upstream_on, out)


@njit
def _limited_step(C, S, P, K, W, k, q, d, t, valid, ref, upstream_on, out):  # pragma: no cover - compiled
    flags = 0
    dt = C[C_DT]
    tag = CMD
    v = W[W_V : W_V + 6]
    is_t = True
    if valid:
        for i in range(6):
            vr = (t[i] - q[i]) / dt
            S[S_VIOL + i] = _pmax(_pmax(S[S_VIOL + i], t[i] - C[C_HI + i]), C[C_LO + i] - t[i])
            S[S_VIOL + 6 + i] = _pmax(S[S_VIOL + 6 + i], abs(vr) - C[C_VMAX + i])
            S[S_VIOL + 12 + i] = _pmax(S[S_VIOL + 12 + i], abs((vr - d[i] / dt) / dt) - C[C_AMAX + i])
        for i in range(6):
            v[i] = t[i]
        if not _inside(C, t):
            _bring_inside(C, S, P, t, v)
            tag = MODIFIED
            is_t = False
            flags |= int(C[C_OOR])
        if C[C_HASKO] != 0.0 and not _ko_point_ok(K, v, W[W_KO : W_KO + 120]):
            flags |= KEEP_OUT
            valid = False
        elif tag == MODIFIED and C[C_CLIP] == 0.0:
            S[S_INVR] += 1.0
        else:
            S[S_INVR] = 0.0
    if valid:
        if S[S_GAP] != 0.0:
            tag = REJOIN
            for i in range(6):
                S[S_CVEL + i] = 0.0
        else:
            for i in range(6):
                S[S_CVEL + i] = v[i] - S[S_TPREV + i]
        for i in range(6):
            S[S_TPREV + i] = v[i]
        S[S_GAP] = 0.0
        cmdpt = is_t and upstream_on
        if S[S_HOMING] != 0.0:
            S[S_PEND] = 1.0
            for i in range(6):
                S[S_PV + i] = v[i]
            for i in range(7):
                S[S_PR + i] = ref[i]
            S[S_PC] = 1.0 if cmdpt else 0.0
            S[S_PK] = k
        else:
            _append(C, S, P, v, ref, tag, cmdpt, k)
    else:
        flags |= HOLD
        S[S_GAP] = 1.0
        S[S_INVR] += 1.0
    if S[S_INVR] >= C[C_FAULTN] and S[S_HOMING] == 0.0:
        _go_neutral(C, S, P, W, k)
        flags |= RECOVER
    # the command is kept at most MAX_LAG_S behind: short-cut an older path
    if S[S_PLEN] != 0.0 and k - S[S_KOWN] > C[C_LAGN] and S[S_HOMING] == 0.0:
        n = int(S[S_PLEN])
        last = P[_row(C, S, P, n - 1)]
        row = W[W_ROW : W_ROW + 16]
        for i in range(16):
            row[i] = last[i]
        _clear(S)
        _push(S, P, row[0:6], row[6:13], REJOIN, row[14] != 0.0, row[15])
    final = S[S_HOMING] != 0.0 or S[S_GAP] != 0.0 or S[S_STAT] != 0.0
    nxt = out
    flags |= _advance(C, S, P, K, W, q, d, final, nxt)
    if S[S_PLEN] != 0.0 and _same(C, nxt, q):
        S[S_STALL] += 1.0
        if S[S_STALL] >= C[C_STALLN] and S[S_HOMING] == 0.0:
            _go_neutral(C, S, P, W, k)
            flags |= RECOVER
    else:
        S[S_STALL] = 0.0
    if S[S_HOMING] != 0.0 and S[S_PLEN] == 0.0:
        S[S_HOMING] = 0.0
        if S[S_PEND] != 0.0:
            _append(C, S, P, S[S_PV : S_PV + 6], S[S_PR : S_PR + 7], REJOIN, S[S_PC] != 0.0, S[S_PK])
            S[S_PEND] = 0.0
        else:
            S[S_GAP] = 1.0
    if S[S_HOMING] != 0.0:
        flags |= RECOVER
    for i in range(6):
        d[i] = nxt[i] - q[i]
        q[i] = nxt[i]
    if S[S_WIDE] != 0.0:
        wide = False
        for i in range(6):
            lo, hi = C[C_LO + i], C[C_HI + i]
            S[S_LOE + i] = _pmin(lo, _pmax(S[S_LOE + i], nxt[i]))
            S[S_HIE + i] = _pmax(hi, _pmin(S[S_HIE + i], nxt[i]))
            if S[S_LOE + i] != lo or S[S_HIE + i] != hi:
                wide = True
        S[S_WIDE] = 1.0 if wide else 0.0
    for b in range(7):
        if flags >> b & 1:
            S[S_CNT + b] += 1.0
    differ = False
    for i in range(6):
        if nxt[i] != t[i]:
            differ = True
    if valid:
        for i in range(6):
            c = abs(t[i] - nxt[i])
            if c > S[S_CORR + i]:
                S[S_CORR + i] = c
    if flags or differ:
        S[S_NLIM] += 1.0
    S[S_FLAGS] = flags
    S[S_OONP] = S[S_ONPATH]
    lag = 0.0 if S[S_PLEN] == 0.0 else (k - S[S_KOWN]) * dt
    S[S_LAG] = lag
    if lag > S[S_MAXLAG] * dt:
        S[S_MAXLAG] = lag / dt


@njit
def run(C, S, P, K, W, T, ok, R, up, out, ref_out, flags, onpath):  # pragma: no cover - compiled
    """:func:`step` over the rows of ``T`` (n, 6) (``SafetyFilter.run``): validity ``ok`` (n,),
    references ``R`` (n, 7), upstream on-path ``up`` (n,); outputs (n, 6), references (n, 7),
    flags (n,) and on-path flags (n,)."""
    for k in range(T.shape[0]):
        step(C, S, P, K, W, T[k], ok[k], R[k], ok[k], up[k], out[k])
        for i in range(7):
            ref_out[k, i] = S[S_REF + i]
        flags[k] = int(S[S_FLAGS])
        onpath[k] = S[S_OONP] != 0.0
