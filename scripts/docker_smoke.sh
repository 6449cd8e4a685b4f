#!/usr/bin/env bash
# One command that proves the Docker image (`make docker-smoke`): an engine (a private one when
# none answers, installed from Debian's docker.io if missing), a base image (python:3.11-slim,
# or a Debian bookworm stand-in made with mmdebstrap when no registry is reachable), an offline
# build from a wheelhouse, then the container run with a token and a mounted volume: checkpoint
# import, /map and /propose through the Python client, the HEALTHCHECK reporting healthy, the
# server running as non-root without SAPIEN, a clean stop. Ends with PASS or FAIL.
#
# Environment (all optional):
#   PYTHON       host Python with the project's client and models (default .venv/bin/python, else python3)
#   BASE_IMAGE   base image; default python:3.11-slim if present or pullable, else the stand-in
#   WHEELHOUSE   wheels folder inside the repo (default wheels; filled by scripts/wheelhouse.sh
#                when empty); ONLINE=1 builds from the public indexes instead
#   SMOKE_DATA   working folder: the private engine's data root, the base tarball, the volume
#                (default /tmp/biadapt-docker-smoke)
#   IMAGE        tag to build (default biadapt:smoke)
#   CLEAN_ENGINE_DATA=1  also delete the private engine's data root (its layer cache) at the end
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON=${PYTHON:-$([[ -x .venv/bin/python ]] && echo .venv/bin/python || echo python3)}
WHEELHOUSE=${WHEELHOUSE:-wheels}
SMOKE_DATA=$(mkdir -p "${SMOKE_DATA:-/tmp/biadapt-docker-smoke}" && cd "${SMOKE_DATA:-/tmp/biadapt-docker-smoke}" && pwd)
IMAGE=${IMAGE:-biadapt:smoke}
STANDIN=local/bookworm-python3
CONTAINER=biadapt-smoke-$$
TOKEN=smoke-$(od -An -N8 -tx1 /dev/urandom | tr -d ' \n')
VOLUME=$SMOKE_DATA/volume-$$
ENGINE_PID=
STEP="start"
export DOCKER_BUILDKIT=0  # the classic builder: no buildx plugin needed, same on every engine

say() { printf '[%s] %s\n' "$(date -u +%H:%M:%S)" "$*"; }
step() { STEP=$1; say "== step $STEP"; }
fail() { say "FAILED: $*"; exit 1; }

cleanup() {
    local rc=$?
    trap - EXIT
    set +e
    if [[ -n ${DOCKER_READY:-} ]]; then
        docker rm -f "$CONTAINER" >/dev/null 2>&1
    fi
    rm -rf "$VOLUME"
    if [[ -n $ENGINE_PID ]]; then
        say "stopping the private Docker engine (pid $ENGINE_PID)"
        kill "$ENGINE_PID" 2>/dev/null
        for _ in $(seq 60); do kill -0 "$ENGINE_PID" 2>/dev/null || break; sleep 0.5; done
        kill -0 "$ENGINE_PID" 2>/dev/null && say "the engine did not stop within 30 s (pid $ENGINE_PID)"
        umount "$SMOKE_DATA/engine/exec/netns/default" 2>/dev/null  # dockerd leaves its network namespace mounted
        if [[ ${CLEAN_ENGINE_DATA:-0} == 1 ]]; then
            rm -rf "$SMOKE_DATA/engine"
        else
            say "engine data kept for cached rebuilds: $SMOKE_DATA/engine ($(du -sh "$SMOKE_DATA/engine" 2>/dev/null | cut -f1); CLEAN_ENGINE_DATA=1 removes it)"
        fi
    fi
    if [[ $rc == 0 ]]; then say "docker smoke: PASS"; else say "docker smoke: FAIL (at step $STEP)"; fi
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

step "1/9 Docker engine"
if docker info >/dev/null 2>&1; then
    say "using the engine that answers (${DOCKER_HOST:-default socket})"
else
    [[ $(id -u) == 0 ]] || fail "no Docker engine answers, and starting a private one needs root"
    if ! command -v dockerd >/dev/null; then
        say "installing Debian's docker.io"
        DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends docker.io
    fi
    engine=$SMOKE_DATA/engine
    mkdir -p "$engine"
    export DOCKER_HOST=unix://$engine/docker.sock
    # Private socket, vfs storage (works on any file system), no iptables or bridge (the host's
    # network stays untouched; containers use --network host). Niced: the machine is shared.
    nice -n 10 dockerd --storage-driver=vfs --iptables=false --ip6tables=false --bridge=none \
        --data-root "$engine/root" --exec-root "$engine/exec" --pidfile "$engine/docker.pid" \
        -H "$DOCKER_HOST" >"$engine/dockerd.log" 2>&1 &
    ENGINE_PID=$!
    for _ in $(seq 60); do docker info >/dev/null 2>&1 && break; kill -0 $ENGINE_PID || fail "dockerd exited: $(tail -5 "$engine/dockerd.log")"; sleep 1; done
    docker info >/dev/null 2>&1 || fail "dockerd did not answer within 60 s (log: $engine/dockerd.log)"
    say "started a private engine: pid $ENGINE_PID, $DOCKER_HOST, data root $engine/root"
fi
DOCKER_READY=1
say "engine $(docker version --format '{{.Server.Version}}'), storage $(docker info --format '{{.Driver}}')"

step "2/9 base image"
if [[ -z ${BASE_IMAGE:-} ]]; then
    if docker image inspect python:3.11-slim >/dev/null 2>&1 || timeout 60 docker pull -q python:3.11-slim >/dev/null 2>&1; then
        BASE_IMAGE=python:3.11-slim
    else
        BASE_IMAGE=$STANDIN
        say "python:3.11-slim can be neither found nor pulled: using a Debian bookworm stand-in ($STANDIN)"
    fi
fi
if [[ $BASE_IMAGE == "$STANDIN" ]] && ! docker image inspect "$STANDIN" >/dev/null 2>&1; then
    command -v mmdebstrap >/dev/null || DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends mmdebstrap
    say "mmdebstrap: Debian bookworm minbase with CPython 3.11 (python3, python3-venv)"
    nice -n 10 mmdebstrap --quiet --variant=minbase --include=python3,python3-venv,passwd,ca-certificates \
        bookworm "$SMOKE_DATA/bookworm-python3.tar"
    docker import "$SMOKE_DATA/bookworm-python3.tar" "$STANDIN" >/dev/null
    rm -f "$SMOKE_DATA/bookworm-python3.tar"
fi
say "base $BASE_IMAGE: $(docker run --rm --network host "$BASE_IMAGE" python3 --version)"

step "3/9 wheelhouse"
build_args=(--build-arg "BASE_IMAGE=$BASE_IMAGE")
if [[ ${ONLINE:-0} == 1 ]]; then
    say "ONLINE=1: torch and the rest from the public indexes"
else
    if [[ -z $(ls "$WHEELHOUSE"/torch-*.whl 2>/dev/null) ]]; then
        PYTHON=$PYTHON bash scripts/wheelhouse.sh "$WHEELHOUSE"
    fi
    say "offline build from $WHEELHOUSE/: $(ls "$WHEELHOUSE" | wc -l) files, $(du -sh "$WHEELHOUSE" | cut -f1), $(basename "$(ls "$WHEELHOUSE"/torch-*.whl)")"
    build_args+=(--build-arg "WHEELHOUSE=$WHEELHOUSE")
fi

step "4/9 build $IMAGE"
started=$(date +%s)
docker build --network host "${build_args[@]}" -t "$IMAGE" .
say "built $IMAGE in $(( $(date +%s) - started )) s; size $(docker image inspect -f '{{.Size}}' "$IMAGE" | awk '{printf "%.2f GB", $1/1e9}')"

step "5/9 run with a token and a mounted volume"
mkdir -p "$VOLUME"
chown 10001 "$VOLUME" 2>/dev/null || chmod 0777 "$VOLUME"  # the server runs as uid 10001
PORT=$("$PYTHON" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
# Host networking: a private engine has no bridge. Elsewhere `-p 8000:8000` is the usual way.
BIADAPT_TOKEN=$TOKEN docker run -d --name "$CONTAINER" --network host -e BIADAPT_TOKEN \
    -e BIADAPT_PORT="$PORT" -e BIADAPT_HOST=127.0.0.1 -v "$VOLUME:/data" "$IMAGE" >/dev/null
URL=http://127.0.0.1:$PORT
for _ in $(seq 120); do
    "$PYTHON" -c "import urllib.request; urllib.request.urlopen('$URL/healthz', timeout=1)" 2>/dev/null && break
    [[ $(docker inspect -f '{{.State.Running}}' "$CONTAINER") == true ]] || fail "the container exited: $(docker logs --tail 20 "$CONTAINER" 2>&1)"
    sleep 1
done
say "container $CONTAINER serves $URL (volume $VOLUME on /data)"

step "6/9 checkpoint import, /map and /propose through the client"
"$PYTHON" scripts/docker_smoke_client.py --url "$URL" --token "$TOKEN" --volume "$VOLUME/checkpoints"
owner=$(stat -c %u "$(find "$VOLUME/checkpoints" -name model.safetensors | head -1)")
[[ $owner == 10001 ]] || fail "the stored checkpoint belongs to uid $owner, not the container's 10001"
say "the stored checkpoint on the host volume belongs to uid $owner"

step "7/9 HEALTHCHECK reports healthy"
for _ in $(seq 150); do
    health=$(docker inspect -f '{{.State.Health.Status}}' "$CONTAINER")
    [[ $health == healthy || $health == unhealthy ]] && break
    sleep 1
done
[[ $health == healthy ]] || fail "health status '$health': $(docker inspect -f '{{json .State.Health.Log}}' "$CONTAINER")"
say "health: $health (probe exit $(docker inspect -f '{{(index .State.Health.Log 0).ExitCode}}' "$CONTAINER"))"

step "8/9 non-root, no SAPIEN"
user=$(docker inspect -f '{{.Config.User}}' "$IMAGE")
uid=$(docker exec "$CONTAINER" awk '/^Uid:/ {print $2}' /proc/1/status)
[[ $uid != 0 ]] || fail "the server process (pid 1) runs as root"
say "image user '$user'; the server process runs as uid $uid"
docker exec "$CONTAINER" python -c "
import importlib.util, sys
present = [m for m in ('sapien', 'sim_harness') if importlib.util.find_spec(m)]
sys.exit(f'installed in the image: {present}' if present else 0)"
say "neither sapien nor sim_harness is installed in the image"

step "9/9 stop"
docker stop -t 30 "$CONTAINER" >/dev/null
code=$(docker inspect -f '{{.State.ExitCode}}' "$CONTAINER")
docker logs --tail 4 "$CONTAINER" 2>&1 | sed 's/^/  server: /'
[[ $code == 0 ]] || fail "the server exited with $code on docker stop"
say "stopped cleanly (exit code $code)"
