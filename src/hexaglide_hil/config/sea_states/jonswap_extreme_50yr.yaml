# An extreme sea (Hs 15 m, Tp 17 s, gamma from the IEC rule) on the illustrative spar RAOs at 1:75 (model Tp 1.96 s).
source: jonswap
duration: 300.0
ramp_time: 10.0
scale: 75.0
rao: raos/spar_oc3_illustrative.yaml
reference_point_offset: [0.0, 0.0, 10.0]
jonswap: {hs: 15.0, tp: 17.0, gamma: 0.0, seed: 7, depth: 320.0}
