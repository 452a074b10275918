# cranedyn service image. Build from the repository root:
#   docker build -f docker/Dockerfile -t cranedyn .
# The package lists come from scripts/deps.txt (the same file that
# `make run` and `make test` install from), so the image cannot drift.
FROM debian:bookworm AS build
WORKDIR /src
COPY scripts/deps.txt scripts/install-deps.sh scripts/
RUN bash scripts/install-deps.sh build && rm -rf /var/lib/apt/lists/*
COPY . .
RUN make -j"$(nproc)" all CD_BUILD="docker"

FROM debian:bookworm-slim
COPY scripts/deps.txt scripts/install-deps.sh /opt/cranedyn/scripts/
RUN bash /opt/cranedyn/scripts/install-deps.sh runtime && rm -rf /var/lib/apt/lists/* \
 && useradd --system --uid 10001 --home-dir /nonexistent --shell /usr/sbin/nologin cranedyn \
 && mkdir -p /var/lib/cranedyn && chown cranedyn /var/lib/cranedyn
COPY --from=build /src/build/crane-server /src/build/cranesim /src/build/cranesim-full /usr/local/bin/
COPY --from=build /src/static /usr/share/cranedyn/static
USER cranedyn
# jobs and results with --data /var/lib/cranedyn (docker/compose.yaml)
VOLUME /var/lib/cranedyn
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s --retries=3 \
  CMD curl -fsS http://127.0.0.1:8080/api/v1/health || exit 1
# 0.0.0.0 inside the container: the port is published by the runtime
ENTRYPOINT ["crane-server", "--bind", "0.0.0.0", "--port", "8080", "--static", "/usr/share/cranedyn/static"]
