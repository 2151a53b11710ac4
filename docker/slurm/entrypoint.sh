#!/usr/bin/env bash
# Entry point of the phri:slurm image (docker/Dockerfile, target slurm): one image, three roles.
#   controller  creates the munge key in the shared /etc/munge volume if it is not there yet,
#               then runs slurmctld
#   node        runs slurmd (the jobs it starts run `phri worker`, from the same image)
#   server      runs `phri serve --executor slurm` as user phri (the arguments after "server"
#               are added; $PHRI_TOKEN is the API token, $PHRI_SLURM_URL the address the
#               workers reach the server at)
# Every role starts munged first: Slurm authenticates each message with the shared key.
# Anything else is run as a command (e.g. `sinfo`, `bash`).
set -euo pipefail
role=${1:-server}
[ $# -gt 0 ] && shift

key=/etc/munge/munge.key
start_munge() {
  if [ "$role" = controller ] && [ ! -s "$key" ]; then
    mungekey --create --keyfile="$key"
    echo "entrypoint: created $key" >&2
  fi
  for _ in $(seq 120); do [ -s "$key" ] && break; sleep 0.5; done
  [ -s "$key" ] || { echo "entrypoint: no munge key in /etc/munge (is the volume shared?)" >&2; exit 1; }
  chown -R munge:munge /etc/munge /run/munge
  chmod 700 /etc/munge
  chmod 400 "$key"
  runuser -u munge -- munged
}

case "$role" in
  controller)
    start_munge
    exec slurmctld -D
    ;;
  node)
    start_munge
    # The node's name in slurm.conf is its host name (compose: hostname).
    exec slurmd -D
    ;;
  server)
    start_munge
    chown phri:phri /data
    exec runuser -u phri -- /usr/local/bin/phri serve --data /data --host 0.0.0.0 --port 8080 \
      --web /opt/phri/web --migrations /opt/phri/migrations \
      --executor slurm --slurm-url "${PHRI_SLURM_URL:-http://$(hostname):8080}" "$@"
    ;;
  *)
    exec "$role" "$@"
    ;;
esac
