#!/usr/bin/env bash
# Build the fvs-rsi image and run it for real, as root, on a machine with or without an image
# registry. Idempotent: installs docker.io if missing, starts dockerd if none runs (and stops
# only a dockerd it started), makes a local Debian bookworm base image with debootstrap when
# python:3.11-slim cannot be pulled (the mirror is read from this machine's apt sources), builds
# the wheels here and the image (fvs-rsi:test) from them without an index, then checks:
#   1. --version and --help;  2. no mounted config: exit 2 with the one-line hint;
#   3. serve in the container against the bundled emulator on the host: converged, no invalid
#      answer, steps within limits (and the same run outside the container, for the timing);
#   4. docker stop during tracking: Stop = 1 to the robot, exit 0, within the stop timeout;
#   5. a non-root process inside; `fvs-rsi demo` in the image converges.
# One verdict line per check; exit 1 if any failed, 2 if the image could not be made at all.
#   scripts/docker-test.sh [--cold]  # --cold: remove the images first, pip wheel without its cache
# Each serve run is stopped once the service reports |e| < 0.5 mm while tracking (at most
# FVS_DOCKER_RUN_MAX_S, 120 s); the demo runs FVS_DOCKER_DEMO_S (90) s of robot time.
set -euo pipefail
cd "$(dirname "$0")/.."
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"  # the host side runs this tree, as the image

IMAGE=fvs-rsi:test
LOCAL_BASE=fvs-rsi-base:bookworm
ONLINE_BASE=python:3.11-slim
WHEELS=build/wheels
NAME=fvs-rsi-docker-test
STOP_TIMEOUT_S=10 # docker's default; the Dockerfile's STOPSIGNAL note
RUN_MAX_S=${FVS_DOCKER_RUN_MAX_S:-120}
DEMO_S=${FVS_DOCKER_DEMO_S:-90}
STOP_AT_E_MM=0.5
WORK=$(mktemp -d /tmp/fvs-docker-test.XXXXXX)
LOGS=build/docker-test-logs # the last run's logs and summaries, kept to read after a failure
STARTED_DOCKERD=""
RT_CGROUP=/sys/fs/cgroup/cpu/docker/cpu.rt_runtime_us # cgroup v1 only
RT_PARENT_US=950000                                   # of each 1 s period, for all containers
RT_CONTAINER_US=400000                                # for the one container running at a time
RT_CGROUP_WAS=""
FAILED=0

log() { echo "docker-test: $*"; }
die() { echo "docker-test: $*" >&2; exit 2; }
verdict() { # verdict N PASS|FAIL text
    echo "check $1 $2: $3"
    [ "$2" = PASS ] || FAILED=1
}

cleanup() {
    docker rm -f "$NAME" >/dev/null 2>&1 || true
    for pid in $(cat "$WORK"/*.pid 2>/dev/null); do kill "$pid" 2>/dev/null || true; done
    [ -z "$RT_CGROUP_WAS" ] || echo "$RT_CGROUP_WAS" >"$RT_CGROUP" || true
    if [ -n "$STARTED_DOCKERD" ]; then
        log "stopping the dockerd this script started (pid $STARTED_DOCKERD)"
        kill "$STARTED_DOCKERD" 2>/dev/null || true
        while kill -0 "$STARTED_DOCKERD" 2>/dev/null; do sleep 0.2; done
    fi
    mkdir -p "$LOGS" && cp "$WORK"/*.log "$WORK"/*.json "$WORK"/*.toml "$LOGS"/ 2>/dev/null || true
    rm -rf "$WORK" "$WHEELS"
}
trap cleanup EXIT

[ "$(id -u)" -eq 0 ] || die "run as root (it installs packages and starts dockerd)"
if [ "${1:-}" = "--cold" ]; then COLD=1; else COLD=0; fi
rm -rf "$LOGS"

# --- docker ---------------------------------------------------------------------------------
if ! command -v dockerd >/dev/null; then
    log "installing docker.io"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq docker.io >/dev/null
fi
if ! docker info >/dev/null 2>&1; then
    log "starting dockerd"
    rt_flag=()
    [ -f /sys/fs/cgroup/cpu/cpu.rt_runtime_us ] && rt_flag=(--cpu-rt-runtime="$RT_PARENT_US")
    dockerd "${rt_flag[@]}" >"$WORK/dockerd.log" 2>&1 &
    STARTED_DOCKERD=$!
    for _ in $(seq 60); do docker info >/dev/null 2>&1 && break; sleep 0.5; done
    docker info >/dev/null 2>&1 || die "dockerd did not start: $(tail -3 "$WORK/dockerd.log")"
fi
if [ "$COLD" = 1 ]; then
    docker rmi -f "$IMAGE" "$IMAGE-build" "$LOCAL_BASE" >/dev/null 2>&1 || true
    docker image prune -f >/dev/null 2>&1 || true # the dangling layers of earlier builds
fi

# --- the base image ---------------------------------------------------------------------------
debian_mirror() { # the first Debian archive URI of this machine's apt sources (not -security)
    local uri
    uri=$(cat /etc/apt/sources.list.d/*.sources /etc/apt/sources.list /etc/apt/sources.list.d/*.list \
        2>/dev/null | sed -E 's/\[[^]]*\] //' \
        | awk '$1 == "URIs:" || $1 == "deb" {print $2}' | grep -v -- '-security' \
        | grep '/debian/\?$' | head -1 || true)
    [ -n "$uri" ] && echo "$uri"
}

make_local_base() {
    command -v debootstrap >/dev/null || {
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap >/dev/null
    }
    local mirror root="$WORK/rootfs"
    mirror=$(debian_mirror) || die "no Debian mirror in /etc/apt/sources*: cannot debootstrap"
    log "debootstrap bookworm (minbase, python3 python3-venv libusb-1.0-0) from the apt mirror"
    debootstrap --variant=minbase --include=python3,python3-venv,libusb-1.0-0 \
        bookworm "$root" "$mirror" >"$WORK/debootstrap.log" 2>&1 \
        || die "debootstrap failed: $(tail -3 "$WORK/debootstrap.log")"
    rm -rf "$root"/var/cache/apt/archives/*.deb "$root"/var/lib/apt/lists/*
    tar -C "$root" -c . | docker import \
        --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
        --change 'ENV LANG=C.UTF-8' \
        --change 'CMD ["/bin/bash"]' - "$LOCAL_BASE" >/dev/null
    rm -rf "$root"
}

if docker image inspect "$ONLINE_BASE" >/dev/null 2>&1 \
    || timeout 60 docker pull -q "$ONLINE_BASE" >/dev/null 2>&1; then
    BASE=$ONLINE_BASE
else
    BASE=$LOCAL_BASE
    docker image inspect "$LOCAL_BASE" >/dev/null 2>&1 || make_local_base
fi
log "base image: $BASE"

# --- wheels and the image --------------------------------------------------------------------
rm -rf "$WHEELS"
log "building the wheels here (pip wheel)"
PIP_CACHE=()
[ "$COLD" = 0 ] || PIP_CACHE=(--no-cache-dir)
# A fixed zip timestamp makes the project's wheel the same bytes while its sources are: then the
# image's install layer comes from docker's build cache instead of being rebuilt every run.
SOURCE_DATE_EPOCH=315532800 python3 -m pip wheel --quiet "${PIP_CACHE[@]}" --wheel-dir "$WHEELS" . \
    || die "pip wheel failed"
log "docker build -t $IMAGE (BASE=$BASE, WHEELS=$WHEELS)"
# The build stage is tagged too, so that the earlier runs' images, and only they, are left
# untagged: pruning those keeps the disk from filling up and this run's build cache intact.
for target in build ""; do
    docker build -q -t "$IMAGE${target:+-$target}" ${target:+--target "$target"} \
        --build-arg BASE="$BASE" --build-arg WHEELS="$WHEELS" . \
        >>"$WORK/build.log" 2>&1 || die "docker build failed: $(tail -5 "$WORK/build.log")"
done
docker image prune -f >/dev/null

# --- 1. --version, --help ------------------------------------------------------------------
want=$(python3 -m fvs_rsi --version)
got=$(docker run --rm "$IMAGE" --version 2>&1) || true
help_out=$(docker run --rm "$IMAGE" --help 2>&1) && help_rc=0 || help_rc=$?
if [ "$got" = "$want" ] && [ "$help_rc" = 0 ] && grep -q 'serve' <<<"$help_out"; then
    verdict 1 PASS "--version says '$got', --help exits 0 and lists serve"
else
    verdict 1 FAIL "--version said '$got' (want '$want'), --help exit $help_rc"
fi

# --- 2. no mounted config ------------------------------------------------------------------
out=$(docker run --rm "$IMAGE" 2>&1) && rc=0 || rc=$?
lines=$(grep -c . <<<"$out" || true)
if [ "$rc" = 2 ] && grep -q 'docker run' <<<"$out" && ! grep -q Traceback <<<"$out"; then
    verdict 2 PASS "exit 2, $lines line(s): $out"
else
    verdict 2 FAIL "exit $rc (want 2 and a hint with 'docker run ... -v ...'): $(head -3 <<<"$out")"
fi

# --- realtime ---------------------------------------------------------------------------------
# The service asks for SCHED_FIFO (realtime_priority) as it would in a cell, outside as root and
# inside as the unprivileged user, which needs `--ulimit rtprio`. Docker can only grant a limit
# the host has: where it refuses (a host rtprio hard limit of 0), the script gives the container's
# service the same priority from outside (chrt on its host pid), so both runs are alike; and the
# demo (check 5), whose emulator and service both run inside, runs as the image's root instead.
# On a cgroup v1 host with RT group scheduling a container may run SCHED_FIFO only within an RT
# budget (--cpu-rt-runtime), which docker's parent cgroup lacks unless dockerd was started with
# --cpu-rt-runtime: the script then gives that cgroup the budget, and takes it back at the end.
# Under cgroup v1 all of a container's processes together weigh one ordinary task (1024 shares)
# against every task outside: on a loaded host the camera worker inside would get a fraction of
# what it gets outside. 4096 gives the container about the weight of the service's own tasks
# outside (its loop, the camera worker and their busy threads).
PRIORITY=10
RT=(--cap-add SYS_NICE --cpu-shares 4096)
DEMO_USER=()
if [ -f "$RT_CGROUP" ]; then
    if [ "$(cat "$RT_CGROUP")" -lt "$RT_PARENT_US" ]; then
        RT_CGROUP_WAS=$(cat "$RT_CGROUP")
        echo "$RT_PARENT_US" >"$RT_CGROUP" || die "cannot give $RT_CGROUP an RT budget"
        log "docker's cgroup had an RT budget of $RT_CGROUP_WAS us/s: $RT_PARENT_US for this run"
    fi
    RT+=(--cpu-rt-runtime="$RT_CONTAINER_US")
fi
if docker run --rm --ulimit rtprio=95 "$IMAGE" --version >/dev/null 2>&1; then
    RT+=(--ulimit rtprio=95)
    RT_FROM_OUTSIDE=0
else
    RT_FROM_OUTSIDE=1
    DEMO_USER=(--user 0)
    log "--ulimit rtprio=95 refused here (host rtprio hard limit $(ulimit -Hr)): SCHED_FIFO" \
        "$PRIORITY given to the container's service from outside (chrt); the demo runs as root"
fi

# --- 3. and 4.: serve against the emulator, outside and inside, then stop it -----------------
PORT=$(python3 -c 'import socket; s = socket.socket(2, 2); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
CELL="$WORK/cell.toml"
python3 scripts/docker_checks.py cell "$CELL" "$PORT" "$PRIORITY"
chmod 644 "$CELL"

start_emulator() { # start_emulator TAG: the emulator on the host, in the background
    python3 -m sim --sensor "127.0.0.1:$PORT" --start=1400,0,1200,0,0,0 --duration 600 \
        --realtime-priority $((PRIORITY + 10)) \
        --summary "$WORK/emu-$1.json" >"$WORK/emu-$1.log" 2>&1 &
    echo $! >"$WORK/emu-$1.pid"
}
wait_emulator() { # wait_emulator TAG: its exit code
    local pid rc=0
    pid=$(cat "$WORK/emu-$1.pid")
    wait "$pid" || rc=$?
    rm -f "$WORK/emu-$1.pid"
    return $rc
}
wait_for_line() { # wait_for_line PATTERN SECONDS COMMAND...: until COMMAND's output matches
    local pattern=$1 seconds=$2
    shift 2
    for _ in $(seq $((seconds * 5))); do "$@" 2>&1 | grep -q "$pattern" && return 0; sleep 0.2; done
    return 1
}
last_summary() { "$@" 2>&1 | grep '"event": *"summary"' | tail -1 || true; }
field() { sed -nE "s/.*\"$1\": *\"?([a-z_0-9.]+)\"?.*/\1/p"; } # field KEY <<<JSON-LINE
converged_and_tracking() { # the service's own view: |e| small, then a summary saying tracking
    local line err t0=$SECONDS near=0
    while [ $((SECONDS - t0)) -lt "$RUN_MAX_S" ]; do
        sleep 1
        line=$(last_summary "$@")
        err=$(field error_norm_mm <<<"$line")
        if [ "$near" = 0 ] && [ -n "$err" ] && [ "$err" != null ] \
            && python3 -c "import sys; sys.exit(not $err < $STOP_AT_E_MM)"; then
            near=1 # from now on: the next summary that says tracking (a starved camera worker
            # can make the supervisor hold now and then: that is not the state to stop in)
        fi
        [ "$near" = 1 ] && [ "$(field state <<<"$line")" = tracking ] && return 0
    done
    return 1
}

# Outside: the same service, same config, same emulator.
python3 -m fvs_rsi serve --config "$CELL" >"$WORK/serve-outside.log" 2>&1 &
echo $! >"$WORK/serve-outside.pid"
wait_for_line '"serving"' 60 cat "$WORK/serve-outside.log" || die "serve did not start outside"
start_emulator outside
converged_and_tracking cat "$WORK/serve-outside.log" || log "outside: not converged in $RUN_MAX_S s"
kill -TERM "$(cat "$WORK/serve-outside.pid")"
wait "$(cat "$WORK/serve-outside.pid")" && outside_rc=0 || outside_rc=$?
rm -f "$WORK/serve-outside.pid"
wait_emulator outside || true

# Inside.
docker rm -f "$NAME" >/dev/null 2>&1 || true
docker run -d --name "$NAME" --network host "${RT[@]}" --stop-timeout "$STOP_TIMEOUT_S" \
    -v "$CELL:/etc/fvs-rsi/config.toml:ro" "$IMAGE" serve >/dev/null
wait_for_line '"serving"' 60 docker logs "$NAME" || die "serve did not start in the container"
if [ "$RT_FROM_OUTSIDE" = 1 ]; then
    chrt --fifo --reset-on-fork --pid "$PRIORITY" "$(docker inspect -f '{{.State.Pid}}' "$NAME")"
fi
start_emulator inside
converged_and_tracking docker logs "$NAME" || log "inside: not converged in $RUN_MAX_S s"
state=$(last_summary docker logs "$NAME" | field state)
uid_line=$(docker exec "$NAME" grep '^Uid:' /proc/1/status || true)
health=$(docker inspect -f '{{.State.Health.Status}}' "$NAME" 2>/dev/null || true)
t0=$(date +%s.%N)
docker stop -t "$STOP_TIMEOUT_S" "$NAME" >/dev/null
stop_s=$(python3 -c "import time; print(f'{time.time() - $t0:.2f}')")
inside_rc=$(docker inspect -f '{{.State.ExitCode}}' "$NAME")
docker logs "$NAME" >"$WORK/serve-inside.log" 2>&1
wait_emulator inside || true

if detail=$(python3 scripts/docker_checks.py run "$WORK/emu-inside.json" "$CELL" 2>&1); then
    verdict 3 PASS "in the container: $detail"
else
    verdict 3 FAIL "in the container: $detail"
fi
outside_detail=$(python3 scripts/docker_checks.py run "$WORK/emu-outside.json" "$CELL" 2>&1) || true
log "outside the container (exit $outside_rc): $outside_detail"

stop_detail=$(python3 scripts/docker_checks.py stop "$WORK/emu-inside.json" 2>&1) && stop_ok=1 || stop_ok=0
if [ "$stop_ok" = 1 ] && [ "$state" = tracking ] && [ "$inside_rc" = 0 ] \
    && python3 -c "import sys; sys.exit(not $stop_s < $STOP_TIMEOUT_S)"; then
    verdict 4 PASS "docker stop while $state: exit $inside_rc after $stop_s s (timeout ${STOP_TIMEOUT_S} s); $stop_detail"
else
    verdict 4 FAIL "docker stop while '$state': exit $inside_rc after $stop_s s (timeout ${STOP_TIMEOUT_S} s); $stop_detail"
fi
timing=$(python3 scripts/docker_checks.py timing "$WORK/emu-outside.json" "$WORK/emu-inside.json" 2>&1) \
    && log "timing (target met): $timing" || log "timing (target NOT met): $timing"
log "health status while serving: ${health:-none}"

# --- 5. non-root inside; the demo in the image ------------------------------------------------
uid=$(awk '{print $2}' <<<"$uid_line")
demo_out=$(docker run --rm --network none "${RT[@]}" "${DEMO_USER[@]}" -e FVS_CONFIG= \
    "$IMAGE" demo --duration "$DEMO_S" --no-plots --out /tmp/demo 2>&1) \
    && demo_rc=0 || demo_rc=$?
converged=$(grep -o '"converged": *[a-z]*' <<<"$demo_out" | tail -1 || true)
if [ -n "$uid" ] && [ "$uid" != 0 ] && [ "$demo_rc" = 0 ]; then
    verdict 5 PASS "serve ran as uid $uid; demo in the image (--network none${DEMO_USER[*]:+, as root}): exit 0, $converged"
else
    verdict 5 FAIL "serve ran as uid '${uid:-?}'; demo exit $demo_rc, ${converged:-no summary}"
fi

exit "$FAILED"
