"""Electro-hydrostatic actuator: parameters, drive, stepped model, the paper's analysis and benches."""

from .params import EHAParams, ParameterError, PRESETS, preset
from .model import EHA, DutyAccount, EnergyAccount

__all__ = ["EHA", "DutyAccount", "EHAParams", "EnergyAccount", "ParameterError", "PRESETS", "preset"]
