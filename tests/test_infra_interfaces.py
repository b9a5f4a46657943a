"""The vendored interface packages (src/vendor/*, built by scripts/setup.sh when the system lacks them) are the
upstream types: tf2_msgs/msg/TFMessage has Jazzy's type hash (bags mix with everyone's), canopen_interfaces has
ros2_canopen's field names and types, and both serialize through rclpy."""
from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

import rosproc

CODE = r"""
import json, sys
from ament_index_python.packages import get_package_share_directory
out = {}
for pkg, kind, name in [("tf2_msgs", "msg", "TFMessage"), ("canopen_interfaces", "srv", "CORead"),
                        ("canopen_interfaces", "srv", "COWrite"), ("canopen_interfaces", "msg", "COData")]:
    share = get_package_share_directory(pkg)
    desc = json.load(open(f"{share}/{kind}/{name}.json"))
    out[f"{pkg}/{kind}/{name}"] = desc["type_hashes"][0]["hash_string"]
from tf2_msgs.msg import TFMessage
from geometry_msgs.msg import TransformStamped
from canopen_interfaces.srv import CORead, COWrite
from rclpy.serialization import serialize_message, deserialize_message
m = TFMessage(transforms=[TransformStamped(child_frame_id="a")])
assert deserialize_message(serialize_message(m), TFMessage).transforms[0].child_frame_id == "a"
out["CORead"] = [CORead.Request.get_fields_and_field_types(), CORead.Response.get_fields_and_field_types()]
out["COWrite"] = [COWrite.Request.get_fields_and_field_types(), COWrite.Response.get_fields_and_field_types()]
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def built():
    env = rosproc.ros_env(domain_id=1)
    out = subprocess.run([sys.executable, "-c", CODE], env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, f"{out.stderr}\n(run bash scripts/setup.sh: it builds src/vendor/* when needed)"
    return json.loads(out.stdout)


def test_tf_message_has_the_jazzy_type_hash(built):
    from rosbags.typesys import Stores, get_typestore

    jazzy = get_typestore(Stores.ROS2_JAZZY).hash_rihs01("tf2_msgs/msg/TFMessage")
    assert built["tf2_msgs/msg/TFMessage"] == jazzy
    assert jazzy == "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"


def test_canopen_interfaces_have_the_ros2_canopen_fields(built):
    req, resp = built["CORead"]
    assert req == {"index": "uint16", "subindex": "uint8"} and resp == {"success": "boolean", "data": "uint32"}
    req, resp = built["COWrite"]
    assert req == {"index": "uint16", "subindex": "uint8", "data": "uint32"} and resp == {"success": "boolean"}
    assert all(built[k].startswith("RIHS01_") for k in built if "/" in k)


def test_setup_builds_vendored_packages_only_when_missing():
    text = (rosproc.REPO / "scripts" / "setup.sh").read_text()
    assert "VENDORED_INTERFACES=(tf2_msgs canopen_interfaces)" in text
    for pkg in ("tf2_msgs", "canopen_interfaces"):
        assert (rosproc.REPO / "src" / "vendor" / pkg / "package.xml").is_file()
    # the build ran here (the PyPI path has neither package): installed into the workspace
    assert (rosproc.INSTALL / "tf2_msgs" / "share" / "tf2_msgs" / "msg" / "TFMessage.msg").is_file() or \
        os.environ.get("HEXAGLIDE_USE_SYSTEM_ROS") == "1"
