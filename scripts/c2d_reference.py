"""The exact frequency response of a ZOH-sampled plant in high-precision arithmetic,
independent of the library: G(s) = K Π(s - zᵢ)/Π(s - pⱼ) with distinct poles, none at the
origin, expanded in the partial fractions of G(s)/s, each mode sampled exactly:

    G(z) = G(0) + (z - 1) Σⱼ rⱼ / (z - e^{pⱼT}),   rⱼ = Res_{s = pⱼ} G(s)/s.

The sum cancels heavily where the relative degree is high and the sampling fast (1e-40 of its
terms on an all-pole plant of order 10 near the Nyquist frequency), so each point is computed
at 60 digits and again at twice the digits, doubling until two agree to 1e-15.

    nmp plant --plant plant.toml --ts 1e-4 --json > sampled.json
    python3 scripts/c2d_reference.py plant.toml 1e-4 sampled.json

prints the largest relative difference between the sampled ZPK model of `sampled.json` and
the exact response on 24 frequencies from 1e-2 of the slowest root to 0.9 of the Nyquist
frequency. `random_plant` draws the plants of python/tests/test_c2d_reference.py. Needs
mpmath."""
import json
import math
import random
import sys

import mpmath as mp


def _roots(rs):
    return [mp.mpc(r[0], r[1]) if isinstance(r, (list, tuple)) else mp.mpc(r, 0) for r in rs]


def _sampled(zeros, poles, gain, ts, dps):
    """G(z) of the exactly sampled plant at `dps` digits, as a function of z."""
    with mp.workdps(dps):
        z = _roots(zeros)
        p = _roots(poles)
        k = mp.mpf(gain)
        t = mp.mpf(ts)
        lam = [mp.exp(b * t) for b in p]
        res = [
            k * mp.fprod([b - a for a in z]) / (b * mp.fprod([b - c for j, c in enumerate(p) if j != i]))
            for i, b in enumerate(p)
        ]
        g0 = k * mp.fprod([-a for a in z]) / mp.fprod([-b for b in p])

    def g(q):
        with mp.workdps(dps):
            return g0 + (q - 1) * mp.fsum([r / (q - l) for r, l in zip(res, lam)])

    return g


def exact_response(zeros, poles, gain, ts, omegas):
    """The exact G(e^{jωT}) at each ω of `omegas` [rad/s], to at least 15 digits."""
    levels = [(60, _sampled(zeros, poles, gain, ts, 60)), (120, _sampled(zeros, poles, gain, ts, 120))]
    out = []
    for w in omegas:
        k = 0
        while True:
            (d1, g1), (d2, g2) = levels[k], levels[k + 1]
            with mp.workdps(d2):
                q = mp.exp(mp.mpc(0, w * ts))
                a, b = g1(q), g2(q)
                if abs(a - b) <= mp.mpf(10) ** -15 * abs(b):
                    out.append(b)
                    break
            k += 1
            if k + 1 >= len(levels):
                if d2 > 4000:
                    raise RuntimeError(f"the reference did not converge at {w} rad/s")
                levels.append((2 * d2, _sampled(zeros, poles, gain, ts, 2 * d2)))
    return out


def frequencies(zeros, poles, ts, count=24):
    """`count` frequencies from 1e-2 of the slowest root to 0.9 of the Nyquist frequency."""
    slowest = min(abs(complex(*r)) if isinstance(r, (list, tuple)) else abs(r) for r in list(zeros) + list(poles))
    lo, hi = slowest * 1e-2, 0.9 * math.pi / ts
    return [lo * (hi / lo) ** (i / (count - 1)) for i in range(count)]


def worst_miss(zeros, poles, gain, ts, dzeros, dpoles, dgain):
    """The largest relative difference between the sampled ZPK model (`dzeros`, `dpoles`:
    complex numbers, `dgain`) and the exact response."""
    ws = frequencies(zeros, poles, ts)
    worst = 0.0
    for w, want in zip(ws, exact_response(zeros, poles, gain, ts, ws)):
        with mp.workdps(40):
            q = mp.exp(mp.mpc(0, w * ts))
            got = dgain * mp.fprod([q - mp.mpc(c.real, c.imag) for c in dzeros])
            got /= mp.fprod([q - mp.mpc(c.real, c.imag) for c in dpoles])
            worst = max(worst, float(abs(got - want) / abs(want)))
    return worst


def _random_roots(rng, count, rhp, decades):
    out = []
    while len(out) < count:
        w = 10 ** rng.uniform(-decades / 2, decades / 2)
        sign = 1 if rng.random() < rhp else -1
        if count - len(out) >= 2 and rng.random() < 0.5:
            zeta = 10 ** rng.uniform(-2.5, -0.05)
            re, im = sign * zeta * w, w * math.sqrt(1 - zeta * zeta)
            out += [[re, im], [re, -im]]
        else:
            out.append([sign * w, 0.0])
    return out


def random_plant(rng):
    """A random plant of order 2-10 and its sampling period, one of four kinds drawn evenly:
    roots over four decades (poles unstable with probability 0.1, zeros 0.3) with the fastest
    root at |s|T in [0.1, 3.2] (1.5 decades); the same with the zeros in one cluster (within
    ±40 % of one value); with zeros within 1e-4 to 1e-1 of poles; and of relative degree 5 or
    more with roots over two decades at |s|T of the fastest in [0.003, 0.1]. (The slowest root
    stays at |s|T ≥ 1e-5: a double e^{pT} nearer 1 cannot hold the response to 1e-9.)"""
    n = rng.randint(2, 10)
    m = rng.randint(0, n - 1)
    kind = rng.randrange(4)
    poles = _random_roots(rng, n, 0.1, 4)
    zeros = _random_roots(rng, m, 0.3, 4)
    if kind == 1 and m >= 2:
        c = 10 ** rng.uniform(-2, 2)
        sign = rng.choice([-1, 1])
        zeros = [[sign * c * (1 + rng.uniform(-0.4, 0.4)), 0.0] for _ in range(m)]
    elif kind == 2 and m >= 1:
        zs = []
        for p in poles:
            if len(zs) >= m or p[1] < 0:
                continue
            f = 1 + rng.choice([-1, 1]) * 10 ** rng.uniform(-4, -1)
            if p[1] > 0:
                if len(zs) + 2 <= m:
                    zs += [[p[0] * f, p[1] * f], [p[0] * f, -p[1] * f]]
            else:
                zs.append([p[0] * f, 0.0])
        zeros = zs + _random_roots(rng, m - len(zs), 0.3, 4)
    if kind == 3:
        poles = _random_roots(rng, n, 0.1, 2)
        zeros = _random_roots(rng, rng.randint(0, max(0, n - 5)), 0.3, 2) if n >= 5 else []
    fastest = max(math.hypot(*r) for r in poles + zeros)
    span = (-2.5, -1.0) if kind == 3 else (-1.0, 0.5)
    ts = 10 ** rng.uniform(*span) / fastest
    gain = 10 ** rng.uniform(-2, 2)
    return dict(zeros=zeros, poles=poles, gain=gain, ts=ts, kind=kind)


if __name__ == "__main__":
    import tomllib

    with open(sys.argv[1], "rb") as f:
        plant = tomllib.load(f)
    ts = float(sys.argv[2])
    with open(sys.argv[3]) as f:
        d = json.load(f)["discrete"]
    dz = [complex(*z) for z in d["intrinsic_zeros"] + d["discretization_zeros"]]
    dp = [complex(*p) for p in d["poles"]]
    print(f"{worst_miss(plant['zeros'], plant['poles'], plant['gain'], ts, dz, dp, d['gain']):.3e}")
