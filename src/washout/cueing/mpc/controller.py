"""One channel of the model-predictive cueing: its condensed QP, plan, fallbacks and motion.

See :mod:`washout.cueing.mpc` for the formulation. A :class:`ChannelController` is driven at
the MPC period: :meth:`ChannelController.solve` builds the QP data for the state at an MPC
sample and solves it (this is what may run on a worker thread), :meth:`ChannelController.interval`
turns the chosen plan (or a fallback) into the loop-rate motion of the next MPC period.
"""

from __future__ import annotations

import math

import numpy as np

from .model import ChannelModel, ReferenceModel, blocking_matrix, condense
from .solvers import QPResult, make_solver

ROT_PAIR_DOFS = (3, 4)  # roll, pitch: the DoFs whose rate carries the tilt-rate bound


class ChannelController:
    """Condensed QP and fallback logic of one channel (see module docstring).

    Parameters
    ----------
    model : ChannelModel
    ref : ReferenceModel
    cfg : MPCConfig
    limits : PlatformLimits
    thresholds : tuple of 6 float
        Perception thresholds (fx fy fz m/s^2, p q r rad/s).
    N : int
        Horizon, MPC periods.
    blocks : tuple of int
        Move-blocking lengths (sum N).
    nsub : int
        Loop samples per MPC period.
    """

    def __init__(
        self,
        model: ChannelModel,
        ref: ReferenceModel,
        cfg,
        limits,
        thresholds,
        N: int,
        blocks: tuple,
        nsub: int,
    ):
        self.model, self.ref, self.cfg = model, ref, cfg
        self.N, self.nsub, self.blocks = N, nsub, tuple(blocks)
        self.name = model.name
        dofs = model.dofs
        nd, nx = model.nu, model.nx
        self.nd = nd
        Ts = model.Ts
        m = cfg.margin
        # ---------------------------------------------------------------- bounds (SI)
        self.acc_max = np.array([limits.acc_max[d] for d in dofs]) * (1.0 - m)
        self.vel_max = np.array([limits.vel_max[d] for d in dofs]) * (1.0 - m)
        inter = self.acc_max * Ts * Ts / 8.0  # largest excursion between MPC samples
        self.pos_lo = np.array([limits.pose_min[d] for d in dofs]) * (1.0 - m) + inter
        self.pos_hi = np.array([limits.pose_max[d] for d in dofs]) * (1.0 - m) - inter
        if np.any(self.pos_lo >= 0) or np.any(self.pos_hi <= 0):
            from ...errors import ConfigError

            raise ConfigError(f"mpc: the envelope of channel {self.name} is too small for margin {m}")
        self.half = np.array([min(-limits.pose_min[d], limits.pose_max[d]) for d in dofs])
        self.vel_true = np.array([limits.vel_max[d] for d in dofs])
        self.tol_pos = 0.5 * m * self.half
        self.tol_vel = 0.5 * m * self.vel_true
        self.rot_pair = [j for j, d in enumerate(dofs) if d in ROT_PAIR_DOFS]
        self.tilt_rate = cfg.tilt_rate_limit * (1.0 - m)
        # the tracker's speed bound: the tilt-rate bound for roll and pitch
        self.track_vmax = self.vel_max.copy()
        for j in self.rot_pair:
            self.track_vmax[j] = min(self.track_vmax[j], self.tilt_rate)
        # ---------------------------------------------------------------- condensed model
        Cc = np.eye(nx)[: 2 * nd]  # pos_0, vel_0, pos_1, vel_1
        Cs = model.C_sensed
        ns = Cs.shape[0]
        self.ns = ns
        Phi_c, Gam_c = condense(model.Ad, model.Bd, Cc, N)
        int_dofs = [j for j, d in enumerate(dofs) if cfg.w_int[d] > 0]
        Ci = np.eye(nx)[list(model.integrals)]
        Phi_i, Gam_i = condense(model.Ad, model.Bd, Ci, N)
        Phi_s, Gam_s = condense(model.Ad, model.Bd, Cs, N)
        Phi_a, Gam_a = condense(ref.Ad, ref.Bd, ref.C, N)
        self.Phi_a, self.Gam_a = Phi_a, Gam_a
        self.D_a = np.kron(np.eye(N), ref.D)
        self._ref_mats = (Phi_a, Gam_a, self.D_a)
        M = blocking_matrix(N, self.blocks, nd)
        self.M = M
        # weights
        axes = [d for d in dofs]  # sensed axis index == dof index here
        ws = np.array([cfg.w_sensed[a] / thresholds[a] ** 2 for a in axes])
        wp = np.array([cfg.w_pos[d] / self.half[j] ** 2 for j, d in enumerate(dofs)])
        wv = np.array([cfg.w_vel[d] / self.vel_true[j] ** 2 for j, d in enumerate(dofs)])
        acc_true = np.array([limits.acc_max[d] for d in dofs])
        wa = np.array([cfg.w_acc[d] / acc_true[j] ** 2 for j, d in enumerate(dofs)])
        wj = np.array([cfg.w_jerk[d] / acc_true[j] ** 2 for j, d in enumerate(dofs)])
        Ws = np.tile(ws, N)
        wc = np.empty(2 * nd)
        wc[0::2], wc[1::2] = wp, wv
        Wc = np.tile(wc, N)
        Wc[-2 * nd :] *= 1.0 + cfg.w_terminal
        Wa = np.tile(wa, N)
        Wj = np.tile(wj, N)
        wi = np.array([cfg.w_int[dofs[j]] / self.half[j] ** 2 for j in int_dofs])  # (int p dt / (half 1 s))^2
        Wi = np.tile(wi, N)
        Dm = np.eye(N * nd) - np.eye(N * nd, k=-nd)  # (D U)_k = u_k - u_{k-1}
        # following the optimal washout filter's predicted motion (w_follow, w_follow_vel):
        # (p_k - p_owf,k)^2 / half^2 and (v_k - v_owf,k)^2 / v_max^2, on the same rows as Wc
        wf = np.empty(2 * nd)
        wf[0::2] = [cfg.w_follow[d] / self.half[j] ** 2 for j, d in enumerate(dofs)]
        wf[1::2] = [cfg.w_follow_vel[d] / self.vel_true[j] ** 2 for j, d in enumerate(dofs)]
        Wf = np.tile(wf, N)
        self.follows = bool(np.any(wf > 0))
        Wc = Wc + Wf
        H = 2.0 * (
            Gam_s.T @ (Ws[:, None] * Gam_s)
            + Gam_c.T @ (Wc[:, None] * Gam_c)
            + Gam_i.T @ (Wi[:, None] * Gam_i)
            + np.diag(Wa)
            + Dm.T @ (Wj[:, None] * Dm)
        )
        Fx = 2.0 * (
            Gam_s.T @ (Ws[:, None] * Phi_s)
            + Gam_c.T @ (Wc[:, None] * Phi_c)
            + Gam_i.T @ (Wi[:, None] * Phi_i)
        )
        Fr = -2.0 * Gam_s.T * Ws[None, :]
        E0 = np.zeros((N * nd, nd))
        E0[:nd] = np.eye(nd)
        Fu = -2.0 * Dm.T @ (Wj[:, None] * E0)
        self.H = 0.5 * (M.T @ H @ M + (M.T @ H @ M).T)
        self.Fx, self.Fr, self.Fu = M.T @ Fx, M.T @ Fr, M.T @ Fu
        #: linear term of the followed motion Y (N 2 nd,: p, v per DoF per step)
        self.F_follow = M.T @ (-2.0 * Gam_c.T * Wf[None, :]) if self.follows else None
        # the reference enters the linear term only: fold its maps in
        self.F_xa = self.Fr @ Phi_a
        self.F_int = self.Fr @ Gam_a
        self.F_in = self.Fr @ self.D_a
        self.Phi_s, self.Gam_s = Phi_s, Gam_s
        nb = len(self.blocks)
        self.lb = -np.tile(self.acc_max, nb)
        self.ub = np.tile(self.acc_max, nb)
        # static row bounds (pos, vel per step) before the per-solve adjustments
        lo = np.empty(2 * nd)
        hi = np.empty(2 * nd)
        lo[0::2], hi[0::2] = self.pos_lo, self.pos_hi
        lo[1::2], hi[1::2] = -self.vel_max, self.vel_max
        self.row_lo = np.tile(lo, N)
        self.row_hi = np.tile(hi, N)
        tl = np.empty(2 * nd)
        tl[0::2], tl[1::2] = self.tol_pos, self.tol_vel
        self.row_tol = np.tile(tl, N)
        if cfg.terminal_brake:
            # the plan ends where full braking stays inside: v_N + c p_N in [c lo, c hi] with
            # c = sqrt(2 a / range), so that v^2 / (2 a) <= the distance to the bound ahead
            c = np.sqrt(2.0 * self.acc_max / (self.pos_hi - self.pos_lo))
            T = np.zeros((2 * nd, N * 2 * nd))
            for j in range(nd):
                T[2 * j, (N - 1) * 2 * nd + 2 * j + 1] = 1.0  # v_N + c p_N
                T[2 * j, (N - 1) * 2 * nd + 2 * j] = c[j]
                T[2 * j + 1, (N - 1) * 2 * nd + 2 * j + 1] = 1.0  # and the same for the lower bound
                T[2 * j + 1, (N - 1) * 2 * nd + 2 * j] = c[j]
            T = T[0::2]
            Phi_c = np.vstack([Phi_c, T @ Phi_c])
            Gam_c_rows = np.vstack([Gam_c, T @ Gam_c])
            self.row_lo = np.concatenate([self.row_lo, c * self.pos_lo])
            self.row_hi = np.concatenate([self.row_hi, c * self.pos_hi])
            self.row_tol = np.concatenate([self.row_tol, c * self.tol_pos])
        else:
            Gam_c_rows = Gam_c
        self.Phi_c = Phi_c
        self.G = Gam_c_rows @ M
        # how far a velocity row may be relaxed at step k (reachability from the current rate)
        self.k_steps = np.arange(1, N + 1, dtype=float)
        self.solver = make_solver(
            cfg.solver,
            self.H,
            self.G,
            self.lb,
            self.ub,
            self.row_lo,
            self.row_hi,
            max_iter=cfg.max_iter,
            time_limit=cfg.time_budget * Ts,
        )
        self.cfg_shift_max = shift_max(cfg, N, Ts)
        self.plan: np.ndarray | None = None
        self.reset_state()

    # ------------------------------------------------------------------ state
    def reset_state(self) -> None:
        self.x = np.zeros(self.model.nx)
        self.u_prev = np.zeros(self.nd)
        #: peak |velocity| and |acceleration| per DoF of the last accepted plan (the demand the
        #: joint-space allocation of :mod:`washout.cueing.mpc.joints` follows)
        self.peak_v = np.zeros(self.nd)
        self.peak_a = np.zeros(self.nd)
        self.plan = None  # (N, nd) accelerations of the last accepted solve
        self.plan_idx = 0
        self.shift_budget = 0

    def settle(
        self, u0: np.ndarray, R: np.ndarray, cfg, thresholds, g: float, follow: np.ndarray | None = None
    ) -> None:
        """Settled start under the constant scaled input u0 (6,) whose horizon reference is R.

        Without active constraints the MPC law is linear and time-invariant, so the closed loop
        has a fixed point: x = Ad x + Bd u, u = first input of -H^-1 (Fx x + Fr R + Fu u). That
        state (cabin at rest, v = 0 and u = 0 follow from the double integrators, tilt at its
        sustained value, sensors settled) is where the MPC stays under u0. If it is outside the
        constraints (an input beyond what the envelope can sustain), the cabin starts at the
        static optimum of the stage cost instead, tilt clipped to the envelope.
        """
        self.reset_state()
        nx, nd = self.model.nx, self.nd
        Kf = -np.linalg.solve(self.H, np.eye(self.H.shape[0]))
        Kf = (self.M @ Kf)[:nd]
        Ad, Bd = self.model.Ad, self.model.Bd
        A = np.block([[np.eye(nx) - Ad, -Bd], [-Kf @ self.Fx, np.eye(nd) - Kf @ self.Fu]])
        lin = self.Fr @ R
        if self.F_follow is not None and follow is not None:
            lin = lin + self.F_follow @ follow
        b = np.concatenate([np.zeros(nx), Kf @ lin])
        try:
            sol = np.linalg.solve(A, b)
        except np.linalg.LinAlgError:
            sol = None
        if sol is not None and np.all(np.isfinite(sol)):
            x = sol[:nx]
            p = x[0 : 2 * nd : 2]
            if np.all(p >= self.pos_lo) and np.all(p <= self.pos_hi):
                x[1 : 2 * nd : 2] = 0.0  # exactly at rest (zero up to rounding already)
                sl = self.model.sensors
                x[sl] = np.linalg.solve(self.model.A[sl, sl], -self.model.A[sl, : 2 * nd] @ x[: 2 * nd])
                self.x = x
                return
        self._settle_static(u0, cfg, thresholds, g)

    def _settle_static(self, u0: np.ndarray, cfg, thresholds, g: float) -> None:
        """Cabin at neutral position, tilt at the static optimum of the stage cost (clipped)."""
        model = self.model
        for j in self.rot_pair:
            d = model.dofs[j]
            trans = 0 if d == 4 else 1
            s = 1.0 if d == 4 else -1.0  # f_x = a_x + g theta, f_y = a_y - g phi
            K = _otolith_dc(model, trans)
            w = cfg.w_sensed[trans] / thresholds[trans] ** 2
            wp = cfg.w_pos[d] / self.half[j] ** 2
            th = s * g * K * K * w * u0[trans] / (K * K * w * g * g + wp)
            self.x[2 * j] = float(np.clip(th, self.pos_lo[j], self.pos_hi[j]))
        # sensors at rest for this cabin pose: A_ss x_s + A_sc x_c = 0
        nc = 2 * self.nd
        A, sl = model.A, model.sensors
        self.x[sl] = np.linalg.solve(A[sl, sl], -A[sl, :nc] @ self.x[:nc])

    # ------------------------------------------------------------------ the QP
    def qp_data(
        self,
        x0: np.ndarray,
        f_ref: np.ndarray,
        w_rot: np.ndarray | None,
        u_prev: np.ndarray,
        vmax: np.ndarray | None = None,
        amax: np.ndarray | None = None,
    ):
        """Linear term and row bounds of the QP at state x0; ``f_ref`` is the reference's part of
        the linear term (Fr R); ``vmax``, ``amax`` (nd,): tighter velocity and acceleration
        bounds for this solve (joint-space constraints), else the envelope's."""
        f = self.Fx @ x0 + f_ref + self.Fu @ u_prev
        free = self.Phi_c @ x0
        lo = self.row_lo.copy()
        hi = self.row_hi.copy()
        nd = self.nd
        Ts = self.model.Ts
        n_steps = self.N * 2 * nd
        lv, hv = lo[:n_steps], hi[:n_steps]  # views: the per-step rows (terminal rows after)
        if vmax is not None:
            for j in range(nd):
                r = slice(2 * j + 1, None, 2 * nd)
                hv[r] = np.minimum(hv[r], vmax[j])
                lv[r] = np.maximum(lv[r], -vmax[j])
        acc = self.acc_max if amax is None else amax
        for j in self.rot_pair:
            r = slice(2 * j + 1, None, 2 * nd)  # rate rows of this DoF
            w = w_rot if w_rot is not None else np.zeros(self.N)
            hv[r] = np.minimum(hv[r], np.maximum(0.0, w) + self.tilt_rate)
            lv[r] = np.maximum(lv[r], np.minimum(0.0, w) - self.tilt_rate)
        for j in range(nd):  # reachability of every rate/velocity row
            r = slice(2 * j + 1, None, 2 * nd)
            v0 = x0[2 * j + 1]
            reach = acc[j] * Ts * self.k_steps
            hv[r] = np.maximum(hv[r], v0 - reach)
            lv[r] = np.minimum(lv[r], v0 + reach)
        return f, lo - free, hi - free, lo, hi, free

    def reference(self, xa0: np.ndarray, Uint: np.ndarray, Uin: np.ndarray) -> np.ndarray:
        """Aircraft pilot's sensed reference over the horizon, (N ns,)."""
        return self.Phi_a @ xa0 + self.Gam_a @ Uint.reshape(-1) + self.D_a @ Uin.reshape(-1)

    def solve(
        self,
        x0: np.ndarray,
        xa0: np.ndarray,
        Uint: np.ndarray,
        Uin: np.ndarray,
        u_prev: np.ndarray,
        vmax: np.ndarray | None = None,
        amax: np.ndarray | None = None,
        follow: np.ndarray | None = None,
    ) -> tuple[QPResult, np.ndarray | None, str]:
        """Solve at state x0; returns (solver result, accepted plan (N, nd) or None, reason).

        ``vmax``, ``amax`` (nd,): per-DoF velocity and acceleration bounds of this solve (the
        joint-space constraints), at most the envelope's; None: the envelope's. ``follow``
        (N 2 nd,): the optimal washout filter's predicted position and velocity of this
        channel's DoF at the end of each MPC period (used when ``w_follow`` is set)."""
        f_ref = self.F_xa @ xa0 + self.F_int @ Uint.reshape(-1) + self.F_in @ Uin.reshape(-1)
        if self.F_follow is not None and follow is not None:
            f_ref = f_ref + self.F_follow @ follow
        w_rot = None
        if self.rot_pair:
            # rate of the aircraft on the pair's rotational axis at each step of the horizon
            w_rot = Uin[:, self.rot_pair[0]]
        f, lo, hi, rlo, rhi, free = self.qp_data(x0, f_ref, w_rot, u_prev, vmax, amax)
        if amax is None:
            lb, ub = self.lb, self.ub
            res = self.solver.solve(f, lo, hi)
        else:
            ub = np.tile(self.amax_of(amax), len(self.blocks))
            lb = -ub
            res = self.solver.solve(f, lo, hi, lb, ub)
        if not res.ok:
            return res, None, "solver"
        if self.cfg.enforce_time_budget and res.time_s > self.cfg.time_budget * self.model.Ts:
            return res, None, "time"
        V = np.clip(res.x, lb, ub)
        rows = free + self.G @ V
        tol = self.row_tol
        if not ((rows >= rlo - tol) & (rows <= rhi + tol)).all():  # also false for NaN
            return res, None, "verify"
        nd, n_steps = self.nd, self.N * 2 * self.nd
        self.peak_v = np.abs(rows[1:n_steps:2]).reshape(self.N, nd).max(axis=0)
        self.peak_a = np.abs(V).reshape(-1, nd).max(axis=0)
        return res, (self.M @ V).reshape(self.N, self.nd), ""

    # ------------------------------------------------------------------ one MPC period
    def interval(self, plan: np.ndarray | None, target: np.ndarray) -> tuple[np.ndarray, str]:
        """Accelerations (nsub, nd) of the next MPC period and which source gave them.

        ``plan``: a freshly accepted plan, or None when the solve failed or was late. Then the
        shifted previous plan is used while its budget lasts, then the limit-respecting tracker
        toward ``target`` (the optimal washout filter's pose for these DoFs).
        """
        if plan is not None:
            self.plan = plan
            self.plan_idx = 0
            self.shift_budget = self.cfg_shift_max
            return np.repeat(plan[:1], self.nsub, axis=0), "mpc"
        if self.plan is not None and self.shift_budget > 0 and self.plan_idx + 1 < self.N:
            self.plan_idx += 1
            self.shift_budget -= 1
            return np.repeat(self.plan[self.plan_idx : self.plan_idx + 1], self.nsub, axis=0), "shifted"
        self.plan = None
        return self.track(target), "optimal"

    def amax_of(self, amax: np.ndarray | None) -> np.ndarray:
        """The acceleration bound (nd,) of a solve given its joint-space bound ``amax`` (None:
        none): the envelope's, or the joint-space one where that is tighter."""
        return self.acc_max if amax is None else np.minimum(amax, self.acc_max)

    def track(self, target: np.ndarray) -> np.ndarray:
        """Loop-rate accelerations toward ``target`` within the channel's limits.

        Per DoF: the speed toward the (clipped) target is capped by a braking profile
        sqrt(2 beta a_max |e|) and the tracker's speed bound; the acceleration that reaches it
        in one loop sample is clipped to a_max. Integration is exact (zero-order hold).
        """
        dt = self.model.dt
        tgt = np.clip(target, self.pos_lo, self.pos_hi)
        p = self.x[0 : 2 * self.nd : 2].copy()
        v = self.x[1 : 2 * self.nd : 2].copy()
        amax, vmax = self.acc_max, self.track_vmax
        acc = np.empty((self.nsub, self.nd))
        for k in range(self.nsub):
            e = tgt - p
            vd = np.sign(e) * np.minimum(vmax, np.sqrt(2.0 * 0.8 * amax * np.abs(e)))
            a = np.clip((vd - v) / dt, -amax, amax)
            acc[k] = a
            p = p + v * dt + 0.5 * a * dt * dt
            v = v + a * dt
        return acc


def _otolith_dc(model: ChannelModel, axis: int) -> float:
    """DC gain of the otolith of ``axis`` in this channel's model (from its realisation)."""
    sl = model.sensors
    A, B, C = model.A, model.B, model.C_sensed
    i = model.dofs.index(axis)
    # the otolith block is driven by the cabin acceleration input of this DoF
    return float(-(C[i, sl] @ np.linalg.solve(A[sl, sl], B[sl, i])))


def shift_max(cfg, N: int, Ts: float) -> int:
    return max(0, min(N - 1, int(math.floor(cfg.shift_max_s / Ts + 1e-9))))
