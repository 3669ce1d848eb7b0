"""The frames in the smoother's window and the covariance recursion over them.

`Window` mirrors the keys the GTSAM smoother still holds (it marginalises those stamped
before newest - lag) and counts the frames that leave it without being reported as smoothed
(`stats.smoothed_skipped`). `WindowCovariances` carries every window frame's smoothed
covariance to the newest frame, so that the oldest frame's is known without
`marginalCovariance` on it, which recomputes the Bayes-tree shortcuts of the whole window
(O(window), about half the update time at a 1 s lag).
"""

from __future__ import annotations

import math
from collections import deque
from typing import NamedTuple

import numpy as np

from estimators.base import EstimatorStats
from estimators.smoother.factors import Row
from estimators.state import Matrix, Step

__all__ = ["Frame", "Window", "WindowCovariances"]


class Frame(NamedTuple):
    key: int
    t_s: float
    t_ns: int
    ego_mps: float = 0.0  # the frame's ego velocity (`use_ego_velocity`), m/s
    # The frame's online variance with `consider` as (white, shared): its white part over
    # the filter's own variance, and the shared errors' part (m^2). The frame's smoothed
    # variance is the smoother's times the first plus the second: smoothing averages the
    # white part further, not the errors every frame shares.
    consider: tuple[float, float] = (1.0, 0.0)


class Window:
    """The frames in the window, oldest first, and the bookkeeping of what was reported."""

    def __init__(self, stats: EstimatorStats) -> None:
        self.stats = stats
        self.frames: deque[Frame] = deque()
        self.full = False  # the window has reached its lag once
        # The stamp of the newest frame reported as smoothed, and the frames counted when a
        # window was dropped, uncounted if the rebuilt window takes them back (a reseed,
        # the retried frame).
        self.reported_t_ns: int | None = None
        self._dropped_unreported: set[int] = set()

    @property
    def oldest(self) -> Frame:
        return self.frames[0]

    @property
    def stamps_ns(self) -> list[int]:
        return [frame.t_ns for frame in self.frames]

    def append(self, frame: Frame) -> None:
        """Put `frame` in the window; a frame counted unreported when an earlier window was
        dropped and now taken back is uncounted."""
        if frame.t_ns in self._dropped_unreported:
            self._dropped_unreported.discard(frame.t_ns)
            self.stats.smoothed_skipped -= 1
        self.frames.append(frame)

    def settle(self) -> None:
        """A frame solved in this window: frames dropped with an earlier one cannot come
        back now."""
        self._dropped_unreported.clear()

    def pop_before(self, cutoff_s: float) -> int:
        """Drop the frames stamped before `cutoff_s` (as the GTSAM smoothers marginalise
        them, with the same double arithmetic); the number dropped. Only the oldest frame is
        ever reported: when the cutoff crosses two frames in one update, the second leaves
        unreported."""
        popped = 0
        while self.frames[0].t_s < cutoff_s:
            self._count_unreported(self.frames.popleft())
            popped += 1
            self.full = True
        return popped

    def clear(self) -> None:
        """Forget the window, counting the frames never reported as smoothed."""
        for frame in self.frames:
            if self._count_unreported(frame):
                self._dropped_unreported.add(frame.t_ns)
        self.frames.clear()
        self.full = False

    def forget(self) -> None:
        """`clear`, and forget what was reported (a new track)."""
        self.clear()
        self.reported_t_ns = None
        self._dropped_unreported.clear()

    def _count_unreported(self, frame: Frame) -> bool:
        reported = self.reported_t_ns
        if reported is not None and frame.t_ns <= reported:
            return False
        self.stats.smoothed_skipped += 1
        return True


class WindowCovariances:
    """P_{j|k} and Cov(x_j, x_k | readings to k) for every frame j in the window, oldest
    first, shape (n, d, d).

    The factors are linear once linearised (see `FixedLagSmoother._add_depth`), so the
    recursion is exact: with C_j = Cov(x_j, x_k), the prediction gives Cov(x_j, x_{k+1}) =
    C_j F^T; a reading of row h with S = h P^- h^T + R and g_j = C_j h^T removes
    g_j g_j^T / S from P_{j|k} and g_j (P^- h^T)^T / S from C_j.
    `tests/estimators/test_smoother.py` checks it against GTSAM's own marginals.
    """

    def __init__(self, dim: int) -> None:
        """`dim`: the state's size (`StateLayout.dim`)."""
        self.smoothed = np.zeros((0, dim, dim))
        self.cross = np.zeros((0, dim, dim))

    def start(self, P: Matrix) -> None:
        """A window of one frame with covariance `P`."""
        self.smoothed = P[None].copy()
        self.cross = P[None].copy()

    def advance(self, step: Step, rows: list[Row], P_online: Matrix, popped: int) -> None:
        """Carry the window over `step` and this frame's readings `rows`, drop the `popped`
        oldest frames and append the newest, whose covariance is GTSAM's marginal
        `P_online`: carried from frame to frame the recursion's rounding would grow (the
        scale's variance is ~1e-6 of p's and the keypoint row couples them), so it only
        carries each frame over the window, from an exact start.

        The readings (those of finite variance) are applied together, as one block: with
        their rows H (r x d), S = H P^- H^T + diag(R) = L L^T and G = C H^T (every frame's
        cross covariance stacked, n d x r), B = G L^-T removes B B^T from P_{j|k} and
        B L^-1 H P^- from C_j: equal to applying them one after the other (their errors are
        independent), in a dozen numpy calls for the whole window, not a dozen per reading.
        Where rounding leaves S not positive definite (two nearly collinear rows, P^- far
        above R), or with more than two readings, they are applied one after the other, each
        with S = h P^- h + R > 0."""
        Ps = self.smoothed
        n, d, _ = Ps.shape
        F = step.F
        Cs = self.cross.reshape(n * d, d) @ F.T  # Cov(x_j, x_{k+1}) = C_j F^T, stacked
        used = [(h, R) for h, R in rows if math.isfinite(R)]
        if used:
            P_pred = F @ Ps[-1] @ F.T + step.Q
            H = np.array([h for h, _ in used])  # (r, d)
            HP = H @ P_pred  # (r, d): H P^-
            L_inv = _inverse_cholesky((HP @ H.T).tolist(), [R for _, R in used])
            if L_inv is not None:
                Cs, Ps = _remove(Cs, Ps, H, HP, L_inv)
            else:
                for h, R in used:
                    H1 = h[None, :]
                    HP1 = H1 @ P_pred
                    S = float(HP1[0] @ h) + R
                    Cs, Ps = _remove(Cs, Ps, H1, HP1, np.array([[1.0 / math.sqrt(S)]]))
                    P_pred = P_pred - HP1.T @ HP1 / S
        self.smoothed = np.concatenate((Ps[popped:], P_online[None]))
        self.cross = np.concatenate((Cs.reshape(n, d, d)[popped:], P_online[None]))


def _remove(Cs: Matrix, Ps: Matrix, H: Matrix, HP: Matrix, L_inv: Matrix) -> tuple[Matrix, Matrix]:
    """The readings of rows `H` (with `HP` = H P^- and `L_inv` = L^-1, S = L L^T) taken out
    of the stacked cross covariances `Cs` (n d x d) and the smoothed covariances `Ps`
    (n, d, d)."""
    B = (Cs @ H.T) @ L_inv.T  # (n d, r)
    B3 = B.reshape(Ps.shape[0], Ps.shape[1], H.shape[0])
    return Cs - B @ (L_inv @ HP), Ps - B3 @ B3.transpose(0, 2, 1)


def _inverse_cholesky(HPH: list[list[float]], R: list[float]) -> Matrix | None:
    """L^-1 for S = H P H^T + diag(R) = L L^T for one or two readings (a frame has at most
    a depth and a keypoint); None where rounding leaves S not positive definite, and for
    more readings (the caller then applies them one at a time). With two rows, L22^2 is the
    second reading's variance after the first, at least its R: below that, the subtraction
    has cancelled."""
    r = len(R)
    if r == 1:
        return np.array([[1.0 / math.sqrt(HPH[0][0] + R[0])]])
    if r == 2:
        l11 = math.sqrt(HPH[0][0] + R[0])
        l21 = HPH[1][0] / l11
        l22_sq = HPH[1][1] + R[1] - l21 * l21
        if not l22_sq >= R[1]:
            return None
        l22 = math.sqrt(l22_sq)
        return np.array([[1.0 / l11, 0.0], [-l21 / (l11 * l22), 1.0 / l22]])
    return None
