#!/usr/bin/env bash
# Scale-out integration test: lanetrack as the task of a real Slurm job array, reading and writing
# a real S3 API (moto's server), all on 127.0.0.1.
#
#   bash scripts/it-scale.sh        (run by `scripts/dev.sh test`, so by .ci/run)
#
# It installs what is missing through `scripts/dev.sh setup-scale` (Debian's slurm-wlm and munge,
# moto[server] in a cached venv), builds lanetrack with --features s3, starts munged, slurmctld,
# slurmd and moto with their state in a temporary directory, uploads three short synthetic clips
# and a manifest, and runs `sbatch --wait --array=0-1` of
#   lanetrack run --inputs-from s3://… -o s3://… --shard auto --skip-existing
# five times, checking after each: every output exists once; a rerun skips everything; a corrupt
# clip fails only its task and leaves the other outputs as they were; a task stopped by SIGTERM
# mid-file leaves no completion marker and the next run redoes that file alone; a new clip under
# a finished clip's name, and a clip replaced under the same key, are processed under the next
# free name while the finished one is skipped. Everything it started is stopped by PID on the
# way out, pass or fail.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)

bash scripts/dev.sh setup-scale
VENV=$(bash scripts/dev.sh scale-venv)
PY="$VENV/bin/python"
cargo build --release --locked --features s3 --bin lanetrack
BIN="$ROOT/target/release/lanetrack"

WORK=$(mktemp -d "${TMPDIR:-/tmp}/lanetrack-it-scale.XXXXXX")
PIDS=()
JOBS=()
PASSED=0
FAILED=0

cleanup() {
  local rc=$?
  set +e
  for j in "${JOBS[@]}"; do SLURM_CONF="$WORK/slurm.conf" scancel --quiet "$j" 2>/dev/null; done
  # Newest first: slurmd before slurmctld before munged.
  for ((i = ${#PIDS[@]} - 1; i >= 0; i--)); do kill "${PIDS[i]}" 2>/dev/null; done
  for pid in "${PIDS[@]}"; do
    for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
  done
  if [ "$rc" -ne 0 ]; then
    echo "it-scale: failed (exit $rc); daemon logs:" >&2
    tail -n 20 "$WORK"/log/* >&2 2>/dev/null
  fi
  rm -rf "$WORK"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

check() { # check "what" command...: one assertion, counted
  local what=$1
  shift
  if "$@"; then
    PASSED=$((PASSED + 1))
    echo "it-scale: ok: $what"
  else
    FAILED=$((FAILED + 1))
    echo "it-scale: FAILED: $what" >&2
  fi
}

wait_for() { # wait_for SECONDS command...: poll until it succeeds
  local limit=$1
  shift
  for _ in $(seq 1 $((limit * 10))); do
    "$@" >/dev/null 2>&1 && return 0
    sleep 0.1
  done
  echo "it-scale: gave up after ${limit}s waiting for: $*" >&2
  return 1
}

free_port() {
  "$PY" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

mkdir -p "$WORK"/{munge,log,slurm/state,slurm/spool,clips,rc,tmp}
# munged wants every directory above its socket searchable.
chmod 711 "$WORK"

# --- munge: its own key and socket, so nothing of the machine's own set-up is touched.
chmod 711 "$WORK/munge"
dd if=/dev/urandom of="$WORK/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$WORK/munge/munge.key"
munged --foreground --force --socket="$WORK/munge/munge.sock" --key-file="$WORK/munge/munge.key" \
  --pid-file="$WORK/munge/munged.pid" --log-file="$WORK/log/munged.log" \
  --seed-file="$WORK/munge/seed" 2>>"$WORK/log/munged.log" &
PIDS+=($!)
wait_for 10 test -S "$WORK/munge/munge.sock"

# --- Slurm: one node, this machine, two CPUs' worth of task slots, on loopback ports.
CTLD_PORT=$(free_port)
SLURMD_PORT=$(free_port)
cat >"$WORK/slurm.conf" <<EOF
ClusterName=lanetrack-it
SlurmctldHost=$(hostname -s)(127.0.0.1)
SlurmctldPort=$CTLD_PORT
SlurmdPort=$SLURMD_PORT
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$WORK/munge/munge.sock
SlurmUser=root
SlurmdUser=root
StateSaveLocation=$WORK/slurm/state
SlurmdSpoolDir=$WORK/slurm/spool
SlurmctldPidFile=$WORK/slurm/slurmctld.pid
SlurmdPidFile=$WORK/slurm/slurmd.pid
SlurmctldLogFile=$WORK/log/slurmctld.log
SlurmdLogFile=$WORK/log/slurmd.log
MailProg=/bin/true
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/builtin
ReturnToService=2
NodeName=it1 NodeAddr=127.0.0.1 NodeHostname=localhost CPUs=2 State=UNKNOWN
PartitionName=it Nodes=it1 Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$WORK/slurm.conf"
slurmctld -D >>"$WORK/log/slurmctld.out" 2>&1 &
PIDS+=($!)
slurmd -D -N it1 >>"$WORK/log/slurmd.out" 2>&1 &
PIDS+=($!)
wait_for 30 bash -c 'sinfo -h -o %T | grep -qx idle'

# --- moto's S3 server, and the environment lanetrack (object_store) and s3tool.py read.
S3_PORT=$(free_port)
"$VENV/bin/moto_server" -H 127.0.0.1 -p "$S3_PORT" >>"$WORK/log/moto.log" 2>&1 &
PIDS+=($!)
export AWS_ENDPOINT="http://127.0.0.1:$S3_PORT" AWS_ALLOW_HTTP=true AWS_REGION=us-east-1
export AWS_ACCESS_KEY_ID=lanetrack-it AWS_SECRET_ACCESS_KEY=lanetrack-it-secret
# Nothing may go to a real AWS endpoint or read the machine's own credentials.
unset AWS_PROFILE AWS_SESSION_TOKEN AWS_ENDPOINT_URL
export AWS_CONFIG_FILE=/dev/null AWS_SHARED_CREDENTIALS_FILE=/dev/null
s3() { "$PY" "$ROOT/scripts/s3tool.py" "$@"; }
wait_for 60 s3 ping
BUCKET=lanetrack-it
s3 mkbucket "$BUCKET"
# The completion marker's create-only put is what keeps two tasks from both claiming a file:
# make sure this server really refuses a second If-None-Match put before relying on it.
check "the S3 server refuses a second If-None-Match: * put" s3 check-conditional "$BUCKET"

# --- Inputs: three short clips and a manifest; later a corrupt clip and a long one.
for i in 1 2 3; do
  "$BIN" synth -o "$WORK/clips/c$i.mp4" --frames 6 --seed "$i" >/dev/null
  s3 put "$WORK/clips/c$i.mp4" "s3://$BUCKET/in/c$i.mp4"
done
head -c 20000 /dev/urandom >"$WORK/clips/bad.mp4"
s3 put "$WORK/clips/bad.mp4" "s3://$BUCKET/in/bad.mp4"
# Long enough to be caught part-way (a few seconds of work), still small.
"$BIN" synth -o "$WORK/clips/long.mp4" --frames 240 --seed 9 >/dev/null
s3 put "$WORK/clips/long.mp4" "s3://$BUCKET/in/long.mp4"
manifest() { # manifest NAME clip...: upload a manifest of those clips' URLs
  local name=$1
  shift
  {
    echo "# it-scale manifest $name"
    for c in "$@"; do echo "s3://$BUCKET/in/$c.mp4"; done
  } >"$WORK/$name.txt"
  s3 put "$WORK/$name.txt" "s3://$BUCKET/manifests/$name.txt"
}
manifest three c1 c2 c3
manifest with-bad c1 c2 c3 bad # bad is line 3: shard 1 of 2
manifest with-long c1 c2 c3 long # long is line 3: shard 1 of 2

# The array task: lanetrack in the background so its PID can be recorded (the SIGTERM check
# signals it directly), then its exit code kept per run and task.
cat >"$WORK/task.sh" <<'EOF'
#!/usr/bin/env bash
export TMPDIR="$WORK/tmp/$RUN-$SLURM_ARRAY_TASK_ID"
mkdir -p "$TMPDIR"
"$BIN" run --quiet --inputs-from "s3://$BUCKET/manifests/$MANIFEST.txt" -o "s3://$BUCKET/out/" \
  --shard auto --skip-existing --preset ultrafast --threads 1 &
child=$!
echo "$child" >"$WORK/rc/$RUN-$SLURM_ARRAY_TASK_ID.pid"
wait "$child"
rc=$?
echo "$rc" >"$WORK/rc/$RUN-$SLURM_ARRAY_TASK_ID"
exit "$rc"
EOF
chmod +x "$WORK/task.sh"
export WORK BIN BUCKET

submit() { # submit RUN MANIFEST [--background]: one sbatch --wait --array=0-1
  local run=$1 manifest=$2
  local args=(--parsable --wait --array=0-1 --cpus-per-task=1 -o "$WORK/log/$run-%a.out"
    -e "$WORK/log/$run-%a.out" --export=ALL,RUN="$run",MANIFEST="$manifest" "$WORK/task.sh")
  if [ "${3:-}" = --background ]; then
    sbatch "${args[@]}" >"$WORK/rc/$run.jobid" 2>>"$WORK/log/sbatch.log" &
    SBATCH_PID=$!
  else
    sbatch "${args[@]}" >"$WORK/rc/$run.jobid" 2>>"$WORK/log/sbatch.log" || true
  fi
}
task_rc() { cat "$WORK/rc/$1-$2" 2>/dev/null || echo none; }
# Output keys with their ETags: what a rerun must leave as it was (batch summaries aside).
outputs() { s3 ls "s3://$BUCKET/out/" --etag | grep -v '/batch-' || true; }
status_of() { # status_of SHARD CLIP: that clip's status in the shard's batch summary
  s3 get "s3://$BUCKET/out/batch-$1-of-2.json" "$WORK/batch.json" &&
    "$PY" -c 'import json, sys
b = json.load(open(sys.argv[1]))
print(" ".join(f["status"] for f in b["files"] if f["input"].endswith("/" + sys.argv[2] + ".mp4")) or "absent")' \
      "$WORK/batch.json" "$2"
}
owner_count() { # how many shards' batch summaries list CLIP with status STATUS
  local n=0
  for s in 0 1; do [ "$(status_of "$s" "$1")" = "$2" ] && n=$((n + 1)); done
  echo "$n"
}

# --- Run 1: everything is processed, each output exactly once.
submit r1 three
JOBS+=("$(cat "$WORK/rc/r1.jobid")")
check "run 1: both tasks exit 0" test "$(task_rc r1 0) $(task_rc r1 1)" = "0 0"
expected=""
for c in c1 c2 c3; do expected+="out/$c.jsonl out/$c.lanes.mp4 out/$c.summary.json "; done
got=$(outputs | awk '{print $1}' | tr '\n' ' ')
check "run 1: every clip's video, report and summary exist, once, nothing else" \
  test "$got" = "$expected"
for c in c1 c2 c3; do
  check "run 1: $c is done by exactly one shard" test "$(owner_count "$c" ok)" = 1
done
s3 get "s3://$BUCKET/out/c2.lanes.mp4" "$WORK/c2.lanes.mp4"
frames=$(ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames \
  -of csv=p=0 "$WORK/c2.lanes.mp4")
check "run 1: an uploaded video holds every frame ($frames of 6)" test "$frames" = 6
s3 get "s3://$BUCKET/out/c2.summary.json" "$WORK/c2.summary.json"
check "run 1: the uploaded summary names the input and output URLs" \
  "$PY" -c 'import json, sys; s = json.load(open(sys.argv[1]))
sys.exit(not (s["input"] == sys.argv[2] + "/in/c2.mp4" and s["output"] == sys.argv[2] + "/out/c2.lanes.mp4" and s["frames"] == 6))' \
  "$WORK/c2.summary.json" "s3://$BUCKET"
before=$(outputs)

# --- Run 2: a rerun skips everything and changes nothing.
submit r2 three
JOBS+=("$(cat "$WORK/rc/r2.jobid")")
check "run 2: both tasks exit 0" test "$(task_rc r2 0) $(task_rc r2 1)" = "0 0"
for c in c1 c2 c3; do
  check "run 2: $c is skipped" test "$(owner_count "$c" skipped)" = 1
done
check "run 2: no output changed" test "$(outputs)" = "$before"

# --- Run 3: a corrupt clip fails its own task only; the other outputs stay as they were.
submit r3 with-bad
JOBS+=("$(cat "$WORK/rc/r3.jobid")")
check "run 3: the corrupt clip's task exits 1, the other 0" \
  test "$(task_rc r3 0) $(task_rc r3 1)" = "0 1"
check "run 3: the corrupt clip is failed in its shard's summary" test "$(status_of 1 bad)" = failed
check "run 3: the corrupt clip left no output" test -z "$(outputs | grep 'out/bad\.' || true)"
check "run 3: the other outputs are intact" test "$(outputs)" = "$before"

# --- Run 4: the task holding the long clip is stopped by SIGTERM part-way through it.
submit r4 with-long --background
# Part-way: its report in scratch (a hidden .partial file until the file is done) has frames.
wait_for 300 bash -c 'for f in "$0"/tmp/r4-1/lanetrack-*/out/.long.partial-*.jsonl; do
  [ -s "$f" ] && exit 0; done; exit 1' "$WORK"
kill -TERM "$(cat "$WORK/rc/r4-1.pid")"
wait "$SBATCH_PID" || true
JOBS+=("$(cat "$WORK/rc/r4.jobid")")
check "run 4: the signalled task exits 143, the other 0" \
  test "$(task_rc r4 0) $(task_rc r4 1)" = "0 143"
check "run 4: the stopped file is interrupted in its shard's summary" \
  test "$(status_of 1 long)" = interrupted
check "run 4: the stopped file has no completion marker, no output" \
  test -z "$(outputs | grep 'out/long\.' || true)"
check "run 4: the other outputs are intact" test "$(outputs)" = "$before"

# --- Run 5: the next run redoes the stopped file, and only it.
submit r5 with-long
JOBS+=("$(cat "$WORK/rc/r5.jobid")")
check "run 5: both tasks exit 0" test "$(task_rc r5 0) $(task_rc r5 1)" = "0 0"
check "run 5: the stopped file is done now" test "$(status_of 1 long)" = ok
for c in c1 c2 c3; do
  check "run 5: $c is skipped" test "$(owner_count "$c" skipped)" = 1
done
check "run 5: the stopped file's outputs exist, once" \
  test "$(outputs | awk '{print $1}' | grep -c 'out/long\.')" = 3
check "run 5: the earlier outputs are untouched" \
  test "$(outputs | grep -v 'out/long\.')" = "$before"

# --- Run 6: a new clip under an old name (dashcams call every card's first clip the same): a
# marker is the input's own (key, size, ETag), so in2/c1.mp4 is processed as c1-2 and the
# finished in/c1.mp4 is skipped, found under its own name.
"$BIN" synth -o "$WORK/clips/c1-new.mp4" --frames 6 --seed 11 >/dev/null
s3 put "$WORK/clips/c1-new.mp4" "s3://$BUCKET/in2/c1.mp4"
{
  echo "s3://$BUCKET/in2/c1.mp4"
  echo "s3://$BUCKET/in/c1.mp4"
} >"$WORK/reused.txt"
s3 put "$WORK/reused.txt" "s3://$BUCKET/manifests/reused.txt"
submit r6 reused
JOBS+=("$(cat "$WORK/rc/r6.jobid")")
check "run 6: both tasks exit 0" test "$(task_rc r6 0) $(task_rc r6 1)" = "0 0"
check "run 6: the finished clip of that name is skipped" test "$(status_of 1 c1)" = skipped
check "run 6: the new clip of an old name is processed" test "$(status_of 0 c1)" = ok
check "run 6: under the next free name, once" \
  test "$(outputs | awk '{print $1}' | grep -c 'out/c1-2\.')" = 3
s3 get "s3://$BUCKET/out/c1-2.summary.json" "$WORK/c1-2.summary.json"
check "run 6: its marker is the new object's (key, size, ETag)" \
  "$PY" -c 'import json, sys; s = json.load(open(sys.argv[1])); o = s["input_object"]
sys.exit(not (s["input"] == o["url"] == sys.argv[2] and o["bytes"] == int(sys.argv[3]) and o["e_tag"]))' \
  "$WORK/c1-2.summary.json" "s3://$BUCKET/in2/c1.mp4" "$(stat -c %s "$WORK/clips/c1-new.mp4")"
check "run 6: the earlier outputs are untouched" \
  test "$(outputs | grep -v 'out/long\.' | grep -v 'out/c1-2\.')" = "$before"

# --- Run 7: in/c2.mp4 replaced by another clip under the same key: processed again, as c2-2,
# the old outputs left as they were; a rerun then skips it, found under c2-2.
"$BIN" synth -o "$WORK/clips/c2-new.mp4" --frames 6 --seed 12 >/dev/null
s3 put "$WORK/clips/c2-new.mp4" "s3://$BUCKET/in/c2.mp4"
submit r7 three
JOBS+=("$(cat "$WORK/rc/r7.jobid")")
check "run 7: both tasks exit 0" test "$(task_rc r7 0) $(task_rc r7 1)" = "0 0"
check "run 7: the replaced clip is processed" test "$(owner_count c2 ok)" = 1
check "run 7: the unchanged clips are skipped" \
  test "$(owner_count c1 skipped) $(owner_count c3 skipped)" = "1 1"
check "run 7: as c2-2, the old c2 outputs as they were" \
  test "$(outputs | awk '{print $1}' | grep -c 'out/c2-2\.') $(outputs | grep 'out/c2\.')" \
  = "3 $(echo "$before" | grep 'out/c2\.')"
submit r8 three
JOBS+=("$(cat "$WORK/rc/r8.jobid")")
check "run 8: a rerun skips the replaced clip too" test "$(owner_count c2 skipped)" = 1

echo "it-scale: $PASSED passed, $FAILED failed"
[ "$FAILED" -eq 0 ]
