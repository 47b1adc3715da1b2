"""Student's t quantile for the 95 % two-sided intervals of the study scripts.

Debian's python3 here has numpy but not scipy, so the quantile comes from the standard table:
exact (to 3 decimals) for 1-30 degrees of freedom, then linear in 1/dof through 40, 60 and 120
towards the normal 1.96, which is within 0.002 of the true value in between.
"""
import math

T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
        2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
        2.060, 2.056, 2.052, 2.048, 2.045, 2.042]  # dof 1..30
TAIL = [(30, 2.042), (40, 2.021), (60, 2.000), (120, 1.980), (math.inf, 1.960)]


def t975(dof):
    """Two-sided 95 % Student t quantile at dof degrees of freedom (nan below 1)."""
    if not dof >= 1:
        return math.nan
    if dof <= 30:
        lo = int(math.floor(dof))
        if lo == dof:
            return T975[lo - 1]
        return T975[lo - 1] + (T975[lo] - T975[lo - 1]) * (dof - lo)
    for (a, ta), (b, tb) in zip(TAIL, TAIL[1:]):
        if dof <= b:
            w = (1 / a - 1 / dof) / (1 / a - (0 if math.isinf(b) else 1 / b))
            return ta + (tb - ta) * w
    return 1.960
