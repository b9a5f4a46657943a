"""Simulated HIL session: CAN hub (127.0.0.1), mock drives, controller (homes and arms itself), sea_state, recorder.

    ros2 launch hexaglide_hil sim.launch.py [use_mock:=true] [can_interface:=remote] [record:=true]
                                            [namespace:=hexaglide] [params_file:=my_params.yaml]

The PyPI path has no ros2 launch: ``hil_session`` starts the same processes (in a private network namespace).
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from common import description  # noqa: E402


def generate_launch_description():
    return description(rig=False)
