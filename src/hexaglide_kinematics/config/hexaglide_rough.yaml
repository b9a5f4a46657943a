# Thesis Table 3-2 mass set (the rough Adams model of Chapter 3), on the Table 2-2 geometry of hexaglide.yaml.
# Everything not given here comes from the base file.
base: hexaglide.yaml
name: hexaglide_rough
mass_set: rough
masses:
  sliders: [8.0, 8.0, 8.0, 8.0, 8.0, 8.0]
  legs:
    # Table 3-2 prints m_l2 = m_l4 = 1.96 and m_l3 = m_l5 = 1.74 but pairs the inertias 2&5, 3&4. The mechanism is
    # mirror-symmetric (chains 1-6, 2-5, 3-4), so the masses are paired the same way as the inertias here.
    mass: [1.69, 1.96, 1.74, 1.74, 1.96, 1.69]
    inertia_com:
      - [0.22, 0.22, 3.3e-4]
      - [0.33, 0.33, 3.8e-4]
      - [0.23, 0.23, 3.4e-4]
      - [0.23, 0.23, 3.4e-4]
      - [0.33, 0.33, 3.8e-4]
      - [0.22, 0.22, 3.3e-4]
    com_fraction: [0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
  platform:
    mass: 35.0
    inertia_com: [[0.89, 0, 0], [0, 1.57, 0], [0, 0, 2.43]]
    com_offset_from_tcp: [0.1446, 0.0, -0.2314]   # same ASSUMPTION as hexaglide.yaml
  payload: []                                    # the rough model carries no prototype
