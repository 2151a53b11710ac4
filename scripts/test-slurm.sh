#!/usr/bin/env bash
# End-to-end check of the Slurm executor on a throw-away single-node Slurm cluster.
#  1. Starts munged, slurmctld and slurmd under a temporary folder (own key, socket, ports and
#     slurm.conf; nothing in /etc is used or changed) and checks that `sbatch --wait` runs a job.
#  2. Builds phri (scripts/build.sh release), runs the smoke sweep (2 conditions × 2 seeds) on
#     `phri serve --executor slurm` and again on the local executor, and requires every job to
#     succeed with identical metrics (each epoch's loss and val, and test) per condition × seed.
#  3. Reconciliation: a longer job whose Slurm job is cancelled (scancel) mid-training must go
#     back to the queue, resume from its last uploaded epoch, succeed and equal the local run;
#     every worker, the cancelled one too, removes its work folder.
# Everything (servers, Slurm daemons, munged, the folder) is stopped and removed on exit.
# Usage: scripts/test-slurm.sh [--cluster-only] [--epochs N] [--timeout S] [--binary PATH] [--keep]
#
# Notes from making Slurm 22.05 run inside an unprivileged-looking container (Debian 12, root):
#  - No cgroup plugins: proctrack/cgroup and task/cgroup need a writable cgroup hierarchy that
#    containers (and gVisor) usually lack, and slurmd then refuses to start. proctrack/linuxproc
#    (tracks a job's processes through /proc parent ids) and task/none need nothing.
#  - No accounting: AccountingStorageType=accounting_storage/none and jobacct_gather/none, so
#    no slurmdbd/MySQL; `sacct` then only answers "Slurm accounting storage is disabled".
#  - munged runs with its socket, key, pid, log and seed files in the folder; Slurm finds the
#    socket through AuthInfo=socket=…, so the default /run/munge is neither needed nor touched.
#  - NodeAddr/SlurmctldHost addresses are 127.0.0.1 and slurmd is started with -N, so the node
#    works whether or not the host name resolves.
#  - slurmd logs "can not load PMIx library" errors (mpi/pmix is probed at start-up even with
#    MpiDefault=none); they are harmless for batch jobs.
#  - The first slurmctld start logs "Could not open … state file": the state folder is new.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
cluster_only=0
epochs=40
timeout_s=300
bin=build/phri
keep=0
while [ $# -gt 0 ]; do
  case "$1" in
    --cluster-only) cluster_only=1; shift ;;
    --epochs) epochs=$2; shift 2 ;;
    --timeout) timeout_s=$2; shift 2 ;;
    --binary) bin=$2; shift 2 ;;
    --keep) keep=1; shift ;;
    -h|--help) sed -n '2,11p' "$0"; exit 0 ;;
    *) echo "test-slurm: unknown argument $1" >&2; exit 2 ;;
  esac
done
t_start=$(date +%s)
log() { echo "test-slurm: $*" >&2; }
die() { log "FAILED: $*"; exit 1; }

# --- packages -------------------------------------------------------------------------------
need=()
command -v slurmctld >/dev/null 2>&1 && command -v slurmd >/dev/null 2>&1 &&
  command -v sbatch >/dev/null 2>&1 || need+=(slurm-wlm)
command -v munged >/dev/null 2>&1 || need+=(munge)
if [ ${#need[@]} -gt 0 ]; then
  log "installing ${need[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends \
    slurm-wlm munge >/dev/null
fi
for tool in curl jq; do
  command -v "$tool" >/dev/null || die "needs $tool (scripts/setup.sh)"
done
# slurmd runs jobs as the submitting user and SlurmUser is root here: simplest as root.
[ "$(id -u)" -eq 0 ] || die "run as root (the throw-away cluster's daemons run as root)"

# --- clean-up -------------------------------------------------------------------------------
tmp=$(mktemp -d "${TMPDIR:-/tmp}/phri-slurm.XXXXXX")
chmod 700 "$tmp"
server_pids=()
ctld_pid=""
slurmd_pid=""
cleanup() {
  local rc=$?
  set +e
  for p in "${server_pids[@]}"; do
    kill -0 "$p" 2>/dev/null && kill -TERM "$p"
  done
  for p in "${server_pids[@]}"; do
    for _ in $(seq 100); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$p" 2>/dev/null && kill -9 "$p"
    wait "$p" 2>/dev/null
  done
  if [ -n "$ctld_pid" ] && kill -0 "$ctld_pid" 2>/dev/null; then
    # Jobs first, so that slurmd stops their processes before it goes away itself.
    scancel --full --quiet -u root 2>/dev/null
    for _ in $(seq 50); do
      [ -z "$(squeue -h -o %i 2>/dev/null)" ] && break
      sleep 0.2
    done
  fi
  for p in "$slurmd_pid" "$ctld_pid"; do
    [ -n "$p" ] && kill -0 "$p" 2>/dev/null && kill -TERM "$p"
  done
  for p in "$slurmd_pid" "$ctld_pid"; do
    [ -n "$p" ] || continue
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$p" 2>/dev/null && kill -9 "$p"
    wait "$p" 2>/dev/null
  done
  if [ -f "$tmp/munge/munged.pid" ]; then
    local mp
    mp=$(cat "$tmp/munge/munged.pid")
    kill -TERM "$mp" 2>/dev/null
    for _ in $(seq 50); do kill -0 "$mp" 2>/dev/null || break; sleep 0.1; done
  fi
  if [ "$rc" -ne 0 ]; then
    for f in "$tmp"/log/slurmctld.log "$tmp"/log/slurmd.log "$tmp"/*.log; do
      [ -s "$f" ] || continue
      echo "--- last lines of $f" >&2
      tail -n 15 "$f" >&2
    done
  fi
  if [ "$keep" -eq 1 ]; then log "kept $tmp"; else rm -rf "$tmp"; fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# free_port: a TCP port that no socket uses, below the kernel's ephemeral range (where an
# earlier test's connection in TIME_WAIT could still hold it: slurmctld binds without
# SO_REUSEADDR and would fail with "Address already in use").
free_port() {
  local p low
  low=$(cut -f1 /proc/sys/net/ipv4/ip_local_port_range 2>/dev/null || echo 32768)
  for _ in $(seq 200); do
    p=$((10000 + RANDOM % (low - 10000)))
    if command -v ss >/dev/null 2>&1; then
      [ -z "$(ss -Htan "( sport = :$p )" 2>/dev/null)" ] && { echo "$p"; return 0; }
    else
      (exec 3<>"/dev/tcp/127.0.0.1/$p") 2>/dev/null || { echo "$p"; return 0; }
    fi
  done
  die "no free port"
}

# --- step 1: a single-node Slurm cluster ------------------------------------------------------
host=$(hostname -s)
mkdir -p "$tmp/munge" "$tmp/state" "$tmp/spool" "$tmp/log" "$tmp/jobs"
chmod 700 "$tmp/munge"
# Any 1024 random bytes make a munge key (mungekey --create writes the same kind of file).
dd if=/dev/urandom of="$tmp/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$tmp/munge/munge.key"
munged --socket="$tmp/munge/munge.socket" --key-file="$tmp/munge/munge.key" \
  --pid-file="$tmp/munge/munged.pid" --log-file="$tmp/munge/munged.log" \
  --seed-file="$tmp/munge/munged.seed" --force ||
  die "munged did not start: $(tail -n 5 "$tmp/munge/munged.log" 2>/dev/null)"
# munged forks and writes its pid file: wait for the socket before anything talks to it.
for _ in $(seq 50); do [ -S "$tmp/munge/munge.socket" ] && break; sleep 0.1; done
[ -S "$tmp/munge/munge.socket" ] || die "munged socket did not appear"

ctld_port=$(free_port)
slurmd_port=$(free_port)
[ "$slurmd_port" != "$ctld_port" ] || slurmd_port=$((ctld_port + 1))
cat >"$tmp/slurm.conf" <<EOF
# Throw-away single-node cluster of scripts/test-slurm.sh.
ClusterName=phri-test
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/munge.socket
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/log/slurmctld.log
SlurmdLogFile=$tmp/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
MpiDefault=none
MailProg=/bin/true
ReturnToService=2
# Short timeouts: a job that is cancelled or a node that is stopped is noticed quickly.
KillWait=5
MinJobAge=60
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=1000 State=UNKNOWN
PartitionName=debug Nodes=$host Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$tmp/slurm.conf
slurmctld -D -f "$SLURM_CONF" >"$tmp/log/slurmctld.out" 2>&1 &
ctld_pid=$!
slurmd -D -N "$host" -f "$SLURM_CONF" >"$tmp/log/slurmd.out" 2>&1 &
slurmd_pid=$!

state=""
for _ in $(seq 60); do
  kill -0 "$ctld_pid" 2>/dev/null || die "slurmctld exited: $(tail -n 5 "$tmp/log/slurmctld.out")"
  kill -0 "$slurmd_pid" 2>/dev/null || die "slurmd exited: $(tail -n 5 "$tmp/log/slurmd.out")"
  state=$(sinfo -h -n "$host" -o %T 2>/dev/null || true)
  [ "$state" = idle ] && break
  sleep 0.5
done
[ "$state" = idle ] || die "node $host is not idle after 30 s (state: ${state:-none})"
log "cluster up: node $host idle ($(nproc) CPUs), slurmctld port $ctld_port, slurmd port $slurmd_port"
# shellcheck disable=SC2016 # expanded by the job's shell
sbatch --wait --quiet -o "$tmp/jobs/hello.out" --wrap 'echo hi from $(hostname -s)' ||
  die "sbatch --wait failed"
grep -q '^hi from' "$tmp/jobs/hello.out" || die "the test job wrote: $(cat "$tmp/jobs/hello.out")"
log "sbatch --wait: $(cat "$tmp/jobs/hello.out")"
if [ "$cluster_only" -eq 1 ]; then
  echo "test-slurm: cluster ok (munged, slurmctld, slurmd on $host; sbatch --wait ran a job) in $(($(date +%s) - t_start)) s"
  exit 0
fi

# --- step 2: phri on the cluster ------------------------------------------------------------
if [ "$bin" = build/phri ]; then
  log "building phri (scripts/build.sh release)"
  scripts/build.sh release >"$tmp/build.log" 2>&1 || { tail -n 30 "$tmp/build.log" >&2; die "build"; }
fi
bin=$(cd "$(dirname "$bin")" && pwd)/$(basename "$bin")
[ -x "$bin" ] || die "$bin is not built"
"$bin" serve --help 2>&1 | grep -q -- --executor ||
  die "$bin serve has no --executor option (the Slurm executor is not in this build)"

token=$(head -c 16 /dev/urandom | od -An -tx1 | tr -d ' \n')
auth=(-H "Authorization: Bearer $token")

# start NAME EXTRA...: phri serve on a fresh data folder and a free port; sets url. An
# argument @URL@ becomes the server's own address.
start() {
  local name=$1 port p a extra
  shift
  for _ in 1 2 3; do
    port=$(free_port)
    extra=()
    for a in "$@"; do extra+=("${a//@URL@/http://127.0.0.1:$port}"); done
    : >"$tmp/$name.log"
    # Its own working folder: nothing Slurm or the server writes lands in the repository.
    mkdir -p "$tmp/$name.cwd" "$tmp/$name.tmp"
    # TMPDIR, which sbatch passes on to the jobs: where their workers make their work folders.
    (cd "$tmp/$name.cwd" && TMPDIR="$tmp/$name.tmp" exec "$bin" serve --data "$tmp/$name" --host 127.0.0.1 \
      --port "$port" --token "$token" --web "$root/web" --migrations "$root/migrations" \
      "${extra[@]}") >>"$tmp/$name.log" 2>&1 &
    p=$!
    server_pids+=("$p")
    for _ in $(seq 300); do
      if grep -q "listening on http://127.0.0.1:$port" "$tmp/$name.log"; then
        url=http://127.0.0.1:$port
        return 0
      fi
      kill -0 "$p" 2>/dev/null || break
      sleep 0.1
    done
    kill -0 "$p" 2>/dev/null && die "$name server did not listen: $(tail -n 5 "$tmp/$name.log")"
    grep -qi 'address\|bind\|in use' "$tmp/$name.log" ||
      die "$name server exited: $(tail -n 5 "$tmp/$name.log")"
  done
  die "$name server: no port to listen on"
}

post() {  # post URL PATH BODY
  curl -sS -f "${auth[@]}" -H 'Content-Type: application/json' -d "$3" "$1/api/v1$2"
}
get() { curl -sS -f "${auth[@]}" "$1/api/v1$2"; }  # with --token, reads need it too

dataset_body='{"name":"rope","simulator":{"seed":1,"per_condition":[2,1,1],"steps":200}}'
# submit URL BODY: the dataset (once per server) is dataset 1; prints the new sweep's id.
submit() {
  local sweep
  sweep=$(post "$1" /sweeps "$2") || die "POST /sweeps at $1 failed"
  jq -r '.id' <<<"$sweep"
}
smoke_body='{"name":"slurm-smoke","dataset_id":1,"preset":"smoke",
  "conditions":["+D+A+C","-D-A-C"],"seeds":[0,1]}'
long_body="{\"name\":\"slurm-requeue\",\"dataset_id\":1,\"preset\":\"smoke\",
  \"conditions\":[\"+D+A+C\"],\"seeds\":[0],\"config\":{\"epochs\":$epochs}}"

# wait_sweep NAME URL ID: until every job of the sweep is final; prints progress.
wait_sweep() {
  local name=$1 u=$2 id=$3 deadline s state counts last=""
  deadline=$(($(date +%s) + timeout_s))
  while :; do
    s=$(get "$u" "/sweeps/$id") || die "GET /sweeps/$id at $name failed"
    state=$(jq -r '.state' <<<"$s")
    counts=$(jq -r '.counts | to_entries | map("\(.key) \(.value)") | join(", ")' <<<"$s")
    if [ "$counts" != "$last" ]; then
      log "$name sweep $id: $state ($counts)"
      last=$counts
    fi
    case "$state" in succeeded | failed | cancelled) break ;; esac
    [ "$(date +%s)" -lt "$deadline" ] || die "$name sweep $id not final after $timeout_s s"
    sleep 1
  done
  [ "$state" = succeeded ] || {
    get "$u" "/jobs?sweep_id=$id&limit=500" | jq -c '.items[] | {id, state, error}' >&2
    die "$name sweep $id ended $state"
  }
}

# results URL ID FILE: per job, its condition, seed, state, test and epochs without timings.
results() {
  local u=$1 id=$2 out=$3 j
  get "$u" "/jobs?sweep_id=$id&limit=500" >"$out.jobs" || die "GET /jobs at $u"
  : >"$out"
  for j in $(jq -r '.items[].id' "$out.jobs"); do
    get "$u" "/jobs/$j/metrics" |
      jq -cS '{condition, seed, state, test, epochs: [.epochs[] | del(.seconds)]}' >>"$out" ||
      die "GET /jobs/$j/metrics at $u"
  done
  sort -o "$out" "$out"
}

# same A B WHAT: A and B hold the same lines, or the difference is shown and the run fails.
same() {
  if ! cmp -s "$1" "$2"; then
    diff <(jq -c . "$1") <(jq -c . "$2") | head -n 20 >&2 || true
    die "$3"
  fi
}

slurm_args=(--executor slurm --slurm-poll 1 --slurm-partition debug --slurm-url @URL@
  --slurm-args "--time=30 --nice=0")
log "starting the Slurm-executor server"
start slurm --jobs 2 "${slurm_args[@]}"
slurm_url=$url
post "$slurm_url" /datasets "$dataset_body" >/dev/null || die "POST /datasets (slurm)"
t_smoke=$(date +%s)
smoke_id=$(submit "$slurm_url" "$smoke_body")
saw_slurm=0
# While the sweep runs, the server's jobs must show up in squeue as phri-job-<id>.
for _ in $(seq 100); do
  if squeue -h -o %j | grep -q '^phri-job-'; then saw_slurm=1; break; fi
  [ "$(get "$slurm_url" "/sweeps/$smoke_id" | jq -r .state)" = succeeded ] && break
  sleep 0.2
done
wait_sweep slurm "$slurm_url" "$smoke_id"
smoke_s=$(($(date +%s) - t_smoke))
results "$slurm_url" "$smoke_id" "$tmp/slurm.smoke"
[ "$(jq -s 'length' "$tmp/slurm.smoke")" -eq 4 ] || die "the smoke sweep has not 4 jobs"
[ "$saw_slurm" -eq 1 ] || die "no phri-job-<id> job was seen in squeue while the sweep ran"

log "starting the local-executor server"
start local --jobs 2
local_url=$url
post "$local_url" /datasets "$dataset_body" >/dev/null || die "POST /datasets (local)"
lsmoke_id=$(submit "$local_url" "$smoke_body")
wait_sweep local "$local_url" "$lsmoke_id"
results "$local_url" "$lsmoke_id" "$tmp/local.smoke"
same "$tmp/local.smoke" "$tmp/slurm.smoke" "smoke sweep: Slurm and local metrics differ"
log "ok: smoke sweep, 4/4 jobs succeeded on Slurm in $smoke_s s, metrics equal the local executor's"

# --- step 3: a Slurm job cancelled under the server ------------------------------------------
lid=$(submit "$local_url" "$long_body")
long_id=$(submit "$slurm_url" "$long_body")
long_job=$(get "$slurm_url" "/sweeps/$long_id" | jq -r '.jobs[0]')
deadline=$(($(date +%s) + timeout_s))
slurm_job=""
epoch=0
# Wait until the job trains and has uploaded at least one epoch, then cancel its Slurm job.
while :; do
  j=$(get "$slurm_url" "/jobs/$long_job")
  epoch=$(jq -r '.epoch // 0' <<<"$j")
  jstate=$(jq -r '.state' <<<"$j")
  slurm_job=$(squeue -h -n "phri-job-$long_job" -t RUNNING -o %i | head -n1)
  [ "$jstate" = running ] && [ "$epoch" -ge 1 ] && [ -n "$slurm_job" ] && break
  case "$jstate" in succeeded | failed | cancelled)
    die "job $long_job ended $jstate before its Slurm job could be cancelled (raise --epochs)" ;;
  esac
  [ "$(date +%s)" -lt "$deadline" ] || die "job $long_job did not reach epoch 1 on Slurm"
  sleep 0.2
done
# The worker trains in a work folder under the TMPDIR the server passed on.
compgen -G "$tmp/slurm.tmp/phri-worker-$long_job-*" >/dev/null ||
  die "no work folder of job $long_job under the server's TMPDIR: $(ls -A "$tmp/slurm.tmp")"
log "cancelling Slurm job $slurm_job (phri job $long_job at epoch $epoch of $epochs)"
scancel "$slurm_job"
# The server must notice, put the job back in the queue and submit it again (a new Slurm job
# with the same name) or count a new attempt.
resubmitted=""
while :; do
  jstate=$(get "$slurm_url" "/jobs/$long_job" | jq -r '.state')
  case "$jstate" in succeeded | failed | cancelled) break ;; esac
  for i in $(squeue -h -n "phri-job-$long_job" -o %i); do
    [ "$i" != "$slurm_job" ] && [ -z "$resubmitted" ] && resubmitted=$i &&
      log "phri job $long_job is Slurm job $i now"
  done
  [ "$(date +%s)" -lt "$deadline" ] || die "job $long_job not final after the cancel"
  sleep 0.5
done
wait_sweep slurm "$slurm_url" "$long_id"
j=$(get "$slurm_url" "/jobs/$long_job")
attempts=$(jq -r '.attempts // 0' <<<"$j")
[ -n "$resubmitted" ] || [ "$attempts" -ge 2 ] ||
  die "job $long_job was not submitted again after scancel (attempts $attempts)"
results "$slurm_url" "$long_id" "$tmp/slurm.long"
wait_sweep local "$local_url" "$lid"
results "$local_url" "$lid" "$tmp/local.long"
# Where the next attempt started: the first epoch its worker's log (in the job's folder) shows.
resumed_at="?"
if [ -n "$resubmitted" ] && [ -f "$tmp/slurm/jobs/$long_job/slurm-$resubmitted.out" ]; then
  resumed_at=$(grep -m1 -o 'epoch [0-9]*/' "$tmp/slurm/jobs/$long_job/slurm-$resubmitted.out" |
    tr -dc 0-9) || resumed_at="?"
fi
# One record per epoch, 1..N: a record lost between the attempts shows here by its number.
missing=$(jq -r --argjson n "$epochs" '[range(1; $n + 1)] - [.epochs[].epoch] | map(tostring) |
  join(" ")' "$tmp/slurm.long")
repeated=$(jq -r '[.epochs[].epoch] | group_by(.) | map(select(length > 1)[0] | tostring) |
  join(" ")' "$tmp/slurm.long")
if [ -n "$missing" ] || [ -n "$repeated" ]; then
  die "requeued job $long_job: epoch records missing: \
${missing:-none}; repeated: ${repeated:-none} (resumed at epoch $resumed_at; the cancelled Slurm \
job's log: $(tail -n 2 "$tmp/slurm/jobs/$long_job/slurm-$slurm_job.out" 2>/dev/null | tr '\n' ' '))"
fi
same "$tmp/local.long" "$tmp/slurm.long" "requeued job: Slurm and local metrics differ"
# Every worker removed its work folder, the cancelled one too (it stopped at scancel's SIGTERM).
left=""
for _ in $(seq 50); do
  left=$(ls -A "$tmp/slurm.tmp")
  [ -z "$left" ] && break
  sleep 0.2
done
[ -z "$left" ] || die "workers left their work folders behind: $left"
log "ok: cancelled Slurm job $slurm_job, phri job $long_job resumed at epoch ${resumed_at:-?} (attempts $attempts) and equals the local run"

echo "test-slurm: ok in $(($(date +%s) - t_start)) s: single-node Slurm on $host; smoke sweep 4/4 succeeded via sbatch (${smoke_s} s), metrics identical to the local executor; scancel (job at epoch $epoch/$epochs), requeued, resumed at epoch ${resumed_at:-?} (attempts $attempts), metrics identical"
