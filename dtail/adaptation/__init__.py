"""Adaptation: repetition schedules and (later) the adaptation loop."""

from dtail.adaptation import schedules
from dtail.adaptation.schedules import Bernoulli, ForgettingCurve, Never, Schedule, make_schedule

__all__ = ["Bernoulli", "ForgettingCurve", "Never", "Schedule", "make_schedule", "schedules"]
