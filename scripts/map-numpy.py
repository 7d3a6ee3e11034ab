#!/usr/bin/env python3
"""The Case 2 stability map's episodes in vectorised NumPy: the peer that
`scripts/bench-sim` times beside `pidtune map` in the same run.

Same grid (step 0.2, τI from 0.2), same plant (0.3 e^(−10s)/(25s² + 10s + 1),
exact ZOH at Δt = 1 s, 10 samples of delay), same law (SPEC §3: derivative on
measurement, sign-aware conditional integration, u ∈ [−20, 100]), same
episode (r = 7.5, T = 200), float32, all 195 075 points as one array per
signal. Only the episodes and the paper's rule: the exact spectral-radius
test that `pidtune map` also runs is not in this timing.

Prints one JSON object: wall time, the paper's-rule unstable fraction, the
best point, and — given `pidtune map`'s CSV — the largest relative MSE
difference from it.
"""
import csv, json, sys, time

import numpy as np
from scipy.linalg import expm

STEP, R, T, U_MIN, U_MAX, DELAY = 0.2, 7.5, 200, -20.0, 100.0, 10


def axis(lo, hi):
    first = round(lo / STEP)
    last = int(np.floor(hi / STEP + 1e-4))
    return np.array([np.float32(i * STEP) for i in range(first, last + 1)], dtype=np.float32)


def grid():
    kp, ti, td = np.meshgrid(axis(0, 10), axis(STEP, 15), axis(0, 10), indexing="ij")
    return kp.ravel(), ti.ravel(), td.ravel()


def plant():
    a = np.array([[0.0, 1.0], [-1 / 25, -10 / 25]])
    b = np.array([[0.0], [0.3 / 25]])
    m = np.zeros((3, 3))
    m[:2, :2], m[:2, 2:] = a, b
    e = expm(m)
    return e[:2, :2].astype(np.float32), e[:2, 2].astype(np.float32)


def episodes(kp, ti, td):
    ad, bd = plant()
    ki = np.where(ti == 0, np.float32(0), kp / ti).astype(np.float32)
    kd = (kp * td).astype(np.float32)
    n = kp.size
    x1 = np.zeros(n, np.float32)
    x2 = np.zeros(n, np.float32)
    integral = np.zeros(n, np.float32)
    previous = np.zeros(n, np.float32)
    rr = np.zeros(n, np.float32)
    max_y = np.full(n, -np.inf, np.float32)
    line = np.zeros((DELAY + 1, n), np.float32)
    inv = np.float32(1 / T)
    for k in range(T):
        y = x1
        e = np.float32(R) - y
        d = kd * (previous - y) if k else np.zeros(n, np.float32)
        p = kp * e
        inc = ki * e
        v = p + (integral + inc) + d
        winds = ((v > U_MAX) & (inc > 0)) | ((v < U_MIN) & (inc < 0))
        integral = np.where(winds, integral, integral + inc)
        u = np.clip(p + integral + d, U_MIN, U_MAX)
        rr += e * e * inv
        np.maximum(max_y, y, out=max_y)
        previous = y
        line[k % (DELAY + 1)] = u
        delayed = line[(k - DELAY) % (DELAY + 1)] if k >= DELAY else np.zeros(n, np.float32)
        x1, x2 = ad[0, 0] * x1 + ad[0, 1] * x2 + bd[0] * delayed, ad[1, 0] * x1 + ad[1, 1] * x2 + bd[1] * delayed
    return rr, max_y


def main():
    kp, ti, td = grid()
    start = time.perf_counter()
    mse, max_y = episodes(kp, ti, td)
    wall = time.perf_counter() - start
    unstable = (mse > 15) & (max_y > R)
    best = int(np.argmin(np.where(np.isfinite(mse), mse, np.inf)))
    out = {
        "points": int(kp.size),
        "wall_s": wall,
        "heuristic_unstable_fraction": float(unstable.mean()),
        "grid_best": {"kp": float(kp[best]), "ti": float(ti[best]), "td": float(td[best]), "mse": float(mse[best])},
    }
    if len(sys.argv) > 1:
        ours = {}
        with open(sys.argv[1]) as f:
            for row in csv.DictReader(f):
                ours[(round(float(row["kp"]), 3), round(float(row["ti"]), 3), round(float(row["td"]), 3))] = float(row["mse"])
        stable = (mse < 15)
        diffs = [abs(m - ours[(round(float(a), 3), round(float(b), 3), round(float(c), 3))]) / m
                 for a, b, c, m, s in zip(kp, ti, td, mse, stable) if s]
        out["max_relative_mse_difference_where_mse_below_15"] = float(max(diffs))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
