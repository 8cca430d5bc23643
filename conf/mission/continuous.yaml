# Continuous feature (e.g. surface temperature) mapped with a grid Kalman filter.
# Why these numbers: docs/calibration.md (derivation; checked by benchmarks/calibration.py).
name: continuous
feature: continuous
side_m: 50.0             # 50 m square, a 5 m waypoint lattice (the group's multi-UAV setup)
grid_size: 32
lattice_spacing_m: 5.0
move_radius_steps: 2.0
budget_s: 100.0          # the paper's B
v_max: 5.0               # UAV dynamics of Popović et al. 2020 (the paper's ref. for the
a_max: 3.0               #   camera/confusion setup): 5 m/s, 3 m/s²
map: kf                  # kf | gp
signal_var: 0.0833333    # 1/12: the variance of the gp fields' uniform marginals
prior_mean: 0.5          # their mean
sensor:
  kind: point            # samples along the flown segment
  spacing_m: 1.25        # a quarter of the lattice: ~one sample per 1.56 m cell, exact counts
  noise_std: 0.05        # 5 % of the [0, 1] range (the group's earlier sensor model)
terrain:
  source: synthetic
  generator: gp          # samples of the map's own prior (l = the mission's l_GP), Φ-mapped
  alpha_min: 2.5         # spectral generator only
  alpha_max: 5.0
