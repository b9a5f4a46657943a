"""The real rig: the controller on SocketCAN can0, no mock drives, no hub; sea_state waits for ~/start.

    sudo ip link set can0 type can bitrate 1000000 && sudo ip link set can0 up
    ros2 launch hexaglide_hil rig.launch.py [can_channel:=can0] [record:=false] [namespace:=hexaglide]
                                            [params_file:=my_params.yaml]
    ros2 service call /hexaglide/controller/home std_srvs/srv/Trigger
    ros2 service call /hexaglide/controller/arm std_srvs/srv/Trigger
    ros2 service call /hexaglide/sea_state/start std_srvs/srv/Trigger

The PyPI path has no ros2 launch: ``hil_session --rig --can-channel can0`` does the same.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))
from common import description  # noqa: E402


def generate_launch_description():
    return description(rig=True)
