# The node graph in containers, one per node, on the pip image (docker/Dockerfile): the
# controller-to-actuator link crosses containers over UDP. The launcher container supervises
# the run (auv-ftc sil --external all: waits for the four nodes, starts the plant, watches it to
# the end) and hosts the recorder, whose bag and run record land on the host.
#   docker build -f docker/Dockerfile -t auv-ftc .                      (from the repository root)
#   docker compose -f docker/compose.yaml up --exit-code-from launcher   (or docker-compose 1.29)
#   AUV_FTC_RUN="--scenario paper --duration 60" AUV_FTC_MODE=realtime docker compose ... up
#   docker compose -f docker/compose.yaml exec actuator_channel \
#       auv-ftc param set /actuator_channel fault.u.loe 0.5           (a live fault, from outside)
#   auv-ftc analyze docker/runs/run_<UTC time>/bag --out an   (a fresh run directory per up)
# Traffic stays between these containers: the network is internal (no route out), where
# multicast discovery finds nothing, so discovery uses static peers (ROS_STATIC_PEERS, Jazzy's
# unicast discovery). The peers are fixed addresses, not names: a participant whose peer name
# does not resolve (a container not up yet, or gone) cannot start at all. AUV_FTC_NET picks
# another /24 when 10.231.7.0/24 is taken on this host; dynamic addresses (`run`, `exec`) come
# from its upper half.
x-graph: &graph
  image: ${AUV_FTC_IMAGE:-auv-ftc:latest}
  environment:
    ROS_DOMAIN_ID: ${ROS_DOMAIN_ID:-42}
    ROS_AUTOMATIC_DISCOVERY_RANGE: SUBNET
    # plant, reference, actuator_channel, controller, launcher
    ROS_STATIC_PEERS: ${AUV_FTC_NET:-10.231.7}.10;${AUV_FTC_NET:-10.231.7}.11;${AUV_FTC_NET:-10.231.7}.12;${AUV_FTC_NET:-10.231.7}.13;${AUV_FTC_NET:-10.231.7}.14
    FASTDDS_BUILTIN_TRANSPORTS: UDPv4  # shared memory does not cross containers
    # OpenBLAS's choice of kernels, as on the host where it is set (a host may force one): its
    # dot products differ in the last bits between kernels, and a graph of containers equals
    # `auv-ftc sim` on the host bit for bit only with the same ones. Unset here if unset there
    OPENBLAS_CORETYPE:
    OPENBLAS_NUM_THREADS:
  init: true  # signals reach the node; no zombie is left behind
  # what a node of --mode realtime asks for (SCHED_FIFO, mlockall: docs/performance.md); a
  # lock-step node asks for nothing, so the grants change nothing there. The capabilities, not
  # raised rlimits: an engine that may not raise RLIMIT_RTPRIO cannot start such a container
  cap_add: [SYS_NICE, IPC_LOCK]
  # and, on a cgroup-v1 kernel with RT group scheduling (CONFIG_RT_GROUP_SCHED), a budget of
  # real-time CPU time per second: a container's is 0 there, so SCHED_FIFO is refused (EPERM)
  # whatever its capabilities. 0 (the default) leaves the engine's; in real time set e.g.
  # AUV_FTC_RT_RUNTIME=150ms (per second, each of the five: the daemon needs --cpu-rt-runtime
  # of at least their sum, docs/docker.md)
  cpu_rt_runtime: ${AUV_FTC_RT_RUNTIME:-0us}

services:
  plant:
    <<: *graph
    networks:
      dds:
        ipv4_address: "${AUV_FTC_NET:-10.231.7}.10"
    command: node plant ${AUV_FTC_RUN:---scenario paper} --mode ${AUV_FTC_MODE:-lockstep}
  reference:
    <<: *graph
    networks:
      dds:
        ipv4_address: "${AUV_FTC_NET:-10.231.7}.11"
    command: node reference ${AUV_FTC_RUN:---scenario paper} --mode ${AUV_FTC_MODE:-lockstep}
  actuator_channel:
    <<: *graph
    networks:
      dds:
        ipv4_address: "${AUV_FTC_NET:-10.231.7}.12"
    command: node actuator_channel ${AUV_FTC_RUN:---scenario paper} --mode ${AUV_FTC_MODE:-lockstep}
  controller:
    <<: *graph
    networks:
      dds:
        ipv4_address: "${AUV_FTC_NET:-10.231.7}.13"
    command: node controller ${AUV_FTC_RUN:---scenario paper} --mode ${AUV_FTC_MODE:-lockstep}
  launcher:
    <<: *graph
    networks:
      dds:
        ipv4_address: "${AUV_FTC_NET:-10.231.7}.14"
    # a fresh run directory (bag, metrics.json, timeseries.npz, logs) per `up`
    command: >-
      sh -c 'exec auv-ftc sil ${AUV_FTC_RUN:---scenario paper} --mode ${AUV_FTC_MODE:-lockstep}
      --external all --no-figures --out /runs/run_$$(date -u +%Y%m%dT%H%M%SZ)'
    volumes:
      - ${AUV_FTC_RUNS:-./runs}:/runs

  # one-off commands on the graph's network (an address from the dynamic range), e.g.
  #   docker compose -f docker/compose.yaml run --rm tools auv-ftc param list /actuator_channel
  tools:
    <<: *graph
    profiles: [tools]
    networks: [dds]
    command: auv-ftc --help

  # the live view, on request: docker compose -f docker/compose.yaml --profile foxglove up
  # (on a second, non-internal network so its port can be published: on this host's loopback)
  foxglove:
    <<: *graph
    profiles: [foxglove]
    networks: [dds, view]
    command: foxglove --ros-args -p host:=0.0.0.0 -p port:=8765
    ports:
      - "127.0.0.1:8765:8765"

networks:
  dds:
    internal: true
    ipam:
      config:
        - subnet: ${AUV_FTC_NET:-10.231.7}.0/24
          ip_range: ${AUV_FTC_NET:-10.231.7}.128/25
  view: {}
