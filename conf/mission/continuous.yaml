# Continuous feature (e.g. surface temperature) mapped with a grid Kalman filter.
name: continuous
feature: continuous
side_m: 50.0
grid_size: 32
lattice_spacing_m: 5.0
move_radius_steps: 2.0
budget_s: 100.0
v_max: 2.0
a_max: 2.0
map: kf            # kf | gp
signal_var: 1.0
prior_mean: 0.5
sensor:
  kind: point      # samples along the flown segment
  spacing_m: 1.5
  noise_std: 0.1
terrain:
  source: synthetic
  alpha_min: 2.5
  alpha_max: 5.0
