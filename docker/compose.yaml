# phri in containers (build context: the repository root).
#   PHRI_TOKEN=secret docker compose -f docker/compose.yaml up --build
#       the server with the local executor on http://127.0.0.1:8080, data in volume phri-data
#   PHRI_TOKEN=secret docker compose -f docker/compose.yaml --profile slurm up --build
#       also a small Slurm cluster (controller "slurmctld", compute node "c1") and a second
#       server on http://127.0.0.1:8081 whose jobs run as Slurm jobs (`phri worker` on c1)
# All Slurm services run the same image (docker/Dockerfile, target slurm); the munge key is
# created by the controller in the shared volume munge-key.
x-slurm-image: &slurm-image
  image: phri:slurm
  build:
    context: ..
    dockerfile: docker/Dockerfile
    target: slurm
  volumes:
    - munge-key:/etc/munge

services:
  phri:
    image: phri:latest
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: runtime
    ports:
      - "127.0.0.1:8080:8080"
    environment:
      PHRI_TOKEN: ${PHRI_TOKEN:?set PHRI_TOKEN to the API token}
    volumes:
      - phri-data:/data
    restart: unless-stopped

  slurmctld:
    <<: *slurm-image
    profiles: [slurm]
    hostname: slurmctld
    command: [controller]
    healthcheck:
      disable: true

  c1:
    <<: *slurm-image
    profiles: [slurm]
    hostname: c1
    command: [node]
    depends_on: [slurmctld]
    healthcheck:
      disable: true
    volumes:
      - munge-key:/etc/munge
      # The server passes sbatch --output=<its data folder>/jobs/<id>/slurm-%j.out: the
      # node needs the folder at the same path (Slurm does not start a job whose output file
      # it cannot open). The worker itself talks to the server over HTTP only.
      - phri-slurm-data:/data

  phri-slurm:
    <<: *slurm-image
    profiles: [slurm]
    hostname: phri-slurm
    command: [server, --jobs, "2", --slurm-partition, debug]
    depends_on: [slurmctld, c1]
    ports:
      - "127.0.0.1:8081:8080"
    environment:
      PHRI_TOKEN: ${PHRI_TOKEN:?set PHRI_TOKEN to the API token}
      # Where the workers on c1 reach this server (the compose network's name for it).
      PHRI_SLURM_URL: http://phri-slurm:8080
    volumes:
      - munge-key:/etc/munge
      - phri-slurm-data:/data
    restart: unless-stopped

volumes:
  phri-data:
  phri-slurm-data:
  munge-key:
