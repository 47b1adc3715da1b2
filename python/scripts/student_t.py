"""Student's t quantile for the 95 % two-sided intervals of the study scripts: the one the
command's tables use (`rftdem.student_t_quantile`, uq/stats/size_effect.cpp)."""
import math

from module import rftdem


def t975(dof):
    """Two-sided 95 % Student t quantile at dof degrees of freedom (nan below 1)."""
    if not dof >= 1:
        return math.nan
    return rftdem.student_t_quantile(0.975, int(dof))
