"""Field draws on given points: the lognormal coefficient's mean and COV, the kernel's correlation,
the method's measured errors, and draws that depend on their stream only."""

import math

import numpy as np
import pytest

import rftdem

R = 4000  # draws: at 40 points by Cholesky, a fraction of a second
COV, SOF = 0.5, 2e-4


@pytest.fixture
def draws(work):
    study = rftdem.Study.load(work / "tiny.toml")  # Gaussian kernel, SOF 0.2 mm, COV 0.5
    assert (study["field.cov"], study["field.sof_m"], study["field.kernel"]) == (COV, SOF, "gaussian")
    rng = np.random.default_rng(7)
    points = rng.uniform(0, 6e-4, size=(40, 3))
    points[1] = points[0] + [1e-4, 0, 0]  # a pair at half the SOF
    return study, points, rftdem.draw_field(study, points, realizations=R)


def test_the_method_and_its_errors(draws):
    _, points, d = draws
    assert d.coefficient.shape == d.normal.shape == (R, len(points))
    rep = d.report
    # 40 points: auto takes the exact Cholesky factor; its measured errors are round-off
    assert rep["method"] == "cholesky" and rep["met_targets"]
    assert rep["n"] == len(points)
    assert rep["mean_variance_error"] < 1e-8 and rep["max_pointwise_variance_error"] < 1e-8


def test_the_coefficient_is_lognormal_with_mean_1_and_the_study_cov(draws):
    _, _, d = draws
    # The coefficient is exp(s z - s^2/2) of the normal field z, s = sqrt(ln(1 + COV^2)).
    s = math.sqrt(math.log1p(COV**2))
    np.testing.assert_allclose(d.coefficient, np.exp(s * d.normal - s * s / 2), rtol=1e-12)
    # At each point the R draws are independent: the sample mean has standard error COV/sqrt(R)
    # (0.0079); 4.5 standard errors, over 40 points, fail by chance once in 3000 seeds.
    mean = d.coefficient.mean(axis=0)
    assert np.all(np.abs(mean - 1) < 4.5 * COV / math.sqrt(R))
    # The sample standard deviation of a lognormal of COV 0.5 (kurtosis 8.03) has a relative
    # standard error of sqrt((8.03 - 1) / R) / 2 = 0.021; the COV adds the mean's 0.008. Five
    # of them: 11 %.
    cov = d.coefficient.std(axis=0, ddof=1) / mean
    assert np.all(np.abs(cov / COV - 1) < 5 * 0.0225)
    # The normal field has unit variance (standard error sqrt(2/R) = 0.022 relative).
    assert np.all(np.abs(d.normal.var(axis=0, ddof=1) - 1) < 5 * math.sqrt(2 / R))


def test_the_correlation_is_the_kernel_s(draws):
    _, points, d = draws
    r = np.linalg.norm(points[1] - points[0])
    rho = math.exp(-math.pi * (r / SOF) ** 2)  # docs/model.md 4, the Gaussian kernel: 0.456
    sample = np.corrcoef(d.normal[:, 0], d.normal[:, 1])[0, 1]
    # the sample correlation's standard error is (1 - rho^2) / sqrt(R) = 0.0125
    assert abs(sample - rho) < 4.5 * (1 - rho**2) / math.sqrt(R)


def test_a_draw_depends_on_its_stream_only(draws):
    study, points, d = draws
    again = rftdem.draw_field(study, points, realizations=[3, 0])
    assert np.array_equal(again.normal[0], d.normal[3]) and np.array_equal(again.normal[1], d.normal[0])
    other_seed = study.copy(study__seed=2)
    assert not np.array_equal(rftdem.draw_field(other_seed, points, [0]).normal[0], d.normal[0])
    with pytest.raises(ValueError, match="shape"):
        rftdem.draw_field(study, points[:, :2], 1)
