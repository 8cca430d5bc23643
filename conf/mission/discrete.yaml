# Discrete feature (K = 3 semantic classes) mapped with a categorical occupancy grid.
# Why these numbers: docs/calibration.md.
name: discrete
feature: discrete
side_m: 50.0
grid_size: 32
lattice_spacing_m: 5.0
move_radius_steps: 2.0
budget_s: 100.0
v_max: 5.0               # the same UAV as the continuous missions
a_max: 3.0
map: categorical
n_classes: 3
sensor:
  kind: camera
  spacing_m: 5.0         # one image per 5 m flown (57 % forward overlap of the 11.5 m footprint)
  altitude_m: 10.0
  fov_deg: 60.0
  flip_prob: null        # null: interpolated from altitude (0.01/0.27/0.38 at 5/10/15 m)
terrain:
  source: synthetic
  generator: spectral    # a GRF cut at random quantiles into K classes (the only one)
  alpha_min: 2.5
  alpha_max: 5.0
