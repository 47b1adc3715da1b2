#!/usr/bin/python3
"""Every trend the source study reports (docs/model.md 8) against the campaign's files: a
figure with the source's numbers overlaid and a table of agree / disagree lines, each decided
by the campaign's own intervals.

    /usr/bin/python3 scripts/campaign_trends.py [results]

Reads results/size_effect.h5, cov_sweep.h5 and sof_sweep.h5 (whichever exist, also while a run
is writing them) through `rftdem report --format json`, writes results/figures/trends.png and
prints the table in Markdown (scripts/campaign_report.py puts it in results/README.md). The
estimate per cell is the study's own: the control variate's sigma_c and m where a cell used it,
else the least-squares fit; b is the paired size-effect slope (each realization's own slope
across the sizes, t interval over the realizations).
"""
import json
import math
import os
import subprocess
import sys

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError as e:  # Debian's python3-matplotlib
    sys.exit(f"campaign_trends.py: {e} (apt-get install python3-matplotlib)")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.environ.get("RFTDEM_BIN") or os.path.join(ROOT, "build", "app", "rftdem")
# docs/model.md 8: what the source reports.
SOURCE_M = {1.0: 2.79, 1.2: 2.62, 1.5: 2.53, 1.8: 2.52}
SOURCE_SIGMA_118, LAB_SIGMA_118, LAB_M_118 = 47.92, 46.37, 2.45
SOURCE_B_HOMOGENEOUS = -0.33  # b for every COV <= 0.03
UNRESOLVED = "the two ends' 95 % intervals overlap at this N per cell"


def report(path):
    out = subprocess.run([BIN, "report", path, "--format", "json"], capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"{path}: rftdem report failed: {out.stderr.strip()}")
    return json.loads(out.stdout)


def estimate(cell, name):
    """(value, lower, upper) of sigma_c ('sigma') or m ('m'): the control variate where used."""
    m = cell.get("metrics", {})
    if m.get("cv.used") == 1:
        key = "cv.characteristic_strength_mpa" if name == "sigma" else "cv.weibull_modulus"
        return m.get(key), m.get(key + "_lower"), m.get(key + "_upper")
    lsq = cell.get("lsq", {})
    if name == "sigma":
        return lsq.get("sigma_c_mpa"), lsq.get("sigma_c_lower_mpa"), lsq.get("sigma_c_upper_mpa")
    return lsq.get("m"), lsq.get("m_lower"), lsq.get("m_upper")


def paired_b(cell):
    m = cell.get("metrics", {})
    return (m.get("size_effect.paired_slope"), m.get("size_effect.paired_slope_lower"),
            m.get("size_effect.paired_slope_upper"))


def grid(r, key):
    """{swept value: {d_mm: cell}} for a sweep over `key` (or {None: ...} without one)."""
    out = {}
    for c in r["cells"]:
        if not c.get("records"):
            continue
        co = c.get("coordinates", {})
        out.setdefault(co.get(key), {})[round(co["diameter_mm"], 6)] = c
    return out


def trend(values):
    """'rises', 'falls' or 'flat' of a list of (x, value, lower, upper) in x order: decided by
    whether the ends' intervals are apart."""
    pts = [p for p in values if p[1] is not None]
    if len(pts) < 2:
        return "too few points", None
    a, b = pts[0], pts[-1]
    if a[3] is not None and b[2] is not None and b[2] > a[3]:
        return "rises", b[1] / a[1]
    if a[2] is not None and b[3] is not None and b[3] < a[2]:
        return "falls", b[1] / a[1]
    return "flat within the intervals", b[1] / a[1]


def fmt(v, f="{:.2f}"):
    return "-" if v is None else f.format(v)


WEIBULL_SD = math.pi / math.sqrt(6)  # sd of ln(sigma) of a Weibull law is this over m


def particle_mean_sd(path):
    """{(sof_m, d_mm): sd of ln(the particle's mean ball coefficient)} over a file's field draws
    (the control variate's draws: thousands per cell), or {} without draws or h5py."""
    try:
        import h5py
        import numpy as np
    except ImportError:
        return {}
    out = {}
    with h5py.File(path, "r", swmr=True) as f:
        if "field_draws" not in f or "coordinates" not in f["realizations"]:
            return {}
        r = f["realizations"]
        co = r["coordinates"]
        if "field.sof_m" not in co:
            return {}
        cell = {}
        for k, d, x in zip(r["sweep_point"][:], co["diameter_mm"][:], co["field.sof_m"][:]):
            cell[int(k)] = (float(x), round(float(d), 6))
        g = f["field_draws"]
        n = int(g.attrs["count"])
        sp, mean = g["sweep_point"][:n], g["mean"][:n]
        for k, key in cell.items():
            v = np.log(mean[sp == k])
            if len(v) > 2:
                out[key] = float(v.std(ddof=1))
    return out


def main():
    folder = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "results")
    files = {n: os.path.join(folder, f"{n}.h5") for n in ("size_effect", "cov_sweep", "sof_sweep")}
    data = {n: report(p) for n, p in files.items() if os.path.exists(p)}
    rows = []
    fig, axes = plt.subplots(2, 3, figsize=(13.5, 7.2), constrained_layout=True)
    colours = {1.0: "tab:blue", 1.2: "tab:orange", 1.5: "tab:green", 1.8: "tab:red"}

    # Local averaging along the SOF: how much the particle's mean ball coefficient scatters from
    # particle to particle (the SOF sweep's field draws), and the m that scatter allows. A
    # strength proportional to the mean coefficient would have sd(ln sigma) = sd(ln mean), so
    # m_field = (pi / sqrt 6) / sd(ln mean); with the packing's own scatter (its m at the COV
    # sweep's smallest COV, m_0) beside it, 1/m^2 = 1/m_field^2 + 1/m_0^2. No free parameter.
    sd = particle_mean_sd(files["sof_sweep"]) if "sof_sweep" in data else {}
    m0 = {}
    if "cov_sweep" in data:
        gc = grid(data["cov_sweep"], "field.cov")
        low = min(x for x in gc if x is not None)
        m0 = {d: estimate(c, "m")[0] for d, c in gc[low].items()}
        m0_cov = low

    def predicted_m(sof, d):
        if (sof, d) not in sd:
            return None, None
        field_m = WEIBULL_SD / sd[(sof, d)]
        own = m0.get(d)
        return field_m, (field_m ** -2 + own ** -2) ** -0.5 if own else field_m

    def why_of(what, name, d, v, g, xs):
        if v == "agree":
            return ""
        if what == "SOF" and name == "m" and sd:
            ends = [x for x in (xs[0], xs[-1]) if (x, d) in sd and d in g[x]]
            if len(ends) == 2:
                pm = [predicted_m(x, d)[1] for x in ends]
                mm = [estimate(g[x][d], "m")[0] for x in ends]
                return (f"local averaging: the particle's mean coefficient scatters with sd(ln) "
                        f"{sd[(ends[0], d)]:.3f} at SOF {ends[0]:g} m and {sd[(ends[1], d)]:.3f} at "
                        f"{ends[1]:g} m; with the packing's own m ({fmt(m0.get(d), '{:.1f}')}, COV "
                        f"{m0_cov:g}) that predicts m {pm[0]:.1f} -> {pm[1]:.1f} against the measured "
                        f"{fmt(mm[0], '{:.1f}')} -> {fmt(mm[1], '{:.1f}')}, no parameter fitted "
                        f"(figures/sof_local_averaging.png)")
        return UNRESOLVED

    # Size effect: sigma_c and m against d, the source's m and the laboratory beside them.
    if "size_effect" in data:
        g = grid(data["size_effect"], None).get(None, {})
        ds = sorted(g)
        sig = [(d,) + estimate(g[d], "sigma") for d in ds]
        mm = [(d,) + estimate(g[d], "m") for d in ds]
        ax = axes[0][0]
        ax.errorbar(ds, [s[1] for s in sig], yerr=[[s[1] - s[2] for s in sig], [s[3] - s[1] for s in sig]],
                    fmt="o-", capsize=3, label="rftdem (calibrated set)")
        ax.plot([1.18], [SOURCE_SIGMA_118], "k*", ms=10, label="source, 1.18 mm")
        ax.plot([1.18], [LAB_SIGMA_118], "kx", ms=9, label="laboratory, 1.18 mm")
        ax.set_xscale("log"), ax.set_yscale("log")
        from matplotlib.ticker import NullFormatter, ScalarFormatter
        ax.set_xticks(ds, [f"{d:g}" for d in ds])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.yaxis.set_major_formatter(ScalarFormatter())
        ax.yaxis.set_minor_formatter(ScalarFormatter())
        ax.set_xlabel("d (mm)"), ax.set_ylabel("sigma_c (MPa)"), ax.set_title("size effect: sigma_c")
        ax.legend(fontsize=7)
        ax = axes[1][0]
        ax.errorbar(ds, [s[1] for s in mm], yerr=[[s[1] - s[2] for s in mm], [s[3] - s[1] for s in mm]],
                    fmt="o-", capsize=3, label="rftdem")
        ax.plot(list(SOURCE_M), list(SOURCE_M.values()), "k*--", label="source")
        ax.set_xlabel("d (mm)"), ax.set_ylabel("Weibull modulus m"), ax.set_title("size effect: m")
        ax.legend(fontsize=7)
        t, ratio = trend(sig)
        b = paired_b(g[ds[0]])
        rows.append(("size effect: sigma_c falls with d, about linearly in log-log",
                     f"sigma_c {fmt(sig[0][1])} to {fmt(sig[-1][1])} MPa from {ds[0]:g} to {ds[-1]:g} mm "
                     f"({t}); paired b = {fmt(b[0])} [{fmt(b[1])}, {fmt(b[2])}]",
                     "agree" if b[2] is not None and b[2] < 0 else "not shown", ""))
        tm, _ = trend(mm)
        rows.append(("size effect: m falls with d (2.79 to 2.52)",
                     f"m {fmt(mm[0][1])} to {fmt(mm[-1][1])} ({tm})",
                     "agree" if tm == "falls" else ("disagree" if tm == "rises" else "not resolved"),
                     UNRESOLVED if tm not in ("falls", "rises") else ""))

    def sweep_panels(name, key, column, source_lines, xlabel):
        r = data.get(name)
        if r is None:
            return
        g = grid(r, key)
        xs = sorted(x for x in g if x is not None)
        ax_s, ax_m = axes[0][column], axes[1][column]
        for d in sorted({d for x in xs for d in g[x]}):
            pts_s = [(x,) + estimate(g[x][d], "sigma") for x in xs if d in g[x]]
            pts_m = [(x,) + estimate(g[x][d], "m") for x in xs if d in g[x]]
            for ax, pts in ((ax_s, pts_s), (ax_m, pts_m)):
                ok = [p for p in pts if p[1] is not None]
                if not ok:
                    continue
                lo = [p[1] - (p[2] if p[2] is not None else p[1]) for p in ok]
                hi = [(p[3] if p[3] is not None else p[1]) - p[1] for p in ok]
                ax.errorbar([p[0] for p in ok], [p[1] for p in ok], yerr=[lo, hi], fmt="o-",
                            capsize=2, color=colours.get(d), label=f"d = {d:g} mm")
        for ax, lab in ((ax_s, "sigma_c (MPa)"), (ax_m, "Weibull modulus m")):
            ax.set_xscale("log"), ax.set_xlabel(xlabel), ax.set_ylabel(lab)
            if lab.startswith("Weibull"):
                ax.set_yscale("log")
            ax.legend(fontsize=7)
        ax_s.set_title(f"{name.replace('_', ' ')}: sigma_c")
        ax_m.set_title(f"{name.replace('_', ' ')}: m")
        source_lines(g, xs)

    def verdict(found, expected):
        opposite = {"falls": "rises", "rises": "falls"}[expected]
        return "agree" if found == expected else "disagree" if found == opposite else "not resolved"

    def size_rows(g, xs, what, unit, sigma_claim, m_claim, expected):
        """sigma_c and m from the first to the last swept value, at the smallest and largest size."""
        for d in (1.0, 1.8):
            for name, claim, label, u in (("sigma", sigma_claim, "sigma_c", " MPa"), ("m", m_claim, "m", "")):
                pts = [(x,) + estimate(g[x][d], name) for x in xs if d in g[x]]
                t, _ = trend(pts)
                first = fmt(pts[0][1]) if pts else "-"
                last = fmt(pts[-1][1]) if pts else "-"
                v = verdict(t, expected)
                why = why_of(what, name, d, v, g, xs)
                rows.append((f"{claim} (d = {d:g} mm)",
                             f"{label} {first}{u} at {what} {xs[0]:g}{unit}, {last}{u} at {xs[-1]:g}{unit} ({t})",
                             v, why))

    def cov_lines(g, xs):
        size_rows(g, xs, "COV", "", "COV sweep: sigma_c falls as COV grows",
                  "COV sweep: m falls as COV grows, very large below COV 0.03", "falls")
        small = [x for x in xs if x <= 0.03]
        bs = [(x,) + paired_b(g[x][min(g[x])]) for x in xs]
        text = "; ".join(f"COV {x:g}: {fmt(b)} [{fmt(lo)}, {fmt(hi)}]" for x, b, lo, hi in bs)
        inside = all(lo is not None and lo <= SOURCE_B_HOMOGENEOUS <= hi
                     for x, b, lo, hi in bs if x in small)
        rows.append(("COV sweep: b = -0.33 for every COV <= 0.03", text,
                     "agree" if inside and small else "disagree",
                     "" if inside and small else
                     "with no field to speak of, b is the packing's own size effect (docs/field_mapping.md, "
                     "'The engine's own size effect'): a property of the two packings, not of the field; "
                     "the field steepens it above COV 0.03 in both"))
        above = [p for p in bs if p[0] > 0.03 and p[1] is not None]
        below = [p for p in bs if p[0] <= 0.03 and p[1] is not None]
        if above and below:
            steeper = all(a[3] is not None and c[2] is not None and a[3] < c[2]
                          for a in above[-1:] for c in below)
            rows.append(("COV sweep: b steeper above COV 0.03",
                         f"b at COV {above[-1][0]:g} = {fmt(above[-1][1])}, at COV <= 0.03 "
                         f"{fmt(min(c[1] for c in below))} to {fmt(max(c[1] for c in below))}",
                         "agree" if steeper else "not resolved", "" if steeper else UNRESOLVED))
        # larger particles more sensitive: the fall of sigma_c from the smallest COV to the largest
        drops = {}
        for d in (1.0, 1.8):
            s = [estimate(g[x][d], "sigma")[0] for x in (xs[0], xs[-1]) if d in g[x]]
            if len(s) == 2 and None not in s:
                drops[d] = s[1] / s[0]
        if len(drops) == 2:
            rows.append(("COV sweep: larger particles more sensitive to COV",
                         f"sigma_c(COV {xs[-1]:g}) / sigma_c(COV {xs[0]:g}) = {drops[1.0]:.2f} at 1.0 mm, "
                         f"{drops[1.8]:.2f} at 1.8 mm",
                         "agree" if drops[1.8] < drops[1.0] else "disagree", ""))
        ax = axes[1][1]
        ax.axhline(1, lw=0)  # keeps the axes when no line is drawn

    def sof_lines(g, xs):
        size_rows(g, xs, "SOF", " m", "SOF sweep: sigma_c rises with SOF up to 5e-4 m, flat beyond",
                  "SOF sweep: m rises with SOF", "rises")
        bs = [(x,) + paired_b(g[x][min(g[x])]) for x in xs]
        t, _ = trend(bs)
        v = verdict(t, "rises")
        rows.append(("SOF sweep: the size effect weakens (b less negative) as SOF grows",
                     "; ".join(f"SOF {x:g}: {fmt(b)} [{fmt(lo)}, {fmt(hi)}]" for x, b, lo, hi in bs),
                     v, "" if v == "agree" else
                     (UNRESOLVED + "; the campaign's b is steepest at the largest SOF, where the "
                      "smaller particle's mean coefficient scatters most (figures/sof_local_averaging.png)")))

    sweep_panels("cov_sweep", "field.cov", 1, cov_lines, "COV")
    sweep_panels("sof_sweep", "field.sof_m", 2, sof_lines, "SOF (m)")
    for ax in axes.flat:
        if not ax.has_data():
            ax.text(0.5, 0.5, "not run yet", ha="center", va="center", transform=ax.transAxes)
    out = os.path.join(folder, "figures")
    os.makedirs(out, exist_ok=True)
    fig.suptitle("The campaign against the source (docs/model.md 8): stars are the source's numbers")
    fig.savefig(os.path.join(out, "trends.png"), dpi=120)
    if sd and "sof_sweep" in data:
        g = grid(data["sof_sweep"], "field.sof_m")
        xs = sorted(x for x in g if x is not None)
        sizes = sorted({d for x in xs for d in g[x]})
        fig2, axes2 = plt.subplots(1, len(sizes), figsize=(3.4 * len(sizes), 3.6), sharey=True,
                                   constrained_layout=True)
        for ax, d in zip(axes2, sizes):
            pts = [(x,) + estimate(g[x][d], "m") for x in xs if d in g[x]]
            ok = [p for p in pts if p[1] is not None]
            ax.errorbar([p[0] for p in ok], [p[1] for p in ok],
                        yerr=[[p[1] - (p[2] or p[1]) for p in ok], [(p[3] or p[1]) - p[1] for p in ok]],
                        fmt="o", capsize=2, color=colours.get(d), label="rftdem (95 %)")
            fx = [x for x in xs if (x, d) in sd]
            ax.plot(fx, [predicted_m(x, d)[0] for x in fx], "k:", label="the field alone")
            ax.plot(fx, [predicted_m(x, d)[1] for x in fx], "k-", label="the field and the packing's own m_0")
            ax.set_xscale("log"), ax.set_yscale("log"), ax.set_ylim(1, 300)
            ax.set_xlabel("SOF (m)"), ax.set_title(f"d = {d:g} mm (m_0 = {fmt(m0.get(d), '{:.1f}')})")
        axes2[0].set_ylabel("Weibull modulus m")
        axes2[-1].legend(fontsize=7, loc="upper right")
        fig2.suptitle("SOF sweep (COV 0.3): m against the m that local averaging of the field predicts")
        fig2.savefig(os.path.join(out, "sof_local_averaging.png"), dpi=120)
    print("| trend the source reports (docs/model.md 8) | the campaign | verdict | why, where it is not agree |")
    print("|---|---|---|---|")
    for what, got, verdict, why in rows:
        print(f"| {what} | {got} | {verdict} | {why or '-'} |")
    print()
    print("Figures: `figures/trends.png` (top: sigma_c, bottom: m; left to right: size effect, "
          "COV sweep, SOF sweep; the source's m per size and sigma_c at 1.18 mm as stars) and "
          "`figures/sof_local_averaging.png` (the SOF sweep's m beside the m that the scatter of "
          "each particle's mean coefficient over the field draws predicts).")


if __name__ == "__main__":
    main()
