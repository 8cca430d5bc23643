# The paper's unified, map-agnostic formulation (eqs. 3-6).
name: ours
