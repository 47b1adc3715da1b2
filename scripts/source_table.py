#!/usr/bin/python3
"""The source study (docs/model.md 8) against rftdem: a table and a figure from results files.

Reads the four-size run (results/source/source_table2.h5) and, where given, the 60-crush
1.18 mm run (results/source/source_1_18.h5) through `rftdem report --format json`, and writes
between the markers of results/source/README.md a table of sigma_c, m (least squares, 95 %
bootstrap intervals), the field's mean coefficient and weak fraction per size, and the
size-effect slope b, each beside what the source reports; and results/source/source_table2.png:
sigma_c and m against d on log axes, the source's numbers overlaid.

Usage: /usr/bin/python3 scripts/source_table.py [--bin build/app/rftdem] [--folder results/source]
"""
import argparse
import json
import math
import os
import subprocess

# What the source reports (docs/model.md 8): sigma_c at 1.18 mm only, m at every size, the
# field's mean coefficient and weak fraction (coefficient <= 1) at four sizes.
SOURCE_SIGMA_C = {1.18: 47.92}
SOURCE_M = {1.0: 2.79, 1.2: 2.62, 1.18: 2.62, 1.5: 2.53, 1.8: 2.52}
SOURCE_MEAN = {1.0: 1.84, 1.2: 1.84, 1.5: 1.80, 1.8: 1.70}
SOURCE_WEAK = {1.0: 0.014, 1.2: 0.043, 1.5: 0.083, 1.8: 0.096}
BEGIN, END = "<!-- source table: begin -->", "<!-- source table: end -->"


def report(binary, path):
    out = subprocess.run([binary, "-q", "report", path, "--format", "json"], check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out)


def number(x, digits=2):
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{digits}f}"


def interval(value, lower, upper, digits=2):
    if lower is None or upper is None:
        return number(value, digits)
    return f"{number(value, digits)} [{number(lower, digits)}, {number(upper, digits)}]"


def rows_of(data):
    """Per cell: its size, failures, least-squares fit, size effect, and the particle's field
    (the mean over its realizations of the mean ball coefficient and of the weak fraction)."""
    rows = []
    for c in data["cells"]:
        mine = [r for r in data["realizations"] if r["sweep_point"] == c["sweep_point"]]
        mean = lambda key: sum(r[key] for r in mine) / len(mine) if mine else None  # noqa: E731
        rows.append({"d": round(c["coordinates"]["diameter_mm"], 3), "n": c["failures"],
                     "lsq": c["lsq"], "size_effect": c["size_effect"],
                     "mean": mean("field_mean"), "weak": mean("field_weak_fraction")})
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default="build/app/rftdem")
    ap.add_argument("--folder", default="results/source")
    args = ap.parse_args()
    four = os.path.join(args.folder, "source_table2.h5")
    single = os.path.join(args.folder, "source_1_18.h5")
    rows = rows_of(report(args.bin, four))
    extra = rows_of(report(args.bin, single)) if os.path.exists(single) else []

    lines = ["| d (mm) | N | σ_c LSQ [95 %] MPa | source σ_c | m LSQ [95 %] | source m | "
             "mean coefficient | source's | weak fraction | source's |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows + extra, key=lambda r: (r["d"], r["n"])):
        lsq = r["lsq"]
        lines.append(
            f"| {r['d']:g} | {r['n']} | "
            f"{interval(lsq['sigma_c_mpa'], lsq['sigma_c_lower_mpa'], lsq['sigma_c_upper_mpa'])} | "
            f"{number(SOURCE_SIGMA_C.get(r['d']))} | "
            f"{interval(lsq['m'], lsq['m_lower'], lsq['m_upper'])} | {number(SOURCE_M.get(r['d']))} | "
            f"{number(r['mean'], 3)} | {number(SOURCE_MEAN.get(r['d']), 2)} | "
            f"{number(r['weak'], 3)} | {number(SOURCE_WEAK.get(r['d']), 3)} |")
    se = next((r["size_effect"] for r in rows if r["size_effect"]["sizes"]), None)
    slope = ("the size-effect slope b of ln σ_c on ln d over the four sizes: "
             + (interval(se["slope"], se["slope_lower"], se["slope_upper"]) if se else "-")
             + " (t interval); the source: σ_c falls with d, about linearly in log-log, no b given")
    table = "\n".join(lines) + "\n\n" + slope + "\n"

    readme = os.path.join(args.folder, "README.md")
    text = open(readme).read()
    if BEGIN in text and END in text:
        text = text[:text.index(BEGIN) + len(BEGIN)] + "\n" + table + text[text.index(END):]
    else:
        text += "\n" + BEGIN + "\n" + table + END + "\n"
    open(readme, "w").write(text)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(9, 4.2))
    fig.subplots_adjust(bottom=0.25, wspace=0.3)
    for r, marker in [(r, "o") for r in rows] + [(r, "s") for r in extra]:
        lsq = r["lsq"]
        for axis, key, lo, hi in ((a, "sigma_c_mpa", "sigma_c_lower_mpa", "sigma_c_upper_mpa"),
                                  (b, "m", "m_lower", "m_upper")):
            v = lsq[key]
            err = None
            if lsq[lo] is not None and lsq[hi] is not None:
                err = [[v - lsq[lo]], [lsq[hi] - v]]
            axis.errorbar([r["d"]], [v], yerr=err, fmt=marker, color="C0", capsize=3,
                          label=f"rftdem, N = {r['n']}" if r is (rows + extra)[0] or
                          (marker == "s" and r is extra[0]) else None)
    a.plot(list(SOURCE_SIGMA_C), list(SOURCE_SIGMA_C.values()), "D", color="C3", label="source")
    b.plot(sorted(k for k in SOURCE_M if k != 1.18), [SOURCE_M[k] for k in sorted(SOURCE_M)
                                                        if k != 1.18], "D-", color="C3",
           label="source")
    for axis, name, ticks in ((a, "σ_c (LSQ), MPa", [10, 15, 20, 30, 50]),
                              (b, "Weibull modulus m (LSQ)", [2, 3, 5, 10, 15])):
        axis.set_xscale("log")
        axis.set_yscale("log")
        axis.set_xlabel("particle diameter d, mm")
        axis.set_ylabel(name)
        axis.minorticks_off()
        axis.set_xticks([1.0, 1.2, 1.5, 1.8], ["1.0", "1.2", "1.5", "1.8"])
        axis.set_yticks(ticks, [str(t) for t in ticks])
        axis.set_ylim(ticks[0] * 0.9, ticks[-1] * 1.1)
    a.set_title("strength: the settled model at MODEL.md 6", fontsize=9)
    b.set_title("scatter", fontsize=9)
    handles, labels = a.get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.savefig(os.path.join(args.folder, "source_table2.png"), dpi=130)
    print(table)


if __name__ == "__main__":
    main()
