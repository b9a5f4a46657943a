# Catalogue entry for the actuator check of the design study (docs/design_study.md, "Actuator check").
# Every number carries `source`:
#   datasheet   - copied from the manufacturer's datasheet (document named in `ref`)
#   placeholder - NOT verified against a datasheet in this repository: an order-of-magnitude value for the
#                 size class, to be replaced from the current Festo datasheet before a purchase decision.
# Axis frame: x along the rail (= base x), y across (= base y), z normal to the mounting surface (= base z,
# axis mounted flat, carriage on top). Forces/moments are the loads the carriage may carry, dynamic values.
actuator:
  name: "Festo EGC-80-TB-KF (toothed belt axis, recirculating ball bearing guide)"
  ref: "Festo catalogue 'Toothed belt axes EGC-TB-KF' - values below NOT checked against it (no datasheet copy here)"
  stroke:           {value: 2.0,    unit: m,      source: placeholder, note: "nominal stroke as ordered (catalogue max ~8.5 m)"}
  max_speed:        {value: 5.0,    unit: m/s,    source: placeholder}
  max_acceleration: {value: 50.0,   unit: m/s^2,  source: placeholder}
  max_feed_force:   {value: 450.0,  unit: N,      source: placeholder, note: "Fx, belt feed force"}
  max_force_y:      {value: 1850.0, unit: N,      source: placeholder}
  max_force_z:      {value: 1850.0, unit: N,      source: placeholder}
  max_moment_x:     {value: 40.0,   unit: N m,    source: placeholder}
  max_moment_y:     {value: 120.0,  unit: N m,    source: placeholder}
  max_moment_z:     {value: 120.0,  unit: N m,    source: placeholder}
  feed_constant:    {value: 0.090,  unit: m/rev,  source: placeholder, note: "EGC-80-TB; a Festo CMMP manual quotes a real feed constant of 90.2 mm/rev"}
  combined_load: true    # also check Festo's comparison value |Fy|/Fy,max + |Fz|/Fz,max + |Mx|/Mx,max + |My|/My,max + |Mz|/Mz,max <= 1
