# Forklane's images, all from one Debian 12 base (docs/deployment.md):
#   --target runtime      forklane/forklane:local, every service binary (the
#                         default target); each container runs one of them
#   --target prometheus   forklane/prometheus:local, Debian's Prometheus with
#                         deploy/prometheus/prometheus.yml
# Build from the repository root:
#   docker build -f deploy/Dockerfile -t forklane/forklane:local .
#   docker build -f deploy/Dockerfile --target prometheus -t forklane/prometheus:local .
# BASE_IMAGE defaults to debian:bookworm-slim; where no registry can be
# reached, deploy/make-base-image.sh makes an image of that name from Debian's
# archive. No BuildKit feature is used, so the legacy builder (docker-compose
# 1.29's) builds it too. The prometheus stage comes first: the legacy builder
# builds every stage before its --target, and Prometheus needs no compiler.
ARG BASE_IMAGE=debian:bookworm-slim

FROM ${BASE_IMAGE} AS prometheus
# On every stage: tests/e2e/compose_test.sh prunes the untagged images that
# carry it (those that rebuilds replaced), and no others.
LABEL org.forklane.project=forklane
# policy-rc.d: the package's maintainer scripts must not start the daemon here.
RUN printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d && chmod 755 /usr/sbin/policy-rc.d \
 && apt-get update -qq \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends prometheus \
 && rm -rf /var/lib/apt/lists/* \
 && mkdir -p /prometheus && chown prometheus:prometheus /prometheus
COPY deploy/bin/forklane-http-check /usr/local/bin/
COPY deploy/prometheus/prometheus.yml /etc/forklane/prometheus.yml
RUN promtool check config /etc/forklane/prometheus.yml
USER prometheus
EXPOSE 9090
VOLUME ["/prometheus"]
HEALTHCHECK --interval=5s --timeout=3s --retries=10 \
  CMD ["forklane-http-check", "127.0.0.1", "9090", "/-/ready"]
ENTRYPOINT ["prometheus"]
CMD ["--config.file=/etc/forklane/prometheus.yml", "--storage.tsdb.path=/prometheus", \
     "--web.listen-address=0.0.0.0:9090", "--storage.tsdb.retention.time=15d"]

# Builder: Debian's -dev packages (one layer, cached while this list stays the
# same), then only the sources the service binaries need, built once without
# the tests and benchmarks.
FROM ${BASE_IMAGE} AS builder
LABEL org.forklane.project=forklane
RUN apt-get update -qq \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      g++ cmake ninja-build pkgconf \
      libabsl-dev nlohmann-json3-dev libeigen3-dev libsqlite3-dev \
      libgrpc++-dev protobuf-compiler-grpc libprotobuf-dev protobuf-compiler grpc-proto \
      libspdlog-dev prometheus-cpp-dev libcpp-httplib-dev golang-github-gogo-googleapis-dev \
 && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY CMakeLists.txt ./
COPY cmake/ cmake/
COPY core/ core/
COPY sim/ sim/
COPY proto/ proto/
COPY services/ services/
COPY forklift/ forklift/
COPY tools/ tools/
ARG JOBS=2
RUN cmake -S . -B /build -G Ninja -DCMAKE_BUILD_TYPE=Release -DFL_BUILD_TESTS=OFF -DFL_BUILD_BENCH=OFF \
 && cmake --build /build -j "${JOBS}" --target forklane-routing forklane-allocation \
      forklane-fleet-monitor forklane-gateway forklane-forklift forklanectl \
 && mkdir /out \
 && cd /build/bin \
 && cp forklane-routing forklane-allocation forklane-fleet-monitor forklane-gateway forklane-forklift \
      forklanectl /out/ \
 && strip /out/*

# Runtime: only the shared libraries the binaries link (the build fails below
# if one is missing), the binaries, the scenario files and the entry scripts.
FROM ${BASE_IMAGE} AS runtime
LABEL org.forklane.project=forklane
RUN apt-get update -qq \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      libgrpc++1.51 libprotobuf32 libprometheus-cpp-core1.0 libcpp-httplib0.11 libspdlog1.10 \
      libsqlite3-0 libabsl20220623 \
 && rm -rf /var/lib/apt/lists/* \
 && mkdir -p /var/lib/forklane/orders /var/lib/forklane-clock \
 && chown 65534:65534 /var/lib/forklane/orders /var/lib/forklane-clock
COPY sim/scenarios/*.json /usr/share/forklane/scenarios/
COPY deploy/bin/ /usr/local/bin/
COPY --from=builder /out/ /usr/local/bin/
RUN cd /usr/local/bin \
 && if ldd forklane-routing forklane-allocation forklane-fleet-monitor forklane-gateway forklane-forklift \
      forklanectl | grep 'not found'; then \
      echo 'runtime stage: a shared library above is missing from its apt-get install' >&2; exit 1; fi
# nobody: the named volumes of the order database and the clock are created
# owned by it, from the directories above.
USER 65534:65534
WORKDIR /var/lib/forklane
# No EXPOSE: each service listens on its own ports (gRPC 5005x, metrics 910x,
# the gateway's REST 8080; docker-compose.yml).
CMD ["forklanectl", "--help"]
