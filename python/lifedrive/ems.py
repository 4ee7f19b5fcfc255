"""The Speed4E study: fatigue-aware energy management of the two-motor EV of Tao et al.

>>> from lifedrive import cycles, ems                                  # doctest: +SKIP
>>> study = ems.Ems.load("maps/speed4e")                               # doctest: +SKIP
>>> tables = study.stage_tables(cycles.load("cycles/wltc_class3b.csv"))  # doctest: +SKIP
>>> dp = study.dp(tables, ems.paper_beta(14))                          # doctest: +SKIP
>>> mpc = study.mpc(tables, ems.paper_beta(14), prediction_horizon=9)  # doctest: +SKIP
>>> dp.to_dict()["energy_kwh_per_100km"], mpc.trajectory()["gear"]     # doctest: +SKIP

A Python plant loop steps the controller itself::

    ctrl = ems.Speed4eController(study, ems.paper_beta(14), prediction_horizon=9)
    for speed, accel, grade in plant_measurements():
        cmd = ctrl.step(speed, accel, grade)    # cmd.em1_torque_nm, cmd.gear, cmd.status, cmd.solve_s

Results carry numpy trajectories (:meth:`EmsResult.trajectory`) and :meth:`EmsResult.to_dict`
with the keys of ``speed4e dp --json``; :func:`to_dataframe` gives the trajectory as a pandas
DataFrame where pandas is installed.
"""

from ._lifedrive import (
    Command,
    Ems,
    EmsResult,
    Speed4eController,
    StageTables,
    paper_beta,
    paper_betas,
    trip_split,
)

__all__ = [
    "Command",
    "Ems",
    "EmsResult",
    "Speed4eController",
    "StageTables",
    "paper_beta",
    "paper_betas",
    "sensitivity",
    "to_dataframe",
    "trip_split",
]


def sensitivity(study, cycle):
    """The sensitivity study over the 16 fatigue convention sets on ``cycle`` (see
    :meth:`Ems.sensitivity`): the dict of ``speed4e sensitivity --json``."""
    return study.sensitivity(cycle)


def to_dataframe(result):
    """The per-step trajectory of ``result`` as a pandas DataFrame (needs pandas)."""
    import pandas as pd

    return pd.DataFrame(result.trajectory())
