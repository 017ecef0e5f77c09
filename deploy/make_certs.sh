#!/usr/bin/env bash
# Make a private certificate authority and the certificates of a gaitevo deployment, with openssl.
#
#   deploy/make_certs.sh OUT_DIR [BASE_STATION_NAME_OR_IP ...]
#
# OUT_DIR gets (PEM files; every *-key.pem is a private key: keep it on its own machine, never commit it):
#   ca.pem, ca-key.pem                    the authority: ca.pem goes to every machine, ca-key.pem to none
#   basestation.pem, basestation-key.pem  the base station's server certificate (and its client certificate
#                                         for mutual TLS); its subject alternative names are "localhost",
#                                         127.0.0.1, "basestation" (the compose service) and every name or
#                                         IP address given after OUT_DIR: give the names the agents connect to
#   router.pem, router-key.pem            a Zenoh router's certificate (deploy/router/README.md), server and
#                                         client, common name "gaitevo-router", for the same names
#   ID.pem, ID-key.pem, ID.json5          each agent's own client certificate, whose common name is its id
#                                         (ID in $AGENTS, default "agent-1 agent-2 agent-3 agent-4"), and its
#                                         Zenoh configuration (deploy/zenoh/agent-mtls.json5 with its files):
#                                         robot-agent run --id ID --zenoh-config certs/ID.json5 ...
#   monitor.pem, monitor-key.pem          a monitor's client certificate, common name "gaitevo-monitor"
#
# basestation-acl.json5 lets each agent use only the keys of the id in its certificate. Certificates are
# valid for DAYS days (default 365; set DAYS=... to change). Re-running replaces them all.
set -euo pipefail

if [[ $# -lt 1 || "$1" == -* ]]; then
    sed -n '2,21p' "$0" | sed 's/^# \{0,1\}//'
    exit 2
fi
out=$1
shift
days=${DAYS:-365}
agents=${AGENTS:-agent-1 agent-2 agent-3 agent-4}
template="$(cd "$(dirname "$0")" && pwd)/zenoh/agent-mtls.json5"
for id in $agents; do
    if [[ ! "$id" =~ ^[A-Za-z0-9_.-]{1,64}$ || "$id" == gaitevo-* ]]; then
        echo "make_certs.sh: agent id '$id' must be 1-64 of A-Z a-z 0-9 _ . - and not start with gaitevo-" >&2
        exit 2
    fi
done
mkdir -p "$out"
cd "$out"
umask 077

san="DNS:localhost,IP:127.0.0.1,DNS:basestation"
for name in "$@"; do
    if [[ "$name" =~ ^[0-9.]+$ || "$name" == *:* ]]; then
        san="$san,IP:$name"
    else
        san="$san,DNS:$name"
    fi
done

key() { openssl ecparam -name prime256v1 -genkey -noout | openssl pkcs8 -topk8 -nocrypt -out "$1"; }

key ca-key.pem
openssl req -x509 -new -key ca-key.pem -sha256 -days "$days" -subj "/CN=gaitevo-ca" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
    -out ca.pem 2>/dev/null

issue() {  # issue NAME COMMON_NAME EXTENDED_KEY_USAGE [SUBJECT_ALT_NAMES]
    local name=$1 cn=$2 eku=$3 alt=${4:-}
    local ext
    ext=$(mktemp)
    {
        echo "basicConstraints=critical,CA:FALSE"
        echo "keyUsage=critical,digitalSignature"
        echo "extendedKeyUsage=$eku"
        if [[ -n "$alt" ]]; then echo "subjectAltName=$alt"; fi
    } >"$ext"
    key "$name-key.pem"
    openssl req -new -key "$name-key.pem" -subj "/CN=$cn" -out "$name.csr" 2>/dev/null
    openssl x509 -req -in "$name.csr" -CA ca.pem -CAkey ca-key.pem -CAcreateserial -sha256 -days "$days" \
        -extfile "$ext" -out "$name.pem" 2>/dev/null
    rm -f "$name.csr" "$ext"
}

issue basestation gaitevo-basestation serverAuth,clientAuth "$san"
issue router gaitevo-router serverAuth,clientAuth "$san,DNS:router"
for id in $agents; do
    issue "$id" "$id" clientAuth
    sed "s#certs/agent-1#certs/$id#g" "$template" >"$id.json5"
done
issue monitor gaitevo-monitor clientAuth
rm -f ca.srl
chmod 644 ./*.pem ./*.json5
chmod 600 ./*-key.pem
echo "certificates in $PWD (server names: $(echo "${san}" | sed "s/DNS://g; s/IP://g")); copy ca.pem everywhere, each *-key.pem only where it is used"
