# Extra parameters for the nodes of sim.launch.py / rig.launch.py (argument params_file). Every node reads its own
# config/*.yaml section by itself; put overrides here with wildcard node names, e.g.
#   /**/controller:
#     ros__parameters:
#       feedforward: merlet
/**:
  ros__parameters: {}
