"""Conditioning of the n-sample and longer lifted input matrices of a ZPK plant file
(default examples/test16.toml) in modal (diagonal) coordinates with the rows equilibrated (a row-scaled Vandermonde matrix in the discrete poles; no polynomial is formed).
Complex modes are kept complex: the conditioning is that of the real block-diagonal form up to
a unitary change of each pair's coordinates.

Diagnostic for issue 5: our controllable-canonical route reports test16's 16-sample lift as
numerically singular, while the plant itself admits a solvable one.

Usage: python3 scripts/reachability_conditioning.py [PLANT.toml]   (needs numpy)
"""
import sys
import tomllib

import numpy as np


def roots(items):
    out = []
    for v in items:
        out.append(complex(v[0], v[1]) if isinstance(v, list) else complex(v))
    return out


def main(path):
    with open(path, "rb") as f:
        spec = tomllib.load(f)
    poles = np.array(roots(spec["poles"]))
    n = len(poles)
    print(f"{spec.get('name', path)}: order {n}")
    print(f"{'Ts [s]':>8} {'frame':>6} {'condition':>10}")
    for ts in [4e-4, 1e-3, 2e-3]:
        # in diagonal (modal) coordinates the m-sample lifted input matrix has the rows
        # gamma_i [lam_i^(m-1), ..., lam_i, 1] with lam_i = exp(p_i Ts): a Vandermonde matrix in
        # the discrete poles; the row scaling (gamma_i, the residues, any state scaling) is
        # removed by equilibrating the rows, so the figure depends on the poles alone
        lam = np.exp(poles * ts)
        for m in [n, 3 * n // 2, 2 * n, 3 * n, 4 * n]:
            R = lam[:, None] ** np.arange(m - 1, -1, -1)[None, :]
            R = R / np.linalg.norm(R, axis=1, keepdims=True)
            s = np.linalg.svd(R, compute_uv=False)
            print(f"{ts:>8.0e} {m:>6} {s[0] / s[-1]:>10.3e}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "examples/test16.toml")
