"""The Speed4E study (fatigue-aware energy management): see the package README."""
