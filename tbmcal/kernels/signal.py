"""Signal kernels (numba) for the metrics: rainflow reversals and cycle extraction.

Each kernel has a plain numpy/Python twin ``*_numpy`` that the tests compare it with.
Rainflow counting follows ASTM E1049-85 (reapproved 2017), section 5.4.4 "Rainflow Counting".
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def reversals(x: np.ndarray) -> np.ndarray:
    """Indices of the turning points of ``x`` (float64, (n,)); the first and last samples
    are always included; on a plateau the last sample of the plateau is the turning point."""
    n = x.shape[0]
    if n < 2:
        return np.arange(n).astype(np.int64)
    out = np.empty(n, dtype=np.int64)
    out[0] = 0
    m = 1
    cand = 0
    last_dir = 0
    for i in range(1, n):
        d = x[i] - x[cand]
        if d == 0.0:
            cand = i
            continue
        direction = 1 if d > 0.0 else -1
        if last_dir != 0 and direction != last_dir:
            out[m] = cand
            m += 1
        last_dir = direction
        cand = i
    out[m] = n - 1
    m += 1
    return out[:m]


def reversals_numpy(x: np.ndarray) -> np.ndarray:
    """Vectorised twin of :func:`reversals`."""
    x = np.asarray(x, dtype=np.float64)
    n = x.size
    if n < 2:
        return np.arange(n, dtype=np.int64)
    ends = np.flatnonzero(np.concatenate([x[1:] != x[:-1], [True]]))  # last of each run
    s = np.sign(np.diff(x[ends]))
    turning = ends[np.flatnonzero(s[:-1] != s[1:]) + 1]
    return np.concatenate([[0], turning, [n - 1]]).astype(np.int64)


@njit(cache=True)
def rainflow_cycles(x: np.ndarray, rev: np.ndarray):
    """ASTM E1049-85 §5.4.4 rainflow counting on the turning points ``x[rev]``.

    Returns (range, mean, count, i_start, i_end) arrays; count is 1.0 for a full cycle and
    0.5 for a half cycle; i_start/i_end index ``x``.
    """
    m = rev.shape[0]
    rng = np.empty(m, dtype=np.float64)
    mean = np.empty(m, dtype=np.float64)
    cnt = np.empty(m, dtype=np.float64)
    i0 = np.empty(m, dtype=np.int64)
    i1 = np.empty(m, dtype=np.int64)
    stack = np.empty(m, dtype=np.int64)
    top = 0
    k = 0
    for r in range(m):
        stack[top] = rev[r]
        top += 1
        while top >= 3:
            a = x[stack[top - 3]]
            b = x[stack[top - 2]]
            c = x[stack[top - 1]]
            rx = abs(c - b)  # most recent range X
            ry = abs(b - a)  # previous range Y
            if rx < ry:
                break
            if top == 3:  # Y holds the starting point: half cycle, drop the start
                rng[k] = ry
                mean[k] = 0.5 * (a + b)
                cnt[k] = 0.5
                i0[k] = stack[0]
                i1[k] = stack[1]
                k += 1
                stack[0] = stack[1]
                stack[1] = stack[2]
                top = 2
            else:  # full cycle: drop the peak and valley of Y
                rng[k] = ry
                mean[k] = 0.5 * (a + b)
                cnt[k] = 1.0
                i0[k] = stack[top - 3]
                i1[k] = stack[top - 2]
                k += 1
                stack[top - 3] = stack[top - 1]
                top -= 2
    for j in range(top - 1):  # residue: half cycles
        a = x[stack[j]]
        b = x[stack[j + 1]]
        rng[k] = abs(b - a)
        mean[k] = 0.5 * (a + b)
        cnt[k] = 0.5
        i0[k] = stack[j]
        i1[k] = stack[j + 1]
        k += 1
    return rng[:k], mean[:k], cnt[:k], i0[:k], i1[:k]


def rainflow_cycles_numpy(x: np.ndarray, rev: np.ndarray):
    """Plain-Python twin of :func:`rainflow_cycles` (list stack)."""
    x = np.asarray(x, dtype=np.float64)
    out: list[tuple[float, float, float, int, int]] = []
    stack: list[int] = []

    def emit(p: int, q: int, c: float) -> None:
        out.append((abs(x[q] - x[p]), 0.5 * (x[p] + x[q]), c, p, q))

    for r in np.asarray(rev, dtype=np.int64):
        stack.append(int(r))
        while len(stack) >= 3:
            ry = abs(x[stack[-2]] - x[stack[-3]])
            if abs(x[stack[-1]] - x[stack[-2]]) < ry:
                break
            if len(stack) == 3:
                emit(stack[0], stack[1], 0.5)
                stack.pop(0)
            else:
                emit(stack[-3], stack[-2], 1.0)
                del stack[-3:-1]
    for p, q in zip(stack[:-1], stack[1:], strict=True):
        emit(p, q, 0.5)
    if not out:
        e = np.empty(0)
        return e, e.copy(), e.copy(), np.empty(0, np.int64), np.empty(0, np.int64)
    a = np.array(out, dtype=object)
    return (
        a[:, 0].astype(np.float64),
        a[:, 1].astype(np.float64),
        a[:, 2].astype(np.float64),
        a[:, 3].astype(np.int64),
        a[:, 4].astype(np.int64),
    )
