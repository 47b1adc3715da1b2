"""Studies from Python: reading and setting keys, validated as the file and --set are, with the
command's own messages."""

import pytest

import rftdem
from conftest import BAD


def cli_error(cli, *args):
    code, _, err = cli(*args)
    assert code == 2, err
    # the command prints "rftdem: error: <message>"
    line = err.strip().splitlines()[-1]
    assert line.startswith("rftdem: error: "), err
    return line[len("rftdem: error: "):]


def test_keys_read_with_defaults_filled_in(work):
    s = rftdem.Study.load(work / "tiny.toml")
    assert s["field.cov"] == 0.5  # the file's
    assert s["monte_carlo.realizations"] == 4
    assert s["field.kernel"] == "gaussian"  # a default
    assert s["specimen.diameters_mm"] == [0.4]
    with pytest.raises(KeyError, match="field.nonsense"):
        s["field.nonsense"]


def test_full_text_is_what_check_prints(work, cli):
    s = rftdem.Study.load(work / "tiny.toml")
    code, out, err = cli("-q", "check", work / "tiny.toml")
    assert code == 0, err
    assert s.to_toml() == out
    s.save(work / "again.toml")
    again = rftdem.Study.load(work / "again.toml")
    assert again.to_toml() == s.to_toml()


def test_a_set_value_is_validated_like_set_on_the_command_line(work, cli):
    s = rftdem.Study.load(work / "tiny.toml")
    s["field.cov"] = 0.25
    assert s["field.cov"] == 0.25
    code, out, _ = cli("-q", "check", work / "tiny.toml", "--set", "field.cov=0.25")
    assert code == 0 and s.to_toml() == out
    for key, value, text in [("field.cov", -1, "-1"), ("monte_carlo.realizations", 0, "0"),
                             ("field.kernel", "spiral", '"spiral"')]:
        with pytest.raises(rftdem.StudyError) as e:
            s[key] = value
        # the command's message, the value named as set from Python rather than by --set
        assert str(e.value) == cli_error(cli, "check", work / "tiny.toml", "--set",
                                         f"{key}={text}").replace("--set ", "set from Python: ", 1)
        assert e.value.key == key
        assert e.value.value == text
        assert e.value.assignment == f"{key}={text}"
    assert s["field.cov"] == 0.25  # a refused value leaves the study as it was
    with pytest.raises(rftdem.StudyError, match="unknown key"):
        s["field.covv"] = 0.3
    with pytest.raises(rftdem.StudyError) as e:
        s["field.cov"] = "high"
    assert e.value.key == "field.cov"


def test_keys_that_must_change_together_are_set_together(work):
    # Larger balls fill the cube: a larger minimum alone overfills it (mean radius 0.0378 mm,
    # above the densest packing), with a smaller maximum beside it the mean (0.0365 mm) fits.
    s = rftdem.Study.load(work / "tiny.toml")
    assert (s["specimen.radius_min_mm"], s["specimen.radius_max_mm"]) == (0.03, 0.04)
    with pytest.raises(rftdem.StudyError, match="fill"):
        s["specimen.radius_min_mm"] = 0.0355
    s.update({"specimen.radius_min_mm": 0.0355, "specimen.radius_max_mm": 0.0375})
    assert (s["specimen.radius_min_mm"], s["specimen.radius_max_mm"]) == (0.0355, 0.0375)


def test_a_bad_file_names_file_line_key_and_value(cli):
    for case in ("out_of_range", "wrong_type", "unknown_key"):
        path = BAD / f"{case}.toml"
        with pytest.raises(rftdem.StudyError) as e:
            rftdem.Study.load(path)
        assert str(e.value) == cli_error(cli, "check", path)
        assert e.value.file == str(path)
        assert e.value.line is not None and e.value.line >= 1
        assert e.value.key
    with pytest.raises(rftdem.StudyError) as e:
        rftdem.Study.load(BAD / "out_of_range.toml")
    assert (e.value.key, e.value.value, e.value.line) == ("field.sof_m", "-0.001", 2)
    assert isinstance(e.value, ValueError)


def test_a_dict_gives_the_same_study_as_the_file(work):
    from_file = rftdem.Study.load(work / "tiny.toml")
    d = {"specimen": {"side_mm": 0.6, "ball_count": 700, "diameters_mm": [0.4], "cache_dir": "cache",
                      "bond_gap_ratio": 0.05},
         "field.cov": 0.5, "field.sof_m": 2e-4, "loading.plate_velocity_m_per_s": 0.2,
         "monte_carlo": {"realizations": 4, "bootstrap_resamples": 100}, "study.name": "tiny",
         "study.output": "tiny.h5"}
    from_dict = rftdem.Study.from_dict(d, path=work / "tiny.toml")
    assert from_dict.to_toml() == from_file.to_toml()
    with pytest.raises(rftdem.StudyError) as e:
        rftdem.Study.from_dict({"field": {"sof_m": -1.0}}, path=work / "x.toml")
    assert (e.value.key, e.value.value) == ("field.sof_m", "-1.0")


def test_inheritance_and_sweeps(work):
    (work / "child.toml").write_text('[study]\nbase = "tiny.toml"\n\n[field]\ncov = 0.3\n\n'
                                     '[[sweep]]\nkey = "field.sof_m"\nvalues = [1e-4, 3e-4]\n')
    child = rftdem.Study.load(work / "child.toml")
    assert child["field.cov"] == 0.3  # its own
    assert child["specimen.ball_count"] == 700  # the base's
    assert child.bases == [str(work / "tiny.toml")]
    assert [p["assignments"] for p in child.sweep_points()] == [{"field.sof_m": 1e-4},
                                                                {"field.sof_m": 3e-4}]
    child["sweep"] = [{"key": "field.cov", "values": [0.2, 0.4, 0.6]}]
    assert len(child.cells()) == 3
    assert child["field.sof_m"] == 2e-4  # the base's again, no longer swept
    with pytest.raises(rftdem.StudyError, match="sweep"):
        child["sweep"] = [{"key": "field.kernel", "values": [1.0]}]


def test_a_study_is_a_mapping_of_its_keys(work):
    s = rftdem.Study.load(work / "tiny.toml")
    assert "field.cov" in s and "sweep" in s and "field.covv" not in s
    keys = list(s)
    assert keys == s.keys() and len(s) == len(keys) and "bond.modulus_pa" in keys
    assert dict(s.items())["field.cov"] == s["field.cov"] == 0.5  # tiny.toml's own value
    assert s.get("field.covv", "none") == "none"
    with pytest.raises(KeyError):
        s["field.covv"]


def test_missing_files_raise_file_not_found(work):
    with pytest.raises(FileNotFoundError):
        rftdem.Study.load(work / "no_such_study.toml")
    with pytest.raises(FileNotFoundError):
        rftdem.open_results(work / "no_such_results.h5")


def test_the_statistics_of_the_command_from_python():
    import numpy as np
    strengths = np.array([12.0, 15.5, 17.2, 18.9, 21.0, 22.4, 25.1, 28.3, 30.0, 35.7])
    fit = rftdem.weibull_lsq(strengths)
    # docs/model.md 5, computed independently: P_s,i = 1 - i/(N+1) of the i-th weakest, then
    # ln ln(1/P_s) = m ln sigma - m ln sigma_c by ordinary least squares (to round-off)
    n = len(strengths)
    x = np.log(np.sort(strengths))
    y = np.log(np.log(1 / (1 - np.arange(1, n + 1) / (n + 1))))
    m, c = np.polyfit(x, y, 1)
    assert abs(fit["m"] - m) < 1e-10 * m and abs(fit["sigma_c"] - np.exp(-c / m)) < 1e-9
    assert fit["n"] == n
    # the ML estimate solves its profile equation: sum(s^m ln s)/sum(s^m) - 1/m - mean(ln s) = 0
    ml = rftdem.weibull_ml(strengths)
    s_m = strengths ** ml["m"]
    assert abs((s_m * np.log(strengths)).sum() / s_m.sum() - 1 / ml["m"] - np.log(strengths).mean()) < 1e-9
    # Student's t: the 97.5 % quantile with 10 degrees of freedom is 2.228139 (tables)
    assert abs(rftdem.student_t_quantile(0.975, 10) - 2.228139) < 1e-6
    # an exact power law sigma_c = 50 d^-0.5 gives b = -0.5 (round-off)
    d = np.array([1.0, 1.2, 1.5, 1.8])
    assert abs(rftdem.size_effect(d, 50 * d ** -0.5)["slope"] + 0.5) < 1e-12
    boot = rftdem.weibull_bootstrap(strengths, resamples=200, confidence=0.9, seed=3)
    lo, hi = boot["lsq_m"]
    assert lo < fit["m"] < hi
    with pytest.raises(ValueError):
        rftdem.weibull_lsq([1.0])
