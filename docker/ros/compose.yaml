# One service per node, so the controller-to-actuator link crosses containers, plus a recorder.
#   docker compose -f docker/ros/compose.yaml up --build
#   docker compose -f docker/ros/compose.yaml exec actuator_channel ros2 param set /actuator_channel fault.u.loe 0.5
#   docker compose -f docker/ros/compose.yaml exec actuator_channel ros2 param set /actuator_channel fault.u.start 0.0
#   ros2 bag info docker/bags/run_<UTC time>   (a fresh bag per up, in docker/bags on the host)
x-node: &node
  build:
    context: ../..
    dockerfile: docker/ros/Dockerfile
  image: auv-ftc-ros:latest
  environment:
    ROS_DOMAIN_ID: "42"
    # shared memory does not cross containers; UDP does
    FASTDDS_BUILTIN_TRANSPORTS: UDPv4
  networks: [dds]

services:
  plant:
    <<: *node
    command: >-
      ros2 run auv_plant_sim plant --ros-args
      --params-file /ws/install/auv_ftc_ros/share/auv_ftc_ros/config/paper.yaml
      -p use_sim_time:=true -p autostart:=true -p mode:=realtime

  reference:
    <<: *node
    command: >-
      ros2 run auv_ftc_ros reference --ros-args
      --params-file /ws/install/auv_ftc_ros/share/auv_ftc_ros/config/paper.yaml
      -p use_sim_time:=true

  actuator_channel:
    <<: *node
    command: >-
      ros2 run auv_ftc_ros actuator_channel --ros-args
      --params-file /ws/install/auv_ftc_ros/share/auv_ftc_ros/config/paper.yaml
      -p use_sim_time:=true

  controller:
    <<: *node
    command: >-
      ros2 run auv_ftc_ros controller --ros-args
      --params-file /ws/install/auv_ftc_ros/share/auv_ftc_ros/config/paper.yaml
      -p use_sim_time:=true

  recorder:
    <<: *node
    # a fresh bag per `compose up` (rosbag2 refuses an existing output directory)
    command: >-
      bash -c 'exec ros2 bag record --all --storage mcap --output /bags/run_$$(date -u +%Y%m%dT%H%M%SZ)'
    volumes:
      - ../bags:/bags

  # the live view, on request: docker compose -f docker/ros/compose.yaml --profile foxglove up
  # (binds all addresses inside its container; published on this host's loopback only)
  foxglove:
    <<: *node
    profiles: [foxglove]
    command: ros2 run auv_ftc_ros foxglove --ros-args -p host:=0.0.0.0 -p port:=8765
    ports:
      - "127.0.0.1:8765:8765"

networks:
  dds: {}
