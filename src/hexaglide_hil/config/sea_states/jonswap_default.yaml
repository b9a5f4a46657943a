# Embedded default sea state of the sea_state node: a severe operational JONSWAP sea (Hs 6 m, Tp 10 s, IEC default
# gamma 2.87) on the illustrative OC3-like spar RAOs at 1:75 (model Tp 1.15 s). Uses ~2-3 % of the slider limits.
source: jonswap
duration: 600.0
ramp_time: 5.0
scale: 75.0
rao: raos/spar_oc3_illustrative.yaml
reference_point_offset: [0.0, 0.0, 10.0]
jonswap: {hs: 6.0, tp: 10.0, gamma: 0.0, seed: 1, depth: 320.0}
