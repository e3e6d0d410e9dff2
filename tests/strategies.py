"""Hypothesis strategies shared by the tests of the law."""

import math

import numpy as np
from hypothesis import strategies as st

from fwmr_drake.core.model import rotation

finite = st.floats(-3.0, 3.0, allow_nan=False)
vector3 = st.tuples(finite, finite, finite).map(np.array)
alphas = st.floats(0.55, 1.0)
positive = st.floats(0.2, 5.0)


@st.composite
def spd_gains(draw, eigenvalues=positive):
    """Random symmetric positive definite 3x3 gains R diag(l) R^T."""
    angles = draw(st.tuples(*[st.floats(-math.pi, math.pi)] * 3))
    eigen = draw(st.tuples(eigenvalues, eigenvalues, eigenvalues))
    basis = rotation(angles[0]) @ rotation(angles[1])[[1, 2, 0]][:, [1, 2, 0]] \
        @ rotation(angles[2])
    return basis @ np.diag(eigen) @ basis.T
