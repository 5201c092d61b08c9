# auv-ftc on the official ROS 2 Jazzy image: the three packages built with colcon.
#   docker build -f docker/ros/Dockerfile -t auv-ftc-ros .    (from the repository root)
# For users with ROS (the ros2 CLI, colcon). Not built here: ros:jazzy is on Docker Hub, which
# the project's CI machine cannot reach; the tested image is docker/Dockerfile (pip route).
FROM ros:jazzy-ros-base-noble

SHELL ["/bin/bash", "-o", "pipefail", "-c"]

# Python dependencies of the packages (package.xml exec_depend), from Ubuntu's archive
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      python3-numpy \
      python3-yaml \
      python3-matplotlib \
      ros-jazzy-rosbag2-storage-mcap \
 && rm -rf /var/lib/apt/lists/*
# the live view's server (the foxglove node); not in Ubuntu's archive
RUN pip3 install --no-cache-dir --break-system-packages foxglove-sdk==0.30.3

WORKDIR /ws
COPY src /ws/src
RUN source /opt/ros/jazzy/setup.bash \
 && colcon build --base-paths src --event-handlers console_direct+

COPY docker/ros/entrypoint.sh /entrypoint.sh
# `docker compose exec SERVICE ros2 ...` does not run the entrypoint: a ros2 on the default PATH
# (/usr/local/bin comes first) that sources the environment and runs the real one, and
# `ros-env CMD ...` for any other command (python3, colcon, ...)
RUN ln -s /entrypoint.sh /usr/local/bin/ros-env \
 && printf '#!/bin/bash\nexec /entrypoint.sh /opt/ros/jazzy/bin/ros2 "$@"\n' > /usr/local/bin/ros2 \
 && chmod +x /usr/local/bin/ros2
ENV ROS_DOMAIN_ID=42 \
    FASTDDS_BUILTIN_TRANSPORTS=UDPv4 \
    ROS_DISTRO=jazzy
ENTRYPOINT ["/entrypoint.sh"]
CMD ["ros2", "launch", "auv_ftc_ros", "sil.launch.py"]
