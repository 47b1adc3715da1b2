#!/usr/bin/python3
"""The campaign's tables and figures (results/README.md), from the results files alone.

    /usr/bin/python3 scripts/campaign_report.py [results]

For each study of the campaign found in the folder it reads `rftdem report --format json`
(the summaries the run stored, or, for a run still in progress, the fits of the records it
holds) and writes, between the markers of results/README.md (the prose around them is kept):
  - sigma_c and m (least squares, and the control variate where the study uses it) with 95 %
    intervals per cell, the size-effect slope b over the sizes and paired, and N;
  - each study's numerical error (field truncation) and its wall time;
  - the field statistics per size (results/field_statistics.txt, from `rftdem field`);
and the figures of python/scripts/plot_results.py under results/figures/<study>/, and every trend
of docs/model.md 8 against the campaign (scripts/campaign_trends.py: results/figures/trends.png
and a table of agree / disagree lines).
"""
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, "build", "app", "rftdem")
STUDIES = [
    ("validation", "Validation of the calibration (fresh seeds, 1.18 mm)"),
    ("size_effect", "Size effect at the calibrated set"),
    ("cov_sweep", "COV sweep (SOF 1 mm)"),
    ("sof_sweep", "SOF sweep (COV 0.3)"),
]
BEGIN, END = "<!-- begin generated: scripts/campaign_report.py -->", "<!-- end generated -->"


def fmt(v, f="{:.2f}"):
    return "-" if v is None else f.format(v)


def ci(lo, hi, f="{:.2f}"):
    return "" if lo is None or hi is None else f" [{fmt(lo, f)}, {fmt(hi, f)}]"


def report(path):
    out = subprocess.run([BIN, "report", path, "--format", "json"], capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"{path}: rftdem report failed: {out.stderr.strip()}")
    return json.loads(out.stdout)


def study_section(name, title, r):
    m0 = r["study_metrics"]
    lines = [f"### {title}", "",
             f"`results/{name}.h5`: {len(r['realizations'])} crushes; wall time "
             f"{fmt(m0.get('run.total_wall_seconds'), '{:.0f}')} s over every run that wrote the file.", ""]
    for c in r["cells"]:  # a run in progress: cells without records have no fits yet
        c.setdefault("metrics", {})
        c.setdefault("size_effect", {})
        c.setdefault("lsq", {})
        c.setdefault("mle", {})
    cv = any("cv.used" in c["metrics"] for c in r["cells"])
    head = "| cell | N | sigma_c LSQ [95 %] MPa | m LSQ [95 %] | m ML |"
    rule = "|---|---|---|---|---|"
    if cv:
        head += " estimator | sigma_c cv [95 %] MPa | m cv [95 %] |"
        rule += "---|---|---|"
    head += " b over sizes [95 %] | b paired [95 %] |"
    rule += "---|---|"
    bcv = any("size_effect.paired_slope_cv_used" in c["metrics"] for c in r["cells"])
    if bcv:
        head += " b paired cv [95 %] |"
        rule += "---|"
    lines += [head, rule]
    for c in r["cells"]:
        m, l, se = c["metrics"], c["lsq"], c["size_effect"]
        row = (f"| {c['label']} | {c.get('failures', 0)} | {fmt(l.get('sigma_c_mpa'))}"
               f"{ci(l.get('sigma_c_lower_mpa'), l.get('sigma_c_upper_mpa'))} "
               f"| {fmt(l.get('m'))}{ci(l.get('m_lower'), l.get('m_upper'))} | {fmt(c['mle'].get('m'))} |")
        if cv:
            used = m.get("cv.used")
            est = "-" if used is None else ("control variate" if used == 1 else "plain (fallback)")
            row += (f" {est}, adj. R² {fmt(m.get('cv.adjusted_r_squared'))} "
                    f"| {fmt(m.get('cv.characteristic_strength_mpa'))}"
                    f"{ci(m.get('cv.characteristic_strength_mpa_lower'), m.get('cv.characteristic_strength_mpa_upper'))} "
                    f"| {fmt(m.get('cv.weibull_modulus'))}{ci(m.get('cv.weibull_modulus_lower'), m.get('cv.weibull_modulus_upper'))} |")
        row += (f" {fmt(se.get('slope'), '{:.3f}')}{ci(se.get('slope_lower'), se.get('slope_upper'), '{:.3f}')} "
                f"| {fmt(m.get('size_effect.paired_slope'), '{:.3f}')}"
                f"{ci(m.get('size_effect.paired_slope_lower'), m.get('size_effect.paired_slope_upper'), '{:.3f}')} |")
        if bcv:
            used = m.get("size_effect.paired_slope_cv_used")
            row += (" - |" if used is None else " plain (fallback) |" if used != 1 else
                    f" {fmt(m.get('size_effect.paired_slope_cv'), '{:.3f}')}"
                    f"{ci(m.get('size_effect.paired_slope_cv_lower'), m.get('size_effect.paired_slope_cv_upper'), '{:.3f}')}, "
                    f"adj. R² {fmt(m.get('size_effect.paired_slope_cv_adjusted_r_squared'))} |")
        lines.append(row)
    errs = [(c["metrics"].get("field.mean_variance_error"), c["metrics"].get("field.max_pointwise_variance_error"))
            for c in r["cells"] if c["metrics"].get("field.mean_variance_error") is not None]
    if errs:
        lines += ["", f"Field truncation: mean variance error at most {max(e[0] for e in errs):.1e}, "
                      f"worst point at most {max(e[1] for e in errs):.1e} over the cells."]
    return lines + [""]


def field_section(path):
    lines = ["### Field statistics per size", "",
             "`results/field_statistics.txt`: `rftdem field studies/field_statistics.toml -n 30` (COV 0.3, "
             "the SOF sweep; per size the ball coefficients of the particle over 30 draws: mean, COV, min, max, "
             "weak fraction and weak balls per draw, with the field method's set-up and per-draw seconds).", "",
             "```"]
    lines += [l.rstrip() for l in open(path) if l.strip()]
    return lines + ["```", ""]


def main():
    folder = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "results"))
    body = []
    for name, title in STUDIES:
        path = os.path.join(folder, name + ".h5")
        if not os.path.exists(path):
            body += [f"### {title}", "", f"`results/{name}.h5`: not run yet.", ""]
            continue
        body += study_section(name, title, report(path))
        figures = os.path.join(folder, "figures", name)
        subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "python", "scripts", "plot_results.py"), path, "--out", figures],
                       check=True, capture_output=True)
        pngs = sorted(p for p in os.listdir(figures) if p.endswith(".png"))
        body += ["Figures: " + ", ".join(f"[{p[:-4]}](figures/{name}/{p})" for p in pngs), ""]
    trends = subprocess.run(["/usr/bin/python3", os.path.join(ROOT, "scripts", "campaign_trends.py"), folder],
                            check=True, capture_output=True, text=True).stdout
    body += ["### Every trend of docs/model.md 8 against the campaign", "",
             "Each verdict is decided by the campaign's own 95 % intervals (`scripts/campaign_trends.py`): "
             "a trend agrees when the two ends of the sweep are apart in the source's direction, is not "
             "resolved when their intervals overlap.", "", trends.rstrip(), ""]
    field = os.path.join(folder, "field_statistics.txt")
    body += field_section(field) if os.path.exists(field) else ["### Field statistics per size", "", "not run yet.", ""]
    readme = os.path.join(folder, "README.md")
    text = open(readme).read() if os.path.exists(readme) else f"# Results\n\n{BEGIN}\n{END}\n"
    if BEGIN not in text or END not in text:
        sys.exit(f"{readme}: the markers {BEGIN} and {END} are missing")
    head, rest = text.split(BEGIN, 1)
    tail = rest.split(END, 1)[1]
    with open(readme, "w") as f:
        f.write(head + BEGIN + "\n" + "\n".join(body) + END + tail)
    print(f"wrote {readme}")


if __name__ == "__main__":
    main()
