"""Mission definitions: terrain generators, raster terrains, the continuous and discrete
mission builders and the Static / Varying protocols."""

from ippbench.missions.builders import build_mission
from ippbench.missions.protocols import ProtocolConfig, sample_hyperparameters

__all__ = ["ProtocolConfig", "build_mission", "sample_hyperparameters"]
