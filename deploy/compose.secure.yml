# The compose demo with mutual TLS and access control (deploy/zenoh/basestation-acl.json5 and
# agent-mtls.json5). Make the certificates first, in ./certs next to docker-compose.yml:
#
#   deploy/make_certs.sh certs BASE_STATION_HOST
#   docker compose -f docker-compose.yml -f deploy/compose.secure.yml up --scale robot-agent=4 --exit-code-from basestation
#
# Agents on another machine (with the same certs/ minus the base station's and the CA's keys):
#
#   BASESTATION_HOST=... docker compose -f docker-compose.yml -f deploy/compose.secure.yml up --no-deps --scale robot-agent=4 robot-agent
#
# Paths are relative to docker-compose.yml (the first file), as compose resolves them.
services:
  basestation:
    command:
      - sh
      - -ec
      - |
        run="runs/$${RUN_NAME}"
        if [ -f "$$run/config.json" ]; then exec basestation resume "$$run"; fi
        exec basestation evolve --run-dir "$$run" --agents 0 --listen tls/0.0.0.0:7447 --zenoh-config /opt/gaitevo/deploy/zenoh/basestation-acl.json5 --generations "$$GENERATIONS" --population "$$POPULATION" --seed "$$SEED" --lease-s "$$LEASE_S"
    volumes:
      - ./certs:/data/certs:ro

  robot-agent:
    command:
      - robot-agent
      - run
      - --zenoh-config
      - /opt/gaitevo/deploy/zenoh/agent-mtls.json5
      - --connect
      - tls/${BASESTATION_HOST:-basestation}:7447
      - --pace
      - ${AGENT_PACE:-0}
    volumes:
      - ./certs:/data/certs:ro
