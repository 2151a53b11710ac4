# phri server image, built with the same scripts as a developer machine.
#   docker build -f docker/Dockerfile -t phri .                      # the server
#   docker run -p 8080:8080 -v phri-data:/data -e PHRI_TOKEN=secret phri
#   docker build -f docker/Dockerfile --target slurm -t phri:slurm .  # + Slurm and munge
# docker/compose.yaml runs both (the Slurm one as a small cluster: profile "slurm").
# Build context: the repository root; docker/Dockerfile.dockerignore keeps build trees out.

FROM debian:12 AS build
ENV DEBIAN_FRONTEND=noninteractive
WORKDIR /src
COPY . .
# setup.sh installs the Debian and npm packages (web/vendor) the build needs. The tree is
# configured here first, so that build.sh only builds it: PHRI_NATIVE=OFF with
# PHRI_MARCH=x86-64-v3 makes a binary that runs on any x86-64-v3 (AVX2) machine instead of
# one tuned to the build host (-march=native, the default for developer builds).
RUN scripts/setup.sh \
 && cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DPHRI_NATIVE=OFF \
      -DPHRI_MARCH=x86-64-v3 >/dev/null \
 && scripts/build.sh release \
 && mkdir -p /out/web \
 && cp -r web/index.html web/style.css web/favicon.svg web/js web/vendor /out/web/

FROM debian:12-slim AS runtime
# The shared libraries build/phri links (ldd): TBB, oneDNN (with libgomp), FFTW (single), SQLite,
# libarchive, httplib.
RUN apt-get update -qq \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      libtbb12 libdnnl2 libgomp1 libfftw3-single3 libsqlite3-0 libarchive13 libcpp-httplib0.11 \
      curl ca-certificates \
 && rm -rf /var/lib/apt/lists/* \
 && useradd --create-home --uid 10001 --user-group phri \
 && mkdir -p /data && chown phri:phri /data
COPY --from=build /src/build/phri /usr/local/bin/phri
COPY --from=build /out/web /opt/phri/web
COPY --from=build /src/migrations /opt/phri/migrations
USER phri
WORKDIR /home/phri
VOLUME ["/data"]
EXPOSE 8080
HEALTHCHECK --interval=30s --timeout=5s --start-period=10s \
  CMD curl -fsS http://127.0.0.1:8080/api/v1/health || exit 1
# Listening beyond loopback needs a token: phri serve reads it from PHRI_TOKEN (docker run -e).
ENTRYPOINT ["/usr/local/bin/phri"]
CMD ["serve", "--data", "/data", "--host", "0.0.0.0", "--port", "8080", \
     "--web", "/opt/phri/web", "--migrations", "/opt/phri/migrations"]

# The same image with Slurm (controller, node daemon, client commands) and munge: one image
# for the controller, the compute nodes (which run `phri worker`) and `phri serve --executor
# slurm`. docker/slurm/entrypoint.sh starts munged and the role's daemon (see compose.yaml).
FROM runtime AS slurm
USER root
RUN apt-get update -qq \
 && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends \
      slurm-wlm munge \
 && rm -rf /var/lib/apt/lists/* \
 && rm -f /etc/munge/munge.key \
 && mkdir -p /run/munge /var/spool/slurmctld /var/spool/slurmd \
 && chown munge:munge /run/munge && chown slurm:slurm /var/spool/slurmctld
# The key is not baked in: the controller creates it in the shared /etc/munge volume.
COPY docker/slurm/slurm.conf /etc/slurm/slurm.conf
COPY docker/slurm/entrypoint.sh /usr/local/bin/phri-slurm-entrypoint
ENTRYPOINT ["/usr/local/bin/phri-slurm-entrypoint"]
CMD ["server"]
