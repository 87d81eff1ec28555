#!/usr/bin/env bash
# Per-deployment Zenoh credentials of a swarm: one random password per process, the
# router's dictionary file, the secured router config and one client config per process.
#
#   scripts/make-credentials.sh DIR [SCENARIO] [--ns NS] [--tls] [--endpoint E] [--force]
#
# DIR (created mode 0700, must not be tracked by git) receives, all mode 0600:
#   passwords.txt                 usrpwd dictionary of the router (user:password lines)
#   router-secure.json5           router config: usrpwd + access control, dictionary_file
#                                 = DIR/passwords.txt (router-secure-tls.json5 with --tls)
#   clients/<user>.json5          client config of each process: its user and password
#                                 (swarm <command> ... --config DIR/clients/<user>.json5)
#   docker-compose.secure.yml     compose override mounting into each container only its
#                                 own client config (docker compose -f docker-compose.yml
#                                 -f DIR/docker-compose.secure.yml up)
# Users: physics, camera, leader, robot<id> for each robot of SCENARIO (default
# paper_pool), wire, dashboard, record. The access-control policy is generated from the
# scenario (robot ids) by `python -m swarm.ops.compose` (docs/DEPLOYMENT.md, "Security").
# --tls: run scripts/make-certs.sh DIR first; the configs then use TLS with mutual
# authentication (DIR/tls/). --endpoint: connect endpoint written in the client configs
# (default tcp/127.0.0.1:7447 or tls/127.0.0.1:7447; `--connect` on a command overrides
# it). Existing passwords are kept unless --force (which rotates them all).
set -euo pipefail

usage() { sed -n '2,25p' "$0" | sed 's/^# \{0,1\}//'; exit "${1:-2}"; }

# shellcheck source=scripts/_common.sh
source "$(dirname "$0")/_common.sh"

DIR="" SCENARIO="paper_pool" FORCE=0 EXTRA=()
option() {
    case "$1" in
        --ns|--endpoint) [[ $# -ge 2 ]] || usage; EXTRA+=("$1" "$2"); TAKEN=2 ;;
        --tls) EXTRA+=(--tls); TAKEN=1 ;;
    esac
}
parse_args make-credentials "$@"

need_openssl make-credentials
DIR="$(realpath -m "$DIR")"
# Secrets never in the repository (checked before anything is created).
refuse_tracked_dir make-credentials "$DIR" passwords.txt clients/x.json5

umask 077
mkdir -p "$DIR/clients"
chmod 700 "$DIR" "$DIR/clients"

USERS="$("$PYTHON" -m swarm.ops.compose users "$SCENARIO")"
DICT="$DIR/passwords.txt"
if [[ -s "$DICT" && "$FORCE" -eq 0 ]]; then
    echo "make-credentials: keeping the passwords of $DICT (--force to rotate them)" >&2
    for u in $USERS; do
        grep -q "^$u:" "$DICT" || echo "$u:$(openssl rand -hex 24)" >> "$DICT"
    done
else
    TMP="$(mktemp "$DIR/.passwords.XXXXXX")"
    for u in $USERS; do echo "$u:$(openssl rand -hex 24)"; done > "$TMP"
    mv -f "$TMP" "$DICT"
fi
chmod 600 "$DICT"

"$PYTHON" -m swarm.ops.compose secure "$SCENARIO" --dir "$DIR" ${EXTRA[@]+"${EXTRA[@]}"}
echo "$DICT"
