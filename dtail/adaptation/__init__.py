"""Adaptation: repetition schedules (two tasks) and review selectors (many tasks,
`dtail.adaptation.continual`)."""

from dtail.adaptation import continual, schedules
from dtail.adaptation.continual import (
    LowestRetention,
    ReviewSelector,
    UniformReview,
    make_selector,
)
from dtail.adaptation.schedules import Bernoulli, ForgettingCurve, Never, Schedule, make_schedule

__all__ = [
    "Bernoulli",
    "ForgettingCurve",
    "LowestRetention",
    "Never",
    "ReviewSelector",
    "Schedule",
    "UniformReview",
    "continual",
    "make_schedule",
    "make_selector",
    "schedules",
]
