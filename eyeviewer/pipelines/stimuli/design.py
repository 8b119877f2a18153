"""The design of a stimulus set: trial seeds and counterbalanced positions.

The trial seed is derived from ``--seed`` and the trial number
(``numpy.random.SeedSequence([seed, trial])``): ``eyeviewer export --seed S``
with the condition's options reproduces a trial.  Positions are
counterbalanced: in each block of k consecutive trials every condition takes
every position once (a Latin-square rotation, its order within the block
shuffled from ``--seed``), so a set of ``k m`` trials is exactly balanced and
any set is balanced to within one trial.
"""

from __future__ import annotations

import numpy as np

from ...sim.params import Params
from .conditions import Condition


def trial_seed(seed: int, trial: int) -> int:
    """The seed of trial ``trial`` (1-based) of a set made with ``--seed seed``."""
    return int(np.random.SeedSequence([int(seed) % 2**63, int(trial)]).generate_state(1)[0])


def rotation(seed: int, trial: int, k: int) -> int:
    """Latin-square rotation of trial ``trial``: balanced in blocks of ``k`` trials."""
    block, i = divmod(trial - 1, k)
    perm = np.random.default_rng([int(seed) % 2**63, 7919, block]).permutation(k)
    return int(perm[i])


def positions(seed: int, trial: int, k: int) -> list[int]:
    """Position (0 .. k-1, left to right) of each of ``k`` conditions in ``trial``."""
    r = rotation(seed, trial, k)
    return [(i + r) % k for i in range(k)]


def position_label(pos: int, k: int) -> str:
    """``left``/``right`` with two conditions, ``1`` ... ``k`` with more."""
    if k == 2:
        return ("left", "right")[pos]
    return str(pos + 1)


def differing_params(base: Params, conditions: list[Condition]) -> list[str]:
    """Dotted names of the parameters whose value differs between the conditions
    (with one condition: the parameters it changes)."""
    flats = [base.replace(**c.changes).flat() for c in conditions]
    if len(flats) == 1:
        return list(conditions[0].changes)
    return [k for k in flats[0] if len({repr(f[k]) for f in flats}) > 1]


__all__ = ["trial_seed", "rotation", "positions", "position_label", "differing_params"]
