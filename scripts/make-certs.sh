#!/usr/bin/env bash
# TLS certificates of a swarm deployment (openssl): a CA, the router's certificate and
# one client certificate per process (its CN is the process's Zenoh user name, which the
# router's access control matches in the TLS variant).
#
#   scripts/make-certs.sh DIR [SCENARIO] [--san NAME]... [--days N] [--force]
#
# DIR/tls/ (mode 0700) receives: ca.pem, ca.key (keep it offline once the certificates
# are issued), router.pem/router.key (server and client auth: a router joining another
# router presents it), and <user>.pem/<user>.key for every process of SCENARIO (default
# paper_pool: physics, camera, leader, robot1, robot2, wire, dashboard, record).
# The router certificate is valid for the names router (compose), localhost and
# 127.0.0.1, plus every --san (a DNS name or an IP address, e.g. --san host-a.example).
# Keys: ECDSA P-256, PKCS#8; certificates valid --days days (default 365).
# Then: scripts/make-credentials.sh DIR SCENARIO --tls.
set -euo pipefail

usage() { sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; exit "${1:-2}"; }

# shellcheck source=scripts/_common.sh
source "$(dirname "$0")/_common.sh"

DIR="" SCENARIO="paper_pool" DAYS=365 FORCE=0 SANS=(DNS:router DNS:localhost IP:127.0.0.1)
option() {
    case "$1" in
        --san) [[ $# -ge 2 ]] || usage
               if [[ "$2" =~ ^[0-9.]+$ || "$2" == *:*:* ]]; then SANS+=("IP:$2"); else SANS+=("DNS:$2"); fi
               TAKEN=2 ;;
        --days) [[ $# -ge 2 ]] || usage; DAYS="$2"; TAKEN=2 ;;
    esac
}
parse_args make-certs "$@"
need_openssl make-certs

DIR="$(realpath -m "$DIR")"
refuse_tracked_dir make-certs "$DIR" tls/x.key tls/x.pem   # keys never in the repository

umask 077
TLS="$DIR/tls"
mkdir -p "$TLS"
chmod 700 "$DIR" "$TLS"
if [[ -e "$TLS/ca.pem" && "$FORCE" -eq 0 ]]; then
    echo "make-certs: $TLS/ca.pem exists (--force to issue a new CA and certificates)" >&2
    exit 1
fi
USERS="$("$PYTHON" -m swarm.ops.compose users "$SCENARIO")"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT

cat > "$WORK/openssl.cnf" <<CNF
[req]
distinguished_name = dn
prompt = no
[dn]
CN = unused
[ca]
basicConstraints = critical, CA:TRUE, pathlen:0
keyUsage = critical, keyCertSign, cRLSign
subjectKeyIdentifier = hash
[router]
basicConstraints = critical, CA:FALSE
keyUsage = critical, digitalSignature
extendedKeyUsage = serverAuth, clientAuth
subjectAltName = $(IFS=,; echo "${SANS[*]}")
subjectKeyIdentifier = hash
authorityKeyIdentifier = keyid
[client]
basicConstraints = critical, CA:FALSE
keyUsage = critical, digitalSignature
extendedKeyUsage = clientAuth
subjectKeyIdentifier = hash
authorityKeyIdentifier = keyid
CNF

key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }
serial() { echo "0x$(openssl rand -hex 16)"; }

key "$TLS/ca.key"
openssl req -x509 -new -config "$WORK/openssl.cnf" -key "$TLS/ca.key" -subj "/CN=swarm-linkage CA" \
    -days "$DAYS" -set_serial "$(serial)" -extensions ca -out "$TLS/ca.pem"

issue() {  # issue NAME SECTION
    key "$TLS/$1.key"
    openssl req -new -config "$WORK/openssl.cnf" -key "$TLS/$1.key" -subj "/CN=$1" -out "$WORK/$1.csr"
    openssl x509 -req -in "$WORK/$1.csr" -CA "$TLS/ca.pem" -CAkey "$TLS/ca.key" -days "$DAYS" \
        -set_serial "$(serial)" -extfile "$WORK/openssl.cnf" -extensions "$2" -out "$TLS/$1.pem" 2>/dev/null
}
issue router router
for u in $USERS; do issue "$u" client; done
chmod 600 "$TLS"/*
for f in "$TLS"/*.pem; do
    [[ "$f" == "$TLS/ca.pem" ]] && continue
    openssl verify -CAfile "$TLS/ca.pem" "$f" >/dev/null
done
echo "$TLS"
