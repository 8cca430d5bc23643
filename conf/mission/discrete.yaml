# Discrete feature (K = 3 semantic classes) mapped with a categorical occupancy grid.
name: discrete
feature: discrete
side_m: 50.0
grid_size: 32
lattice_spacing_m: 5.0
move_radius_steps: 2.0
budget_s: 100.0
v_max: 2.0
a_max: 2.0
map: categorical
n_classes: 3
sensor:
  kind: camera
  altitude_m: 10.0
  fov_deg: 60.0
  flip_prob: null  # null: interpolated from altitude (0.01/0.27/0.38 at 5/10/15 m)
terrain:
  source: synthetic
  alpha_min: 2.5
  alpha_max: 5.0
