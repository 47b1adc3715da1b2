#!/usr/bin/python3
"""A sweep written in Python: the bond strength ratio at a fixed strength level.

A [[sweep]] table varies one key at a time over a grid. This sweep varies a derived quantity:
the ratio r = tensile strength / cohesion of the bonds, with their mean held at the study's,
so both keys move together (tensile = 2 mean r / (1 + r), cohesion = 2 mean / (1 + r)). Each
point is its own study and results file (resumable: a second run replays the finished points),
and the table reads the crack record too: the share of the broken bonds that broke in tension.

    /usr/bin/python3 python/scripts/custom_sweep.py             # studies/quick.toml, 6 crushes per point
    /usr/bin/python3 python/scripts/custom_sweep.py --small     # the 700-ball test particle (seconds)

Cost: points x realizations crushes (default 3 x 6 of the 1.18 mm particle, about 18 s each on
one core: about 3 minutes on 2 cores; --small: 3 x 4 tiny crushes, about 3 s).
"""

import argparse
import pathlib
import shutil
import sys

try:
    import numpy as np
except ImportError as e:
    sys.exit(f"{e}: run this with Debian's /usr/bin/python3")
import rftdem

SOURCE = pathlib.Path(__file__).resolve().parent.parent.parent  # the repository
TINY = SOURCE / "tests" / "app" / "studies" / "tiny.toml"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--small", action="store_true", help="the 700-ball test particle (what CI runs)")
    ap.add_argument("--ratios", type=float, nargs="+", default=[0.5, 1.0, 2.0])
    ap.add_argument("--realizations", type=int, help="crushes per point (default 6; --small 4)")
    ap.add_argument("--work", type=pathlib.Path, default=pathlib.Path("custom_sweep"),
                    help="folder of the points' results files")
    ap.add_argument("--fresh", action="store_true", help="empty --work first (run everything)")
    args = ap.parse_args()
    if args.fresh:
        shutil.rmtree(args.work, ignore_errors=True)
    args.work.mkdir(parents=True, exist_ok=True)

    base = rftdem.Study.load(TINY if args.small else SOURCE / "studies" / "quick.toml")
    base["monte_carlo.realizations"] = args.realizations or (4 if args.small else 6)
    mean = 0.5 * (base["bond.tensile_strength_pa"] + base["bond.cohesion_pa"])

    print(f"{'tensile/cohesion':>16} {'N':>3} {'sigma_c MPa':>12} {'m':>6} {'mean sigma MPa':>15} "
          f"{'breaks in tension':>18}")
    for r in args.ratios:
        study = base.copy()
        study.update({"bond.tensile_strength_pa": 2 * mean * r / (1 + r),
                      "bond.cohesion_pa": 2 * mean / (1 + r)})
        res = rftdem.run(study, output=args.work / f"ratio-{r:g}.h5")
        cell = res.cell(0)
        tension = res.breaks["break_tension"]
        share = tension.mean() if len(tension) else float("nan")
        print(f"{r:>16g} {len(res):>3} {cell['lsq']['sigma_c_mpa']:>12.2f} {cell['lsq']['m']:>6.2f} "
              f"{np.mean(res.sigma):>15.2f} {share:>18.2f}")


if __name__ == "__main__":
    main()
