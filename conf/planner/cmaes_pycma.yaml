# CMA-ES on the cma package, the engine of cmaes versions 1-2, as a named variant: the same
# search space, start, population, iterations and step size as the default (vectorised)
# engine, with cma's own step-size control. Its rows carry the label below, so tables keep
# it apart from the default cmaes; the measured difference is in docs/scaling.md.
defaults:
  - cmaes
  - _self_

label: cmaes-pycma
params:
  engine: pycma
