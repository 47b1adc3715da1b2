#!/usr/bin/env python3
"""Exit 0 if two or more rftdem results files hold bit-identical realizations."""
import sys
import h5py
import numpy as np

COLUMNS = ["crushing_force_n", "crushing_strength_mpa", "displacement_at_peak_m", "steps",
           "bonds_broken_tension", "bonds_broken_shear", "field_mean", "field_min", "field_max",
           "time_step_s", "curve_force_n"]

def load(path):
    with h5py.File(path, "r") as f:
        g = f["realizations"]
        key = np.lexsort((g["realization"][:], g["sweep_point"][:]))
        out = {"key": np.stack([g["sweep_point"][:][key], g["realization"][:][key]])}
        for c in COLUMNS:
            v = g[c][:]
            out[c] = v if c.startswith("curve") else v[key]
        # the control variate's field draws, where the study has them (an empty group, or
        # none in files written before it was always created, means none)
        if "field_draws" in f and int(f["field_draws"].attrs.get("count", 0)) > 0:
            d = f["field_draws"]
            key = np.lexsort((d["realization"][:], d["sweep_point"][:]))
            for c in d:
                out["draw_" + c] = d[c][:][key]
        return out

ref = load(sys.argv[1])
if ref["key"].shape[1] == 0:
    sys.exit(f"{sys.argv[1]}: no realizations")
for other in sys.argv[2:]:
    o = load(other)
    for c in sorted(set(["key"] + COLUMNS) | set(ref) | set(o)):
        if c not in ref or c not in o:
            sys.exit(f"{other} and {sys.argv[1]}: only one has '{c}'")
        if ref[c].shape != o[c].shape or not np.array_equal(ref[c], o[c]):
            sys.exit(f"{other} differs from {sys.argv[1]} in '{c}'")
print(f"{len(sys.argv) - 1} files identical over {ref['key'].shape[1]} realizations")
