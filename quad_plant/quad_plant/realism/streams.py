"""
Random streams: one numpy Generator per (seed, vehicle, model).

Each model of each vehicle draws from its own stream, derived as
``SeedSequence([seed, vehicle_index, model_id])``. So

* a batched run of N vehicles and a scalar run of vehicle k draw the same numbers for
  vehicle k (the batch holds N generators, never one shared generator);
* turning one model on or off does not shift the numbers another model draws;
* the same seed gives the same numbers on every platform (PCG64 and SeedSequence are
  specified by numpy, independent of the machine).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from quad_plant.realism.checks import integer

#: Fixed identifiers of the models that draw random numbers (never renumber: seeds would
#: give other numbers than before).
MODEL_IDS = {'imu': 1, 'wind': 2}


def model_generator(seed: int, vehicle_index: int, model: str) -> np.random.Generator:
    """Return the generator of ``model`` for vehicle ``vehicle_index`` of a run seeded ``seed``."""
    integer('realism.seed', seed, 0)
    integer('vehicle_index', vehicle_index, 0)
    if model not in MODEL_IDS:
        raise ValueError(f'model = {model!r}: must be one of {", ".join(MODEL_IDS)}')
    return np.random.Generator(np.random.PCG64(
        np.random.SeedSequence([seed, vehicle_index, MODEL_IDS[model]])))


def model_generators(seed: int, vehicle_indices: Sequence[int],
                     model: str) -> list[np.random.Generator]:
    """Return one generator per vehicle (the batched form of :func:`model_generator`)."""
    return [model_generator(seed, k, model) for k in vehicle_indices]
