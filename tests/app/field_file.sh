#!/usr/bin/env bash
# `rftdem field` writes a self-describing file (uq/store/field_export.hpp): schema version, units and
# descriptions on every dataset, the sampler's numbers as attributes of their own, and fields
# whose particle rows index the cube.
set -euo pipefail
BIN="$1"; SRC="$2"; WORK="$3"
PY=/usr/bin/python3; [ -x "$PY" ] || PY=python3
rm -rf "$WORK"; mkdir -p "$WORK"; cp "$SRC/studies/tiny.toml" "$WORK/"
cd "$WORK"
"$BIN" -q field tiny.toml -n 3 --no-vtk -o f.h5 > field.txt
"$PY" - <<'PY'
import h5py, numpy as np
with h5py.File("f.h5", "r") as f:
    assert f.attrs["schema_version"] == 2 and f.attrs["kind"] == "rftdem field draws", dict(f.attrs)
    assert "rftdem" in f.attrs["rftdem_version"] or f.attrs["rftdem_version"], f.attrs["rftdem_version"]
    assert f.attrs["draws"] == 3
    n = 0
    def check(name, obj):
        global n
        if isinstance(obj, h5py.Dataset):
            assert obj.attrs.get("unit") is not None and obj.attrs.get("description"), name
            n += 1
    f.visititems(check)
    p = f["grid_points/p0"]
    for a in ("method", "cov", "sof_x_m", "modes", "mean_variance_error", "setup_seconds", "draw_seconds"):
        assert a in p.attrs, a
    c = p["coefficient"][:]
    cube = f["cube/x_m"].shape[0]
    assert c.shape == (3, cube), c.shape
    assert np.all(c > 0)  # lognormal
    idx = f["particles/d0/mother_index"][:]
    assert idx.min() >= 0 and idx.max() < cube
    # the three draws are different fields
    assert not np.array_equal(c[0], c[1])
    print(f"field file: {n} datasets, all with unit and description; method {p.attrs['method']}")
PY
