#!/usr/bin/env python3
"""Data-profile table: Torczon's MDS (httrack bench mds --json) against scipy's
Nelder-Mead on the More-Garbow-Hillstrom problems.

For each problem and tau in (1e-3, 1e-6) it prints the evaluations each method
needs to reach, for the first time, f <= f* + tau (f(x0) - f*), in the spirit of
More and Wild, "Benchmarking derivative-free optimization algorithms", SIAM J.
Optim. 20 (2009) 172-191 (with the known f* in place of their best-found f_L).
"-" means not reached within the budget of K (n + 1) evaluations.

Both methods start from the same right-angled simplex, x0 and x0 + h_i e_i with
the steps h printed by httrack. MDS is run in its two modes; its batch counts
say how many callback calls it took: a speculative batch is 3n points, which a
parallel evaluator (the tracker's renderer) takes as one. Nelder-Mead is
sequential: one point per call after the start simplex.

Usage: tools/bench_mds.py [--httrack build/tools/httrack] [--budget K]
       [--adaptive] [--json OUT]
Needs numpy and scipy (e.g. python3 -m venv build-mds/venv &&
build-mds/venv/bin/pip install numpy scipy).
"""
import argparse
import json
import math
import subprocess
import sys

import numpy as np
import scipy
from scipy.optimize import minimize


# More, Garbow and Hillstrom (1981), written independently of tools/bench_mds.c;
# f(x0) is checked against the value the C side prints.
def rosenbrock(x):
    a = 10.0 * (x[1::2] - x[0::2] ** 2)
    b = 1.0 - x[0::2]
    return float(np.sum(a * a + b * b))


def beale(x):
    y = np.array([1.5, 2.25, 2.625])
    r = y - x[0] * (1.0 - x[1] ** np.arange(1, 4))
    return float(np.sum(r * r))


def helical_valley(x):
    th = math.atan(x[1] / x[0]) / (2.0 * math.pi) if x[0] != 0 else math.copysign(0.25, x[1])
    if x[0] < 0:
        th += 0.5
    f1 = 10.0 * (x[2] - 10.0 * th)
    f2 = 10.0 * (math.hypot(x[0], x[1]) - 1.0)
    return f1 * f1 + f2 * f2 + x[2] * x[2]


def powell(x):
    x = x.reshape(-1, 4)
    f1 = x[:, 0] + 10.0 * x[:, 1]
    f2 = math.sqrt(5.0) * (x[:, 2] - x[:, 3])
    f3 = (x[:, 1] - 2.0 * x[:, 2]) ** 2
    f4 = math.sqrt(10.0) * (x[:, 0] - x[:, 3]) ** 2
    return float(np.sum(f1 * f1 + f2 * f2 + f3 * f3 + f4 * f4))


def wood(x):
    return float(100 * (x[0] ** 2 - x[1]) ** 2 + (x[0] - 1) ** 2 + (x[2] - 1) ** 2
                 + 90 * (x[2] ** 2 - x[3]) ** 2
                 + 10.1 * ((x[1] - 1) ** 2 + (x[3] - 1) ** 2)
                 + 19.8 * (x[1] - 1) * (x[3] - 1))


def trigonometric(x):
    n = len(x)
    r = n - np.sum(np.cos(x)) + np.arange(1, n + 1) * (1 - np.cos(x)) - np.sin(x)
    return float(np.sum(r * r))


FUNCTIONS = {
    "rosenbrock": rosenbrock,
    "beale": beale,
    "helical_valley": helical_valley,
    "powell_singular": powell,
    "wood": wood,
    "ext_rosenbrock": rosenbrock,
    "ext_powell": powell,
    "trigonometric": trigonometric,
}


class Recorder:
    """Counts evaluations and records the first one reaching each level."""

    def __init__(self, f, levels, budget):
        self.f, self.levels, self.budget = f, levels, budget
        self.evals = 0
        self.hits = [None] * len(levels)

    def __call__(self, x):
        v = self.f(np.asarray(x, dtype=float))
        self.evals += 1
        if self.evals <= self.budget:
            for i, lv in enumerate(self.levels):
                if self.hits[i] is None and v <= lv:
                    self.hits[i] = self.evals
        return v


def nelder_mead(prob, taus, adaptive):
    f = FUNCTIONS[prob["name"]]
    x0 = np.array(prob["x0"], dtype=float)
    steps = np.array(prob["steps"], dtype=float)
    n = len(x0)
    sim = np.vstack([x0] + [x0 + steps[i] * np.eye(n)[i] for i in range(n)])
    fstar, f0 = prob["fstar"], prob["f0"]
    rec = Recorder(f, [fstar + t * (f0 - fstar) for t in taus], prob["budget"])
    # xatol = fatol = 0: no early stop; the budget ends the run.
    res = minimize(rec, x0, method="Nelder-Mead",
                   options=dict(initial_simplex=sim, maxfev=prob["budget"],
                                maxiter=prob["budget"], xatol=0.0, fatol=0.0,
                                adaptive=adaptive))
    return rec.hits, float(res.fun), rec.evals


def cell(evals, batches=None):
    if evals is None:
        return "-"
    return f"{evals} ({batches})" if batches is not None else f"{evals}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--httrack", default="build/tools/httrack",
                    help="path to the httrack binary (default build/tools/httrack)")
    ap.add_argument("--budget", type=int, default=20000,
                    help="evaluations per problem, in units of n + 1 (default 20000)")
    ap.add_argument("--adaptive", action="store_true",
                    help="also run Nelder-Mead with adaptive=True (Gao and Han 2012)")
    ap.add_argument("--json", metavar="OUT", help="write all numbers to this JSON file")
    args = ap.parse_args()

    cmd = [args.httrack, "bench", "mds", "--json", "--budget", str(args.budget)]
    try:
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError) as e:
        sys.exit(f"bench_mds.py: running {' '.join(cmd)} failed: {e}")
    mds = json.loads(out)
    taus = mds["taus"]

    rows = []
    for prob in mds["problems"]:
        f = FUNCTIONS[prob["name"]]
        f0_py = f(np.array(prob["x0"]))
        if not math.isclose(f0_py, prob["f0"], rel_tol=1e-12, abs_tol=1e-300):
            sys.exit(f"bench_mds.py: {prob['name']} (n = {prob['n']}): f(x0) is "
                     f"{f0_py!r} here and {prob['f0']!r} in httrack: the problem "
                     "definitions differ")
        nm_hits, nm_f, nm_evals = nelder_mead(prob, taus, adaptive=False)
        row = dict(name=prob["name"], n=prob["n"], budget=prob["budget"],
                   mds=prob["modes"], nm=dict(evals_to_tau=nm_hits, f_best=nm_f,
                                              evaluations=nm_evals))
        if args.adaptive:
            h, fb, ev = nelder_mead(prob, taus, adaptive=True)
            row["nm_adaptive"] = dict(evals_to_tau=h, f_best=fb, evaluations=ev)
        rows.append(row)
        print(f"# {prob['name']} n={prob['n']}: MDS f = "
              f"{prob['modes']['sequential']['f_best']:.3e}, NM f = {nm_f:.3e}",
              file=sys.stderr)

    heads = ["problem", "n", "budget"]
    for t in taus:
        heads += [f"MDS seq tau={t:g}", f"MDS spec tau={t:g}", f"NM tau={t:g}"]
        if args.adaptive:
            heads.append(f"NM-adaptive tau={t:g}")
    print("| " + " | ".join(heads) + " |")
    print("|" + "|".join("---" for _ in heads) + "|")
    for r in rows:
        cells = [r["name"], str(r["n"]), str(r["budget"])]
        for i in range(len(taus)):
            for mode in ("sequential", "speculative"):
                m = r["mds"][mode]
                cells.append(cell(m["evals_to_tau"][i], m["batches_to_tau"][i]))
            cells.append(cell(r["nm"]["evals_to_tau"][i]))
            if args.adaptive:
                cells.append(cell(r["nm_adaptive"]["evals_to_tau"][i]))
        print("| " + " | ".join(cells) + " |")
    print(f"\nEvaluations (MDS: evaluations (callback batches)) to the first "
          f"f <= f* + tau (f(x0) - f*); '-': not within {args.budget} (n + 1) "
          f"evaluations. scipy {scipy.__version__}, numpy {np.__version__}.")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(dict(taus=taus, budget_per_simplex=args.budget, problems=rows),
                      fh, indent=1)


if __name__ == "__main__":
    main()
