#!/usr/bin/env bash
# Set up fabric_dolfinx on Debian 12 / 13 and run the headline demo or the test suite.
#
#   bash scripts/setup.sh demo      install what is missing, run the headline scene on 2 MPI ranks
#   bash scripts/setup.sh test      install what is missing, run pytest serially and on 2 MPI ranks
#   bash scripts/setup.sh install   install what is missing, nothing else
#
# Installs only what is missing: Debian packages with apt (dolfinx, gmsh, pytest, MPI, ...), a
# venv .venv made from /usr/bin/python3 with --system-site-packages, and this package in editable
# mode with pip --no-deps --no-build-isolation --no-index (pip never downloads or builds anything).
# A second run with everything in place takes seconds.
set -euo pipefail

# ---- settings ------------------------------------------------------------------------------------
HEADLINE_SCENE="bias-extension"      # scene run by `setup.sh demo`
DEMO_OUT="results/demo"                # its output folder (relative to the repository)
NPROCS=2                               # MPI ranks for the demo and the parallel test run
TEST_TIMEOUT="${FDX_TEST_TIMEOUT:-1500}"   # s, per pytest run (a hung MPI run must not block CI)

APT_PACKAGES=(
  python3-dolfinx python3-gmsh python3-pytest python3-venv python3-matplotlib
  python3-setuptools python3-wheel openmpi-bin cmake python3-scipy
)
# Installed when the release has them, not required: meshio reads STL/Abaqus/OBJ tool files
# (without it those formats are refused with a message; .msh and CAD go through gmsh), numba
# compiles the meshed tools' nearest-facet search (without it a numpy path gives the same).
OPTIONAL_APT_PACKAGES=(python3-meshio python3-numba)

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SYS_PY=/usr/bin/python3
VENV="$REPO/.venv"
PY="$VENV/bin/python"
CLI="$VENV/bin/fabric-dolfinx"
LOGDIR="$REPO/results/test-logs"

say()  { printf '[setup] %s\n' "$*"; }
die()  { printf '[setup] ERROR: %s\n' "$*" >&2; exit 1; }

usage() {
  cat <<EOF
usage: bash scripts/setup.sh COMMAND

commands:
  demo      install what is missing, then run the headline scene '$HEADLINE_SCENE'
            on $NPROCS MPI ranks; results go to $DEMO_OUT/
  test      install what is missing, then run the test suite serially and on $NPROCS MPI ranks
  install   install what is missing, nothing else

Needs Debian 12 or 13, as root or as a user with password-less sudo.
EOF
}

# ---- 1. Debian packages --------------------------------------------------------------------------
install_debian_packages() {
  command -v dpkg-query >/dev/null 2>&1 || die "dpkg-query not found: this script needs Debian 12 or 13"
  local missing=() p
  for p in "${APT_PACKAGES[@]}"; do
    if [[ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)" != "install ok installed" ]]; then
      missing+=("$p")
    fi
  done
  if ((${#missing[@]} == 0)); then
    say "Debian packages: all ${#APT_PACKAGES[@]} present"
    return 0
  fi

  local sudo=()
  if [[ "$(id -u)" -ne 0 ]]; then
    if command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
      sudo=(sudo)
    else
      printf '[setup] ERROR: missing Debian packages, and this user is neither root nor has password-less sudo.\n' >&2
      printf '[setup] Ask an administrator to run:\n\n    apt-get install %s\n\n' "${missing[*]}" >&2
      exit 1
    fi
  fi

  say "Debian packages missing: ${missing[*]}"
  say "running apt-get update and apt-get install (this takes a few minutes on a fresh machine)"
  # A failing extra source (a third-party repository) must not stop us if Debian's own work.
  if ! "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -q; then
    say "WARNING: apt-get update reported errors; trying the install anyway"
  fi
  "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive \
    apt-get install -y -q -o Dpkg::Use-Pty=0 "${missing[@]}" \
    || die "apt-get install failed for: ${missing[*]}"

  for p in "${missing[@]}"; do
    [[ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)" == "install ok installed" ]] \
      || die "package $p is still not installed after apt-get install"
  done
}

install_optional_packages() {
  local p sudo=()
  [[ "$(id -u)" -ne 0 ]] && command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null && sudo=(sudo)
  for p in "${OPTIONAL_APT_PACKAGES[@]}"; do
    if [[ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)" == "install ok installed" ]]; then
      continue
    fi
    if [[ "$(id -u)" -ne 0 && ${#sudo[@]} -eq 0 ]]; then
      say "optional package $p missing (no root): its features fall back or are refused with a message"
      continue
    fi
    "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q -o Dpkg::Use-Pty=0 "$p" \
      >/dev/null 2>&1 && say "optional package $p installed" \
      || say "optional package $p not available here: its features fall back or are refused with a message"
  done
}

# ---- 2. virtual environment ----------------------------------------------------------------------
venv_ok() {
  [[ -x "$PY" && -f "$VENV/pyvenv.cfg" ]] || return 1
  grep -Eq '^include-system-site-packages *= *true' "$VENV/pyvenv.cfg" || return 1
  # The venv must run the same interpreter as /usr/bin/python3 (not one left over from an older
  # Debian, or copied from elsewhere) and see Debian's dolfinx.
  [[ "$("$PY" -c 'import sys; print(sys.version_info[:2])' 2>/dev/null)" == \
     "$("$SYS_PY" -c 'import sys; print(sys.version_info[:2])')" ]] || return 1
  "$PY" -c 'import dolfinx' >/dev/null 2>&1
}

make_venv() {
  "$SYS_PY" -c 'import dolfinx' >/dev/null 2>&1 \
    || die "$SYS_PY cannot import dolfinx although python3-dolfinx is installed"
  if venv_ok; then
    say "venv: $VENV present"
    return 0
  fi
  if [[ -e "$VENV" ]]; then
    say "venv: $VENV is unusable (other Python, or no system site packages); making it anew"
    rm -rf -- "$VENV"
  fi
  say "venv: creating $VENV (with system site packages)"
  "$SYS_PY" -m venv --system-site-packages "$VENV"
  venv_ok || die "the new venv $VENV cannot import dolfinx"
}

# ---- 3. the package, editable --------------------------------------------------------------------
package_ok() {
  [[ -x "$CLI" ]] || return 1
  # find_spec locates the package without running its code, so a package that is mid-edit (and
  # fails to import) is not reinstalled every time; it must resolve to THIS repository.
  local origin
  origin="$(cd / && "$PY" -c '
import importlib.util as u
s = u.find_spec("fabric_dolfinx")
print(s.origin if s and s.origin else "")' 2>/dev/null)" || return 1
  [[ "$origin" == "$REPO/fabric_dolfinx/__init__.py" ]]
}

install_package() {
  if package_ok; then
    say "package: fabric_dolfinx installed (editable) from $REPO"
    return 0
  fi
  say "package: installing fabric_dolfinx in editable mode (no downloads)"
  (cd "$REPO" && PIP_NO_INPUT=1 "$PY" -m pip install -q --disable-pip-version-check \
      --no-deps --no-build-isolation --no-index -e .) \
    || die "pip install -e . failed"
  package_ok || die "fabric_dolfinx is not importable from the venv after pip install -e ."
}

# ---- versions and MPI environment ----------------------------------------------------------------
print_versions() {
  local v deb
  v="$("$PY" -c 'import dolfinx; print(dolfinx.__version__)')"
  deb="$(dpkg-query -W -f='${Version}' python3-dolfinx 2>/dev/null || echo '?')"
  say "dolfinx version: $v (Debian python3-dolfinx $deb, Python $("$PY" -c 'import platform; print(platform.python_version())'), $(. /etc/os-release && echo "$PRETTY_NAME"))"
}

mpi_env() {
  # Open MPI refuses root without these; oversubscribe lets 2 ranks run on a 1-core machine
  # (Open MPI 4 reads OMPI_MCA_*, Open MPI 5 reads PRTE_MCA_*).
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
  export OMPI_MCA_rmaps_base_oversubscribe=1
  export PRTE_MCA_rmaps_default_mapping_policy=:oversubscribe
}

setup_all() {
  install_debian_packages
  install_optional_packages
  make_venv
  install_package
  print_versions
  say "set-up checked/done in ${SECONDS} s"
}

# ---- commands ------------------------------------------------------------------------------------
run_demo() {
  mpi_env
  cd "$REPO"
  say "demo: mpirun -n $NPROCS $CLI run $HEADLINE_SCENE --out $DEMO_OUT"
  mpirun -n "$NPROCS" "$CLI" run "$HEADLINE_SCENE" --out "$DEMO_OUT" \
    || die "the demo '$HEADLINE_SCENE' failed"
  say "demo: done; results in $REPO/$DEMO_OUT/"
}

pytest_status() {  # explain a pytest exit code
  case "$1" in
    0) echo "passed" ;;
    1) echo "tests failed" ;;
    5) echo "NO TESTS COLLECTED (counts as failure)" ;;
    124|137) echo "timed out after ${TEST_TIMEOUT} s" ;;
    *) echo "error (exit code $1)" ;;
  esac
}

run_tests() {
  mpi_env
  cd "$REPO"
  mkdir -p "$LOGDIR"
  local rc_serial=0 rc_mpi=0 r color=no
  # Under mpirun, pytest's output goes through a pseudo-terminal: ask for colour only if ours is one.
  [[ -t 1 ]] && color=yes

  say "tests (serial): $PY -m pytest tests --durations=20"
  local t0=$SECONDS
  timeout -k 30 "$TEST_TIMEOUT" "$PY" -m pytest tests --durations=20 || rc_serial=$?
  say "tests (serial): $(pytest_status "$rc_serial") ($((SECONDS - t0)) s)"

  # On $NPROCS ranks: rank 0 prints (-q), the other ranks write to $LOGDIR/mpi-rankN.log.
  # Each rank records its own exit code, so a failure on any rank fails the run.
  rm -f "$LOGDIR"/mpi-rank*.log "$LOGDIR"/mpi-rank*.rc
  say "tests ($NPROCS MPI ranks): mpirun -n $NPROCS $PY -m pytest tests -q  (ranks > 0 log to $LOGDIR/)"
  t0=$SECONDS
  # shellcheck disable=SC2016
  timeout -k 30 "$TEST_TIMEOUT" mpirun -n "$NPROCS" bash -c '
    r="${OMPI_COMM_WORLD_RANK:-${PMIX_RANK:-0}}"; log="$1"; shift
    rc=0
    if [[ "$r" == 0 ]]; then "$@" || rc=$?; else "$@" >"$log/mpi-rank$r.log" 2>&1 || rc=$?; fi
    echo "$rc" >"$log/mpi-rank$r.rc"
    exit "$rc"' rank-wrapper "$LOGDIR" "$PY" -m pytest tests -q --color="$color" || rc_mpi=$?
  for ((r = 0; r < NPROCS; r++)); do
    local f="$LOGDIR/mpi-rank$r.rc" c
    c="$(cat "$f" 2>/dev/null || echo missing)"
    if [[ "$c" != 0 ]]; then
      [[ "$c" == missing ]] && say "tests ($NPROCS MPI ranks): rank $r left no exit code (ended by mpirun or the timeout)" \
                            || say "tests ($NPROCS MPI ranks): rank $r: $(pytest_status "$c")"
      ((rc_mpi != 0)) || rc_mpi=1
      if ((r > 0)) && [[ -s "$LOGDIR/mpi-rank$r.log" ]]; then
        say "---- last lines of $LOGDIR/mpi-rank$r.log ----"; tail -n 40 "$LOGDIR/mpi-rank$r.log"
      fi
    fi
  done
  say "tests ($NPROCS MPI ranks): $(pytest_status "$rc_mpi") ($((SECONDS - t0)) s)"

  print_versions
  if ((rc_serial != 0 || rc_mpi != 0)); then
    say "RESULT: FAIL (serial: $(pytest_status "$rc_serial"); $NPROCS ranks: $(pytest_status "$rc_mpi"); ${SECONDS} s in all)"
    exit 1
  fi
  say "RESULT: PASS (serial and $NPROCS MPI ranks; ${SECONDS} s in all)"
}

case "${1:-}" in
  demo)    setup_all; run_demo ;;
  test)    setup_all; run_tests ;;
  install) setup_all ;;
  -h|--help|help) usage ;;
  *)       usage >&2; exit 2 ;;
esac
