"""The closed-loop poles of a design's feedback loop in 60-digit arithmetic, independent of the
library's realizations: the plant's continuous ZPK (`nmp plant --json`) in controllable
canonical form, sampled by the matrix exponential of the augmented matrix, closed by the
controller's sections as the runtime steps them (transposed direct form II, from the
`design.json` of `nmp export`).

    nmp plant --plant order12 --json > plant.json
    nmp export --plant order12 --method pptc --out design
    python3 scripts/clpoles.py plant.json design/design.json

Prints the largest pole modulus and whether the loop is stable; used by
python/tests/test_closed_loop_poles.py. Needs mpmath."""
import json, sys, mpmath as mp
mp.mp.dps = 60

def zoh(zeros, poles, gain, ts):
    """(Φ, Γ, c) of the ZOH-sampled plant of `zeros`, `poles` ([re, im] pairs) and `gain`."""
    num = [mp.mpf(1)]
    for z in zeros:
        num = mp_polymul(num, [mp.mpf(1), -mp.mpc(*z)])
    den = [mp.mpf(1)]
    for p in poles:
        den = mp_polymul(den, [mp.mpf(1), -mp.mpc(*p)])
    num = [mp.re(c) * gain for c in num]
    den = [mp.re(c) for c in den]
    n = len(den) - 1
    num = [mp.mpf(0)] * (n + 1 - len(num)) + num
    A = mp.zeros(n, n)
    for i in range(n - 1):
        A[i, i + 1] = 1
    for j in range(n):
        A[n - 1, j] = -den[n - j]
    B = mp.zeros(n, 1); B[n - 1] = 1
    C = mp.zeros(1, n)
    for j in range(n):
        C[0, j] = num[n - j]
    M = mp.zeros(n + 1, n + 1)
    for i in range(n):
        for j in range(n):
            M[i, j] = A[i, j] * ts
        M[i, n] = B[i] * ts
    E = mp.expm(M)
    Phi = E[:n, :n]; Gam = E[:n, n]
    return Phi, Gam, C

def mp_polymul(a, b):
    out = [mp.mpc(0)] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        for j, y in enumerate(b):
            out[i + j] += x * y
    return out

def sections_ss(sections):
    """(A, b, c, d) of a cascade of [b0, b1, b2, a1, a2] sections (two states each)."""
    A = None
    for b0, b1, b2, a1, a2 in sections:
        sa = mp.matrix([[-a1, 1], [-a2, 0]]); sb = mp.matrix([[b1 - a1 * b0], [b2 - a2 * b0]]); sc = mp.matrix([[1, 0]])
        if A is None:
            A, B, C, D = sa, sb, sc, mp.mpf(b0)
            continue
        n, m = A.rows, 2
        A2 = mp.zeros(n + m, n + m)
        for i in range(n):
            for j in range(n): A2[i, j] = A[i, j]
        for i in range(m):
            for j in range(m): A2[n + i, n + j] = sa[i, j]
            for j in range(n): A2[n + i, j] = sb[i] * C[0, j]
        B2 = mp.zeros(n + m, 1)
        for i in range(n): B2[i] = B[i]
        for i in range(m): B2[n + i] = sb[i] * D
        C2 = mp.zeros(1, n + m)
        for j in range(n): C2[0, j] = C[0, j] * b0
        for j in range(m): C2[0, n + j] = sc[0, j]
        A, B, C, D = A2, B2, C2, D * b0
    return A, B, C, D

def closed_loop(Phi, Gam, Cp, sections):
    """The eigenvalues of the loop's state matrix, the controller acting on -y."""
    A, B, C, D = sections_ss(sections)
    n, m = Phi.rows, A.rows
    M = mp.zeros(n + m, n + m)
    for i in range(n):
        for j in range(n): M[i, j] = Phi[i, j] - Gam[i] * D * Cp[0, j]
        for j in range(m): M[i, n + j] = Gam[i] * C[0, j]
    for i in range(m):
        for j in range(n): M[n + i, j] = -B[i] * Cp[0, j]
        for j in range(m): M[n + i, n + j] = A[i, j]
    return mp.eig(M, left=False, right=False)

def largest_pole(plant, design):
    """The largest closed-loop pole modulus of `design` (design.json) on `plant`'s continuous
    model (the `continuous` record of `nmp plant --json`)."""
    ts = mp.mpf(design["ts"])
    Phi, Gam, C = zoh(plant["zeros"], plant["poles"], mp.mpf(plant["gain"]), ts)
    ev = closed_loop(Phi, Gam, C, design["feedback"]["sections"])
    return max(abs(e) for e in ev)


if __name__ == "__main__":
    with open(sys.argv[1]) as f:
        plant = json.load(f)["continuous"]
    with open(sys.argv[2]) as f:
        design = json.load(f)
    m = largest_pole(plant, design)
    print("largest |z|:", mp.nstr(m, 20), " 1-|z|:", mp.nstr(1 - m, 6))
    print("stable" if m < 1 else "UNSTABLE")
