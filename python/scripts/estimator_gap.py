#!/usr/bin/python3
"""How the least-squares and maximum-likelihood Weibull moduli differ, against N.

Pools the failures of the given results files (they must be runs of the same model, for
example the calibration's last evaluation and the validation), then draws subsamples of
size N without replacement and fits both estimators to each (the least-squares Weibull plot
with P_s = 1 - i/(N+1), and the maximum-likelihood profile equation, as rftdem does). For
reference, the same on samples of a Weibull law with the pooled least-squares m: a gap that
the Weibull law also shows is the estimators' small-sample behaviour, the rest is the shape
of the strengths' distribution.

    /usr/bin/python3 python/scripts/estimator_gap.py a.h5 b.h5 [--sizes 10,20,30,60] [--draws 2000]
"""
import argparse
import math
import sys

try:
    import h5py
    import numpy as np
except ImportError as e:
    sys.exit(f"{e}: run this with Debian's /usr/bin/python3")

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from module import rftdem  # noqa: E402


def lsq(s):
    """The least-squares Weibull modulus of the command's tables (docs/model.md 5)."""
    return rftdem.weibull_lsq(np.asarray(s, dtype=float))["m"]


def mle(s):
    """The maximum-likelihood Weibull modulus of the command's tables."""
    return rftdem.weibull_ml(np.asarray(s, dtype=float))["m"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+")
    ap.add_argument("--sizes", default="10,20,30,60")
    ap.add_argument("--draws", type=int, default=2000)
    a = ap.parse_args()
    pooled = []
    for path in a.files:
        with h5py.File(path, "r") as f:
            r = f["realizations"]
            ok = r["failed_by_drop"][:].astype(bool)
            pooled.extend(r["crushing_strength_mpa"][:][ok])
    pooled = np.array(pooled)
    m_all, ml_all = lsq(pooled), mle(pooled)
    print(f"pooled {len(pooled)} failures: LSQ m = {m_all:.2f}, ML m = {ml_all:.2f}\n")
    rng = np.random.default_rng(1)
    print("| N | mean LSQ m | mean ML m | ML/LSQ | Weibull law: mean LSQ m | mean ML m | ML/LSQ |")
    print("|---|---|---|---|---|---|---|")
    for n in [int(v) for v in a.sizes.split(",")]:
        if n > len(pooled):
            continue
        sub = [rng.choice(pooled, n, replace=False) for _ in range(a.draws)]
        ls, ms = np.mean([lsq(s) for s in sub]), np.mean([mle(s) for s in sub])
        ref = [rng.weibull(m_all, n) for _ in range(a.draws)]
        lr, mr = np.mean([lsq(s) for s in ref]), np.mean([mle(s) for s in ref])
        print(f"| {n} | {ls:.2f} | {ms:.2f} | {ms / ls:.2f} | {lr:.2f} | {mr:.2f} | {mr / lr:.2f} |")


if __name__ == "__main__":
    main()
