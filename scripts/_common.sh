# Shared by scripts/make-certs.sh and scripts/make-credentials.sh: sourced, not run.
# Sets ROOT (the repository) and PYTHON (the repository's .venv, else python3, unless
# PYTHON is set), and defines:
#   need_openssl PROG                   exit 1 unless openssl is on PATH
#   refuse_tracked_dir PROG DIR PATH... exit 1 if DIR is inside the repository and any
#                                       PATH (relative to DIR) would not be git-ignored:
#                                       secrets never in the repository

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ -z "${PYTHON:-}" ]]; then
    if [[ -x "$ROOT/.venv/bin/python" ]]; then PYTHON="$ROOT/.venv/bin/python"; else PYTHON=python3; fi
fi

need_openssl() {
    command -v openssl >/dev/null || { echo "$1: openssl not found" >&2; exit 1; }
}

refuse_tracked_dir() {
    local prog="$1" dir="$2" probe
    shift 2
    git -C "$ROOT" rev-parse --is-inside-work-tree >/dev/null 2>&1 || return 0
    case "$dir/" in
        "$ROOT"/*) ;;
        *) return 0 ;;
    esac
    for probe in "$@"; do
        if ! git -C "$ROOT" check-ignore -q --no-index "$dir/$probe"; then
            echo "$prog: $dir is inside the repository and not git-ignored;" \
                 "use a directory outside it or one listed in .gitignore (secrets/)" >&2
            exit 1
        fi
    done
}

# parse_args PROG ARGS...: the command line ``DIR [SCENARIO] [--force] [-h|--help]``
# plus the script's own options: sets DIR, SCENARIO (a later positional replaces it) and
# FORCE=1; hands any other option to the script's `option ARGS...` function, which sets
# TAKEN to the words it used (it stays 0 for an unknown option: usage). DIR is required.
parse_args() {
    local prog="$1"
    shift
    while [[ $# -gt 0 ]]; do
        case "$1" in
            -h|--help) usage 0 ;;
            --force) FORCE=1; shift ;;
            -*) TAKEN=0
                option "$@"
                [[ "$TAKEN" -gt 0 ]] || { echo "$prog: unknown option $1" >&2; usage; }
                shift "$TAKEN" ;;
            *) if [[ -z "$DIR" ]]; then DIR="$1"; else SCENARIO="$1"; fi; shift ;;
        esac
    done
    [[ -n "$DIR" ]] || usage
}
