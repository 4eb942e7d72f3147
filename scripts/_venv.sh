# Sourced by scripts/demo and scripts/test: make sure .venv exists with the pinned
# dependencies of pyproject.toml. Usage: `source scripts/_venv.sh runtime|all` (always
# name it: a sourced file without arguments sees the caller's own arguments).
#   runtime        the runtime only: what `planner solve/view/plot` need; wheels only,
#                  so neither root nor a compiler is needed (scripts/demo)
#   all            runtime + simulator + sweeps + test tools (scripts/test; pycddlib-standalone
#                  builds its bundled cddlib with gcc)
# Idempotent: a stamp per extras set holds the hash of pyproject.toml and skips pip when
# nothing changed; an `all` install also satisfies a runtime-only request.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
PY="$VENV/bin/python"
case "${1:-}" in
    runtime) EXTRAS="" ;;
    all) EXTRAS=all ;;
    *) echo "[setup] _venv.sh needs 'runtime' or 'all', got '${1:-}'" >&2; exit 2 ;;
esac
WANT="$(sha256sum "$ROOT/pyproject.toml" | cut -d' ' -f1)"
_stamp() { echo "$VENV/.cwc-planner-installed-${1:-runtime}"; }
_installed() { [ -f "$(_stamp "$1")" ] && [ "$(cat "$(_stamp "$1")")" = "$WANT" ]; }
if ! command -v python3 >/dev/null 2>&1; then
    echo "[setup] python3 (>= 3.10) is needed and was not found on PATH" >&2
    exit 1
fi
if [ ! -x "$PY" ]; then
    echo "[setup] creating $VENV"
    python3 -m venv "$VENV"
fi
if _installed "$EXTRAS" || { [ -z "$EXTRAS" ] && _installed all; }; then
    :
else
    target="$ROOT${EXTRAS:+[$EXTRAS]}"
    echo "[setup] installing pinned dependencies${EXTRAS:+ with extras [$EXTRAS]} into .venv (a few minutes the first time)"
    start=$SECONDS
    "$PY" -m pip install -q --disable-pip-version-check --upgrade pip
    if [ -z "$EXTRAS" ]; then
        # Runtime wheels only: fail here, clearly, rather than try to compile something.
        "$PY" -m pip install -q --disable-pip-version-check --only-binary :all: -r <(
            "$PY" -c 'import tomllib,sys; print("\n".join(tomllib.load(open(sys.argv[1],"rb"))["project"]["dependencies"]))' \
                "$ROOT/pyproject.toml")
        "$PY" -m pip install -q --disable-pip-version-check --no-deps -e "$ROOT"
    else
        "$PY" -m pip install -q --disable-pip-version-check -e "$target"
    fi
    echo "$WANT" > "$(_stamp "$EXTRAS")"
    echo "[setup] done in $((SECONDS - start)) s"
fi
# BLAS/OpenMP threads spin on 2 cores and double Ipopt's time.
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}" OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}" MKL_NUM_THREADS="${MKL_NUM_THREADS:-1}"
