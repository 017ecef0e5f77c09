#!/usr/bin/env bash
# The compose demo in real containers, end to end, with podman (no Docker engine needed): `make
# compose-check` runs this after installing what it needs (deploy/system-packages.sh containers: podman, runc,
# debootstrap; podman-compose from PyPI into .venv).
#
#   deploy/check_compose.sh [plain|secure ...]      # default: both
#
# 1. The image: the Dockerfile built with podman on a Debian bookworm base made here from Debian's
#    packages (deploy/debian-base.sh, kept as localhost/gaitevo-base:bookworm) unless BASE names another
#    (BASE=python:3.11-slim-bookworm where a registry is reachable). The build reads this machine's CA
#    bundle and pip configuration (mounted for the build only, in no layer), so pip in the build reaches
#    PyPI as pip here does. Layers and pip's downloads are cached by podman between runs.
# 2. plain: docker-compose.yml, `up --scale robot-agent=3 --exit-code-from basestation`.
#    secure: with deploy/compose.secure.yml (mutual TLS and access control), fresh certificates
#    (deploy/make_certs.sh), the base station up, then agent-1, agent-2 and agent-3 each with its own
#    certificate (`AGENT_ID=agent-k podman-compose run -d --no-deps robot-agent`, as the file says).
# 3. Each waits for the base station to finish its run, checks the run directory on the "runs" volume
#    (summary.json finished with every evaluation, each candidate recorded once in results.jsonl, by the
#    agents of the containers), then `down --volumes` (and removes what that leaves: nothing stays).
#
# Each check is a compose project of its own (gaitevo-check-PID-NAME) in a temporary directory holding
# copies of the two compose files, on a free loopback port: a user's own gaitevo project is not touched.
# podman runs with deploy/podman/containers.conf (runc, explicit ulimits: what this kind of host needs).
# Prints each step's wall time. Needs root (rootful podman, debootstrap).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
export CONTAINERS_CONF=${CONTAINERS_CONF:-$root/deploy/podman/containers.conf}
compose=${COMPOSE:-$root/.venv/bin/podman-compose}
python=${PYTHON:-$root/.venv/bin/python}
base=${BASE:-localhost/gaitevo-base:bookworm}
image=localhost/gaitevo:latest
checks=("$@")
[[ ${#checks[@]} -gt 0 ]] || checks=(plain secure)
for check in "${checks[@]}"; do
    [[ "$check" == plain || "$check" == secure ]] || { echo "check_compose.sh: '$check' is not plain or secure" >&2; exit 2; }
done
export RUN_NAME=check GENERATIONS=2 POPULATION=4 SEED=1 LEASE_S=60
expected=6  # a population of 4, then the GA replaces half of it

step() { printf '%s check_compose: %s\n' "$(date -u +%H:%M:%S)" "$*"; }
timed() {  # timed WHAT LOG COMMAND...: run it with its output to LOG, say how long it took (or fail, showing LOG)
    local what=$1 log=$2 start=$SECONDS
    shift 2
    if ! "$@" >"$log" 2>&1; then
        tail -30 "$log" >&2
        echo "check_compose: $what FAILED (its output: $log)" >&2
        return 1
    fi
    step "$what: $((SECONDS - start)) s"
}

build() {
    if [[ "$base" == localhost/gaitevo-base:* ]]; then
        timed "the Debian base ($base)" /tmp/gaitevo-debian-base.log bash deploy/debian-base.sh "$base"
    fi
    local mounts=()
    for file in /etc/ssl/certs/ca-certificates.crt /etc/pip.conf; do
        [[ -f "$file" ]] && mounts+=(-v "$file:$file:ro")
    done
    timed "the image ($image, from $base)" /tmp/gaitevo-build.log \
        podman build "${mounts[@]}" --build-arg "BASE=$base" -t "$image" .
}

check_run() {  # check_run PROJECT: the run directory on the project's runs volume is complete
    local volume
    volume=$(podman volume inspect --format '{{.Mountpoint}}' "$1_runs")
    "$python" - "$volume/$RUN_NAME" "$expected" <<'EOF'
import json, sys
from collections import Counter
from pathlib import Path
run, expected = Path(sys.argv[1]), int(sys.argv[2])
summary = json.loads((run / "summary.json").read_text())
*lines, tail = (run / "results.jsonl").read_bytes().split(b"\n")
records = [json.loads(line) for line in lines]
ids = Counter(r["candidate_id"] for r in records)
agents = Counter(r["agent_id"] for r in records)
assert summary["finished"] and summary["evaluations"] == expected, summary
assert not tail and len(ids) == expected and set(ids.values()) == {1}, ids
print(f"check_compose: {run.name}: finished, {len(ids)} candidates recorded once each, by {dict(agents)}")
EOF
}

down() {  # down PROJECT COMPOSE_ARGS...: compose down, then what it leaves (podman-compose 1.6 fails to remove a
    # scaled service's containers when another depends on them, and `run` containers), so nothing is left
    local project=$1
    shift
    "$compose" "$@" down --volumes >>"$work/down.log" 2>&1 || true
    podman ps -aq --filter "label=io.podman.compose.project=$project" | xargs -r podman rm -f >/dev/null
    podman volume rm -f "${project}_runs" >/dev/null
    podman network rm -f "${project}_default" >/dev/null 2>&1 || true
}

free_port() { "$python" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

run_check() {  # run_check plain|secure
    local name=$1 work project files status
    work=$(mktemp -d /var/tmp/gaitevo-compose.XXXXXX)
    project=gaitevo-check-$$-$name
    mkdir -p "$work/deploy"
    cp docker-compose.yml "$work/"
    cp deploy/compose.secure.yml "$work/deploy/"
    files=(-p "$project" -f "$work/docker-compose.yml")
    export PUBLISH_PORT
    PUBLISH_PORT=$(free_port)
    if [[ "$name" == secure ]]; then
        files+=(-f "$work/deploy/compose.secure.yml")
        AGENTS="agent-1 agent-2 agent-3" bash deploy/make_certs.sh "$work/certs" >/dev/null
        chown -R 1000:1000 "$work/certs"  # the image's user reads them (keys stay mode 600)
    fi
    local start=$SECONDS
    set +e
    if [[ "$name" == plain ]]; then
        "$compose" "${files[@]}" up --no-build --scale robot-agent=3 --exit-code-from basestation >"$work/up.log" 2>&1
        status=$?
    else
        "$compose" "${files[@]}" up --no-build -d basestation >"$work/up.log" 2>&1
        for k in 1 2 3; do
            AGENT_ID=agent-$k "$compose" "${files[@]}" run -d --no-deps --name "${project}_agent-$k" robot-agent \
                >>"$work/up.log" 2>&1
        done
        status=$(podman wait "${project}_basestation_1" 2>>"$work/up.log")
    fi
    set -e
    step "$name: compose up until the run finished: $((SECONDS - start)) s (base station exit code $status)"
    if [[ "$status" != 0 ]] || ! check_run "$project"; then
        tail -40 "$work/up.log" >&2
        podman logs "${project}_basestation_1" 2>&1 | tail -20 >&2 || true
        down "$project" "${files[@]}"
        echo "check_compose: $name FAILED (compose output: $work/up.log)" >&2
        return 1
    fi
    timed "$name: compose down" "$work/down.log" down "$project" "${files[@]}"
    if [[ -n "$(podman ps -aq --filter "label=io.podman.compose.project=$project")" ]]; then
        echo "check_compose: $name: containers of $project are left after down" >&2
        return 1
    fi
    rm -rf "$work"
}

total=$SECONDS
build
for check in "${checks[@]}"; do
    run_check "$check"
done
step "all checks passed in $((SECONDS - total)) s"
