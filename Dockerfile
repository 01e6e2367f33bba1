# mograph service image: build stage compiles with Debian bookworm's packages, the
# runtime stage carries only the shared libraries and the `mograph` binary.
#   podman build --isolation=chroot --pull=never -t mograph .
#   (no registry here: ../shared/tools/local-base-image.sh imports debian:bookworm)
# Run the service:   mograph serve --host 0.0.0.0 --port 8080 --data-dir /data
# Batch jobs:        mograph build --bvh /clips --out /data/g.graph ; mograph synth ...
FROM debian:bookworm AS build
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update \
 && apt-get install -y --no-install-recommends build-essential cmake ninja-build pkg-config \
      libeigen3-dev libboost-graph-dev libflann-dev liblz4-dev nlohmann-json3-dev libcpp-httplib-dev \
      libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev libpng-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY CMakeLists.txt ./
COPY core core
COPY graph graph
COPY api api
COPY server server
COPY tools tools
COPY clients clients
COPY tests tests
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DMOGRAPH_BUILD_TESTS=OFF \
 && ninja -C /build mograph \
 && install -m 0755 /build/tools/mograph /usr/local/bin/mograph

FROM debian:bookworm
ENV DEBIAN_FRONTEND=noninteractive
RUN apt-get update \
 && apt-get install -y --no-install-recommends libboost-graph1.74.0 libflann1.9 liblz4-1 libcpp-httplib0.11 libpng16-16 \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --create-home --home-dir /home/mograph mograph \
 && mkdir -p /data && chown mograph /data
COPY --from=build /usr/local/bin/mograph /usr/local/bin/mograph
USER mograph
VOLUME /data
EXPOSE 8080
ENTRYPOINT ["mograph"]
CMD ["serve", "--host", "0.0.0.0", "--port", "8080", "--data-dir", "/data"]
