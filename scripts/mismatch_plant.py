"""The true plant's side of `scripts/bench-mismatch`: sampled plants, the PID
law's episode, the exact sampled loop's spectral radius and `Ms`, and the
constrained optimum, written from docs/SEMANTICS.md (§2–§4, §7) in NumPy and
SciPy and sharing no code with `pidtune`.

Where `pidtune` takes the characteristic polynomial's roots, this builds the
closed loop's state matrix and takes its eigenvalues; where `pidtune` steps
f32, this steps f64; the plant is realised by `scipy.signal.tf2ss` and
sampled by `scipy.linalg.expm`, not by `pidtune`'s canonical form. The two
agree on the example loops to 1e-4 relative in MSE and 1e-3 in `Ms`
(`scripts/bench-mismatch --check`).
"""
import numpy as np
from scipy import optimize, signal
from scipy.linalg import expm


class Sampled:
    """`num(s)/den(s) e^(−θs)` under a zero-order hold at `dt`: `x⁺ = A x + B
    u_{n−d}`, `y = C x`, a fractional delay folded into one more state."""

    def __init__(self, num, den, theta, dt):
        a, b, c, dd = signal.tf2ss(np.atleast_1d(num).astype(float), np.atleast_1d(den).astype(float))
        if np.any(np.abs(dd) > 0):
            raise ValueError("the plant must be strictly proper")
        n = a.shape[0]
        whole = int(np.floor(theta / dt + 1e-9))
        frac = theta / dt - whole
        if frac < 1e-9:
            frac = 0.0

        def hold(span):
            # ∫₀^span e^{As} ds B and e^{A span}, from one exponential.
            m = np.zeros((n + 1, n + 1))
            m[:n, :n], m[:n, n:] = a * span, b * span
            e = expm(m)
            return e[:n, :n], e[:n, n:]

        if frac == 0.0:
            phi, gamma = hold(dt)
            self.A, self.B, self.C = phi, gamma, c
        else:
            # The held input switches from u_{n−d−1} to u_{n−d} at f·dt.
            phi, _ = hold(dt)
            phi_late, gamma0 = hold((1 - frac) * dt)
            _, gamma_early = hold(frac * dt)
            gamma1 = phi_late @ gamma_early
            self.A = np.block([[phi, gamma1], [np.zeros((1, n)), np.zeros((1, 1))]])
            self.B = np.vstack([gamma0, np.ones((1, 1))])
            self.C = np.hstack([c, np.zeros((1, 1))])
        self.d = whole
        self.dt = dt
        self.gain = float(np.polyval(num, 0) / np.polyval(den, 0)) if np.polyval(den, 0) != 0 else np.inf

    def response(self, w):
        """`P(e^{jω dt})` at the angular frequencies `w` (rad/s)."""
        z = np.exp(1j * w * self.dt)
        n = self.A.shape[0]
        eye = np.eye(n)
        out = np.empty(w.size, complex)
        for i, zi in enumerate(z):
            out[i] = (self.C @ np.linalg.solve(zi * eye - self.A, self.B))[0, 0] * zi ** (-self.d)
        return out


def coefficients(kp, ti, td, dt):
    """The law's per-sample integral and derivative gains (SEMANTICS §3)."""
    kp, ti, td = np.broadcast_arrays(np.asarray(kp, float), np.asarray(ti, float), np.asarray(td, float))
    with np.errstate(divide="ignore", invalid="ignore"):
        ki = np.where(ti > 0, kp * dt / np.where(ti > 0, ti, 1.0), 0.0)
    return kp, ki, kp * td / dt


def episodes(plant, kp, ti, td, r, samples, u_min, u_max, load=None):
    """The episode MSE of every gain set (arrays): a step `r` from rest,
    derivative on the measurement, sign-aware conditional integration, the
    output clamped to the limits (SEMANTICS §3–§4); supervisor off."""
    kp, ki, kd = coefficients(kp, ti, td, plant.dt)
    shape = kp.shape
    kp, ki, kd = kp.ravel(), ki.ravel(), kd.ravel()
    m = kp.size
    x = np.zeros((plant.A.shape[0], m))
    line = np.zeros((plant.d + 1, m))
    integral = np.zeros(m)
    previous = None
    total = np.zeros(m)
    bt = plant.B[:, 0]
    for k in range(samples):
        y = plant.C[0] @ x
        e = r - y
        d = kd * (previous - y) if previous is not None else 0.0
        p = kp * e
        inc = ki * e
        v = p + integral + inc + d
        winds = ((v > u_max) & (inc > 0)) | ((v < u_min) & (inc < 0))
        integral = np.where(winds, integral, integral + inc)
        u = np.clip(p + integral + d, u_min, u_max)
        total += e * e
        previous = y
        line[k % (plant.d + 1)] = u
        delayed = line[(k - plant.d) % (plant.d + 1)] if k >= plant.d else np.zeros(m)
        x = plant.A @ x + np.outer(bt, delayed)
    return (total / samples).reshape(shape)


def spectral_radius(plant, kp, ti, td):
    """ρ of the linear sampled closed loop (no saturation), from its state
    matrix: plant, delay line, integral, previous measurement."""
    kp, ki, kd = (float(v) for v in coefficients(kp, ti, td, plant.dt))
    n, d = plant.A.shape[0], plant.d
    has_i = ki != 0.0
    size = n + d + (1 if has_i else 0) + 1
    m = np.zeros((size, size))
    c = plant.C[0]
    # u_n = −(kp + ki + kd)·C x + I + kd·y_prev (r = 0), with I_{n+1} = I − ki·C x.
    iu = n + d  # integral's index
    iy = iu + (1 if has_i else 0)  # previous measurement's index
    u_row = np.zeros(size)
    u_row[:n] = -(kp + ki + kd) * c
    if has_i:
        u_row[iu] = 1.0
    u_row[iy] = kd
    # Plant: x⁺ = A x + B·(u_{n−d}): the oldest entry of the line, or u now.
    m[:n, :n] = plant.A
    if d == 0:
        m[:n, :] += np.outer(plant.B[:, 0], u_row)
    else:
        m[:n, n + d - 1] += plant.B[:, 0]
        m[n, :] = u_row  # line[0] ← u_n, then shifts
        for j in range(1, d):
            m[n + j, n + j - 1] = 1.0
    if has_i:
        m[iu, :n] = -ki * c
        m[iu, iu] = 1.0
    m[iy, :n] = c
    return float(np.max(np.abs(np.linalg.eigvals(m))))


class Frequencies:
    """A plant's sampled frequency response on a log grid up to Nyquist."""

    def __init__(self, plant, points=1500):
        nyquist = np.pi / plant.dt
        self.plant = plant
        self.w = np.logspace(np.log10(nyquist) - 5, np.log10(nyquist), points)
        self.p = plant.response(self.w)
        self.z = np.exp(1j * self.w * plant.dt)

    def ms(self, kp, ti, td):
        """`Ms = max |1/(1 + C P)|` for arrays of gains, `C(z) = Kp + Ki
        z/(z − 1) + Kd (z − 1)/z` (the law's own, SEMANTICS §7)."""
        kp, ki, kd = coefficients(kp, ti, td, self.plant.dt)
        shape = kp.shape
        kp, ki, kd = kp.ravel()[:, None], ki.ravel()[:, None], kd.ravel()[:, None]
        z = self.z[None, :]
        c = kp + ki * z / (z - 1) + kd * (z - 1) / z
        s = 1.0 / np.abs(1.0 + c * self.p[None, :])
        peak = s.max(axis=1)
        return peak.reshape(shape)

    def ms_refined(self, kp, ti, td):
        """`Ms` of one gain set with its peak refined between grid points."""
        kp1, ki, kd = (float(v) for v in coefficients(kp, ti, td, self.plant.dt))

        def s_of(w):
            z = np.exp(1j * w * self.plant.dt)
            p = self.plant.response(np.array([w]))[0]
            c = kp1 + ki * z / (z - 1) + kd * (z - 1) / z
            return -1.0 / abs(1.0 + c * p)

        coarse = self.ms(kp, ti, td)
        i = int(np.argmax(1.0 / np.abs(1.0 + (kp1 + ki * self.z / (self.z - 1) + kd * (self.z - 1) / self.z) * self.p)))
        lo, hi = self.w[max(i - 1, 0)], self.w[min(i + 1, self.w.size - 1)]
        best = optimize.minimize_scalar(s_of, bounds=(lo, hi), method="bounded", options={"xatol": lo * 1e-6})
        return max(float(coarse), -float(best.fun))


def admissible(freqs, plants, kp, ti, td, max_ms):
    """Whether each gain set has `ρ < 1` and `Ms ≤ max_ms` on every plant."""
    ok = np.ones(np.shape(kp), bool)
    for f in freqs:
        ok &= f.ms(kp, ti, td) <= max_ms
    flat = np.flatnonzero(ok.ravel())
    kpf, tif, tdf = (np.ravel(v) for v in (kp, ti, td))
    for i in flat:
        if any(spectral_radius(p, kpf[i], tif[i], tdf[i]) >= 1.0 for p in plants):
            ok.ravel()[i] = False
    return ok


def constrained_optimum(true_plant, set_plants, loop, ranges, max_ms, points=15, starts_from=()):
    """The least episode MSE on `true_plant` over the gains in `ranges` with
    `ρ < 1` and `Ms ≤ max_ms` on every plant of `set_plants`: a grid of
    `points`³, then Nelder–Mead from its five best points and from every
    admissible gain set of `starts_from` (e.g. what the tuners found: a
    local search from a coarse grid can miss a narrow valley they found)."""
    freqs = [Frequencies(p, 600) for p in set_plants]
    (kp_lo, kp_hi), (ti_lo, ti_hi), (td_lo, td_hi) = ranges
    kp_axis = np.linspace(max(kp_lo, kp_hi / points / 4), kp_hi, points)
    ti_axis = np.linspace(max(ti_lo, ti_hi / points / 4), ti_hi, points)
    td_axis = np.linspace(td_lo, td_hi, points)
    kp, ti, td = np.meshgrid(kp_axis, ti_axis, td_axis, indexing="ij")
    cost = episodes(true_plant, kp, ti, td, *loop)
    ok = np.ones(kp.shape, bool)
    for f in freqs:
        ok &= f.ms(kp, ti, td) <= max_ms
    order = np.argsort(np.where(ok, cost, np.inf).ravel())
    starts = []
    for i in order:
        if not np.isfinite(np.where(ok, cost, np.inf).ravel()[i]):
            break
        g = (kp.ravel()[i], ti.ravel()[i], td.ravel()[i])
        if all(spectral_radius(p, *g) < 1.0 for p in set_plants):
            starts.append(g)
        if len(starts) == 5:
            break
    for g in starts_from:
        g = tuple(float(v) for v in g)
        if all(f.ms(*g) <= max_ms for f in freqs) and all(spectral_radius(p, *g) < 1.0 for p in set_plants):
            starts.append(g)
    if not starts:
        return None
    fine = [Frequencies(p, 1500) for p in set_plants]
    lows, highs = np.array([kp_lo, ti_lo, td_lo]), np.array([kp_hi, ti_hi, td_hi])

    def objective(g):
        g = np.clip(g, lows, highs)
        if g[1] <= 0:
            return np.inf
        if any(f.ms(*g) > max_ms for f in fine):
            return np.inf
        if any(spectral_radius(p, *g) >= 1.0 for p in set_plants):
            return np.inf
        return float(episodes(true_plant, *g, *loop))

    best = None
    for g0 in starts:
        res = optimize.minimize(objective, np.array(g0), method="Nelder-Mead",
                                options={"xatol": 1e-4, "fatol": 1e-9, "maxfev": 400,
                                         "initial_simplex": simplex(np.array(g0), highs - lows)})
        g = np.clip(res.x, lows, highs)
        value = objective(g)
        if np.isfinite(value) and (best is None or value < best[0]):
            best = (value, tuple(float(v) for v in g))
    return best


def simplex(x0, widths):
    """A start simplex of 5 % of each range around `x0`."""
    pts = [x0]
    for i in range(x0.size):
        p = x0.copy()
        p[i] += 0.05 * widths[i] if p[i] + 0.05 * widths[i] <= x0[i] + widths[i] else -0.05 * widths[i]
        pts.append(p)
    return np.array(pts)
