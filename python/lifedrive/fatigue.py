"""Gear fatigue: Woehler curves with Miner's rule variants (``original``, ``elementary``,
``haibach``, ``iso_long_life``), damage and life of a load collective, and gear parts read from
RON with their flank contact and tooth-root stress for a torque.

Units: stress N/mm^2, torque N m (positive: drive flank), speed rad/s, time s.
"""

from ._lifedrive import GearPart, WoehlerCurve, fatigue_life, service_life

__all__ = ["GearPart", "WoehlerCurve", "fatigue_life", "service_life", "MINER_RULES"]

#: The names of Miner's rule variants that :class:`WoehlerCurve` accepts.
MINER_RULES = ("original", "elementary", "haibach", "iso_long_life")
