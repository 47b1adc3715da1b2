#!/usr/bin/python3
"""rftdem as an OpenTURNS function: first-order Sobol indices of sigma_c and m.

The model Y = (sigma_c, m) of X = (COV, SOF, strength level) is one Monte Carlo of N crushes:
the study at field.cov = COV, field.sof_m = SOF and the bond strengths (tensile and cohesion)
times the level, fitted by rftdem's least-squares Weibull plot. Every evaluation uses the same
seed (common random numbers: realization k sees the same underlying normal field at every X),
so the model is a smooth function of X and the Monte Carlo noise does not pass for sensitivity.

The Sobol indices come from a polynomial chaos of degree 2 (1 when the design is too small for
the 10 coefficients) fitted by least squares to a Latin hypercube design: far fewer evaluations
than a pick-freeze (Saltelli) estimate, whose first-order indices need (3 + 2) x n runs. Their
95 % intervals are a residual bootstrap: the chaos refitted to its own values plus resampled
residuals, so they say how far the misfit (Monte Carlo noise, truncation) moves the indices.

Each evaluation is its own results file in --work, named by its study text: a second run of
this script replays the finished evaluations and runs only what is missing.

    /usr/bin/python3 python/scripts/openturns_sobol.py            # 1.0 mm particle at the calibrated set
    /usr/bin/python3 python/scripts/openturns_sobol.py --small    # the 700-ball test particle (seconds)

Cost: design x realizations crushes (default 16 x 8 = 128 crushes of the 1.0 mm particle, 11-12 s
each on one core, so about 12-15 minutes on 2 cores; --small: 10 x 4 tiny crushes, about 10 s).
The script prints the crushes run and the wall time of its own run.
Needs Debian's python3-openturns, and the build tree's rftdem package on PYTHONPATH.
"""

import argparse
import hashlib
import math
import pathlib
import shutil
import sys
import time

try:
    import numpy as np
    import openturns as ot
except ImportError as e:
    sys.exit(f"{e}: run this with Debian's /usr/bin/python3 (python3-openturns)")
import rftdem

SOURCE = pathlib.Path(__file__).resolve().parent.parent.parent  # the repository

# (base study, extra keys, input ranges COV, SOF (m), strength level)
SIZES = {
    "default": (SOURCE / "studies" / "calibrated.toml",
                {"specimen.diameters_mm": [1.0], "motion.time_step_safety": 1.0},
                [(0.2, 0.6), (3e-4, 1.5e-3), (0.8, 1.2)]),
    "small": (SOURCE / "tests" / "app" / "studies" / "tiny.toml", {},
              [(0.2, 0.6), (1e-4, 4e-4), (0.8, 1.2)]),
}
NAMES = ["COV", "SOF_m", "strength_level"]
# What the evaluations cost, kept outside the model: OpenTURNS calls a copy of it.
COST = {"evaluations": 0, "crushes_run": 0}
OUTPUTS = ["sigma_c_MPa", "m"]


class Model:
    """(COV, SOF, level) -> (sigma_c, m): one rftdem run per point, resumable."""

    def __init__(self, base, realizations, work, threads):
        self.base = base
        self.tensile = base["bond.tensile_strength_pa"]
        self.cohesion = base["bond.cohesion_pa"]
        self.realizations = realizations
        self.work = work
        self.threads = threads

    def __call__(self, x):
        cov, sof, level = (float(v) for v in x)
        study = self.base.copy()
        study.update({"field.cov": cov, "field.sof_m": sof,
                      "bond.tensile_strength_pa": self.tensile * level,
                      "bond.cohesion_pa": self.cohesion * level,
                      "monte_carlo.realizations": self.realizations})
        name = hashlib.sha256(study.to_toml().encode()).hexdigest()[:12]
        results = rftdem.run(study, output=self.work / f"eval-{name}.h5", threads=self.threads)
        COST["crushes_run"] += results.realizations_run
        COST["evaluations"] += 1
        lsq = results.cell(0)["lsq"]
        if lsq["sigma_c_mpa"] is None or lsq["m"] is None:
            raise RuntimeError(f"too few real failures for a Weibull fit at {x}")
        print(f"  COV {cov:.3f}  SOF {sof * 1e3:.3f} mm  level {level:.3f}:  sigma_c "
              f"{lsq['sigma_c_mpa']:7.2f} MPa  m {lsq['m']:5.2f}  "
              f"({results.realizations_run} run, {results.realizations_resumed} resumed)", flush=True)
        return [lsq["sigma_c_mpa"], lsq["m"]]


def chaos_first_order(X, Y, distribution, degree):
    """First-order Sobol indices of each output from a least-squares polynomial chaos, with the
    chaos's fitted values at the design points and its number of terms."""
    dim = distribution.getDimension()
    enum = ot.LinearEnumerateFunction(dim)
    basis = ot.OrthogonalProductPolynomialFactory(
        [ot.StandardDistributionPolynomialFactory(distribution.getMarginal(i)) for i in range(dim)], enum)
    terms = enum.getStrataCumulatedCardinal(degree)
    algo = ot.FunctionalChaosAlgorithm(X, Y, distribution, ot.FixedStrategy(basis, terms),
                                       ot.LeastSquaresStrategy())
    algo.run()
    result = algo.getResult()
    sobol = ot.FunctionalChaosSobolIndices(result)
    first = np.array([[sobol.getSobolIndex(i, j) for i in range(dim)] for j in range(Y.getDimension())])
    fitted = np.array(result.getMetaModel()(X))
    return first, fitted, terms


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--small", action="store_true", help="the 700-ball test particle (what CI runs)")
    ap.add_argument("--design", type=int, help="Latin hypercube points (default 16; --small 10)")
    ap.add_argument("--realizations", type=int, help="crushes per evaluation (default 8; --small 4)")
    ap.add_argument("--threads", type=int, default=0, help="threads per run (0: all cores)")
    ap.add_argument("--bootstrap", type=int, default=200, help="resamples for the intervals")
    ap.add_argument("--work", type=pathlib.Path, default=pathlib.Path("openturns_sobol"),
                    help="folder of the evaluations' results files (default: openturns_sobol in "
                         "the current folder)")
    ap.add_argument("--fresh", action="store_true", help="empty --work first (run everything)")
    args = ap.parse_args()
    if args.fresh:
        shutil.rmtree(args.work, ignore_errors=True)
    size = "small" if args.small else "default"
    design = args.design or (10 if args.small else 16)
    realizations = args.realizations or (4 if args.small else 8)
    base_path, extra, ranges = SIZES[size]
    args.work.mkdir(parents=True, exist_ok=True)

    base = rftdem.Study.load(base_path)
    if base["specimen.cache_dir"] and not pathlib.Path(base["specimen.cache_dir"]).is_absolute():
        # a relative packing cache is the base file's: keep it there
        extra = {**extra, "specimen.cache_dir": str(base_path.parent / base["specimen.cache_dir"])}
    base.update(extra)

    distribution = ot.ComposedDistribution([ot.Uniform(a, b) for a, b in ranges])
    distribution.setDescription(NAMES)
    ot.RandomGenerator.SetSeed(1)
    X = ot.LHSExperiment(distribution, design, False, True).generate()
    model = Model(base, realizations, args.work, args.threads)
    function = ot.PythonFunction(3, 2, model)
    function.setInputDescription(NAMES)
    function.setOutputDescription(OUTPUTS)

    print(f"{size} size: {base_path.name} {extra or ''}, d = {base['specimen.diameters_mm']} mm; "
          f"{design} design points x {realizations} crushes")
    start = time.monotonic()
    Y = function(X)
    seconds = time.monotonic() - start

    # degree 2 needs 10 coefficients: with fewer than 15 points, the linear chaos (4)
    degree = 2 if design >= 15 else 1
    first, fitted, terms = chaos_first_order(X, Y, distribution, degree)
    warnings = []
    if design <= terms:
        warnings.append(f"the chaos has {terms} terms for {design} design points: it fits them "
                        f"exactly, so it has no residuals and the intervals below have no width; "
                        f"use at least {terms + 5} points (--design)")
    if realizations < 10:
        warnings.append(f"m from {realizations} crushes per point is noisy (the least-squares m "
                        f"of N strengths has a 95 % half-width of about 1.9/sqrt(N) of m, "
                        f"{1.9 / math.sqrt(realizations):.0%} here) and biased low at small N; "
                        f"use at least 10 (--realizations)")
    # Intervals by a residual bootstrap: the design is kept (a resample of 16 points has about
    # 10 distinct ones, too few for 10 coefficients) and the outputs are the chaos's values plus
    # residuals drawn again, inflated by sqrt(n / (n - terms)) for the fitted degrees of freedom.
    # They carry what the chaos does not explain (Monte Carlo noise and truncation), not the
    # design's luck.
    ys = np.array(Y)
    residuals = (ys - fitted) * math.sqrt(design / max(design - terms, 1))
    rng = np.random.default_rng(2)
    boot = np.array([chaos_first_order(X, ot.Sample(fitted + residuals[rng.integers(0, design, design)]),
                                       distribution, degree)[0] for _ in range(args.bootstrap)])
    errors = np.sqrt(((ys - fitted) ** 2).mean(axis=0)) / ys.std(axis=0)

    print(f"\nfirst-order Sobol indices (polynomial chaos of degree {degree}, {design} points; "
          f"95 % residual-bootstrap intervals over {len(boot)} resamples)")
    print(f"{'output':<14}" + "".join(f"{n:>26}" for n in NAMES) + f"{'rms misfit / sd':>18}")
    for j, out in enumerate(OUTPUTS):
        cells = []
        for i in range(3):
            lo, hi = np.percentile(boot[:, j, i], [2.5, 97.5])
            cells.append(f"{first[j, i]:.2f} [{lo:.2f}, {hi:.2f}]")
        print(f"{out:<14}" + "".join(f"{c:>26}" for c in cells) + f"{errors[j]:>18.2f}")
    for w in warnings:
        print(f"warning: {w}")
    print(f"\ncost: {COST['evaluations']} evaluations, {COST['crushes_run']} crushes run now "
          f"({design * realizations - COST['crushes_run']} replayed from {args.work}), {seconds:.1f} s")


if __name__ == "__main__":
    main()
