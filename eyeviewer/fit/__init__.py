"""Fitting the model to recordings: ``eyeviewer.fit(recordings) -> FitResult``."""

from .api import FitError, FitResult, fit

__all__ = ["FitError", "FitResult", "fit"]
