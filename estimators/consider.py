"""The reported variance with the errors every frame shares (Schmidt consider analysis).

Both estimators weight their readings as if each frame's error were new. Two errors are not:

- the keypoint's scale: kp = p L_assumed / L_true, so a person 8% taller than assumed reads
  8% short on every frame (`c[0]` = delta, the relative error of the assumed S-H length,
  sigma = `scale.initial_sigma`, 0.1: ANSUR II men and women differ by 10%, people within
  each by 6%; a keypoint row's sensitivity is -kp);
- the depth camera's overshoot past `depth_noise.overshoot_start_m` (`c[1]` = b, m per
  metre past the start, sigma = `depth_noise.overshoot_sigma_per_m`; a depth row's
  sensitivity is (p - start)+);
- the depth camera's common-mode ("wavy") error (`c[2]` = u, in units of the stereo RMS
  error `estimators.noise.wavy_sigma_m`, a depth row's sensitivity; on with
  `depth_noise.correlation_s` > 0): the error all samples along the line share in a
  frame, which does not average along the line (the front end's per-frame sigma keeps it
  whole) and lasts as long as the surface the line sees, so u is a first-order Gauss-Markov
  process, u_k = phi u_k-1 + w, phi = exp(-dt / correlation_s), Var u = 1.

Thirty frames a second average a white error away, not these, so the filter's own P
promises far less than it delivers at range (NEES 5-10 past 4 m, bench/results/held_out.md).
`ConsiderCovariance` carries the true covariance of the estimate's error x^ - x under that
model, for the gains the estimator actually uses (computed here from the estimator's own
P^- and R, frozen components included): with A = I - K h^T and a reading z = h^T x + m^T c
+ v, Var v = R_w (the reading's white part), Phi = diag(1, 1, phi) over one step,

    prediction   P_ee <- F P_ee F^T + Q,   P_ec <- F P_ec Phi
    reading      P_ee <- A P_ee A^T + A P_ec m K^T + K m^T P_ce A^T + K (m^T P_cc m + R_w) K^T
                 P_ec <- A P_ec + K m^T P_cc

(delta and b are constant over a track: the person and the camera do not change; P_cc is
diagonal and constant, u being stationary). The estimate itself
is unchanged: this is what the estimator reports as `variance_m2`; its gates keep its own P.
A component the state estimates (`scale.enabled`, `depth_bias.enabled`) is not considered:
the state carries it. Tests: `tests/estimators/test_consider.py` (against a Monte Carlo of
the filter and the augmented-state algebra).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from estimators.config import EstimatorConfig
from estimators.noise import wavy_sigma_m
from estimators.state import (
    FloatMatrix,
    FloatVector,
    Matrix,
    Vector,
    gain_floats,
    rank_two_floats,
)

__all__ = [
    "DELTA",
    "DIFFUSE_M2",
    "OVERSHOOT",
    "WAVY",
    "ConsiderCovariance",
    "ConsiderRow",
    "considered_sigmas",
]

DELTA, OVERSHOOT, WAVY = 0, 1, 2  # the indices of the considered errors in c
N_CONSIDERED = 3
# The variance that stands for "no prior" on the distance at a track's start, m^2 (the
# smoother's first frame has no prior on p: its readings alone set it).
DIFFUSE_M2 = 1e6


class ConsiderRow(NamedTuple):
    """One reading as the consider analysis needs it: row `h`, the estimator's variance
    `R_filter`, the white part `R_white` (m^2) and the sensitivity `m` to c; `h_error`: the
    row the reading's true error has on the state's error where it is not `h` (None: `h`).

    The smoother with the scale (`scale.enabled`) takes a keypoint on a frame that does not
    teach s as a reading s^ kp of p (row u_p) and folds s's uncertainty into its variance as
    if it were new on every frame; its true error kp (s^ - s) + s v is shared with every
    other such frame through s's error: `h_error` = u_p - kp u_s, `R_white` = (s sigma)^2."""

    h: Vector | FloatVector
    R_filter: float
    R_white: float
    m: FloatVector
    h_error: Vector | FloatVector | None = None


def considered_sigmas(config: EstimatorConfig) -> tuple[float, float, float]:
    """(sigma of delta, sigma of b, sigma of u) for `config`; 0 for one the state estimates
    or the config switches off (`consider.enabled` false: all 0; u, in units of the sensor's
    sigma, is 1 with `depth_noise.correlation_s` > 0)."""
    if not config.consider.enabled:
        return 0.0, 0.0, 0.0
    delta = 0.0 if config.scale.enabled else config.scale.initial_sigma
    overshoot = 0.0 if config.depth_bias.enabled else config.depth_noise.overshoot_sigma_per_m
    wavy = 1.0 if config.depth_noise.correlation_s > 0 else 0.0
    return delta, overshoot, wavy


class ConsiderCovariance:
    """Cov(x^ - x) and Cov(x^ - x, c) of one track, for a state of `dim` components.

    `sigmas`: the considered errors' standard deviations (`considered_sigmas`);
    `correlation_s`: u's correlation time (s; `depth_noise.correlation_s`, used where u's
    sigma is > 0). Call `start` when the estimator (re)starts a track, `predict` for each
    motion step and `correct` for each reading it applies, in its order.
    """

    def __init__(
        self, dim: int, sigmas: tuple[float, float, float], correlation_s: float = 0.0
    ) -> None:
        if sigmas[WAVY] > 0 and not correlation_s > 0:
            raise ValueError(
                f"a considered wavy error needs correlation_s > 0, got {correlation_s}"
            )
        self.dim = dim
        self.sigmas = sigmas  # sets `active` too
        self.correlation_s = correlation_s
        self._var_c = [sigma * sigma for sigma in sigmas]  # P_cc (diagonal)
        # On Python floats, as `state.correct_floats`: a few entries, where numpy's per-call
        # cost would exceed the EKF's whole update.
        self._E: FloatMatrix = [[0.0] * dim for _ in range(dim)]  # P_ee
        self._C: FloatMatrix = [[0.0] * N_CONSIDERED for _ in range(dim)]  # P_ec
        # b's sigma per metre at a distance past the start where it is not one slope
        # (`depth_noise.overshoot_learn_bands_m`): a reading's b column is then scaled by
        # band_sigma(past) / sigma_b, the error it had as known when it was applied.
        self.band_sigma: Callable[[float], float] | None = None
        # This frame's lasting extra depth sigma near a side of the image, m
        # (`depth_noise.edge_band_fraction`), set by the estimator from its guard: the wavy
        # error's sensitivity grows by it in quadrature.
        self.edge_sigma_m = 0.0
        # This frame's least sigma of b per metre for a depth reading, m/m: nothing can show
        # the overshoot yet (`depth_noise.overshoot_untaught_sigma_per_m`), set by the
        # estimator from its guard; a reading's b column is scaled to at least it.
        self.untaught_sigma_per_m = 0.0
        # The overshoot sigma per metre this frame's depth reading was given (`set_frame`).
        self.depth_sigma_per_m: float | None = None

    @property
    def sigmas(self) -> tuple[float, float, float]:
        """The considered errors' standard deviations (delta, b, u)."""
        return self._sigmas

    @sigmas.setter
    def sigmas(self, sigmas: tuple[float, float, float]) -> None:
        self._sigmas = sigmas
        self._active = any(s > 0 for s in sigmas)  # `active`, read several times a frame

    @property
    def active(self) -> bool:
        """Whether any error is considered (else `variance_m2` is the filter's)."""
        return self._active

    @property
    def variance_m2(self) -> float:
        """The distance's error variance, m^2."""
        return self._E[0][0]

    def snapshot(self) -> tuple[FloatMatrix, FloatMatrix]:
        """The analysis's state, for `restore` (every update builds new lists)."""
        return self._E, self._C

    def restore(self, state: tuple[FloatMatrix, FloatMatrix]) -> None:
        """Back to a `snapshot` (a frame whose readings were not applied after all)."""
        self._E, self._C = state

    def reset_component(self, index: int, variance: float) -> None:
        """Component `index` drawn afresh with `variance`, independent of the rest and of
        c (the EKF's scale on a new target)."""
        n = self.dim
        E = [row[:] for row in self._E]
        for i in range(n):
            E[index][i] = E[i][index] = 0.0
        E[index][index] = variance
        self._E = E
        C = [row[:] for row in self._C]
        C[index] = [0.0] * N_CONSIDERED
        self._C = C

    def set_frame(
        self,
        edge_sigma_m: float,
        untaught_sigma_per_m: float,
        overshoot_sigma_per_m: float,
        depth_sigma_per_m: float | None = None,
    ) -> None:
        """This frame's readings as the estimator's guard gave them: the extra depth sigma
        near a side (m), the overshoot's floor while the scale is untaught, its learnt
        sigma (m/m; `set_overshoot_sigma`) and the overshoot sigma per metre the depth
        reading was given (m/m; None: the learnt one), whose share of the reading's
        variance is shared, not white (`depth_white_variance`)."""
        self.edge_sigma_m = edge_sigma_m
        self.untaught_sigma_per_m = untaught_sigma_per_m
        self.set_overshoot_sigma(overshoot_sigma_per_m)
        self.depth_sigma_per_m = depth_sigma_per_m

    def set_overshoot_sigma(self, sigma_per_m: float) -> None:
        """b's sigma is now `sigma_per_m` (learnt, `estimators.overshoot`), as if it had been
        from the track's start: the gains do not depend on it, and with e = w + D b (w
        independent of b, D = P_ec[:, b] / var_b) P_ee changes by D D^T (new - old) and
        P_ec[:, b] scales by new / old. A no-op while b is not considered."""
        old = self._var_c[OVERSHOOT]
        new = sigma_per_m * sigma_per_m
        if old <= 0.0 or new == old or not math.isfinite(new):
            return
        D = [row[OVERSHOOT] / old for row in self._C]
        change = new - old
        self._E = [
            [Ei[j] + D[i] * D[j] * change for j, _ in enumerate(Ei)] for i, Ei in enumerate(self._E)
        ]
        C = [row[:] for row in self._C]
        for i, row in enumerate(C):
            row[OVERSHOOT] = D[i] * new
        self._C = C
        self._var_c[OVERSHOOT] = new
        sigmas = list(self.sigmas)
        sigmas[OVERSHOOT] = sigma_per_m
        self.sigmas = (sigmas[0], sigmas[1], sigmas[2])

    @property
    def shared_m2(self) -> float:
        """The part of `variance_m2` that the shared errors make: with e = w + D c (w
        independent of c), Cov(e, c) = D P_cc, so (D P_cc D^T)_pp = sum_c P_ec[p, c]^2 / var_c.
        The wavy error counts as shared: it lasts about as long as a smoother's lag."""
        row = self._C[0]
        var_c = self._var_c
        return sum(row[c] * row[c] / var_c[c] for c in range(N_CONSIDERED) if var_c[c] > 0.0)

    def explained_m2(self, index: int) -> float:
        """The part of `variance_m2` that state component `index`'s error explains,
        Cov(e_p, e_i)^2 / Var(e_i) (m^2; 0 where Var(e_i) is 0): the smoother's scale, whose
        error its keypoints past the teaching range share (`ConsiderRow.h_error`)."""
        var = self._E[index][index]
        return self._E[0][index] ** 2 / var if var > 0.0 else 0.0

    @property
    def covariance(self) -> tuple[Matrix, Matrix]:
        """(P_ee, P_ec) as arrays."""
        return np.array(self._E), np.array(self._C)

    def start(self, P0: Matrix | FloatMatrix, m0: Vector | FloatVector | None = None) -> None:
        """A track that starts with the estimator's covariance `P0`, its distance set to a
        reading of sensitivity `m0` to c (None: a prior that shares no error with c)."""
        n = self.dim
        self._E = [[float(P0[i][j]) for j in range(n)] for i in range(n)]
        self._C = [[0.0] * N_CONSIDERED for _ in range(n)]
        if m0 is not None:
            cross = [self._var_c[c] * float(m0[c]) for c in range(N_CONSIDERED)]
            self._C[0] = cross  # Cov(m0^T c, c)
            self._E[0][0] += sum([float(m0[c]) * cross[c] for c in range(N_CONSIDERED)])

    def persistence(self, dt_s: float) -> float:
        """phi = exp(-dt / correlation_s): how much of u lasts over `dt_s` seconds (1 while
        u is not considered, where its column stays 0)."""
        if self._var_c[WAVY] <= 0.0:
            return 1.0
        return math.exp(-max(dt_s, 0.0) / self.correlation_s)

    def predict(self, F: Matrix | FloatMatrix, Q: Matrix | FloatMatrix, dt_s: float) -> None:
        """One motion step x_k = F x_{k-1} + u + w, Var w = Q (u known), over `dt_s` s."""
        n = self.dim
        F_ = F.tolist() if isinstance(F, np.ndarray) else F
        Q_ = Q.tolist() if isinstance(Q, np.ndarray) else Q
        E, C = self._E, self._C
        phi = self.persistence(dt_s)
        if n == 2:  # [p, v]: written out (the generic sums cost 10x)
            (f00, f01), (f10, f11) = F_
            (e00, e01), (_, e11) = E
            a00, a01 = f00 * e00 + f01 * e01, f00 * e01 + f01 * e11  # F E
            a10, a11 = f10 * e00 + f11 * e01, f10 * e01 + f11 * e11
            p01 = a00 * f10 + a01 * f11 + Q_[0][1]
            self._E = [
                [a00 * f00 + a01 * f01 + Q_[0][0], p01],
                [p01, a10 * f10 + a11 * f11 + Q_[1][1]],
            ]
            (c00, c01, c02), (c10, c11, c12) = C
            self._C = [
                [f00 * c00 + f01 * c10, f00 * c01 + f01 * c11, (f00 * c02 + f01 * c12) * phi],
                [f10 * c00 + f11 * c10, f10 * c01 + f11 * c11, (f10 * c02 + f11 * c12) * phi],
            ]
            return
        if n == 3:  # [p, v, s] (the person's scale): written out, the sums below in order
            (f00, f01, f02), (f10, f11, f12), (f20, f21, f22) = F_
            (e00, e01, e02), (_, e11, e12), (_, _, e22) = E
            FE_ = [
                [
                    f * e00 + g * e01 + h * e02,
                    f * e01 + g * e11 + h * e12,
                    f * e02 + g * e12 + h * e22,
                ]
                for f, g, h in F_
            ]
            (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = FE_
            (q00, q01, q02), (_, q11, q12), (_, _, q22) = Q_
            p01 = q01 + a00 * f10 + a01 * f11 + a02 * f12
            p02 = q02 + a00 * f20 + a01 * f21 + a02 * f22
            p12 = q12 + a10 * f20 + a11 * f21 + a12 * f22
            self._E = [
                [q00 + a00 * f00 + a01 * f01 + a02 * f02, p01, p02],
                [p01, q11 + a10 * f10 + a11 * f11 + a12 * f12, p12],
                [p02, p12, q22 + a20 * f20 + a21 * f21 + a22 * f22],
            ]
            (c00, c01, c02), (c10, c11, c12), (c20, c21, c22) = C
            self._C = [
                [
                    f * c00 + g * c10 + h * c20,
                    f * c01 + g * c11 + h * c21,
                    (f * c02 + g * c12 + h * c22) * phi,
                ]
                for f, g, h in F_
            ]
            return
        # General n: E' = F E F^T + Q (each entry once, mirrored), C' = F C with u's
        # column kept by phi; F's zeros skipped (the motion step is sparse).
        FE: FloatMatrix = []
        FC: FloatMatrix = []
        for Fi in F_:
            fe, fc0, fc1, fc2 = [0.0] * n, 0.0, 0.0, 0.0
            for k in range(n):
                f = Fi[k]
                if f != 0.0:
                    Ek, Ck = E[k], C[k]
                    for j in range(n):
                        fe[j] += f * Ek[j]
                    fc0 += f * Ck[0]
                    fc1 += f * Ck[1]
                    fc2 += f * Ck[2]
            FE.append(fe)
            FC.append([fc0, fc1, fc2 * phi])
        E_new = [Qi[:] for Qi in Q_]
        for i in range(n):
            fe, Ei = FE[i], E_new[i]
            for j in range(i, n):
                Fj = F_[j]
                value = Ei[j]
                for k in range(n):
                    if Fj[k] != 0.0:
                        value += fe[k] * Fj[k]
                Ei[j] = value
                if j != i:
                    E_new[j][i] = value
        self._E, self._C = E_new, FC

    def correct(
        self,
        P_filter: Matrix | FloatMatrix,
        h: Vector | FloatVector,
        R_filter: float,
        R_white: float,
        m: Vector | FloatVector,
        frozen: int | None = None,
        h_error: Vector | FloatVector | None = None,
    ) -> FloatMatrix:
        """A reading of row `h` applied with the estimator's gain K = P h / (h^T P h + R)
        (`P_filter`, `R_filter`: its own covariance before the reading and the variance it
        gives the reading; K[frozen] = 0 for a Schmidt-frozen component); `R_white`: the
        reading's white variance, `m`: its sensitivity to c; `h_error`: the row of its true
        error on the state's error, where it is not `h` (`ConsiderRow`): A = I - K h_error^T.
        Returns the estimator's own covariance after the reading (Joseph form), for the next
        reading of the frame."""
        n = self.dim
        P = P_filter.tolist() if isinstance(P_filter, np.ndarray) else P_filter
        m_ = [float(value) for value in m]
        if n == 2 and h[0] == 1.0 and h[1] == 0.0 and frozen is None and h_error is None:
            return self._correct_p(P, R_filter, R_white, m_)
        h_ = [float(value) for value in h]
        nz, g, S, K = gain_floats(P, h_, R_filter, frozen)
        he = h_ if h_error is None else [float(value) for value in h_error]
        nz_e = nz if h_error is None else [k for k in range(n) if he[k] != 0.0]
        E, C, var_c = self._E, self._C, self._var_c
        m0, m1, m2 = m_
        gc0, gc1, gc2 = var_c[0] * m0, var_c[1] * m1, var_c[2] * m2  # P_cc m
        q = gc0 * m0 + gc1 * m1 + gc2 * m2 + R_white
        # A = I - K h_error^T. hE = E h_error, hC = h_error^T P_ec, v = A P_ec m; then
        # A E A^T + v K^T + K v^T + q K K^T = E - K u^T - u K^T + (h_e^T E h_e + q) K K^T
        # with u = hE - v (E symmetric), each entry once and mirrored.
        hE = [0.0] * n
        hC0 = hC1 = hC2 = 0.0
        for k in nz_e:
            w, Ek, Ck = he[k], E[k], C[k]
            for j in range(n):
                hE[j] += w * Ek[j]
            hC0 += w * Ck[0]
            hC1 += w * Ck[1]
            hC2 += w * Ck[2]
        hPm = hC0 * m0 + hC1 * m1 + hC2 * m2
        hEh = 0.0
        for k in nz_e:
            hEh += hE[k] * he[k]
        kk = hEh + q
        u = [hE[i] - (Ci[0] * m0 + Ci[1] * m1 + Ci[2] * m2 - K[i] * hPm) for i, Ci in enumerate(C)]
        self._E = rank_two_floats(E, K, u, kk)
        d0, d1, d2 = gc0 - hC0, gc1 - hC1, gc2 - hC2
        self._C = [
            [Ci[0] + Ki * d0, Ci[1] + Ki * d1, Ci[2] + Ki * d2] for Ci, Ki in zip(C, K, strict=True)
        ]
        # The estimator's own covariance, the Joseph form with g = P h: P - K g^T - g K^T
        # + S K K^T (as `state.correct_floats`).
        return rank_two_floats(P, K, g, S)

    def innovation_variance(self, row: ConsiderRow) -> float:
        """Var(z - h^T x^-) of the reading `row` (m^2) as the considered errors make it: with
        e the estimate's error and z's error m^T c + w (Var w = `R_white`), h^T P_ee h +
        m^T P_cc m + R_white - 2 h^T P_ec m; what the estimate shares with the reading
        cancels. `h_error` is not used: the innovation is against the row applied."""
        n = self.dim
        h = [float(value) for value in row.h]
        m0, m1, m2 = [float(value) for value in row.m]
        E, C, var_c = self._E, self._C, self._var_c
        hEh = hCm = 0.0
        for i in range(n):
            hi = h[i]
            if hi != 0.0:
                Ei, Ci = E[i], C[i]
                hEh += hi * sum([Ei[j] * h[j] for j in range(n)])
                hCm += hi * (Ci[0] * m0 + Ci[1] * m1 + Ci[2] * m2)
        q = var_c[0] * m0 * m0 + var_c[1] * m1 * m1 + var_c[2] * m2 * m2 + row.R_white
        return hEh + q - 2.0 * hCm

    def _correct_p(
        self, P: FloatMatrix, R_filter: float, R_white: float, m: FloatVector
    ) -> FloatMatrix:
        """`correct` for a reading of p on the [p, v] state, written out (A = [[1 - k0, 0],
        [-k1, 1]])."""
        (P00, P01), (_, P11) = P
        S = P00 + R_filter
        k0, k1 = P00 / S, P01 / S
        a = 1.0 - k0
        (e00, e01), (_, e11) = self._E
        C0, C1 = self._C
        var_c = self._var_c
        g0, g1, g2 = var_c[0] * m[0], var_c[1] * m[1], var_c[2] * m[2]  # P_cc m
        pm0 = C0[0] * m[0] + C0[1] * m[1] + C0[2] * m[2]  # P_ec m
        pm1 = C1[0] * m[0] + C1[1] * m[1] + C1[2] * m[2]
        v0, v1 = a * pm0, pm1 - k1 * pm0  # A P_ec m
        q = g0 * m[0] + g1 * m[1] + g2 * m[2] + R_white
        E01 = a * (e01 - k1 * e00) + v0 * k1 + k0 * v1 + q * k0 * k1
        self._E = [
            [a * a * e00 + 2.0 * v0 * k0 + q * k0 * k0, E01],
            [E01, e11 - 2.0 * k1 * e01 + k1 * k1 * e00 + 2.0 * v1 * k1 + q * k1 * k1],
        ]
        self._C = [
            [a * C0[0] + k0 * g0, a * C0[1] + k0 * g1, a * C0[2] + k0 * g2],
            [
                C1[0] - k1 * C0[0] + k1 * g0,
                C1[1] - k1 * C0[1] + k1 * g1,
                C1[2] - k1 * C0[2] + k1 * g2,
            ],
        ]
        P01_new = a * (P01 - k1 * P00) + R_filter * k0 * k1
        return [
            [a * a * P00 + R_filter * k0 * k0, P01_new],
            [P01_new, P11 - 2.0 * k1 * P01 + k1 * k1 * P00 + R_filter * k1 * k1],
        ]

    def apply(
        self,
        P_filter: Matrix | FloatMatrix,
        rows: list[ConsiderRow],
        frozen: int | None = None,
    ) -> FloatMatrix:
        """`correct` for each of `rows` in order (one with an infinite variance has no weight:
        skipped); the estimator's covariance after them."""
        P = P_filter.tolist() if isinstance(P_filter, np.ndarray) else P_filter
        for row in rows:
            if math.isfinite(row.R_filter):
                P = self.correct(P, row.h, row.R_filter, row.R_white, row.m, frozen, row.h_error)
        return P

    def depth_row(
        self,
        config: EstimatorConfig,
        h: Vector | FloatVector,
        R_filter: float,
        depth_m: float,
        sigma_m: float,
        p_m: float,
    ) -> ConsiderRow:
        """A depth reading `depth_m` of sigma `sigma_m` (the overshoot's included) applied
        with variance `R_filter`, linearised at distance `p_m`."""
        m = self.depth_sensitivity(config, p_m, depth_m, sigma_m)
        R_white = self.depth_white_variance(config, depth_m, sigma_m, R_filter, m[WAVY])
        return ConsiderRow(h, R_filter, R_white, m)

    def keypoint_row(
        self, h: Vector | FloatVector, R_filter: float, keypoint_m: float
    ) -> ConsiderRow:
        """A keypoint reading `keypoint_m` applied with row `h` and variance `R_filter`."""
        return ConsiderRow(h, R_filter, R_filter, self.keypoint_sensitivity(keypoint_m))

    def depth_sensitivity(
        self,
        config: EstimatorConfig,
        p_m: float,
        depth_m: float | None = None,
        sigma_m: float | None = None,
    ) -> FloatVector:
        """m of a depth reading `depth_m` of sigma `sigma_m` at distance `p_m` (c = [delta,
        b, u]): (p - start)+ on b; on u the wavy error's sigma at `depth_m`
        (`estimators.noise.wavy_sigma_m`, with this frame's `edge_sigma_m` in quadrature,
        at most `sigma_m`; `depth_m` None: at `p_m`), where u is considered. The b column
        is scaled to the band's learnt sigma (`band_sigma`) and to at least this frame's
        `untaught_sigma_per_m`, over sigma_b."""
        start = config.depth_noise.overshoot_start_m
        wavy = 0.0
        if self._var_c[WAVY] > 0.0:
            at_m = p_m if depth_m is None else depth_m
            wavy = wavy_sigma_m(config.depth_noise, at_m)
            if self.edge_sigma_m > 0.0:
                wavy = math.hypot(wavy, self.edge_sigma_m)
            if sigma_m is not None:
                wavy = min(wavy, sigma_m)
        past = max(p_m - start, 0.0)
        sigma_b = self.sigmas[OVERSHOOT]
        if past > 0.0 and sigma_b > 0.0:
            known = sigma_b if self.band_sigma is None else self.band_sigma(past)
            past *= max(known, self.untaught_sigma_per_m) / sigma_b
        return [0.0, past, wavy]

    def keypoint_sensitivity(self, keypoint_m: float) -> FloatVector:
        """m of a keypoint reading `keypoint_m`: -kp on delta (kp = p / (1 + delta))."""
        return [-keypoint_m, 0.0, 0.0]

    def depth_white_variance(
        self,
        config: EstimatorConfig,
        depth_m: float,
        sigma_m: float,
        R_filter: float,
        wavy_sigma_m: float = 0.0,
    ) -> float:
        """The white part of a depth reading given `R_filter` (its sigma `sigma_m` with the
        overshoot's added in quadrature, then any robust weight): the considered parts (the
        overshoot's, and the wavy error's `wavy_sigma_m`) taken out in the same proportion."""
        shared_var = wavy_sigma_m * wavy_sigma_m
        if self.sigmas[OVERSHOOT] > 0 and not config.depth_bias.enabled:
            # The overshoot's share the reading's sigma was given: b's sigma now (the
            # learnt one), or its band's (`set_frame`).
            per_m = self.depth_sigma_per_m
            if per_m is None:
                per_m = self.sigmas[OVERSHOOT]
            past = max(depth_m - config.depth_noise.overshoot_start_m, 0.0)
            shared_var += (per_m * past) ** 2
        if shared_var <= 0.0:
            return R_filter
        total = sigma_m * sigma_m
        if not total > 0.0:
            return R_filter
        return R_filter * max(1.0 - shared_var / total, 0.0)
