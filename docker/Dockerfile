# Point2Act's CPU images, one target each (podman/docker build --target T -f docker/Dockerfile .):
#   server  p2a-server, the grounding server (--device cpu)
#   proxy   p2a-proxy, the pointing proxy (the oracle or an OpenAI-compatible MLLM host)
#   agent   p2a-agent, the robot agent with the simulated camera and arm
# One build stage compiles the three executables and p2a-health (the images' health check); each
# runtime stage installs only the Debian packages whose libraries its executables load (listed
# by docker/runtime-packages in the build stage) and runs as the unprivileged user p2a.
# BASE is the Debian 12 image to start from (a local debootstrap import in the container test).
# Build with --format docker under podman: OCI images carry no HEALTHCHECK.
ARG BASE=docker.io/library/debian:bookworm-slim

FROM ${BASE} AS build
ENV DEBIAN_FRONTEND=noninteractive
COPY scripts/setup /src/scripts/setup
RUN /src/scripts/setup --build-only && rm -rf /var/lib/apt/lists/*
COPY . /src
# Again with the sources in: the viewer's npm packages (three.js, embedded into p2a-server).
RUN /src/scripts/setup --build-only
# JOBS: parallel compile jobs (empty: one per core).
ARG JOBS=
RUN cmake -S /src -B /build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DP2A_WITH_CUDA=OFF \
 && cmake --build /build -j"${JOBS:-$(nproc)}" --target p2a-server p2a-proxy p2a-agent p2a-health \
 && mkdir -p /out/bin \
 && for b in p2a-server p2a-proxy p2a-agent p2a-health; do strip -o /out/bin/$b /build/bin/$b; done \
 && cd /out/bin \
 && /src/docker/runtime-packages p2a-server p2a-health > /out/server.packages \
 && /src/docker/runtime-packages p2a-proxy p2a-health > /out/proxy.packages \
 && /src/docker/runtime-packages p2a-agent p2a-health > /out/agent.packages

# What every runtime image has: the user p2a (uid 10001) and its home for session data.
FROM ${BASE} AS runtime
RUN useradd --system --uid 10001 --user-group --home-dir /var/lib/p2a --create-home p2a

FROM runtime AS server
COPY --from=build /out/server.packages /tmp/packages
RUN apt-get update -q && xargs -a /tmp/packages apt-get install -y -q --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin /tmp/packages
COPY --from=build /out/bin/p2a-server /out/bin/p2a-health /usr/local/bin/
USER p2a
WORKDIR /var/lib/p2a
EXPOSE 50051
# Where the health check asks: change it with --listen.
ENV P2A_HEALTH_ADDRESS=127.0.0.1:50051
HEALTHCHECK --interval=10s --timeout=5s --start-period=10s --retries=3 \
  CMD p2a-health "$P2A_HEALTH_ADDRESS"
ENTRYPOINT ["p2a-server"]
CMD ["--listen", "0.0.0.0:50051"]

FROM runtime AS proxy
COPY --from=build /out/proxy.packages /tmp/packages
RUN apt-get update -q && xargs -a /tmp/packages apt-get install -y -q --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin /tmp/packages
COPY --from=build /out/bin/p2a-proxy /out/bin/p2a-health /usr/local/bin/
USER p2a
WORKDIR /var/lib/p2a
EXPOSE 50061
ENV P2A_HEALTH_ADDRESS=127.0.0.1:50061
HEALTHCHECK --interval=10s --timeout=5s --start-period=5s --retries=3 \
  CMD p2a-health "$P2A_HEALTH_ADDRESS"
ENTRYPOINT ["p2a-proxy"]
CMD ["--listen", "0.0.0.0:50061"]

FROM runtime AS agent
COPY --from=build /out/agent.packages /tmp/packages
RUN apt-get update -q && xargs -a /tmp/packages apt-get install -y -q --no-install-recommends \
 && rm -rf /var/lib/apt/lists/* /var/cache/apt/*.bin /tmp/packages
COPY --from=build /out/bin/p2a-agent /out/bin/p2a-health /usr/local/bin/
USER p2a
WORKDIR /var/lib/p2a
EXPOSE 50071
# The health check applies to the served agent (--serve); a one-shot task has no port.
ENV P2A_HEALTH_ADDRESS=127.0.0.1:50071
HEALTHCHECK --interval=10s --timeout=5s --start-period=5s --retries=3 \
  CMD p2a-health "$P2A_HEALTH_ADDRESS"
ENTRYPOINT ["p2a-agent"]
# The simulated robot serves anyone its network reaches; a real one passes --tokens FILE instead.
CMD ["--serve", "0.0.0.0:50071", "--allow-anonymous-remote", "--server", "server:50051"]
