# Real terrain: the Jacksboro fault digital elevation model that ships with matplotlib
# (mpl-data/sample_data/jacksboro_fault_dem.npz, 344x403 cells, a USGS DEM; matplotlib's
# licence). Elevation is min-max normalised to [0, 1] (high ground is "interesting" above
# f_th), the central square is cropped and resampled to the 32x32 map grid. Every mission
# uses the same terrain; starts, hyperparameters (Varying) and sensor noise differ.
defaults:
  - continuous
  - _self_
name: dem_jacksboro
terrain:
  source: raster
  path: "mpl-data:sample_data/jacksboro_fault_dem.npz"
  npz_key: elevation
