"""Results files as NumPy arrays: what `rftdem report` reads, per realization and per cell."""

import json
import os

import numpy as np

from . import _rftdem
from .study import Study, _core_call, _require_file


class Results:
    """A results file, read once (it is not held open: a run may go on writing it).

    Per realization (rows sorted by sweep point, then realization), in arrays:
      results["crushing_strength_mpa"], results.sigma (MPa), results.force (F_p, N), every
      column of the file (results.columns; results.units and results.descriptions name them),
      results.curve(i) (plate displacement in m, force in N), results.breaks_of(i) (the bond
      breaks), results.coordinates (diameter_mm and each sweep key, per row).
    Per cell: results.cells, the command's JSON report (`rftdem report --format json`), with
    the units in the names (_mpa, _n, _mm, _m, _s); results.study_metrics; results.summary_table.
    """

    def __init__(self, path):
        self.path = os.fspath(path)
        _require_file(self.path, "results file")
        d = _core_call(_rftdem.read_results, self.path)
        self._raw = d
        self.study_text = d["study_text"]
        self.rftdem_version = d["rftdem_version"]
        self.rftdem_versions = list(d["rftdem_versions"])
        self.columns = dict(d["columns"])
        self.units = dict(d["units"])
        self.descriptions = dict(d["descriptions"])
        self.curve_offsets = d["curve_offsets"]
        self.curve_displacement_m = d["curve_displacement_m"]
        self.curve_force_n = d["curve_force_n"]
        self.break_offsets = d["break_offsets"]
        self.breaks = dict(d["breaks"])  # every break, rows concatenated (see break_offsets)
        self.break_units = dict(d["break_units"])
        self.coordinates = dict(d["coordinates"])
        self.field_draws = dict(d["field_draws"])
        self.report = json.loads(d["report_json"])
        self.cells = self.report["cells"]
        self.study_metrics = self.report["study_metrics"]
        self.summary_table = d["summary_table"]
        self.error_table = d["error_table"]

    # ---- per realization ------------------------------------------------------------------
    def __len__(self):
        return len(self.columns["realization"])

    def __getitem__(self, name):
        return self.columns[name]

    @property
    def sigma(self):
        """Crushing strength sigma = F_p / d^2 of every realization, MPa."""
        return self.columns["crushing_strength_mpa"]

    @property
    def force(self):
        """Crushing force F_p (peak plate force before failure) of every realization, N."""
        return self.columns["crushing_force_n"]

    @property
    def failed(self):
        """True for a real failure (a force drop), the only crushes the statistics use."""
        return self.columns["failed_by_drop"]

    def curve(self, i):
        """Row i's force-displacement curve: (plate displacement in m, force in N)."""
        a, b = int(self.curve_offsets[i]), int(self.curve_offsets[i + 1])
        return self.curve_displacement_m[a:b], self.curve_force_n[a:b]

    def curves(self):
        """Every row's curve, in row order."""
        return [self.curve(i) for i in range(len(self))]

    def breaks_of(self, i):
        """Row i's bond breaks (the crack record), one array per column."""
        a, b = int(self.break_offsets[i]), int(self.break_offsets[i + 1])
        return {k: v[a:b] for k, v in self.breaks.items()}

    def rows(self, sweep_point):
        """The row indices of one cell (sweep point)."""
        return np.flatnonzero(self.columns["sweep_point"] == sweep_point)

    # ---- per cell -------------------------------------------------------------------------
    def cell(self, sweep_point):
        """The summary of one cell (a dict of the JSON report)."""
        for c in self.cells:
            if c["sweep_point"] == sweep_point:
                return c
        raise KeyError(f"no cell {sweep_point} in {self.path}")

    def study(self):
        """The study that made the file, from its stored text."""
        return Study.from_text(self.study_text, self.path)

    # ---- pandas ---------------------------------------------------------------------------
    def dataframe(self):
        """One row per realization: every column, the coordinates (coordinates_<name>) and the
        number of breaks. Needs pandas (Debian: python3-pandas)."""
        import pandas as pd

        data = dict(self.columns)
        for name, values in self.coordinates.items():
            data[f"coordinates_{name}"] = values
        data["breaks"] = np.diff(self.break_offsets).astype(np.int64)
        frame = pd.DataFrame(data)
        frame.attrs["units"] = dict(self.units)
        return frame

    def cells_dataframe(self):
        """One row per cell, the JSON report's nested names joined by '_' (as its CSV); a
        number that does not exist (an interval from too few failures) is NaN."""
        import pandas as pd

        frame = pd.json_normalize(self.cells, sep="_")
        for name in frame.columns:
            values = frame[name]
            if values.dtype == object and all(v is None or isinstance(v, (int, float))
                                              for v in values):
                frame[name] = pd.to_numeric(values, errors="coerce")
        return frame

    def breaks_dataframe(self):
        """One row per bond break (the crack record): sweep_point, realization and the break
        columns (step, time, plate travel, contact point, mode, field coefficient)."""
        import pandas as pd

        counts = np.diff(np.asarray(self.break_offsets, dtype=np.int64))
        data = {"sweep_point": np.repeat(self.columns["sweep_point"], counts),
                "realization": np.repeat(self.columns["realization"], counts)}
        data.update(self.breaks)
        return pd.DataFrame(data)

    def curves_dataframe(self):
        """One row per stored point of the force-displacement curves: sweep_point, realization,
        plate displacement (m) and force (N)."""
        import pandas as pd

        counts = np.diff(np.asarray(self.curve_offsets, dtype=np.int64))
        return pd.DataFrame({"sweep_point": np.repeat(self.columns["sweep_point"], counts),
                             "realization": np.repeat(self.columns["realization"], counts),
                             "displacement_m": self.curve_displacement_m,
                             "force_n": self.curve_force_n})

    def __repr__(self):
        return f"<rftdem.Results {self.path}: {len(self)} realization(s), {len(self.cells)} cell(s)>"


def open_results(path):
    """Reads a results file (see Results)."""
    return Results(path)
