# The compose demo with mutual TLS and access control (deploy/zenoh/basestation-acl.json5 and
# agent-mtls.json5). Make the certificates first, in ./certs next to docker-compose.yml:
#
#   deploy/make_certs.sh certs BASE_STATION_HOST
#   docker compose -f docker-compose.yml -f deploy/compose.secure.yml up --exit-code-from basestation
#
# Each agent has its own certificate and id (make_certs.sh issues agent-1 ... agent-4; the access control
# lets each use only its own keys), so agents are started one by one, not scaled: AGENT_ID picks one.
# On another machine, with ca.pem and that agent's AGENT_ID.pem, AGENT_ID-key.pem and AGENT_ID.json5 in
# certs/ (never the base station's or the CA's keys):
#
#   AGENT_ID=agent-2 BASESTATION_HOST=... docker compose -p robot-2 -f docker-compose.yml -f deploy/compose.secure.yml up --no-deps robot-agent
#
# The port is published on the host's loopback unless PUBLISH_ADDRESS=0.0.0.0 (safe here: TLS).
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
      - --id
      - ${AGENT_ID:-agent-1}
      - --zenoh-config
      - certs/${AGENT_ID:-agent-1}.json5  # in working_dir /data, as its paths expect
      - --connect
      - tls/${BASESTATION_HOST:-basestation}:7447
      - --pace
      - ${AGENT_PACE:-0}
    volumes:
      - ./certs:/data/certs:ro
