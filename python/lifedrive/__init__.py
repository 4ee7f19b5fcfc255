"""lifedrive from Python: drive cycles, gear fatigue, a generic dynamic-programming engine for
vectorised numpy models, and the Speed4E fatigue-aware energy management study.

Submodules: :mod:`lifedrive.cycles`, :mod:`lifedrive.fatigue`, :mod:`lifedrive.dp`,
:mod:`lifedrive.ems`; exceptions in :mod:`lifedrive.errors`.
"""

from . import cycles, dp, ems, errors, fatigue
from ._lifedrive import __version__
from .errors import LifedriveError

__all__ = ["cycles", "dp", "ems", "errors", "fatigue", "LifedriveError", "__version__"]
