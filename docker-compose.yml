# The gaitevo demo: a base station and robot agents that scale, each in its own container.
#
#   docker compose build
#   docker compose up --scale robot-agent=4 --exit-code-from basestation
#
# The base station waits for remote agents (--agents 0) on tcp/0.0.0.0:7447 inside the compose network
# (plain TCP, hence --insecure: anyone who reaches the port can join the run, PROTOCOL.md, Trust), published
# on the host's loopback port 7447 only; set PUBLISH_ADDRESS=0.0.0.0 to let other machines' agents in
# (better: the TLS set-up below). Each agent connects to tcp/basestation:7447. The run
# is written to the "runs" volume, as /data/runs/$RUN_NAME; `docker compose up` again resumes it where it
# stopped (or says it is complete): a new run needs a new RUN_NAME. Knobs, from the environment or a .env
# file: RUN_NAME, GENERATIONS, POPULATION, SEED, LEASE_S, AGENT_PACE, BASESTATION_HOST, PUBLISH_ADDRESS,
# PUBLISH_PORT. Tested in real containers with podman by deploy/check_compose.sh (make compose-check).
# Secure set-up (mutual TLS, access control) and two machines: deploy/compose.secure.yml, README.md.
name: gaitevo

x-gaitevo: &gaitevo
  build: .
  image: gaitevo:latest
  working_dir: /data
  init: true

services:
  basestation:
    <<: *gaitevo
    environment:
      MUJOCO_GL: egl
      RUN_NAME: ${RUN_NAME:-demo}
      GENERATIONS: ${GENERATIONS:-8}
      POPULATION: ${POPULATION:-10}
      SEED: ${SEED:-0}
      LEASE_S: ${LEASE_S:-60}
    command:
      - sh
      - -ec
      - |
        run="runs/$${RUN_NAME}"
        if [ -f "$$run/config.json" ]; then exec basestation resume "$$run"; fi
        exec basestation evolve --run-dir "$$run" --agents 0 --listen tcp/0.0.0.0:7447 --insecure --generations "$$GENERATIONS" --population "$$POPULATION" --seed "$$SEED" --lease-s "$$LEASE_S"
    ports:
      - "${PUBLISH_ADDRESS:-127.0.0.1}:${PUBLISH_PORT:-7447}:7447"
    volumes:
      - runs:/data/runs

  robot-agent:
    <<: *gaitevo
    environment:
      MUJOCO_GL: egl
    command:
      - robot-agent
      - run
      - --connect
      - tcp/${BASESTATION_HOST:-basestation}:7447
      - --pace
      - ${AGENT_PACE:-0}
    depends_on:
      - basestation
    restart: on-failure

volumes:
  runs:
