#!/usr/bin/env bash
# deploy/check-image.sh: builds the ckcm image and checks it for real. Run as root from
# anywhere (it works from the repository root). Where the public registry's base images
# (rust:1.95-bookworm, debian:bookworm-slim) are not available locally, it makes its own:
# a Debian bookworm root filesystem from debootstrap imported with `docker import`, and a
# builder from it plus this machine's Rust toolchain and CA bundle. Then it runs the
# container with tokens and checks: health SERVING, a call without a token refused, a
# viewer's write refused, a paper run through the container, the non-root user,
# `docker stop` (SIGTERM) → exit 0 with the interrupted run's recording closed; then
# deploy/compose.yaml up (ckcmd + ckcm-plant as its remote rig) and a paper run on it.
# Prints PASS/FAIL per check; exits 1 if any check failed (2 if it could not get that
# far). Environment: IMAGE (ckcm:check), KEEP=1 keeps the container and volume.
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
IMAGE=${IMAGE:-ckcm:check}
NAME=ckcm-check-$$
VOLUME=ckcm-check-data-$$
LOCAL_BASE=ckcm-local/bookworm:latest
LOCAL_BUILDER=ckcm-local/rust:1.95-bookworm
FAILS=0
WORK=""
START=$(date +%s)

say() { printf '[%4ss] %s\n' "$(($(date +%s) - START))" "$*"; }
die() { say "ERROR: $*"; exit 2; }
pass() { say "PASS $*"; }
fail() { say "FAIL $*"; FAILS=$((FAILS + 1)); }

cleanup() {
    if [ -n "$WORK" ]; then rm -rf "$WORK"; fi
    if [ "${KEEP:-0}" != 1 ]; then
        docker rm -f "$NAME" >/dev/null 2>&1 || true
        docker volume rm "$VOLUME" >/dev/null 2>&1 || true
    fi
}
trap cleanup EXIT

# Polls COMMAND every 0.2 s until it succeeds or SECONDS pass; 1 on timeout.
wait_for() {
    local seconds=$1
    shift
    local deadline=$(($(date +%s) + seconds))
    until "$@" >/dev/null 2>&1; do
        [ "$(date +%s)" -lt "$deadline" ] || return 1
        sleep 0.2
    done
}

# --- tools and engine --------------------------------------------------------------
[ "$(id -u)" = 0 ] || die "run as root (it installs packages and may start dockerd)"
missing=()
command -v dockerd >/dev/null || missing+=(docker.io)
command -v debootstrap >/dev/null || missing+=(debootstrap)
if [ ${#missing[@]} -gt 0 ]; then
    say "installing ${missing[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
fi
if ! docker info >/dev/null 2>&1; then
    say "no Docker engine answers: starting dockerd (log /var/log/ckcm-check-dockerd.log)"
    nohup dockerd >/var/log/ckcm-check-dockerd.log 2>&1 &
    wait_for 60 docker info || die "dockerd did not answer within 60 s"
fi
say "engine: Docker $(docker version --format '{{.Server.Version}}')"

# RUN --mount needs BuildKit: the CLI's buildx plugin, or a client (< 23) with BuildKit
# built in, such as Debian bookworm's docker.io.
BUILD=(docker build)
if ! docker buildx version >/dev/null 2>&1; then
    if [ -x /usr/bin/docker ] && /usr/bin/docker version --format '{{.Client.Version}}' | grep -q '^20\.'; then
        BUILD=(env DOCKER_BUILDKIT=1 /usr/bin/docker build)
    else
        export DOCKER_BUILDKIT=1
    fi
fi

# --- base images -------------------------------------------------------------------
mirror() {
    # The Debian mirror this machine's apt uses (deb822 or one-line sources).
    local uri
    uri=$(grep -hE '^(URIs:|deb )' /etc/apt/sources.list /etc/apt/sources.list.d/*.sources \
        /etc/apt/sources.list.d/*.list 2>/dev/null | grep -v -- '-security' \
        | grep -oE 'https?://[^ ]+/debian/?' | head -1 || true)
    echo "${uri:-http://deb.debian.org/debian}"
}

BUILDER_IMAGE=rust:1.95-bookworm
RUNTIME_IMAGE=debian:bookworm-slim
if ! docker image inspect "$RUNTIME_IMAGE" >/dev/null 2>&1; then
    RUNTIME_IMAGE=$LOCAL_BASE
    if ! docker image inspect "$LOCAL_BASE" >/dev/null 2>&1; then
        WORK=$(mktemp -d /var/tmp/ckcm-check.XXXXXX)
        MIRROR=$(mirror)
        say "debian:bookworm-slim is not local: debootstrap bookworm from $MIRROR"
        debootstrap --variant=minbase bookworm "$WORK/rootfs" "$MIRROR" >"$WORK/debootstrap.log" 2>&1 \
            || { tail -20 "$WORK/debootstrap.log"; die "debootstrap failed"; }
        rm -rf "$WORK"/rootfs/var/cache/apt/archives/*.deb "$WORK"/rootfs/var/lib/apt/lists/*
        tar -C "$WORK/rootfs" -c . | docker import - "$LOCAL_BASE" >/dev/null
        rm -rf "$WORK/rootfs"
        say "imported $LOCAL_BASE ($(docker image inspect -f '{{.Size}}' "$LOCAL_BASE") bytes)"
    fi
fi
if ! docker image inspect "$BUILDER_IMAGE" >/dev/null 2>&1; then
    BUILDER_IMAGE=$LOCAL_BUILDER
    if ! docker image inspect "$LOCAL_BUILDER" >/dev/null 2>&1; then
        TOOLCHAIN=$(rustc --print sysroot 2>/dev/null) || die "no Rust toolchain on this machine"
        [ -x "$TOOLCHAIN/bin/cargo" ] || die "$TOOLCHAIN has no cargo"
        say "rust:1.95-bookworm is not local: builder from $RUNTIME_IMAGE + $TOOLCHAIN"
        [ -n "$WORK" ] || WORK=$(mktemp -d /var/tmp/ckcm-check.XXXXXX)
        cat >"$WORK/Dockerfile" <<EOF
FROM $RUNTIME_IMAGE
RUN apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends gcc libc6-dev ca-certificates \
    && rm -rf /var/lib/apt/lists/*
COPY ca-certificates.crt /etc/ssl/certs/ca-certificates.crt
COPY rust/ /usr/local/rust/
ENV CARGO_HOME=/usr/local/cargo PATH=/usr/local/rust/bin:/usr/local/cargo/bin:/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin
RUN cargo --version && rustc --version
EOF
        # The context is streamed: the Dockerfile, the CA bundle and the toolchain
        # (bin, lib, libexec; not its 800 MB of docs) under rust/.
        tar -c -C "$WORK" Dockerfile -C /etc/ssl/certs ca-certificates.crt \
            -C "$TOOLCHAIN" --transform 's,^\(bin\|lib\|libexec\)\(/\|$\),rust/\1\2,' bin lib libexec \
            | "${BUILD[@]}" --network host -t "$LOCAL_BUILDER" - >"$WORK/builder.log" 2>&1 \
            || { tail -30 "$WORK/builder.log"; die "builder image failed"; }
        say "built $LOCAL_BUILDER"
    fi
fi

# --- the image ---------------------------------------------------------------------
say "docker build $IMAGE (BUILDER_IMAGE=$BUILDER_IMAGE RUNTIME_IMAGE=$RUNTIME_IMAGE)"
BUILD_LOG=/var/tmp/ckcm-check-build.log
build_start=$(date +%s)
(cd "$ROOT" && "${BUILD[@]}" --network host --progress plain \
    --build-arg BUILDER_IMAGE="$BUILDER_IMAGE" --build-arg RUNTIME_IMAGE="$RUNTIME_IMAGE" \
    -f deploy/Dockerfile -t "$IMAGE" .) >"$BUILD_LOG" 2>&1 \
    || { tail -40 "$BUILD_LOG"; die "docker build failed (log $BUILD_LOG)"; }
say "built $IMAGE in $(($(date +%s) - build_start)) s ($(docker image inspect -f '{{.Size}}' "$IMAGE") bytes)"

# --- the container -----------------------------------------------------------------
token() { od -An -tx1 -N32 /dev/urandom | tr -d ' \n'; }
OPERATOR=$(token)
VIEWER=$(token)
# Real-time limits as a lab PC would give them, where this machine's own hard limits
# allow raising them (a container cannot get more than dockerd has).
LIMITS=(--cap-add SYS_NICE --cap-add IPC_LOCK)
[ "$(ulimit -Hr)" = unlimited ] || [ "$(ulimit -Hr)" -ge 95 ] && LIMITS+=(--ulimit rtprio=95)
[ "$(ulimit -Hl)" = unlimited ] && LIMITS+=(--ulimit memlock=-1)
say "real-time options for the container: ${LIMITS[*]} (hard limits here: rtprio $(ulimit -Hr), memlock $(ulimit -Hl) KiB)"
run_container() {
    docker run -d --name "$NAME" -p 127.0.0.1::50051 -v "$VOLUME:/var/lib/ckcm" "${LIMITS[@]}" \
        -e CKCM_OPERATOR_TOKEN="$OPERATOR" -e CKCM_VIEWER_TOKEN="$VIEWER" \
        -e CKCM__SERVER__LOCK_MEMORY=true "$IMAGE" >/dev/null || die "docker run failed"
    PORT=$(docker port "$NAME" 50051/tcp | head -1 | sed 's/.*://')
    SERVER=http://127.0.0.1:$PORT
}
# ckcmctl: this machine's build, else the image's (host network, the published port).
CTL_BIN=${CKCMCTL:-}
if [ -z "$CTL_BIN" ]; then
    for c in "$ROOT/target/debug/ckcmctl" "$ROOT/target/release/ckcmctl"; do
        if [ -x "$c" ]; then CTL_BIN=$c; fi
    done
fi
ctl() {
    if [ -n "$CTL_BIN" ]; then
        "$CTL_BIN" --server "$SERVER" "$@"
    else
        docker run --rm --network host --entrypoint ckcmctl "$IMAGE" --server "$SERVER" "$@"
    fi
}
say "ckcmctl: ${CTL_BIN:-the one in the image}"

run_container
say "container $NAME on $SERVER"
if wait_for 60 ctl --timeout 2 health; then
    pass "health SERVING within 60 s ($(ctl health 2>&1 | tr '\n' ' '))"
else
    fail "health not SERVING within 60 s"
    docker logs "$NAME" 2>&1 | tail -20
    exit 1
fi

out=$(ctl rigs list 2>&1) && fail "a call without a token was accepted" \
    || { grep -q UNAUTHENTICATED <<<"$out" && pass "no token → UNAUTHENTICATED" \
        || fail "no token → $out (want UNAUTHENTICATED)"; }
out=$(ctl --token "$VIEWER" rigs list 2>&1) && pass "viewer may read (rigs list)" \
    || fail "viewer read refused: $out"
out=$(ctl --token "$VIEWER" controllers create --law linear 2>&1) \
    && fail "a viewer created a controller" \
    || { grep -q PERMISSION_DENIED <<<"$out" && pass "viewer write → PERMISSION_DENIED" \
        || fail "viewer write → $out (want PERMISSION_DENIED)"; }

paper_start=$(date +%s)
if out=$(ctl --token "$OPERATOR" paper --duration 2 2>&1); then
    if grep -q SYN-TDE-NFTSMC <<<"$out" || grep -qi nftsmc <<<"$out"; then
        pass "paper run (five laws, 2 s each, ACCELERATED) completed in $(($(date +%s) - paper_start)) s"
        head -9 <<<"$out" | sed 's/^/        /'
    else
        fail "paper printed no table: $out"
    fi
else
    fail "paper failed: $out"
fi

uid=$(docker exec "$NAME" sh -c 'awk "/^Uid:/{print \$2}" /proc/1/status')
[ "$uid" = 10001 ] && pass "ckcmd (pid 1) runs as uid $uid (ckcm), not root" \
    || fail "ckcmd runs as uid $uid (want 10001)"
# What real-time setup the daemon got here (informational: it depends on the host).
docker logs "$NAME" 2>&1 | grep -E 'real-time settings|memory locked|lock_memory|SCHED_FIFO|cpu_affinity' \
    | sed -E 's/^.*"fields":\{//; s/\},"target".*$//; s/^/        log: /' | head -4

# A REALTIME run going when docker stop sends SIGTERM: it must end SHUTDOWN, recorded.
# (No heartbeats are sent: the longest window keeps the run alive until the stop.)
ctlr=$(ctl --token "$OPERATOR" controllers create --law syn-tde-nftsmc | awk 'NR==1{print $1}') \
    || die "controllers create failed"
run=$(ctl --token "$OPERATOR" runs start --controller "$ctlr" --clock realtime --duration 60 \
    --heartbeat-window 60 2>/dev/null | awk 'NR==2{print $1}') || die "runs start failed"
say "REALTIME run $run of $ctlr started"
running() { ctl --token "$VIEWER" --output json runs get "$run" | grep -qE '"ticks_done": *[0-9]{4,}'; }
wait_for 20 running || fail "run $run did not reach 1000 ticks within 20 s"
say "REALTIME $run: $(ctl --token "$VIEWER" --output json runs get "$run" | grep -E '"realtime_(elevated|cpus)"' | tr -d ' \n')"
stop_start=$(date +%s)
docker stop -t 30 "$NAME" >/dev/null
code=$(docker inspect -f '{{.State.ExitCode}}' "$NAME")
[ "$code" = 0 ] && pass "docker stop (SIGTERM) → exit code 0 in $(($(date +%s) - stop_start)) s" \
    || fail "docker stop → exit code $code (want 0)"
docker logs "$NAME" 2>&1 | grep -q 'every run stopped and recorded' \
    && pass "log: every run stopped and recorded" || fail "no 'every run stopped and recorded' in the log"
docker rm "$NAME" >/dev/null

run_container
wait_for 60 ctl --timeout 2 health || fail "restarted container not SERVING within 60 s"
got=$(ctl --token "$VIEWER" --output json runs get "$run" 2>&1 || true)
if grep -q '"state": *"RUN_STATE_ENDED"' <<<"$got" && grep -q '"end_reason": *"END_REASON_SHUTDOWN"' <<<"$got"; then
    pass "after restart $run is ENDED/SHUTDOWN (recording closed, not INTERRUPTED)"
else
    fail "after restart $run: $(grep -E '"state"|"end_reason"' <<<"$got" | tr -d '\n ')"
fi
lines=$(ctl --token "$VIEWER" recordings export "$run" 2>/dev/null | wc -l)
[ "$lines" -gt 1 ] && pass "recordings export $run: $lines CSV lines" \
    || fail "recordings export $run gave $lines lines"

# --- the rig stand-in and the compose file ------------------------------------------
if docker run --rm --entrypoint ckcm-sweep "$IMAGE" --help >/dev/null 2>&1; then
    pass "ckcm-sweep is in the image and runs (--help)"
else
    fail "ckcm-sweep --help failed in the image"
fi
if docker run --rm --entrypoint ckcm-plant "$IMAGE" --help >/dev/null 2>&1; then
    pass "ckcm-plant is in the image and runs (--help)"
else
    fail "ckcm-plant --help failed in the image"
fi

# deploy/compose.yaml for real: ckcmd + ckcm-plant as its remote rig `lab`, a paper run
# on the remote rig through the compose network. The compose tool Debian ships is
# docker-compose (1.29); the CLI plugin is used where it is installed instead.
if docker compose version >/dev/null 2>&1; then
    COMPOSE=(docker compose)
else
    command -v docker-compose >/dev/null || {
        say "installing docker-compose"
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq docker-compose >/dev/null
    }
    COMPOSE=(docker-compose)
fi
PROJECT=ckcm-check-$$
COMPOSE_FILES=(-f "$ROOT/deploy/compose.yaml")
# The real-time override only where this machine's hard limits let dockerd grant it.
if { [ "$(ulimit -Hr)" = unlimited ] || [ "$(ulimit -Hr)" -ge 95 ]; } && [ "$(ulimit -Hl)" = unlimited ]; then
    COMPOSE_FILES+=(-f "$ROOT/deploy/compose.realtime.yaml")
    say "compose: with compose.realtime.yaml"
else
    say "compose: without compose.realtime.yaml (hard limits here: rtprio $(ulimit -Hr), memlock $(ulimit -Hl) KiB); checking that it merges"
    CKCM_OPERATOR_TOKEN=x CKCM_VIEWER_TOKEN=x "${COMPOSE[@]}" -f "$ROOT/deploy/compose.yaml" \
        -f "$ROOT/deploy/compose.realtime.yaml" config -q \
        && pass "compose.yaml + compose.realtime.yaml merge" || fail "compose.realtime.yaml does not merge"
fi
compose() {
    CKCM_IMAGE=$IMAGE CKCM_OPERATOR_TOKEN=$OPERATOR CKCM_VIEWER_TOKEN=$VIEWER \
        "${COMPOSE[@]}" -p "$PROJECT" "${COMPOSE_FILES[@]}" "$@"
}
compose_down() { compose down -v >/dev/null 2>&1 || true; }
trap 'compose_down; cleanup' EXIT
say "compose tool: $("${COMPOSE[@]}" version 2>/dev/null | head -1)"
if out=$(compose config -q 2>&1); then
    pass "compose.yaml is valid ($("${COMPOSE[@]}" version --short 2>/dev/null || true))"
else
    fail "compose config: $out"
fi
if compose up -d >/dev/null 2>&1; then
    SERVER=http://127.0.0.1:50051
    if wait_for 60 ctl --timeout 2 health; then
        pass "compose: ckcmd SERVING on 127.0.0.1:50051"
        connected() { ctl --token "$VIEWER" --output json rigs describe lab | grep -q '"LINK_STATE_CONNECTED"'; }
        if wait_for 30 connected; then
            pass "compose: rig lab (ckcm-plant on the compose network) CONNECTED"
        else
            fail "compose: rig lab never CONNECTED: $(ctl --token "$VIEWER" rigs describe lab 2>&1 | tr '\n' ' ')"
        fi
        if out=$(ctl --token "$OPERATOR" paper --rig lab --duration 2 2>&1) && grep -qi nftsmc <<<"$out"; then
            pass "compose: paper run on the remote rig lab (lockstep over UDP) completed"
            head -9 <<<"$out" | sed 's/^/        /'
        else
            fail "compose: paper --rig lab: $out"
        fi
        # Lockstep carries exact f64: the remote rig's metrics are the in-process rig's,
        # but AAEE, which needs the plant's true H (a rig does not send it: null).
        lab_json=$(ctl --token "$OPERATOR" paper --rig lab --duration 2 --json 2>&1 || true)
        sim_json=$(ctl --token "$OPERATOR" paper --rig sim0 --duration 2 --json 2>&1 || true)
        if out=$(python3 - "$lab_json" "$sim_json" <<'PY' 2>&1
import json, sys
lab, sim = (json.loads(a) for a in sys.argv[1:3])
n = 0
for a, b in zip(lab["schemes"], sim["schemes"], strict=True):
    assert a["aaee_n"] is None, a
    for key in set(a) | set(b):
        if key != "aaee_n":
            assert a[key] == b[key], (a["scheme"], key, a[key], b[key])
            n += 1
print(n)
PY
        ); then
            pass "compose: paper --json on lab (over UDP) = on sim0 (in-process), $out values exactly (AAEE null on lab: no true H)"
        else
            fail "compose: paper --json on lab and sim0 differ: $out"
        fi
    else
        fail "compose: ckcmd not SERVING within 60 s"
        compose logs --tail 20 2>&1 | tail -20
    fi
else
    fail "compose up: $(compose up -d 2>&1 | tail -5)"
fi
compose_down

say "done: $FAILS failed"
[ "$FAILS" = 0 ]
