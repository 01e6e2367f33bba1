# mograph service image: build stage compiles with Debian bookworm's packages, the
# runtime stage carries only the shared libraries the binary links and `mograph` itself.
#   podman build --isolation=chroot --pull=never -t mograph .
#   (no registry here: ../shared/tools/local-base-image.sh imports debian:bookworm)
# Run the service:   podman run -e MOGRAPH_TOKEN="$(openssl rand -hex 16)" -p 8080:8080 -v mograph-data:/data mograph
#                    (writes then need 'Authorization: Bearer <token>'; the token may also come from a
#                    mounted file: ... mograph serve --host 0.0.0.0 --token-file /run/secrets/mograph_token ...).
#                    Without a token the default command refuses to start on 0.0.0.0 and says so;
#                    add --allow-unauthenticated (after the image name: the whole command) only on a
#                    trusted network. The web page is embedded: open http://HOST:8080/.
# Batch jobs:        mograph generate --out /data/clips ; mograph build --bvh /data/clips --out /data/g.graph ;
#                    mograph synth --graph /data/g.graph --path path.json --out /data/walk.bvh
# README.md "Container" lists the exact commands that were verified.
FROM debian:bookworm AS build
ENV DEBIAN_FRONTEND=noninteractive
# Only what `mograph` needs (tests and benchmarks are not built here).
RUN apt-get update \
 && apt-get install -y --no-install-recommends build-essential cmake ninja-build pkg-config \
      libeigen3-dev libboost-graph-dev libflann-dev liblz4-dev nlohmann-json3-dev libcpp-httplib-dev \
      libcli11-dev libpng-dev libtbb-dev libfmt-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY CMakeLists.txt ./
COPY core core
COPY graph graph
COPY api api
COPY server server
COPY tools tools
# clients/web/index.html is embedded into the binary (server/embed_file.cmake).
COPY clients/web/index.html clients/web/index.html
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DMOGRAPH_BUILD_TESTS=OFF \
 && ninja -C /build mograph \
 && install -m 0755 /build/tools/mograph /usr/local/bin/mograph

# The web page's browser test (clients/web/e2e), not part of the service image (only built
# when asked for): Debian's chromium, Node.js 18 and npm, playwright-core from the committed
# lock (1.61.1, the newest that runs on Node.js 18; never `npx playwright install`).
#   podman build --isolation=chroot --pull=never --target e2e -t mograph-e2e . && podman run --rm mograph-e2e
# Where `podman run` is refused (this sandbox), with buildah:
#   c=$(buildah from --pull-never mograph-e2e); buildah run --isolation chroot "$c" -- \
#     node synthesize.mjs --mograph /usr/local/bin/mograph --screenshot /tmp/mograph-e2e.png; buildah rm "$c"
FROM build AS e2e
RUN apt-get update \
 && apt-get install -y --no-install-recommends chromium nodejs npm \
 && rm -rf /var/lib/apt/lists/*
COPY clients/web/e2e clients/web/e2e
WORKDIR /src/clients/web/e2e
# A network whose proxy re-signs TLS needs its CA bundle for npm: pass it as a build secret,
#   podman build ... --secret id=ca_bundle,src=/etc/ssl/certs/ca-certificates.crt --target e2e .
# (nothing of it stays in the image; without the secret npm uses the image's own CAs).
RUN --mount=type=secret,id=ca_bundle \
    if [ -s /run/secrets/ca_bundle ]; then export NODE_EXTRA_CA_CERTS=/run/secrets/ca_bundle; fi \
 && npm ci --no-audit --no-fund --loglevel=error
CMD ["node", "synthesize.mjs", "--mograph", "/usr/local/bin/mograph", "--screenshot", "/tmp/mograph-e2e.png"]

FROM debian:bookworm
ENV DEBIAN_FRONTEND=noninteractive
# Boost.Graph, Eigen and FLANN are used header-only; the binary links lz4, libpng, oneTBB, fmt and
# cpp-httplib (which brings OpenSSL, zlib, brotli). The ldd check below fails the build
# when a library is missing.
RUN apt-get update \
 && apt-get install -y --no-install-recommends liblz4-1 libcpp-httplib0.11 libpng16-16 libtbb12 libfmt9 \
 && rm -rf /var/lib/apt/lists/* \
 && groupadd --system --gid 10001 mograph \
 && useradd --system --uid 10001 --gid 10001 --create-home --home-dir /home/mograph mograph \
 && mkdir -p /data && chown mograph /data
COPY --from=build /usr/local/bin/mograph /usr/local/bin/mograph
RUN if ldd /usr/local/bin/mograph | grep 'not found'; then exit 1; fi \
 && mograph --help >/dev/null
USER mograph
WORKDIR /home/mograph
VOLUME /data
EXPOSE 8080
ENTRYPOINT ["mograph"]
# Needs MOGRAPH_TOKEN (or --token-file): see the top of this file.
CMD ["serve", "--host", "0.0.0.0", "--port", "8080", "--data-dir", "/data"]
