# rosdep source for the Python dependencies rosdistro has no key for (the versions the project tests with are in
# requirements.lock). Add it once per machine (README, "System ROS 2 Jazzy"):
#   echo "yaml file://$PWD/rosdep/hexaglide.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-hexaglide.list
#   rosdep update && rosdep install --from-paths src --ignore-src -y
python3-ruckig-pip:
  debian:
    pip:
      packages: [ruckig]
  ubuntu:
    pip:
      packages: [ruckig]
python3-mcap-pip:
  debian:
    pip:
      packages: [mcap]
  ubuntu:
    pip:
      packages: [mcap]
python3-can-remote-pip:
  debian:
    pip:
      packages: [python-can-remote]
  ubuntu:
    pip:
      packages: [python-can-remote]
python3-zstandard:
  debian: [python3-zstandard]
  ubuntu: [python3-zstandard]
python3-numba:
  debian: [python3-numba]
  ubuntu: [python3-numba]
