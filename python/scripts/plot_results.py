#!/usr/bin/env python3
"""Plot an rftdem results file (HDF5; schema in uq/store/results_store.hpp).

    plot_results.py results.h5 --out DIR [--format png|pdf|svg]

writes figures (PNG at 150 dpi by default) into DIR:
  survival.png       survival probability P_s against crushing strength, with the fitted
                     Weibull laws (least squares and maximum likelihood)
  weibull_plot.png   ln(ln(1/P_s)) against ln(sigma) with the least-squares line (docs/model.md 5)
  size_effect.png    sigma_c against d on log-log axes with the fitted slope b (several sizes)
                     and, where the file has it, the paired slope with its interval
  trend_<key>.png    sigma_c and m against each other swept key, e.g. field.cov, field.sof_m
  curves.png         force-displacement curves
  coefficients.png   histograms of the random-field coefficient statistics per realization
  cracks.png         the crack record of the first realization of each sweep point: where the
                     bonds broke (x-z projection, tension and shear), and the broken bonds
                     against plate travel with the force curve
The size-effect and trend plots show the study's own estimator: the control variate's
sigma_c and m with its intervals where a sweep point used it, else the least-squares fit
with its bootstrap intervals; the axis labels say which.

Given a field file of `rftdem field` instead (docs/model.md 7.5: /grid_points/p<k>/coefficient),
it writes field_histograms.png: the coefficient of the balls of each particle size, per
sweep point, with the weak fraction (coefficient <= 1).

Sweep points that differ only in diameter share one panel (one colour per size). Works on a
file whose run was interrupted (no /summary yet): the least-squares fits are then computed
here (by the command's own fit, from the rftdem module the build makes) and the intervals are
left out. Needs Debian's python3-matplotlib, python3-h5py and python3-numpy.
"""

import argparse
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import h5py  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker as ticker  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from module import rftdem  # noqa: E402  (the command's statistics)

DIAMETER_KEYS = ("diameter_mm", "diameter_m", "specimen.diameter_mm", "diameter")
PRETTY = {"field.cov": "COV", "field.sof_m": "SOF [m]", "diameter_mm": "d [mm]"}
MAX_CURVES_PER_POINT = 10


def pretty(key):
    return PRETTY.get(key, key)


def text(value):
    return value.decode() if isinstance(value, bytes) else str(value)


# ---------------------------------------------------------------- reading

class SweepPoint:
    """One sweep point: its strengths, curves and (when the file has them) its summary."""

    def __init__(self, index):
        self.index = index
        self.label = f"sweep point {index}"
        self.diameter_mm = math.nan
        self.strengths = np.empty(0)
        self.curves = []  # (displacement_m, force_n) pairs
        self.coordinates = {}
        self.summary = {}  # column name -> value, from /summary

    def get(self, name):
        value = self.summary.get(name, math.nan)
        return float(value) if np.isscalar(value) else math.nan


def open_hdf5(path):
    try:
        return h5py.File(path, "r")
    except OSError:
        pass
    # A file a run is appending to, or whose run was killed, opens only as a SWMR reader.
    try:
        return h5py.File(path, "r", swmr=True)
    except OSError as e:
        sys.exit(f"{path}: cannot open as HDF5 ({e})")


def read_results(path):
    with open_hdf5(path) as f:
        if "realizations" not in f or "study_text" not in f:
            sys.exit(f"{path}: not an rftdem results file (no /realizations or /study_text)")
        rows = f["realizations"]
        columns = {name: rows[name][()] for name in rows if isinstance(rows[name], h5py.Dataset)}
        version = text(f["rftdem_version"][()]) if "rftdem_version" in f else "?"
        global STUDY_TITLE
        try:
            import tomllib
            study = tomllib.loads(text(f["study_text"][()]))
            s, fl = study.get("study", {}), study.get("field", {})
            sof = fl.get("sof_m", math.nan)
            sof_text = "/".join(f"{v:.3g}" for v in sof) if isinstance(sof, list) else f"{sof:.3g}"
            STUDY_TITLE = (f"study '{s.get('name', '?')}': COV {fl.get('cov', math.nan):.3g}, SOF {sof_text} m")
        except Exception:  # an older Python or an odd text: the generic title
            pass
        points = {}
        sweep = columns["sweep_point"]
        offsets = columns["curve_offsets"]
        for k, index in enumerate(sweep):
            point = points.setdefault(int(index), SweepPoint(int(index)))
            point.diameter_mm = float(columns["diameter_m"][k]) * 1e3
            begin, end = int(offsets[k]), int(offsets[k + 1])
            if end > begin and len(point.curves) < MAX_CURVES_PER_POINT:
                point.curves.append((columns["curve_displacement_m"][begin:end],
                                     columns["curve_force_n"][begin:end]))
        for index, point in points.items():
            point.strengths = np.sort(columns["crushing_strength_mpa"][sweep == index])
        has_summary = "summary" in f
        if has_summary:
            summary = f["summary"]
            labels = summary["label"].asstr()[()]
            names = [n for n in summary if isinstance(summary[n], h5py.Dataset) and n != "label"]
            values = {n: summary[n][()] for n in names}
            metrics = summary.get("metrics", {})
            values.update({n: metrics[n][()] for n in metrics
                           if isinstance(metrics[n], h5py.Dataset)})
            coordinates = {n: summary["coordinates"][n][()] for n in summary.get("coordinates", {})}
            for row, index in enumerate(values["sweep_point"]):
                point = points.setdefault(int(index), SweepPoint(int(index)))
                point.label = labels[row]
                point.summary = {n: v[row] for n, v in values.items()}
                point.coordinates = {n: float(v[row]) for n, v in coordinates.items()
                                     if not math.isnan(v[row])}
                point.diameter_mm = float(values["diameter_m"][row]) * 1e3
    for point in points.values():
        if not point.coordinates:
            # Without /summary the sweep coordinates are unknown: one panel per sweep point.
            point.coordinates = {"sweep point": point.index, "diameter_mm": point.diameter_mm}
            point.label = f"sweep point {point.index}, d = {point.diameter_mm:g} mm"
        if not has_summary:
            fit = least_squares(point.strengths)
            if fit:
                point.summary = {"lsq_weibull_modulus": fit[0],
                                 "lsq_characteristic_strength_mpa": fit[1],
                                 "lsq_r_squared": fit[2]}
    return [points[k] for k in sorted(points)], has_summary, version, columns


def least_squares(strengths):
    """docs/model.md 5 least squares, for files without /summary: (m, sigma_c, R^2) or None.
    The command's own fit (rftdem.weibull_lsq), so the figures show what its tables show."""
    s = np.asarray(strengths, dtype=float)
    if len(s) < 2 or s.min() <= 0 or s.min() == s.max():
        return None
    fit = rftdem.weibull_lsq(s)
    return fit["m"], fit["sigma_c"], fit["r_squared"]


# ---------------------------------------------------------------- layout helpers

def diameter_key(point):
    for key in DIAMETER_KEYS:
        if key in point.coordinates:
            return key
    return None


def group_key(point):
    """The sweep coordinates other than the diameter: points sharing them share a panel."""
    skip = diameter_key(point)
    return tuple(sorted((k, v) for k, v in point.coordinates.items() if k != skip))


def group_title(key):
    return ", ".join(f"{pretty(k)} = {v:g}" for k, v in key) or STUDY_TITLE


def groups_of(points):
    groups = {}
    for point in points:
        groups.setdefault(group_key(point), []).append(point)
    for members in groups.values():
        members.sort(key=lambda p: p.diameter_mm)
    return groups


def size_colours(points):
    sizes = sorted({p.diameter_mm for p in points})
    cmap = plt.get_cmap("viridis")
    return {d: cmap(0.85 * i / max(1, len(sizes) - 1)) for i, d in enumerate(sizes)}


def panel_grid(count, width=4.2, height=3.3):
    columns = min(3, count)
    rows = math.ceil(count / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(width * columns, height * rows),
                             squeeze=False)
    for ax in axes.flat[count:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:count])


def survival_positions(n):
    return 1 - np.arange(1, n + 1) / (n + 1)  # P_s,i = 1 - i/(N+1), docs/model.md 5


def legend(ax, fontsize=7, title=None, title_fontsize=None):
    """Marks a panel's labelled artists for the figure's legend: one legend beside all panels
    (place_legend, at save), so that none covers data or error bars, in a grid of panels too.
    Labels shared by several panels (the sizes' colours) are listed once."""
    spec = getattr(ax.figure, "rftdem_legend", None)
    if spec is None:
        spec = ax.figure.rftdem_legend = {"axes": [], "fontsize": fontsize, "title": title,
                                          "title_fontsize": title_fontsize}
    spec["axes"].append(ax)


def place_legend(fig):
    spec = getattr(fig, "rftdem_legend", None)
    if not spec:
        return
    handles = {}
    for ax in spec["axes"]:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, handle)
    if handles:
        fig.legend(list(handles.values()), list(handles), loc="upper left",
                   bbox_to_anchor=(1.0, 0.98), borderaxespad=0.0, fontsize=spec["fontsize"],
                   title=spec["title"], title_fontsize=spec["title_fontsize"])


def log_axis_if_wide(ax, values, axis="y"):
    """A log axis where the values span a decade or more (one m of 88 beside 3 would flatten the
    rest on a linear one)."""
    v = np.asarray([x for x in values if np.isfinite(x) and x > 0])
    if v.size and v.max() / v.min() >= 10:
        (ax.set_yscale if axis == "y" else ax.set_xscale)("log")
        return True
    return False


def check_layout(fig, name):
    """With --check-layout (the test's): no legend overlaps a panel's data area, and every text
    of the figure lies inside the saved image (bbox_inches="tight" makes it so)."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    for leg in legends:
        box = leg.get_window_extent(renderer)
        for ax in fig.axes:
            if box.overlaps(ax.get_window_extent(renderer)):
                sys.exit(f"{name}: a legend overlaps a panel")


FORMAT = "png"
STUDY_TITLE = "the study"  # set from the file's study text: its name and what it ran


CHECK_LAYOUT = False


def save(fig, out, name, written):
    path = os.path.join(out, os.path.splitext(name)[0] + "." + FORMAT)
    fig.tight_layout()
    place_legend(fig)
    if CHECK_LAYOUT:
        check_layout(fig, name)
    fig.savefig(path, dpi=150, bbox_inches="tight")
    plt.close(fig)
    written.append(path)


# ---------------------------------------------------------------- the plots

def plot_survival(points, out, written):
    groups = groups_of(points)
    colours = size_colours(points)
    fig, axes = panel_grid(len(groups))
    for ax, (key, members) in zip(axes, groups.items()):
        for p in members:
            if len(p.strengths) == 0:
                continue
            c = colours[p.diameter_mm]
            ax.plot(p.strengths, survival_positions(len(p.strengths)), "o", ms=3, color=c,
                    label=f"d = {p.diameter_mm:g} mm (N = {len(p.strengths)})")
            grid = np.linspace(0, 1.15 * p.strengths[-1], 200)
            for prefix, style in (("lsq", "-"), ("mle", ":")):
                m = p.get(f"{prefix}_weibull_modulus")
                sc = p.get(f"{prefix}_characteristic_strength_mpa")
                if math.isfinite(m) and math.isfinite(sc) and m > 0 and sc > 0:
                    ax.plot(grid, np.exp(-(grid / sc) ** m), style, color=c, lw=1)
            # The band: the envelope of the laws at the corners of the least-squares intervals
            # of m and sigma_c (the bootstrap's 95 % by default).
            m_iv, sc_iv = interval(p, "lsq_weibull_modulus"), interval(p, "lsq_characteristic_strength_mpa")
            if m_iv and sc_iv:
                laws = [np.exp(-(grid / s_) ** m_) for m_ in m_iv for s_ in sc_iv]
                ax.fill_between(grid, np.min(laws, axis=0), np.max(laws, axis=0), color=c, alpha=0.15,
                                lw=0)
        ax.axhline(math.exp(-1), color="grey", lw=0.5, ls="--")
        ax.text(ax.get_xlim()[1], math.exp(-1), " $P_s$ = 1/e: σ = σc", fontsize=6, color="grey",
                va="bottom", ha="right")
        ax.set_xlabel("crushing strength σ [MPa]")
        ax.set_ylabel("survival probability $P_s$")
        ax.set_ylim(0, 1)
        ax.set_title(group_title(key), fontsize=9)
        legend(ax, fontsize=7, title="— LSQ fit (band: its intervals), ··· ML fit", title_fontsize=7)
    save(fig, out, "survival.png", written)


def plot_weibull(points, out, written):
    groups = groups_of(points)
    colours = size_colours(points)
    fig, axes = panel_grid(len(groups))
    for ax, (key, members) in zip(axes, groups.items()):
        for p in members:
            s = p.strengths
            if len(s) < 2 or s[0] <= 0:
                continue
            c = colours[p.diameter_mm]
            x, y = np.log(s), np.log(np.log(1 / survival_positions(len(s))))
            m = p.get("lsq_weibull_modulus")
            sc = p.get("lsq_characteristic_strength_mpa")
            r2 = p.get("lsq_r_squared")
            label = f"d = {p.diameter_mm:g} mm"
            line_x = np.array([x[0], x[-1]])
            if math.isfinite(m) and math.isfinite(sc):
                label += f": m = {m:.2f}, σc = {sc:.1f} MPa, R² = {r2:.3f}"
                iv = interval(p, "lsq_weibull_modulus")
                if iv:
                    label += f" (m in [{iv[0]:.2f}, {iv[1]:.2f}])"
                ax.plot(line_x, m * (line_x - math.log(sc)), "-", color=c, lw=1)
            m_ml, sc_ml = p.get("mle_weibull_modulus"), p.get("mle_characteristic_strength_mpa")
            if math.isfinite(m_ml) and math.isfinite(sc_ml) and sc_ml > 0:
                ax.plot(line_x, m_ml * (line_x - math.log(sc_ml)), ":", color=c, lw=1,
                        label=f"  ML: m = {m_ml:.2f}, σc = {sc_ml:.1f} MPa")
            ax.plot(x, y, "o", ms=3, color=c, label=label)
        ax.axhline(0, color="grey", lw=0.5, ls="--")
        ax.text(ax.get_xlim()[0], 0, " $P_s$ = 1/e", fontsize=6, color="grey", va="bottom")
        ax.set_xlabel("ln σ  (σ in MPa)")
        ax.set_ylabel("ln(ln(1/$P_s$))")
        ax.set_title(group_title(key), fontsize=9)
        legend(ax, fontsize=6)
    save(fig, out, "weibull_plot.png", written)


def interval(p, name):
    lower, upper = p.get(f"{name}_lower"), p.get(f"{name}_upper")
    return (lower, upper) if math.isfinite(lower) and math.isfinite(upper) else None


def estimate(p, name):
    """The study's estimate of `name` (characteristic_strength_mpa or weibull_modulus) at
    sweep point p: (value, interval or None, tag), the control variate's where p used it."""
    if p.get("cv.used") == 1 and math.isfinite(p.get(f"cv.{name}")):
        return p.get(f"cv.{name}"), interval(p, f"cv.{name}"), "cv"
    return p.get(f"lsq_{name}"), interval(p, f"lsq_{name}"), "LSQ"


def estimator_label(tags):
    """Axis-label note for the estimators behind a plot's points."""
    names = {"cv": "control variate", "LSQ": "LSQ, bootstrap interval"}
    return "; ".join(names[t] for t in sorted(set(tags)))


def error_bars(values, intervals):
    """matplotlib yerr from (lower, upper) pairs; zero where an interval is missing."""
    below = [v - iv[0] if iv else 0 for v, iv in zip(values, intervals)]
    above = [iv[1] - v if iv else 0 for v, iv in zip(values, intervals)]
    return np.array([below, above])


def plot_size_effect(points, out, written):
    groups = groups_of(points)
    if all(len({p.diameter_mm for p in members}) < 2 for members in groups.values()):
        return
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    series_index = 0
    tags = []
    for key, members in groups.items():
        members = [p for p in members
                   if math.isfinite(estimate(p, "characteristic_strength_mpa")[0])]
        if len({p.diameter_mm for p in members}) < 2:
            continue
        d = np.array([p.diameter_mm for p in members])
        fits = [estimate(p, "characteristic_strength_mpa") for p in members]
        sc = np.array([f[0] for f in fits])
        yerr = error_bars(sc, [f[1] for f in fits])
        tags += [f[2] for f in fits]
        # The line is the fit through the plotted sigma_c; the file's own slope is over the
        # least-squares sigma_c, so it is quoted only where those are what is plotted.
        b = np.polyfit(np.log(d), np.log(sc), 1)[0]
        label = group_title(key) + f": b = {b:.3f}"
        b_interval = interval(members[0], "size_effect_slope")
        if b_interval and all(f[2] == "LSQ" for f in fits):
            label += f" [{b_interval[0]:.3f}, {b_interval[1]:.3f}]"
        paired = members[0].get("size_effect.paired_slope")
        paired_interval = interval(members[0], "size_effect.paired_slope")
        if math.isfinite(paired) and paired_interval:
            label += (f";\n  paired {paired:.3f} [{paired_interval[0]:.3f}, "
                      f"{paired_interval[1]:.3f}]")
        cv_interval = interval(members[0], "size_effect.paired_slope_cv")
        if members[0].get("size_effect.paired_slope_cv_used") == 1 and cv_interval:
            label += (f", paired cv {members[0].get('size_effect.paired_slope_cv'):.3f} "
                      f"[{cv_interval[0]:.3f}, {cv_interval[1]:.3f}]")
        # Small sideways offsets keep the series apart at a shared diameter.
        dodge = 1 + 0.006 * (series_index - 0.5 * (len(groups) - 1))
        series_index += 1
        line = ax.errorbar(d * dodge, sc, yerr=yerr, fmt="o", ms=4, capsize=3, label=label)
        # A least-squares line passes through the means of ln d and ln sigma_c, so slope b
        # through that point is the fitted line whatever unit of d it was fitted in.
        grid = np.geomspace(d.min() * 0.95, d.max() * 1.05, 50)
        mean_x, mean_y = np.log(d).mean(), np.log(sc).mean()
        ax.plot(grid, np.exp(mean_y + b * (np.log(grid) - mean_x)), "-",
                color=line[0].get_color(), lw=1)
    ax.set_xscale("log")
    ax.set_yscale("log")
    sizes = sorted({p.diameter_mm for p in points})
    ax.set_xticks(sizes)
    ax.set_xticks([], minor=True)
    ax.xaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
    ax.yaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
    ax.yaxis.set_minor_formatter(ticker.FormatStrFormatter("%g"))
    ax.set_xlabel("particle diameter d [mm]")
    ax.set_ylabel(f"characteristic strength σc [MPa]\n({estimator_label(tags)})", fontsize=9)
    ax.set_title("size effect: ln σc = a + b ln d", fontsize=10)
    legend(ax, fontsize=7)
    ax.grid(True, which="both", lw=0.3)
    save(fig, out, "size_effect.png", written)


def plot_trends(points, out, written):
    keys = sorted({k for p in points for k in p.coordinates
                   if k != diameter_key(p) and k != "sweep point"})
    for key in keys:
        values = {p.coordinates[key] for p in points if key in p.coordinates}
        if len(values) < 2:
            continue
        # One series per diameter and per combination of the other swept keys.
        series = {}
        for p in points:
            if key not in p.coordinates:
                continue
            rest = tuple(sorted((k, v) for k, v in p.coordinates.items()
                                if k != key and k != diameter_key(p)))
            series.setdefault((p.diameter_mm, rest), []).append(p)
        fig, (ax_sc, ax_m) = plt.subplots(1, 2, figsize=(13, 4.4))
        colours = size_colours(points)
        rests = sorted({rest for _, rest in series})
        tags = {"characteristic_strength_mpa": [], "weibull_modulus": []}
        styles = ["o-", "s--", "^:", "d-.", "v-", "p--"]
        trend_values = {}
        for (d, rest), members in sorted(series.items()):
            members.sort(key=lambda p: p.coordinates[key])
            x = np.array([p.coordinates[key] for p in members])
            style = styles[rests.index(rest) % len(styles)]
            label = f"d = {d:g} mm" + (", " + group_title(rest) if rest else "")
            for ax, name, quantity in ((ax_sc, "characteristic_strength_mpa", "σc [MPa]"),
                                       (ax_m, "weibull_modulus", "Weibull modulus m")):
                fits = [estimate(p, name) for p in members]
                y = np.array([f[0] for f in fits])
                yerr = error_bars(y, [f[1] for f in fits])
                tags[name] += [f[2] for f in fits]
                ax.errorbar(x, y, yerr=yerr, fmt=style, ms=4, capsize=3, lw=1, label=label,
                            color=colours[d])
                trend_values.setdefault(name, []).extend(y)
                ax.set_ylabel(f"{quantity}\n({estimator_label(tags[name])})", fontsize=9)
        for ax in (ax_sc, ax_m):
            ax.set_xlabel(pretty(key))
            if min(values) > 0 and max(values) / min(values) >= 10:
                ax.set_xscale("log")
                ax.set_xticks(sorted(values))
                ax.set_xticks([], minor=True)
                ax.xaxis.set_major_formatter(ticker.FormatStrFormatter("%g"))
            ax.grid(True, which="both", lw=0.3)
        log_axis_if_wide(ax_m, trend_values.get("weibull_modulus", []))
        log_axis_if_wide(ax_sc, trend_values.get("characteristic_strength_mpa", []))
        legend(ax_m, fontsize=7)
        fig.suptitle(f"σc and m against {pretty(key)}", fontsize=10)
        save(fig, out, f"trend_{key.replace('/', '_')}.png", written)


def plot_curves(points, out, written):
    groups = groups_of(points)
    colours = size_colours(points)
    if not any(p.curves for p in points):
        return
    fig, axes = panel_grid(len(groups))
    for ax, (key, members) in zip(axes, groups.items()):
        for p in members:
            for k, (u, force) in enumerate(p.curves):
                ax.plot(u * 1e6, force, color=colours[p.diameter_mm], lw=0.7, alpha=0.6,
                        label=f"d = {p.diameter_mm:g} mm" if k == 0 else None)
        ax.set_xlabel("plate displacement [µm]")
        ax.set_ylabel("plate force [N]")
        ax.set_title(group_title(key) + f" (≤ {MAX_CURVES_PER_POINT} per size)", fontsize=9)
        legend(ax, fontsize=7)
    save(fig, out, "curves.png", written)


def plot_coefficients(points, columns, out, written):
    names = [("field_mean", "mean of the coefficient"), ("field_cov", "COV of the coefficient"),
             ("field_min", "minimum coefficient"), ("field_max", "maximum coefficient"),
             ("field_weak_fraction", "weak fraction (coefficient ≤ 1)"),
             ("field_weak_count", "weak balls (coefficient ≤ 1)")]
    names = [(n, t) for n, t in names if n in columns and len(columns[n]) > 0]
    if not names:
        return
    groups = groups_of(points)
    index_of = {}
    for key, members in groups.items():
        for p in members:
            index_of[p.index] = key
    sweep = columns["sweep_point"]
    fig, axes = panel_grid(len(names), width=4.2, height=3.0)
    for ax, (name, title) in zip(axes, names):
        values = np.asarray(columns[name], dtype=float)
        finite = values[np.isfinite(values)]
        if finite.size == 0:
            ax.set_visible(False)
            continue
        # About sqrt(N) bins: enough to show a shape, few enough to fill them.
        bins = np.histogram_bin_edges(finite, bins=int(min(30, max(5, math.ceil(math.sqrt(finite.size))))))
        if bins[0] == bins[-1]:
            bins = 10
        for key in groups:
            mask = np.array([index_of.get(int(s)) == key for s in sweep])
            if mask.any():
                ax.hist(values[mask], bins=bins, histtype="step", label=group_title(key))
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("realizations")
    if len(groups) <= 8:
        legend(axes[0], fontsize=6)
    fig.suptitle("random-field coefficient over each particle, per realization", fontsize=10)
    save(fig, out, "coefficients.png", written)


def plot_cracks(points, columns, out, written):
    """The crack record of the first stored realization of each sweep point (up to 6)."""
    if "break_offsets" not in columns or len(columns.get("break_step", [])) == 0:
        return
    offsets = columns["break_offsets"]
    sweep, realization = columns["sweep_point"], columns["realization"]
    chosen = []
    for p in points:
        rows = [k for k in range(len(sweep)) if sweep[k] == p.index and offsets[k + 1] > offsets[k]]
        if rows:
            chosen.append((p, min(rows, key=lambda k: realization[k])))
    chosen = chosen[:6]
    if not chosen:
        return
    fig, axes = plt.subplots(len(chosen), 2, figsize=(8.4, 3.4 * len(chosen)), squeeze=False)
    curve_offsets = columns["curve_offsets"]
    for (p, k), (ax_xz, ax_t) in zip(chosen, axes):
        b0, b1 = int(offsets[k]), int(offsets[k + 1])
        x = columns["break_x_m"][b0:b1] * 1e3
        z = columns["break_z_m"][b0:b1] * 1e3
        tension = columns["break_tension"][b0:b1] == 1
        travel = columns["break_plate_displacement_m"][b0:b1] * 1e6
        r = 0.5 * p.diameter_mm
        ax_xz.add_patch(plt.Circle((0, 0), r, fill=False, color="0.6", lw=0.6))
        ax_xz.scatter(x[~tension], z[~tension], s=4, c="tab:blue", label=f"shear ({(~tension).sum()})")
        ax_xz.scatter(x[tension], z[tension], s=4, c="tab:red", label=f"tension ({tension.sum()})")
        ax_xz.set_aspect("equal")
        ax_xz.set_xlim(-1.15 * r, 1.15 * r)
        ax_xz.set_ylim(-1.15 * r, 1.15 * r)
        ax_xz.set_xlabel("x [mm]")
        ax_xz.set_ylabel("z [mm] (loading axis)")
        ax_xz.set_title(f"{p.label}, realization {int(realization[k])}: broken bonds", fontsize=8)
        legend(ax_xz, fontsize=6)
        ax_t.step(travel, np.arange(1, b1 - b0 + 1), where="post", color="k", lw=1, label="broken bonds")
        ax_t.set_xlabel("plate displacement [µm]")
        ax_t.set_ylabel("broken bonds (cumulative)")
        c0, c1 = int(curve_offsets[k]), int(curve_offsets[k + 1])
        if c1 > c0:
            twin = ax_t.twinx()
            twin.plot(columns["curve_displacement_m"][c0:c1] * 1e6, columns["curve_force_n"][c0:c1],
                      color="tab:green", lw=0.8)
            twin.set_ylabel("plate force [N]", color="tab:green")
        ax_t.set_title("bond breaks against plate travel (force in green)", fontsize=8)
    save(fig, out, "cracks.png", written)


def plot_field_file(path, out, written):
    """Histograms of the ball coefficient from a `rftdem field` file, per sweep point."""
    with open_hdf5(path) as f:
        particles = []  # (diameter_mm, mother indices)
        for name in sorted(f.get("particles", {})):
            group = f["particles"][name]
            particles.append((float(group.attrs["diameter_mm"]), group["mother_index"][()]))
        particles.sort(key=lambda p: p[0])
        points = []
        for name in sorted(f["grid_points"], key=lambda n: int(n.lstrip("p") or 0)):
            group = f["grid_points"][name]
            coefficient = np.atleast_2d(group["coefficient"][()])  # draws x mother-cube balls
            points.append((text(group.attrs.get("label", name)), coefficient))
    if not points:
        sys.exit(f"{path}: field file without grid points (COV = 0 draws no field)")
    cmap = plt.get_cmap("viridis")
    fig, axes = panel_grid(len(points))
    for ax, (label, coefficient) in zip(axes, points):
        top = np.quantile(coefficient, 0.995)
        bins = np.linspace(0, max(top, 1.05), 60)
        ax.hist(coefficient.ravel(), bins=bins, density=True, histtype="stepfilled",
                color="0.85", label=f"mother cube ({coefficient.shape[1]} balls)")
        for k, (d, mother) in enumerate(particles):
            values = coefficient[:, mother].ravel()
            weak = np.mean(values <= 1)
            ax.hist(values, bins=bins, density=True, histtype="step",
                    color=cmap(0.85 * k / max(1, len(particles) - 1)),
                    label=f"d = {d:g} mm: weak {100 * weak:.0f} %, mean {values.mean():.2f}, "
                          f"COV {values.std() / values.mean():.2f}")
        ax.axvline(1.0, color="k", lw=0.6, ls="--")
        ax.set_xlabel("random-field coefficient (≤ 1: weak)")
        ax.set_ylabel("density")
        ax.set_title(f"{label} ({coefficient.shape[0]} draws)", fontsize=9)
        legend(ax, fontsize=6)
    save(fig, out, "field_histograms.png", written)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("results", help="results file written by `rftdem run`")
    parser.add_argument("--out", default=".", help="folder for the figures (created if missing)")
    parser.add_argument("--format", default="png", choices=("png", "pdf", "svg"),
                        help="figure format (PNG at 150 dpi; PDF and SVG are vector)")
    parser.add_argument("--check-layout", action="store_true",
                        help="fail if a legend overlaps a panel (what the test checks)")
    args = parser.parse_args()
    global FORMAT, CHECK_LAYOUT
    FORMAT = args.format
    CHECK_LAYOUT = args.check_layout
    with open_hdf5(args.results) as f:
        field_file = "grid_points" in f and "realizations" not in f
    if field_file:
        os.makedirs(args.out, exist_ok=True)
        written = []
        plot_field_file(args.results, args.out, written)
        for path in written:
            print("wrote", path)
        return
    points, has_summary, version, columns = read_results(args.results)
    if not points:
        sys.exit(f"{args.results}: holds no realizations yet")
    os.makedirs(args.out, exist_ok=True)
    written = []
    plot_survival(points, args.out, written)
    plot_weibull(points, args.out, written)
    plot_size_effect(points, args.out, written)
    plot_trends(points, args.out, written)
    plot_curves(points, args.out, written)
    plot_coefficients(points, columns, args.out, written)
    plot_cracks(points, columns, args.out, written)
    note = "" if has_summary else " (no /summary: run unfinished; fits computed here)"
    print(f"{args.results}: {len(columns['sweep_point'])} realizations, {len(points)} sweep "
          f"points, written by {version}{note}")
    for path in written:
        print("wrote", path)


if __name__ == "__main__":
    main()
