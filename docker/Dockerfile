# auv-ftc without a ROS install: the pinned PyPI route (the ros-jazzy-* wheels: real rclpy with
# Fast DDS), the three packages installed, `auv-ftc` and every node on the PATH.
#   docker build -f docker/Dockerfile -t auv-ftc .                     (from the repository root)
#   docker build --build-arg BASE=auv-ftc-base:bookworm -f docker/Dockerfile -t auv-ftc .
#                       (no registry reachable: a base built locally, `make docker-base`)
# Runtime packages only (no test or lint tools); their versions come from constraints.txt, the
# same pins as `make setup`. Behind a proxy that re-signs HTTPS, put its CA certificates (*.crt)
# into docker/ca-certificates/ before building (docker/ca-certificates/README.md).
ARG BASE=python:3.11-slim-bookworm
FROM ${BASE}

COPY docker/ca-certificates/ /usr/local/share/ca-certificates/extra/
RUN update-ca-certificates
ENV PIP_CERT=/etc/ssl/certs/ca-certificates.crt \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_NO_CACHE_DIR=1

COPY requirements.txt constraints.txt /opt/auv-ftc-pins/
RUN python3 -m venv /opt/auv-ftc \
 && /opt/auv-ftc/bin/pip install --quiet -c /opt/auv-ftc-pins/constraints.txt \
      "ros-jazzy-rclpy[fastrtps]" ros-jazzy-common-interfaces numpy PyYAML matplotlib \
      rosbags mcap mcap-ros2-support foxglove-sdk setuptools wheel

COPY src /opt/auv-ftc-src
RUN /opt/auv-ftc/bin/pip install --quiet --no-deps --no-build-isolation \
      /opt/auv-ftc-src/auv_msgs_py /opt/auv-ftc-src/auv_plant_sim /opt/auv-ftc-src/auv_ftc_ros \
 && rm -rf /opt/auv-ftc-src

COPY docker/entrypoint.sh /entrypoint.sh
ENV PATH=/opt/auv-ftc/bin:$PATH \
    MPLBACKEND=Agg \
    FASTDDS_BUILTIN_TRANSPORTS=UDPv4
WORKDIR /runs
ENTRYPOINT ["/entrypoint.sh"]
CMD ["auv-ftc", "--help"]
