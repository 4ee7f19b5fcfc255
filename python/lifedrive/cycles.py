"""Drive cycles: load and save FASTSim CSV files, build one from numpy arrays.

>>> import numpy as np, lifedrive.cycles as cy
>>> c = cy.Cycle.from_arrays(np.array([0.0, 5.0, 10.0, 5.0, 0.0]), step_s=1.0, name="ramp")
>>> len(c), c.duration_s
(5, 4.0)
"""

from ._lifedrive import Cycle

__all__ = ["Cycle", "load", "from_arrays"]


def load(path):
    """Reads a FASTSim CSV cycle (see :meth:`Cycle.load`)."""
    return Cycle.load(path)


def from_arrays(speed_m_s, grade=None, step_s=1.0, name="cycle"):
    """Builds a cycle from numpy arrays (see :meth:`Cycle.from_arrays`)."""
    return Cycle.from_arrays(speed_m_s, grade, step_s, name)
