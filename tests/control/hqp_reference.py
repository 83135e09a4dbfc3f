#!/usr/bin/env python3
"""Independent reference for the HQP solver: random hierarchies solved as sequential QPs
with python3-cvxopt (interior point), earlier levels' optimal sets fixed.

Level k:  min_{x,w} 1/2 |A_k x - b_k|^2 + 1/2 |w|^2 + 1/2 delta |x|^2
          s.t.  A_j x = A_j x_{k-1}           for every j < k   (orthonormalised by SVD)
                l_j - w_j* <= C_j x <= u_j + w_j*   for every j < k (slacks fixed)
                C_k x - w <= u_k,  -C_k x - w <= -l_k

Writes a JSON list of cases; each holds the problem in the `aclm bench hqp` format
(docs/wbc.md) and the reference: x, and per level the equality residual A x - b and the
signed inequality slack C x - clamp(C x, l, u).

Usage: hqp_reference.py --seed S --cases N --out FILE
"""
import argparse
import json
import sys

import numpy as np
from cvxopt import matrix, solvers

DELTA = 1e-11


def random_problem(rng, kind):
    """Returns (n, levels) with levels = list of dicts A, b, C, l, u (numpy, inf allowed)."""
    n = int(rng.integers(6, 25))
    num_levels = int(rng.integers(2, 5))
    levels = []
    free = n
    for k in range(num_levels):
        me = int(rng.integers(0, max(2, min(free + 3, 10))))
        mi = int(rng.integers(0, 8))
        if kind == "rank_deficient" and me >= 2:
            A = rng.standard_normal((me, n))
            A[-1] = A[0] * 2.0 - (A[1] if me > 2 else 0.0)  # dependent row
            b = rng.standard_normal(me)
            b[-1] = 2.0 * b[0] - (b[1] if me > 2 else 0.0) + rng.standard_normal() * 0.5
        else:
            A = rng.standard_normal((me, n))
            b = rng.standard_normal(me) * 2.0
        C = rng.standard_normal((mi, n))
        l = np.full(mi, -np.inf)
        u = np.full(mi, np.inf)
        for i in range(mi):
            t = rng.integers(0, 4)
            if t == 0:
                u[i] = rng.uniform(-0.5, 0.5)
            elif t == 1:
                l[i] = rng.uniform(-0.5, 0.5)
            elif t == 2:
                c = rng.uniform(-0.5, 0.5)
                l[i], u[i] = c - 0.2, c + 0.2
            else:
                c = rng.uniform(-0.5, 0.5)
                l[i] = u[i] = c  # equality as an inequality row
        if kind == "infeasible" and mi >= 2:
            # Two rows that cannot hold together: C0 x >= 1 and C0 x <= -1.
            C[1] = C[0]
            l[0], u[0] = 1.0, np.inf
            l[1], u[1] = -np.inf, -1.0
        levels.append(dict(A=A, b=b, C=C, l=l, u=u))
        free = max(0, free - me)
    if kind in ("regularized", "infeasible", "rank_deficient"):
        # Full-rank last level: makes x unique.
        levels.append(dict(A=np.eye(n), b=rng.standard_normal(n) * 0.1, C=np.zeros((0, n)),
                           l=np.zeros(0), u=np.zeros(0)))
    return n, levels


def dist_signed(cx, l, u):
    return cx - np.clip(cx, l, u)


def solve_sequential(n, levels):
    solvers.options["show_progress"] = False
    solvers.options["abstol"] = 1e-13
    solvers.options["reltol"] = 1e-13
    solvers.options["feastol"] = 1e-12
    solvers.options["maxiters"] = 200
    x_prev = np.zeros(n)
    eq_rows = np.zeros((0, n))
    hard_C = np.zeros((0, n))
    hard_lo = np.zeros(0)
    hard_hi = np.zeros(0)
    out_levels = []
    for lev in levels:
        A, b, C, l, u = lev["A"], lev["b"], lev["C"], lev["l"], lev["u"]
        me, mi = A.shape[0], C.shape[0]
        nv = n + mi
        P = np.zeros((nv, nv))
        P[:n, :n] = A.T @ A + DELTA * np.eye(n)
        P[n:, n:] = np.eye(mi)
        q = np.zeros(nv)
        q[:n] = -A.T @ b
        G_rows, h_rows = [], []
        for i in range(mi):
            if np.isfinite(u[i]):
                g = np.zeros(nv); g[:n] = C[i]; g[n + i] = -1.0
                G_rows.append(g); h_rows.append(u[i])
            if np.isfinite(l[i]):
                g = np.zeros(nv); g[:n] = -C[i]; g[n + i] = -1.0
                G_rows.append(g); h_rows.append(-l[i])
        for j in range(hard_C.shape[0]):
            if np.isfinite(hard_hi[j]):
                g = np.zeros(nv); g[:n] = hard_C[j]
                G_rows.append(g); h_rows.append(hard_hi[j] + 1e-10)
            if np.isfinite(hard_lo[j]):
                g = np.zeros(nv); g[:n] = -hard_C[j]
                G_rows.append(g); h_rows.append(-hard_lo[j] + 1e-10)
        kwargs = {}
        if eq_rows.shape[0] > 0:
            _, s, vt = np.linalg.svd(eq_rows, full_matrices=False)
            rank = int(np.sum(s > 1e-9 * max(1.0, s[0])))
            if rank > 0:
                Aeq = np.zeros((rank, nv))
                Aeq[:, :n] = vt[:rank]
                kwargs["A"] = matrix(Aeq)
                kwargs["b"] = matrix(vt[:rank] @ x_prev)
        if G_rows:
            kwargs["G"] = matrix(np.array(G_rows))
            kwargs["h"] = matrix(np.array(h_rows))
        try:
            res = solvers.qp(matrix(P), matrix(q), **kwargs)
        except (ValueError, ArithmeticError):
            return None  # singular KKT system in cvxopt: this case is skipped
        if res["status"] != "optimal":
            return None
        x = np.array(res["x"]).ravel()[:n]
        cx = C @ x if mi else np.zeros(0)
        w = dist_signed(cx, l, u) if mi else np.zeros(0)
        out_levels.append(dict(eq_slack=(A @ x - b).tolist(), ineq_slack=w.tolist()))
        eq_rows = np.vstack([eq_rows, A])
        if mi:
            hard_C = np.vstack([hard_C, C])
            hard_lo = np.concatenate([hard_lo, np.minimum(l, cx)])
            hard_hi = np.concatenate([hard_hi, np.maximum(u, cx)])
        x_prev = x
    return x_prev, out_levels


def bound_list(v):
    return [None if not np.isfinite(t) else float(t) for t in v]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--cases", type=int, default=40)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    kinds = ["regularized", "plain", "infeasible", "rank_deficient"]
    cases = []
    attempts = 0
    while len(cases) < args.cases and attempts < 10 * args.cases:
        attempts += 1
        kind = kinds[len(cases) % len(kinds)]
        n, levels = random_problem(rng, kind)
        ref = solve_sequential(n, levels)
        if ref is None:
            continue
        x, ref_levels = ref
        problem = dict(n=n, levels=[dict(A=lev["A"].tolist(), b=lev["b"].tolist(),
                                          C=lev["C"].tolist(), l=bound_list(lev["l"]),
                                          u=bound_list(lev["u"])) for lev in levels])
        cases.append(dict(kind=kind, x_unique=kind != "plain", problem=problem,
                          reference=dict(x=x.tolist(), levels=ref_levels)))
    if len(cases) < args.cases:
        print("hqp_reference: cvxopt failed on too many cases", file=sys.stderr)
        return 1
    with open(args.out, "w") as f:
        json.dump(cases, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
