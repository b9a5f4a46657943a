# Catalogue entry for the actuator check (see festo_egc_80_tb_kf.yaml for the meaning of `source`).
actuator:
  name: "Festo EGC-120-TB-KF (toothed belt axis, recirculating ball bearing guide)"
  ref: "Festo catalogue 'Toothed belt axes EGC-TB-KF' - values below NOT checked against it (no datasheet copy here)"
  stroke:           {value: 2.0,    unit: m,      source: placeholder, note: "nominal stroke as ordered"}
  max_speed:        {value: 5.0,    unit: m/s,    source: placeholder}
  max_acceleration: {value: 50.0,   unit: m/s^2,  source: placeholder}
  max_feed_force:   {value: 1000.0, unit: N,      source: placeholder, note: "Fx, belt feed force"}
  max_force_y:      {value: 3650.0, unit: N,      source: placeholder}
  max_force_z:      {value: 3650.0, unit: N,      source: placeholder}
  max_moment_x:     {value: 140.0,  unit: N m,    source: placeholder}
  max_moment_y:     {value: 330.0,  unit: N m,    source: placeholder}
  max_moment_z:     {value: 330.0,  unit: N m,    source: placeholder}
  feed_constant:    {value: 0.125,  unit: m/rev,  source: placeholder}
  combined_load: true
