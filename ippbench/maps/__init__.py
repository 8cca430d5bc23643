"""Map beliefs F̂_t: Gaussian grid maps (``kf``, ``gp``) and categorical occupancy maps.

Every belief and every look-ahead view offers the same read-only interface:
``uncertainty(measure)``, ``interest_probability()`` and ``simulate(sites, rng)``, which
returns a new view and never mutates the belief it came from. Only the live belief has
``update(measurement)``.
"""

from ippbench.maps.categorical import CategoricalBelief, CategoricalView
from ippbench.maps.gaussian import GaussianView, GPBelief, KalmanBelief, matern32

__all__ = ["CategoricalBelief", "CategoricalView", "GPBelief", "GaussianView", "KalmanBelief",
           "matern32"]
