# diagnostic_aggregator analyzers for the Hexaglide (apt Jazzy: ros-jazzy-diagnostic-aggregator):
#   ros2 run diagnostic_aggregator aggregator_node --ros-args --params-file config/diagnostic_aggregator.yaml
# Every status of the suite is named "<node>: <task>" (docs/ros_interfaces.md, "Diagnostics"); one analyzer per
# subsystem groups them by that prefix. tests/test_diagnostics_conventions.py checks that every status name the
# nodes publish falls into exactly one group.
analyzers:
  ros__parameters:
    path: Hexaglide
    controller:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Controller
      startswith: ['controller: ']
    drives:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Drives
      startswith: ['canopen_driver: ']
    mock:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Mock drives
      startswith: ['mock_drives: ']
    setpoints:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Setpoints
      startswith: ['sea_state: ', 'sea_model: ', 'ik_solver: ']
    recording:
      type: diagnostic_aggregator/GenericAnalyzer
      path: Recording
      startswith: ['recorder: ']
