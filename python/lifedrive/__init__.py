"""lifedrive from Python: drive cycles, gear fatigue, a generic dynamic-programming engine for
vectorised numpy models, and the Speed4E fatigue-aware energy management study.

Submodules: :mod:`lifedrive.cycles`, :mod:`lifedrive.fatigue`, :mod:`lifedrive.dp`,
:mod:`lifedrive.ems`, :mod:`lifedrive.sweep` (design sweeps on a process pool or a Ray cluster);
exceptions in :mod:`lifedrive.errors`.
"""

from . import cycles, dp, ems, errors, fatigue, sweep
from ._lifedrive import __version__
from .errors import LifedriveError

__all__ = ["cycles", "dp", "ems", "errors", "fatigue", "sweep", "LifedriveError", "__version__"]
