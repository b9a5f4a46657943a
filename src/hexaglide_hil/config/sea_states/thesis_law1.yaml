# Thesis Table 2-3 motion law 1: x = 0.5 sin(2 pi 0.7 t) about the home pose (ramp 2 s in and out).
source: motion_law
duration: 60.0
ramp_time: 2.0
motion_law: {name: law1, frequency: 0.7, amplitude: 0.0}
