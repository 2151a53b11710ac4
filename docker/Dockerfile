# phri server image: built with the same scripts as a developer machine.
#   docker build -f docker/Dockerfile -t phri .
#   docker run -p 8080:8080 -v phri-data:/data -e PHRI_TOKEN=secret phri
FROM debian:12 AS build
WORKDIR /src
COPY . .
# setup.sh installs the Debian and npm packages the build needs; PHRI_MARCH keeps the binary
# portable across x86-64-v3 machines instead of tuning it to the build host.
RUN scripts/setup.sh \
 && cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DPHRI_MARCH=x86-64-v3 \
 && cmake --build build --target phri -j"$(nproc)"

FROM debian:12-slim
RUN apt-get update -qq \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      libtbb12 libsqlite3-0 libfftw3-single3 libarchive13 curl ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --system --create-home --uid 10001 phri \
 && mkdir -p /data && chown phri:phri /data
COPY --from=build /src/build/phri /usr/local/bin/phri
COPY --from=build /src/web /opt/phri/web
USER phri
VOLUME ["/data"]
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s \
  CMD curl -fsS http://127.0.0.1:8080/api/v1/health || exit 1
# Listening beyond loopback requires a token (PHRI_TOKEN), see the README.
ENTRYPOINT ["phri", "serve", "--data", "/data", "--host", "0.0.0.0", "--port", "8080", \
            "--web", "/opt/phri/web"]
