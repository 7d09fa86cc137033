"""Discrete-time linear stages with identical batch, streaming and explicit-state forms.

Every linear stage of the chain (vestibular models, classical-washout filters, the optimal
washout filter) is a continuous python-control system discretised here and then run in one of
three forms that agree to rounding:

- ``step(u)``: one sample, stateful (the real-time path);
- ``run(U)``: a whole trace at once (vectorised);
- ``run(U, x0)`` / ``state`` / ``with_state(x)``: explicit state in and out.

Why written by hand: python-control's ``forced_response`` and scipy's ``dlsim`` loop over samples
in Python (seconds for an hour at 100 Hz) and neither has a per-sample step with explicit
state. ``run`` here diagonalises the discrete state matrix and runs each mode as a first-order
recursion through ``scipy.signal.lfilter`` (C speed), falling back to the direct recursion when
the eigenvectors are ill-conditioned.

Convention: x[k+1] = A x[k] + B u[k], y[k] = C x[k] + D u[k].
"""
from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np
from scipy import linalg, signal

#: eigenvector condition number above which ``run`` uses the direct recursion
MODAL_COND_LIMIT = 1e6


@dataclass(frozen=True, eq=False)
class DiscreteSS:
    """A discrete state-space system (A, B, C, D) with sample time ``dt``."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float

    @property
    def nstates(self) -> int:
        return self.A.shape[0]

    @property
    def ninputs(self) -> int:
        return self.B.shape[1]

    @property
    def noutputs(self) -> int:
        return self.C.shape[0]


def discretize(sys: control.StateSpace | control.TransferFunction, dt: float,
               method: str = "zoh") -> DiscreteSS:
    """Discretise a continuous LTI system.

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        Continuous-time system (converted to state space).
    dt : float
        Sample time, s.
    method : {'zoh', 'bilinear', 'foh'}
        Discretisation method (scipy.signal.cont2discrete).
    """
    ss = control.ss(sys)
    A, B, C, D = (np.asarray(m, float) for m in (ss.A, ss.B, ss.C, ss.D))
    if A.shape[0] == 0:
        return DiscreteSS(A.reshape(0, 0), B.reshape(0, D.shape[1]), C.reshape(D.shape[0], 0), D, dt)
    Ad, Bd, Cd, Dd, _ = signal.cont2discrete((A, B, C, D), dt, method=method)
    return DiscreteSS(np.ascontiguousarray(Ad), np.ascontiguousarray(Bd),
                      np.ascontiguousarray(Cd), np.ascontiguousarray(Dd), dt)


def block_diag_ss(systems: list[DiscreteSS]) -> DiscreteSS:
    """Stack independent systems (inputs, states and outputs concatenated)."""
    dt = systems[0].dt
    A = linalg.block_diag(*[s.A for s in systems]) if any(s.nstates for s in systems) else np.zeros((0, 0))
    B = linalg.block_diag(*[s.B for s in systems])
    C = linalg.block_diag(*[s.C for s in systems])
    D = linalg.block_diag(*[s.D for s in systems])
    n = sum(s.nstates for s in systems)
    B = B.reshape(n, -1) if n else np.zeros((0, sum(s.ninputs for s in systems)))
    C = C.reshape(-1, n) if n else np.zeros((sum(s.noutputs for s in systems), 0))
    return DiscreteSS(A.reshape(n, n), B, C, D, dt)


class LinearStage:
    """Run a :class:`DiscreteSS` in batch, streaming or explicit-state form.

    Parameters
    ----------
    sys : DiscreteSS
        The discrete system.
    """

    def __init__(self, sys: DiscreteSS):
        self.sys = sys
        n = sys.nstates
        self._x = np.zeros(n)
        self._modal = None
        if n:
            lam, V = linalg.eig(sys.A)
            cond = np.linalg.cond(V)
            if np.isfinite(cond) and cond < MODAL_COND_LIMIT:
                Vinv = linalg.inv(V)
                self._modal = (lam, V, Vinv, Vinv @ sys.B, sys.C @ V)

    # --------------------------------------------------------------- state
    @property
    def state(self) -> np.ndarray:
        """Copy of the current state vector, shape (nstates,)."""
        return self._x.copy()

    def with_state(self, x: np.ndarray) -> LinearStage:
        """A copy of this stage (sharing the system) whose state is ``x``."""
        new = object.__new__(LinearStage)
        new.sys, new._modal = self.sys, self._modal
        new._x = np.array(x, dtype=float).reshape(self.sys.nstates)
        return new

    def reset(self, x: np.ndarray | None = None) -> None:
        """Set the state to ``x`` (default zero)."""
        self._x = np.zeros(self.sys.nstates) if x is None else np.array(x, float).reshape(self.sys.nstates)

    def steady_state(self, u: np.ndarray) -> np.ndarray:
        """State at which a constant input ``u`` keeps the system at rest (x = A x + B u).

        Integrating modes (eigenvalue 1) get the least-squares solution.
        """
        n = self.sys.nstates
        if n == 0:
            return np.zeros(0)
        M = np.eye(n) - self.sys.A
        return np.linalg.lstsq(M, self.sys.B @ np.asarray(u, float), rcond=None)[0]

    # --------------------------------------------------------------- streaming
    def step(self, u: np.ndarray) -> np.ndarray:
        """Advance one sample: return y[k] = C x[k] + D u[k], then x[k+1] = A x[k] + B u[k]."""
        s = self.sys
        u = np.asarray(u, float)
        y = s.C @ self._x + s.D @ u
        self._x = s.A @ self._x + s.B @ u
        return y

    # --------------------------------------------------------------- batch
    def run(self, U: np.ndarray, x0: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Run a whole input sequence.

        Parameters
        ----------
        U : ndarray, shape (n, ninputs)
            Inputs, one row per sample.
        x0 : ndarray, shape (nstates,), optional
            Initial state (default: the stage's current state). The stage's state is not changed.

        Returns
        -------
        Y : ndarray, shape (n, noutputs)
            Outputs.
        x_end : ndarray, shape (nstates,)
            State after the last sample (to continue with ``with_state``).
        """
        s = self.sys
        U = np.asarray(U, float).reshape(-1, s.ninputs)
        x0 = self._x if x0 is None else np.asarray(x0, float).reshape(s.nstates)
        N = U.shape[0]
        if s.nstates == 0:
            return U @ s.D.T, np.zeros(0)
        if self._modal is not None:
            lam, V, Vinv, Bm, Cm = self._modal
            GT = Bm @ U.T  # (n, N): drive of each mode, one contiguous row per mode
            z0 = Vinv @ x0
            ZT = np.empty((lam.size, N), dtype=complex)
            ZT[:, 0] = z0
            for i in range(lam.size):
                # z[k+1] = lam z[k] + g[k]; ZT[i] holds z[0..N-1] (the state before each sample)
                if N > 1:
                    li, gi = lam[i], GT[i, :-1]
                    if li.imag == 0.0 and not np.any(gi.imag) and z0[i].imag == 0.0:
                        zz, _ = signal.lfilter([1.0], [1.0, -li.real], gi.real, zi=[li.real * z0[i].real])
                    else:
                        zz, _ = signal.lfilter([1.0], [1.0, -li], gi, zi=[li * z0[i]])
                    ZT[i, 1:] = zz
            zend = lam * ZT[:, -1] + GT[:, -1]
            Y = (Cm @ ZT).real.T + U @ s.D.T
            x_end = (V @ zend).real
            return Y, x_end
        X = np.empty((N, s.nstates))
        x = x0.copy()
        A, B = s.A, s.B
        for k in range(N):
            X[k] = x
            x = A @ x + B @ U[k]
        return X @ s.C.T + U @ s.D.T, x


def derivative_chain(den: np.ndarray, orders: tuple[int, ...], gain: float = 1.0) -> control.StateSpace:
    """State space of y_j = gain * s^orders[j] / den(s) u, sharing one state vector.

    The realisation is the controllable canonical form of 1/den(s) (states xi, xi', ..),
    so the outputs are exact derivatives of each other (a position, its velocity and its
    acceleration come from one filter, not three).

    Parameters
    ----------
    den : array_like
        Denominator coefficients, highest power first.
    orders : tuple of int
        Powers of s in the numerators; each at most ``len(den) - 1`` (proper).
    """
    den = np.asarray(den, float)
    den = den / den[0]
    n = den.size - 1
    if max(orders) > n:
        raise ValueError("derivative_chain: numerator order above denominator order")
    A = np.zeros((n, n))
    A[:-1, 1:] = np.eye(n - 1)
    A[-1, :] = -den[::-1][:-1]
    B = np.zeros((n, 1))
    B[-1, 0] = 1.0
    C = np.zeros((len(orders), n))
    D = np.zeros((len(orders), 1))
    for j, k in enumerate(orders):
        if k < n:
            C[j, k] = gain
        else:
            C[j, :] = gain * A[-1, :]
            D[j, 0] = gain
    return control.ss(A, B, C, D)
