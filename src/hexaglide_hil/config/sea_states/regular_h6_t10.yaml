# Regular wave H 6 m, T 10 s full scale (model 1.155 s at 1:75) on the illustrative spar RAOs.
source: regular
duration: 120.0
ramp_time: 5.0
scale: 75.0
rao: raos/spar_oc3_illustrative.yaml
reference_point_offset: [0.0, 0.0, 10.0]
regular: {height: 6.0, period: 10.0, phase: 0.0, depth: 320.0}
