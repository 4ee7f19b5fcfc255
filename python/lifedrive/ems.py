"""The Speed4E study: fatigue-aware energy management of the two-motor EV of Tao et al.

>>> from lifedrive import cycles, ems                                  # doctest: +SKIP
>>> study = ems.Ems.load("maps/speed4e")                               # doctest: +SKIP
>>> tables = study.stage_tables(cycles.load("cycles/wltc_class3b.csv"))  # doctest: +SKIP
>>> dp = study.dp(tables, ems.paper_beta(14))                          # doctest: +SKIP
>>> mpc = study.mpc(tables, ems.paper_beta(14), prediction_horizon=9)  # doctest: +SKIP
>>> dp.to_dict()["energy_kwh_per_100km"], mpc.trajectory()["gear"]     # doctest: +SKIP

Results carry numpy trajectories (:meth:`EmsResult.trajectory`) and :meth:`EmsResult.to_dict`
with the keys of ``speed4e dp --json``; :func:`to_dataframe` gives the trajectory as a pandas
DataFrame where pandas is installed.
"""

from ._lifedrive import Ems, EmsResult, StageTables, paper_beta, paper_betas

__all__ = ["Ems", "EmsResult", "StageTables", "paper_beta", "paper_betas", "to_dataframe"]


def to_dataframe(result):
    """The per-step trajectory of ``result`` as a pandas DataFrame (needs pandas)."""
    import pandas as pd

    return pd.DataFrame(result.trajectory())
