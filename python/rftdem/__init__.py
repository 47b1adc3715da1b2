"""rftdem from Python: studies, runs, single crushes, field draws and results files.

    import rftdem
    study = rftdem.Study.load("studies/quick.toml")
    study["field.cov"] = 0.5                      # validated as the file is
    results = rftdem.run(study, output="cov05.h5", progress=rftdem.print_progress)
    print(results.sigma, results.cells[0]["lsq"])

Everything here calls the functions the `rftdem` command calls: a study set from Python is
checked as `rftdem check --set` checks it, a run is `rftdem run` (the same records, bit for
bit, and the same resumable file), a results file reads as `rftdem report` reads it.
"""

import os
import sys
from dataclasses import dataclass, field as _field

import numpy as np

from . import _rftdem
from .results import Results, open_results
from .study import Study, StudyError, as_study, _core_call

__all__ = ["Study", "StudyError", "InputError", "RunStopped", "Results", "open_results", "run",
           "crush", "Crush", "draw_field", "FieldDraw", "print_progress", "version",
           "weibull_lsq", "weibull_ml", "weibull_bootstrap", "lsq_modulus_bias", "size_effect",
           "student_t_quantile"]

# The statistics the command's tables use (docs/model.md 5), for scripts that need them on
# other samples: weibull_lsq(strengths) and weibull_ml(strengths) -> {m, sigma_c, r_squared, n};
# weibull_bootstrap(strengths, resamples, confidence, seed) -> percentile intervals;
# size_effect(diameters, sigma_c) -> slope b of ln sigma_c on ln d with its t interval;
# student_t_quantile(p, dof); lsq_modulus_bias(n), the least-squares m's factor at N = n.
from ._rftdem import (weibull_lsq, weibull_ml, weibull_bootstrap, lsq_modulus_bias,  # noqa: E402
                      size_effect, student_t_quantile)

version = _rftdem.version
InputError = _rftdem.InputError  # an output path that is a folder, a file of another study ...
RunStopped = _rftdem.RunStopped  # a progress callback returned False


def print_progress(done, total, record):
    """A progress callback: one line per stored realization, on stderr."""
    print(f"[{done}/{total}] sweep point {record['sweep_point']} r{record['realization']}: "
          f"sigma = {record['crushing_strength_mpa']:.2f} MPa ({record['wall_seconds']:.1f} s)",
          file=sys.stderr, flush=True)


def run(study, output=None, threads=None, progress=None, verbose=0):
    """Runs or resumes a study (a Study or a study file) and returns its Results.

    output: the results file (default: the study's own). A file of this study is resumed: its
    finished realizations are kept and the rest are run. threads: None for the study's
    monte_carlo.threads. progress: None, or a callable progress(done, total, record) called
    after each stored realization (record: a dict as crush() gives); returning False stops the
    run (RunStopped). Ctrl-C stops it too (KeyboardInterrupt): no realization starts, those in
    progress are abandoned, every finished one is in the file, and running again resumes.
    verbose: 0 silent, 1 the command's lines, 2 its verbose lines (on stdout).
    """
    study = as_study(study)
    outcome = _core_call(_rftdem.run_study, study._core, -1 if threads is None else int(threads),
                         "" if output is None else os.fspath(output), progress, int(verbose))
    results = Results(outcome["results_path"])
    results.realizations_run = outcome["realizations_run"]
    results.realizations_resumed = outcome["realizations_resumed"]
    results.wall_seconds = outcome["wall_seconds"]
    return results


@dataclass
class Crush:
    """One crush of one realization (what a results file row holds, for one particle)."""

    record: dict  # every column of the results file, the curve and the breaks
    peak_force_n: float = 0.0  # F_p
    crushing_strength_mpa: float = 0.0  # sigma = F_p / d^2
    displacement_at_peak_m: float = 0.0
    curve_displacement_m: np.ndarray = _field(default_factory=lambda: np.zeros(0))
    curve_force_n: np.ndarray = _field(default_factory=lambda: np.zeros(0))
    breaks: dict = _field(default_factory=dict)
    ending: str = ""  # "force drop" (a real failure) or "displacement or step limit"

    @property
    def failed(self):
        return self.ending == "force drop"


def crush(study, cell=0, realization=0, verbose=0):
    """Crushes realization `realization` of cell `cell` (the results file's sweep_point), as a
    run of the study would: the same record, bit for bit, but for its wall_seconds. No file is
    written (but the packing cache and, with output.vtk, the VTK files)."""
    study = as_study(study)
    r = _core_call(_rftdem.crush_one, study._core, int(cell), int(realization), int(verbose))
    return Crush(record=r, peak_force_n=r["crushing_force_n"],
                 crushing_strength_mpa=r["crushing_strength_mpa"],
                 displacement_at_peak_m=r["displacement_at_peak_m"],
                 curve_displacement_m=r["curve_displacement_m"], curve_force_n=r["curve_force_n"],
                 breaks=r["breaks"],
                 ending="force drop" if r["failed_by_drop"] else "displacement or step limit")


@dataclass
class FieldDraw:
    """Field draws on given points: one row per realization."""

    normal: np.ndarray  # the standard-normal correlated field, (draws, n)
    coefficient: np.ndarray  # the lognormal coefficient, mean 1 and the study's COV, (draws, n)
    report: dict  # the method and its measured errors (field/sampler.hpp SamplerReport)


def draw_field(study, points, realizations=1, stream=0):
    """Draws the study's random field (kernel, SOF, method, error targets; COV for the
    coefficient) on `points` (n x 3, metres). realizations: a count (0 .. count-1) or a list of
    indices; draw r is the stream (study.seed, r, stream), as a run draws on the mother cube."""
    study = as_study(study)
    if np.isscalar(realizations):
        realizations = range(int(realizations))
    d = _core_call(_rftdem.draw_field, study._core, np.asarray(points, dtype=float),
                   [int(r) for r in realizations], int(stream))
    return FieldDraw(normal=d["normal"], coefficient=d["coefficient"], report=dict(d["report"]))
