"""Shared helpers of the simulation tests."""

from eyeviewer.sim import Params


def quiet(**changes) -> Params:
    """Params with jitter, tracker noise, blinks, pupil unrest and saccade noise off."""
    base = {"jitter.enabled": False, "tracker.enabled": False, "blink.enabled": False,
            "pupil.unrest": False, "saccade.stochastic": False}
    base.update(changes)
    return Params().replace(**base)
