# Real terrain: the Jacksboro fault digital elevation model that ships with matplotlib
# (mpl-data/sample_data/jacksboro_fault_dem.npz, 344x403 pixels, a USGS DEM; matplotlib's
# licence). Elevation (int16 metres, 236-1076 m, no no-data) is min-max normalised to [0, 1]
# over the whole raster, so high ground above f_th is "interesting" and f_th means the same
# elevation in every mission.
#
# Scale: a SCALED TERRAIN MODEL, not the real ground. The DEM's pixels are 3 arc-seconds
# (dx = dy = 0.000833 deg), about 93 m north-south and 75 m east-west at 36.6 deg N; a 50 m
# mission window of the real DEM would be a fraction of one pixel. We fly it as if each pixel
# were 0.5 m (cell_size_m), i.e. a model at about 1:150 (east-west) to 1:185 (north-south),
# ~1:170; the real pixels are not square, so the model is also stretched ~1.24x east-west.
# Why 0.5 m: a 50 m window is then 100x100 real pixels (about 7.5 km x 9.3 km of real relief),
# every 1.56 m map cell is interpolated from ~3 real pixels (ground truth is always sampled
# from data, never upsampled into invented smoothness), and the raster holds 245 x 304
# window positions, so N missions are N different terrains.
defaults:
  - continuous
  - _self_
name: dem_jacksboro
terrain:
  source: raster
  path: "mpl-data:sample_data/jacksboro_fault_dem.npz"
  npz_key: elevation
  cell_size_m: 0.5
  augment: false
# Map prior from the field distribution (as for the synthetic fields): the mean and variance
# of the normalised elevation pooled over 300 random windows (root seed 1000) are 0.363 and
# 0.0428. The correlation length of a window (a fitted Matérn-3/2 l ~ 0.13 of its side) is
# shorter than the Static l_GP = 0.35, which the protocol fixes: the map is over-smooth here,
# a real-terrain mismatch the benchmark keeps rather than hides.
prior_mean: 0.363
signal_var: 0.0428
