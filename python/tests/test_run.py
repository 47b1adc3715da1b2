"""Runs from Python: the command's records bit for bit, a stop that keeps what finished, the resume,
a single crush, and the results file read as arrays."""

import json
import os
import signal
import threading

import numpy as np
import pytest

import rftdem


def same_rows(a, b, skip=("wall_seconds",)):
    """Every column, curve and break of two results files, bit for bit (np.array_equal on the
    raw arrays; NaN break coefficients, where a bond has none, count as equal)."""
    assert len(a) == len(b) > 0
    for name in a.columns:
        if name not in skip:
            assert np.array_equal(a[name], b[name]), name
    for name in ("curve_offsets", "curve_displacement_m", "curve_force_n", "break_offsets"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    for name in a.breaks:
        assert np.array_equal(a.breaks[name], b.breaks[name], equal_nan=True), name


def test_python_and_the_command_give_bit_identical_records(work, cli):
    study = rftdem.Study.load(work / "tiny.toml")
    py = rftdem.run(study, output=work / "py.h5", threads=2)
    code, _, err = cli("-q", "run", work / "tiny.toml", "-j", "1", "-o", work / "cli.h5")
    assert code == 0, err
    cli_results = rftdem.open_results(work / "cli.h5")
    same_rows(py, cli_results)
    assert py.study_text == cli_results.study_text == study.to_toml()
    # The summaries are the command's JSON report of the same file.
    code, out, _ = cli("report", work / "py.h5", "--format", "json")
    assert code == 0
    assert py.report == json.loads(out)


def test_results_as_arrays_with_units(work):
    res = rftdem.run(work / "tiny.toml", output=work / "r.h5")
    assert res.realizations_run == 4 and res.realizations_resumed == 0
    assert len(res) == 4
    assert list(res.columns["realization"]) == [0, 1, 2, 3]
    assert res.units["crushing_strength_mpa"] == "MPa" and res.units["crushing_force_n"] == "N"
    # sigma = F_p / d^2, in MPa: to round-off
    d = res["diameter_m"]
    np.testing.assert_allclose(res.sigma, res.force / d**2 * 1e-6, rtol=1e-12)
    assert np.all(res.sigma > 0) and res.failed.dtype == bool
    for i in range(len(res)):
        disp, force = res.curve(i)
        assert len(disp) == len(force) > 10
        # the peak force F_p is the largest force of the curve, sampled at most at it
        assert force.max() <= res.force[i] * (1 + 1e-12)
        # every break in tension or in shear is one of the bonds counted broken
        breaks = res.breaks_of(i)
        assert len(breaks["break_step"]) >= res["bonds_broken_tension"][i] + res["bonds_broken_shear"][i]
    assert np.all(res.coordinates["diameter_mm"] == 0.4)
    cell = res.cell(0)
    assert cell["records"] == 4 and cell["lsq"]["sigma_c_mpa"] > 0
    assert "run.wall_seconds" in res.study_metrics
    frame = res.dataframe()
    assert frame.shape[0] == 4
    assert np.array_equal(frame["crushing_strength_mpa"].to_numpy(), res.sigma)
    assert np.array_equal(frame["breaks"].to_numpy(), np.diff(res.break_offsets))
    # the crack record and the curves as long tables: one row per break, per curve point,
    # each row's count the same as the file's offsets give
    breaks = res.breaks_dataframe()
    assert len(breaks) == res.break_offsets[-1]
    assert np.array_equal(breaks.groupby("realization").size().to_numpy(), frame["breaks"])
    curves = res.curves_dataframe()
    assert len(curves) == res.curve_offsets[-1]
    assert curves["force_n"].max() <= res.force.max() * (1 + 1e-12)
    # with 4 failures no interval exists: NaN in a float column, not None in an object one
    cells = res.cells_dataframe()
    assert cells["lsq_m_lower"].dtype == float and cells["lsq_m_lower"].isna().all()


def test_a_stop_keeps_the_finished_realizations_and_the_rerun_resumes(work):
    study = rftdem.Study.load(work / "tiny.toml")
    study["monte_carlo.threads"] = 1
    seen = []

    def stop_after_first(done, total, record):
        seen.append((done, total, record["realization"]))
        return False

    with pytest.raises(rftdem.RunStopped, match="finished realization"):
        rftdem.run(study, output=work / "s.h5", progress=stop_after_first)
    assert seen == [(1, 4, 0)]
    kept = rftdem.open_results(work / "s.h5")
    assert 1 <= len(kept) <= 2  # the first, and perhaps the one that was finishing
    again = rftdem.run(study, output=work / "s.h5")
    assert again.realizations_resumed == len(kept)
    assert again.realizations_run == 4 - len(kept)
    # not recomputed: the kept rows, wall time and all, are in the file unchanged
    for name in kept.columns:
        assert np.array_equal(again[name][: len(kept)], kept[name]), name
    whole = rftdem.run(study, output=work / "whole.h5")
    same_rows(again, whole)


def test_ctrl_c_stops_cleanly(work):
    # SIGINT arrives while the C++ run holds no GIL (from a helper thread, once the first
    # record is stored): it must become a KeyboardInterrupt that says what was kept.
    study = rftdem.Study.load(work / "tiny.toml")
    study["monte_carlo.threads"] = 1
    first = threading.Event()

    def interrupt():
        first.wait(30)
        os.kill(os.getpid(), signal.SIGINT)

    helper = threading.Thread(target=interrupt)
    helper.start()
    try:
        with pytest.raises(KeyboardInterrupt, match="finished realization"):
            rftdem.run(study, output=work / "c.h5", progress=lambda d, t, r: first.set())
    finally:
        helper.join()
    kept = rftdem.open_results(work / "c.h5")
    assert 1 <= len(kept) < 4


def test_one_crush_is_the_run_s_record(work):
    study = rftdem.Study.load(work / "tiny.toml")
    res = rftdem.run(study, output=work / "one.h5")
    for r in (1, 2):
        c = rftdem.crush(study, cell=0, realization=r)
        for name in res.columns:
            if name != "wall_seconds":
                assert c.record[name] == res[name][r], name
        disp, force = res.curve(r)
        assert np.array_equal(c.curve_displacement_m, disp) and np.array_equal(c.curve_force_n, force)
        for name, values in res.breaks_of(r).items():
            assert np.array_equal(c.breaks[name], values, equal_nan=True), name
        assert c.peak_force_n == res.force[r] and c.crushing_strength_mpa == res.sigma[r]
        assert c.ending == ("force drop" if res.failed[r] else "displacement or step limit")
    with pytest.raises(IndexError):
        rftdem.crush(study, cell=5, realization=0)


def test_sweep_coordinates_per_row_are_the_file_s(work):
    h5py = pytest.importorskip("h5py")
    study = rftdem.Study.load(work / "tiny.toml")
    study.update({"monte_carlo.realizations": 2,
                  "sweep": [{"key": "field.cov", "values": [0.3, 0.5]}]})
    res = rftdem.run(study, output=work / "sweep.h5")
    assert len(res) == 4 and len(res.cells) == 2
    assert list(res.coordinates["field.cov"]) == [0.3, 0.3, 0.5, 0.5]
    with h5py.File(work / "sweep.h5", "r") as f:
        for name, values in res.coordinates.items():
            assert np.array_equal(f[f"realizations/coordinates/{name}"][:], values), name
    assert [c["coordinates"]["field.cov"] for c in res.cells] == [0.3, 0.5]
    # paired streams: realization k of both points sees the same underlying field, so the
    # coefficient's spread grows with the COV, row by row
    cov = res["field_cov"]
    assert np.all(cov[2:] > cov[:2])
