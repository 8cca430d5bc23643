# Table II of the paper: the learned policies against the online planners and coverage on
# real terrain (ippbench/data/catalogue.yaml). The paper's datasets (two surface-temperature
# orthomosaics near Bonn, Potsdam, RIT-18) are not distributed through a package registry; the
# stand-ins, in the paper's column order: two real continuous fields (a vegetation index and a
# DEM) and two real semantic maps (land cover with its vegetation classes of interest, a soil
# map with the river-bank soil). `ippbench reproduce table2` fetches the rasters it needs
# (`ippbench data fetch NAME`, checksummed); the RL policies are deployed without adaptation,
# as in the paper. Static mission hyperparameters (f_th = 0.4 on the normalised continuous
# fields; the discrete missions fix their interesting classes).
#   ippbench reproduce table2 [--quick]
title: "Table II: real terrain"
tables: [table2]
runs:
  - planner: rl_ours,rl_ours_residual
    formulation: ours
    mission: ndvi_raleigh,dem_jacksboro,landcover_raleigh,soil_meuse
    protocol: static
  - planner: rl_base_c
    formulation: prev
    mission: ndvi_raleigh,dem_jacksboro
    protocol: static
  - planner: rl_base_d
    formulation: prev
    mission: landcover_raleigh,soil_meuse
    protocol: static
  - planner: mcts,greedy,coverage
    formulation: prev
    mission: ndvi_raleigh,dem_jacksboro,landcover_raleigh,soil_meuse
    protocol: static
full: {seeds: [3, 4, 5], n_missions: 100}
quick: {seeds: [3], n_missions: 2}
