"""The state layout the EKF and the smoother share: which components the state holds, and
the motion and reading models on it, written once for every layout.

Components, in this order: p (the C-B distance, m), v (its rate, m/s: the person's own with
`use_ego_velocity`), then with `scale.enabled` s (the person's scale, 1; docs/scale-and-
ego.md), then with `depth_bias.enabled` b (the depth camera's overshoot per metre past its
start, m/m: a depth reading is p + b (p - start)+; docs/depth-bias.md). An estimator asks
its `StateLayout` for the index of a component, the interval's `Step` (F, Q and the known
input u of x_k = F x_{k-1} + u + w, w ~ N(0, Q)) and the row of a reading; the Kalman algebra
(`predict`, `correct`) is the same for every layout. The [p, v] block of Q is the
estimator's own (the paper's diagonal Q for the EKF, white acceleration for the smoother);
every further component is independent of the others: the scale a random walk, the bias a
first-order Gauss-Markov process (`bias_step`). The readings are linearised where the
estimator says (`keypoint_row`, `depth_row`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from estimators.config import DepthBiasConfig, EstimatorConfig
from estimators.scale import keypoint_jacobian, keypoint_model

__all__ = [
    "MIN_SCALE",
    "FloatMatrix",
    "FloatVector",
    "Matrix",
    "P",
    "StateLayout",
    "Step",
    "V",
    "Vector",
    "bias_step",
    "correct",
    "correct_floats",
    "gain_floats",
    "innovation_variance",
    "predict",
    "predict_floats",
    "rank_two_floats",
]

Vector = NDArray[np.float64]
Matrix = NDArray[np.float64]
FloatVector = list[float]
FloatMatrix = list[list[float]]

P, V = 0, 1  # the indices of the distance and its rate, in every layout
# A correction that leaves the scale below this is rejected (s must stay > 0 for p / s).
MIN_SCALE = 1e-3


class Step(NamedTuple):
    """One interval's motion model x_k = F x_{k-1} + u + w, w ~ N(0, Q)."""

    F: Matrix  # (n, n)
    Q: Matrix  # (n, n), block-diagonal: the [p, v] block, then one variance per component
    u: Vector  # (n,): the camera's travel on p (m); a reset component's new prior mean

    @classmethod
    def of(cls, F: FloatMatrix, Q: FloatMatrix, u: FloatVector) -> Step:
        """The arrays of `StateLayout.step_floats`' lists."""
        return cls(np.array(F), np.array(Q), np.array(u))


@dataclass(frozen=True)
class StateLayout:
    """Which components the state holds: [p, v], then s with `scaled`, then b with `biased`."""

    scaled: bool = False
    biased: bool = False
    bias_start_m: float = 4.0  # where the depth's overshoot starts (`overshoot_start_m`)

    @classmethod
    def of(cls, config: EstimatorConfig) -> StateLayout:
        """The layout `config` asks for."""
        return cls(
            scaled=config.scale.enabled,
            biased=config.depth_bias.enabled,
            bias_start_m=config.depth_noise.overshoot_start_m,
        )

    @cached_property
    def names(self) -> tuple[str, ...]:
        """The components' names in state order."""
        return ("p", "v") + ("s",) * self.scaled + ("b",) * self.biased

    @cached_property
    def dim(self) -> int:
        """The number of components."""
        return len(self.names)

    @cached_property
    def unit_p(self) -> Vector:
        """The row of a reading of p alone, e_p (read-only)."""
        row = self.on_p(1.0)
        row.flags.writeable = False
        return row

    @property
    def s(self) -> int:
        """The index of the scale (only with `scaled`)."""
        if not self.scaled:
            raise ValueError("this state holds no scale")
        return 2

    @property
    def b(self) -> int:
        """The index of the depth bias (only with `biased`)."""
        if not self.biased:
            raise ValueError("this state holds no depth bias")
        return 2 + self.scaled

    def on_p(self, value: float) -> Vector:
        """The vector with `value` on p and 0 elsewhere (a reading's row, a prior's mean)."""
        out = np.zeros(self.dim)
        out[P] = value
        return out

    def step_floats(
        self,
        dt_s: float,
        Q_pv: Matrix | FloatMatrix,
        travel_m: float = 0.0,
        var_s: float = 0.0,
        reset_s: float | None = None,
        bias: tuple[float, float] = (1.0, 0.0),
        velocity_tau_s: float = 0.0,
    ) -> tuple[FloatMatrix, FloatMatrix, FloatVector]:
        """The motion over `dt_s` seconds as lists (F, Q, u) (`Step.of` makes the arrays):
        constant velocity on [p, v] with the process noise `Q_pv` (2x2) and the camera's
        `travel_m` as a known input on p; the scale a random walk with variance `var_s`, or
        with `reset_s` (a new person) a fresh draw s_k ~ N(reset_s, var_s) that does not
        depend on s_{k-1}; the depth bias b_k = phi b_{k-1} + w, Var w = q with `bias` =
        (phi, q) (`bias_step`). With `velocity_tau_s` > 0 the velocity reverts to 0 with that
        time constant (v_k = phi v_{k-1} + w, phi = exp(-dt / tau); p moves by its integral
        tau (1 - phi) v_{k-1}); 0 keeps it constant."""
        n = self.dim
        F = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
        F[P][V] = dt_s
        if velocity_tau_s > 0.0:
            phi = math.exp(-dt_s / velocity_tau_s)
            F[V][V] = phi
            F[P][V] = velocity_tau_s * (1.0 - phi)
        Q = [[0.0] * n for _ in range(n)]
        Q[0][0], Q[0][1] = float(Q_pv[0][0]), float(Q_pv[0][1])
        Q[1][0], Q[1][1] = float(Q_pv[1][0]), float(Q_pv[1][1])
        u = [0.0] * n
        u[P] = travel_m
        if self.scaled:
            Q[2][2] = var_s
            if reset_s is not None:
                F[2][2] = 0.0
                u[2] = reset_s
        if self.biased:
            F[self.b][self.b], Q[self.b][self.b] = bias
        return F, Q, u

    def depth_row(self, x: Vector | FloatVector) -> tuple[Vector, float]:
        """(H, h(x)) of a depth reading at `x`: h = p, H = e_p; with `biased`
        h = p + b g(p), g(p) = max(p - start, 0), H = [1 + b g'(p), 0, .., g(p)]."""
        p = float(x[P])
        if not self.biased:
            return self.unit_p, p
        b = float(x[self.b])
        excess = p - self.bias_start_m
        if excess <= 0.0:
            return self.unit_p, p
        h = self.on_p(1.0 + b)
        h[self.b] = excess
        return h, p + b * excess

    def prior(
        self,
        p_m: float,
        var_p: float,
        var_v: float,
        scale: tuple[float, float] = (1.0, 0.0),
        cov_ps: float = 0.0,
        var_b: float = 0.0,
    ) -> tuple[Vector, Matrix]:
        """A first state: p ~ N(`p_m`, `var_p`), v ~ N(0, `var_v`), s ~ N(*`scale`) with
        Cov(p, s) = `cov_ps`, b ~ N(0, `var_b`) (the components this layout holds)."""
        x = self.on_p(p_m)
        P_ = np.zeros((self.dim, self.dim))
        P_[P, P], P_[V, V] = var_p, var_v
        if self.scaled:
            x[2], P_[2, 2] = scale
            P_[P, 2] = P_[2, P] = cov_ps
        if self.biased:
            P_[self.b, self.b] = var_b
        return x, P_

    def keypoint_row(self, x: Vector | FloatVector) -> tuple[Vector, float]:
        """(H, h(x)) of the keypoint reading at `x`: h = p / s, H = [1/s, 0, -p/s^2] (0 on b)
        with the scale (`scale.keypoint_model`), else h = p, H = [1, 0] (0 on b)."""
        if not self.scaled:
            return self.unit_p, float(x[P])
        p, s = float(x[P]), float(x[2])
        h = np.zeros(self.dim)
        h[P], h[2] = keypoint_jacobian(p, s)
        return h, keypoint_model(p, s)

    def valid(self, x: Vector, P_: Matrix) -> bool:
        """A usable state: finite, positive variances of p and v (and s and b), a scale of
        at least `MIN_SCALE`."""
        # A sum is finite only if every term is (on Python floats: numpy reductions cost
        # more on arrays this small).
        xs, Ps = x.tolist(), P_.tolist()
        if not math.isfinite(sum(xs) + sum([sum(row) for row in Ps])):
            return False
        return self.usable(xs, Ps)

    def usable(self, x: Vector | FloatVector, P_: Matrix | FloatMatrix) -> bool:
        """`valid` for a state already known to be finite (what `correct` returns); arrays
        or lists."""
        if not (P_[P][P] > 0.0 and P_[V][V] > 0.0):
            return False
        if self.biased and not P_[self.b][self.b] > 0.0:
            return False
        return not self.scaled or (P_[2][2] > 0.0 and x[2] >= MIN_SCALE)


def bias_step(config: DepthBiasConfig, sigma_per_m: float, dt_s: float) -> tuple[float, float]:
    """(phi, q) of the depth bias over `dt_s`: a first-order Gauss-Markov process with
    phi = exp(-dt / tau) and stationary sigma `sigma_per_m` (its prior), q = (1 - phi^2)
    sigma^2: while the person is within the start nothing observes b and it returns to its
    prior; the overshoot's shape is not linear, so the slope it has changes with the range."""
    phi = math.exp(-dt_s / config.tau_s)
    return phi, (1.0 - phi * phi) * sigma_per_m * sigma_per_m


def predict(x: Vector, P_: Matrix, step: Step) -> tuple[Vector, Matrix]:
    """x^- = F x + u, P^- = F P F^T + Q (`predict_floats` on arrays)."""
    xs, Ps = predict_floats(
        x.tolist(), P_.tolist(), step.F.tolist(), step.Q.tolist(), step.u.tolist()
    )
    return np.array(xs), np.array(Ps)


def correct(
    x: Vector, P_: Matrix, h: Vector, y: float, R: float, frozen: int | None = None
) -> tuple[Vector, Matrix] | None:
    """`correct_floats` on arrays."""
    out = correct_floats(x.tolist(), P_.tolist(), h.tolist(), y, R, frozen)
    if out is None:
        return None
    return np.array(out[0]), np.array(out[1])


def predict_floats(
    x: FloatVector, P_: FloatMatrix, F: FloatMatrix, Q: FloatMatrix, u: FloatVector
) -> tuple[FloatVector, FloatMatrix]:
    """x^- = F x + u, P^- = F P F^T + Q for a `StateLayout.step_floats` step: F is diagonal (f_i: 1,
    phi, or 0 for a reset) but for F[p, v] = dt, so with D = diag(f)
    (F P F^T)_ij = f_i f_j P_ij + dt (d_ip f_j P_vj + d_jp f_i P_iv) + dt^2 d_ip d_jp P_vv.

    On Python floats: for 2-4 components a numpy call costs more than the arithmetic, and
    the EKF runs this on every frame (it keeps its state as lists)."""
    n = len(x)
    dt = F[P][V]
    f = [F[i][i] for i in range(n)]
    x_new = [f[i] * x[i] + u[i] for i in range(n)]
    x_new[P] += dt * x[V]
    Pv = P_[V]
    P_new = [[0.0] * n for _ in range(n)]
    for i in range(n):
        Pi, Qi, fi = P_[i], Q[i], f[i]
        for j in range(i, n):
            value = fi * f[j] * Pi[j] + Qi[j]
            if i == P:
                value += dt * f[j] * Pv[j]
                if j == P:
                    value += dt * (fi * Pi[V] + dt * Pv[V])
            P_new[i][j] = P_new[j][i] = value
    return x_new, P_new


def innovation_variance(h: FloatVector, P_: FloatMatrix, R: float) -> float:
    """S = h P h^T + R."""
    nz = [k for k in range(len(h)) if h[k] != 0.0]
    return sum([h[i] * P_[i][j] * h[j] for i in nz for j in nz]) + R


def gain_floats(
    P_: FloatMatrix, h: FloatVector, R: float, frozen: int | None = None
) -> tuple[list[int], FloatVector, float, FloatVector]:
    """The Kalman gain of one reading of row `h` and variance `R` on covariance `P_`, as
    (the indices where h is not 0, g = P h, S = h^T g + R, K = g / S with K[frozen] = 0)."""
    n = len(P_)
    nz = [k for k in range(n) if h[k] != 0.0]
    if n == 3:  # written out ([p, v, s]); a zero of h adds exact zeros for finite P
        h0, h1, h2 = h
        (P00, P01, P02), (P10, P11, P12), (P20, P21, P22) = P_
        g0 = P00 * h0 + P01 * h1 + P02 * h2
        g1 = P10 * h0 + P11 * h1 + P12 * h2
        g2 = P20 * h0 + P21 * h1 + P22 * h2
        g = [g0, g1, g2]
        S = h0 * g0 + h1 * g1 + h2 * g2 + R
    else:
        g = [sum([P_[i][k] * h[k] for k in nz]) for i in range(n)]
        S = sum([h[k] * g[k] for k in nz]) + R
    K = [gi / S for gi in g]
    if frozen is not None:
        K[frozen] = 0.0
    return nz, g, S, K


def correct_floats(
    x: FloatVector, P_: FloatMatrix, h: FloatVector, y: float, R: float, frozen: int | None = None
) -> tuple[FloatVector, FloatMatrix] | None:
    """Kalman correction with one linear reading of row `h`, innovation `y`, variance `R`.

    `frozen`: a component held as a consider parameter (Schmidt-Kalman: its gain row is 0,
    so the reading does not move it; the covariance still carries its uncertainty).
    P' = P - K g^T - g K^T + S K K^T with g = P h, S = h^T g + R: the Joseph form
    (I - K h^T) P (I - K h^T)^T + K R K^T multiplied out, right for any gain (with the
    optimal gain it is P - g g^T / S). Each entry is computed once for i <= j and mirrored,
    so P' is exactly symmetric. None when R or the result is not finite. On Python floats,
    as `predict_floats`.
    """
    if not math.isfinite(R):
        return None
    n = len(x)
    _, g, S, K = gain_floats(P_, h, R, frozen)
    P_new = rank_two_floats(P_, K, g, S)
    total = sum([P_new[i][j] for i in range(n) for j in range(i, n)])
    x_new = [x[i] + K[i] * y for i in range(n)]
    if not math.isfinite(total + sum(x_new)):
        return None
    return x_new, P_new


def rank_two_floats(M: FloatMatrix, K: FloatVector, a: FloatVector, c: float) -> FloatMatrix:
    """M - K a^T - a K^T + c K K^T for a symmetric M, each entry once and mirrored (so the
    result is exactly symmetric): with a = P h and c = S, the Joseph form of a reading with
    any gain K (`correct_floats`)."""
    n = len(M)
    if n == 3:  # written out ([p, v, s], three times a reading), the same arithmetic
        (M00, M01, M02), (_, M11, M12), (_, _, M22) = M
        K0, K1, K2 = K
        a0, a1, a2 = a
        o01 = M01 - K0 * a1 - a0 * K1 + c * K0 * K1
        o02 = M02 - K0 * a2 - a0 * K2 + c * K0 * K2
        o12 = M12 - K1 * a2 - a1 * K2 + c * K1 * K2
        return [
            [M00 - K0 * a0 - a0 * K0 + c * K0 * K0, o01, o02],
            [o01, M11 - K1 * a1 - a1 * K1 + c * K1 * K1, o12],
            [o02, o12, M22 - K2 * a2 - a2 * K2 + c * K2 * K2],
        ]
    out = [[0.0] * n for _ in range(n)]
    for i in range(n):
        Ki, ai, Mi, out_i = K[i], a[i], M[i], out[i]
        for j in range(i, n):
            value = Mi[j] - Ki * a[j] - ai * K[j] + c * Ki * K[j]
            out_i[j] = value
            out[j][i] = value
    return out
