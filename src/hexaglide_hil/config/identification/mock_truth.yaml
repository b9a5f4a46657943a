# The mock plant's "true" payload for the identification proof on the mock (docs/identification.md): the robot
# config with the payload replaced, given to the mock drives ONLY (session_identification.yaml passes it as the
# mock's `mock.robot_config`); the controller keeps config/hexaglide.yaml. Relative to the config's payload
# (Table 4-5 tower + rotor: 10 kg, COM [-0.03, 0, 1.105] m, principal moments about the COM 0.7717, 3.9785,
# 4.7156 kg m^2): mass +20 %, COM shifted 30 mm (+24 mm x, +18 mm y), principal moments x1.25, x0.75, x0.75 on
# the same principal axes (the config's payload is thin, near its triangle inequality: these are the +-25 %
# combinations that stay physically consistent).
base: hexaglide.yaml
masses:
  payload:
    - name: identification_truth
      shape: custom
      mass: 12.0
      center: [-0.006, 0.018, 1.105]
      inertia_com:                     # about the COM, platform axes [kg m^2]; principal 0.96457, 2.98384, 3.53667
        - [3.531386, 0.0, 0.116413]
        - [0.0, 2.983844, 0.0]
        - [0.116413, 0.0, 0.969848]
