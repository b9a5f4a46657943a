# CSV playback of config/sea_states/example_motion.csv (model scale, angles in degrees), 2 s ramps in and out.
source: csv
ramp_time: 2.0
csv: {file: sea_states/example_motion.csv, angle_unit: deg, smoothing_window: 0.1, scale: 1.0}
