#!/usr/bin/env bash
# The mutation run over the physics modules (docs/testing.md).
#
#   tests/mutation/run.sh [-j JOBS] [-r REV] [-t TESTS_REV] [-o OUT] [-a] [-c] [-S OLD_OUT] [TARGET ...]
#
# For each target of tests/mutation/targets.txt (all, or those named) cosmic-ray mutates one module, one
# mutant at a time, and runs that target's named subset of fast tests with the JIT disabled; a mutant
# survives when they all pass. A target's sample column keeps every k-th mutant (sample.py); -a keeps all.
# -c continues the sessions already under OUT (their copies' sources restored first, in case a run was
# stopped in the middle of a mutant). -S OLD_OUT runs again only the mutants that survived in OLD_OUT's
# sessions, on the same code (each session's own REV), with the tests of TESTS_REV (default HEAD): what the
# tests added since kill. Each target runs in a scratch copy of the repository under OUT (default
# /tmp/saltation-mutation): cosmic-ray edits the files it mutates in place, so the working tree is never
# touched. The copy holds src/ and pyproject.toml of REV (default HEAD) and tests/ of TESTS_REV (default REV;
# an earlier commit measures the tests as they were), with this directory's files always from the working
# tree. JOBS targets run at once (default 2), each under nice -n 10. At the end, tests/mutation/report.py
# prints the score and the surviving mutants.
#
# Environment: COSMIC_RAY, the folder of the cosmic-ray executables (default ~/.venvs/cosmic-ray/bin, see
# docs/testing.md); PYTHON, the interpreter that has saltation's dependencies (default: python3 on PATH).
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(git -C "$here" rev-parse --show-toplevel)"
jobs=2
rev=HEAD
tests_rev=
out=/tmp/saltation-mutation
all=0
continue=0
old_out=
while getopts "j:r:t:o:acS:" opt; do
  case "$opt" in
    S) old_out="$(cd "$OPTARG" && pwd)" ;;
    a) all=1 ;;
    c) continue=1 ;;
    j) jobs="$OPTARG" ;;
    r) rev="$OPTARG" ;;
    t) tests_rev="$OPTARG" ;;
    o) out="$OPTARG" ;;
    *) sed -n '2,20p' "$0"; exit 2 ;;
  esac
done
shift $((OPTIND - 1))
[ -n "$old_out" ] && tests_rev="${tests_rev:-HEAD}"
tests_rev="$(git -C "$repo" rev-parse "${tests_rev:-$rev}")"
rev="$(git -C "$repo" rev-parse "$rev")"
cr="${COSMIC_RAY:-$HOME/.venvs/cosmic-ray/bin}"
py="$("${PYTHON:-python3}" -c 'import sys; print(sys.executable)')"
[ -x "$cr/cosmic-ray" ] || { echo "no cosmic-ray in $cr (set COSMIC_RAY; docs/testing.md)" >&2; exit 2; }
mkdir -p "$out"
out="$(cd "$out" && pwd)"

# name|module|timeout [s]|sample|pytest arguments (the named subset), one target a line
mapfile -t targets < <(grep -v '^\s*\(#\|$\)' "$here/targets.txt")
if [ $# -gt 0 ]; then
  wanted=" $* "
  mapfile -t targets < <(printf '%s\n' "${targets[@]}" | while IFS='|' read -r name rest; do
    name="$(echo "$name" | xargs)"
    [[ "$wanted" == *" $name "* ]] && echo "$name|$rest"
  done)
fi

run_target() {
  IFS='|' read -r name module timeout sample args <<<"$1"
  name="$(echo "$name" | xargs)"; module="$(echo "$module" | xargs)"; timeout="$(echo "$timeout" | xargs)"
  sample="$(echo "$sample" | xargs)"; [ "$all" = 1 ] && sample=1
  args="$(echo "$args" | sed 's/^ *//;s/ *$//')"
  local tree="$out/$name"
  if [ "$continue" = 1 ] && [ -f "$tree/session.sqlite" ]; then
    git -C "$repo" archive "$(cat "$tree/rev")" src | tar -x -C "$tree"  # undo a mutant left by a stopped run
    cd "$tree"
    local t0=$SECONDS
    nice -n 10 "$cr/cosmic-ray" exec config.toml session.sqlite >> exec.log 2>&1
    echo "$name: continued, $((SECONDS - t0)) s more" | tee -a "$tree/time.txt"
    return 0
  fi
  if [ -n "$old_out" ]; then
    [ -f "$old_out/$name/session.sqlite" ] || { echo "$name: no session in $old_out" >&2; return 1; }
    rev="$(cat "$old_out/$name/rev")"
  fi
  rm -rf "$tree"
  mkdir -p "$tree"
  git -C "$repo" archive "$rev" src pyproject.toml | tar -x -C "$tree"
  git -C "$repo" archive "$tests_rev" tests | tar -x -C "$tree"
  echo "$rev" > "$tree/rev"
  echo "$tests_rev" > "$tree/tests_rev"
  rm -rf "$tree/tests/mutation"
  cp -r "$here" "$tree/tests/mutation"
  find "$tree" -name __pycache__ -prune -exec rm -rf {} +
  # every path the tests import from is the copy's; the numba cache of the copy (unused without the JIT)
  # no plugin autoloading (2 s of each mutant's 6 at start-up; hypothesis's @given needs none)
  local command="env NUMBA_DISABLE_JIT=1 NUMBA_NUM_THREADS=1 PYTEST_DISABLE_PLUGIN_AUTOLOAD=1"
  command+=" PYTHONPATH=$tree/src:$tree/tests/mutation"
  command+=" SALTATION_CACHE=$tree/.cache $py -m pytest -x -q -p no:cacheprovider -p nojit"
  command+=" -o addopts= --rootdir=$tree $args"
  sed -e "s#^module-path = .*#module-path = \"$module\"#" -e "s#^timeout = .*#timeout = $timeout#" \
    -e "s#^test-command = .*#test-command = \"$command\"#" \
    "$here/cosmic-ray.toml" > "$tree/config.toml"
  cd "$tree"
  local t0=$SECONDS
  # the subset must pass unmutated (and select tests: pytest exits 5 on none, which would count as a kill)
  if ! (eval "nice -n 10 $command" > "$tree/baseline.log" 2>&1); then
    echo "$name: the tests fail without a mutant, see $tree/baseline.log" >&2
    return 1
  fi
  local base=$((SECONDS - t0))
  if [ -n "$old_out" ]; then
    cp "$old_out/$name/session.sqlite" session.sqlite
    "$py" -c "import sqlite3, sys; c = sqlite3.connect(sys.argv[1]); \
c.execute(\"DELETE FROM work_results WHERE upper(test_outcome) = 'SURVIVED'\"); c.commit()" session.sqlite
  else
    "$cr/cosmic-ray" init config.toml session.sqlite > init.log 2>&1
    "$cr/cr-filter-operators" session.sqlite config.toml > filter.log 2>&1
    "$cr/python" "$here/sample.py" session.sqlite "$sample"
  fi
  nice -n 10 "$cr/cosmic-ray" exec config.toml session.sqlite > exec.log 2>&1
  echo "$name: baseline ${base} s, all mutants $((SECONDS - t0)) s" | tee "$tree/time.txt"
}
export -f run_target
export out rev tests_rev repo here cr py all continue old_out

t0=$SECONDS
printf '%s\n' "${targets[@]}" | xargs -d '\n' -P "$jobs" -I{} bash -c 'run_target "$1"' _ {}
echo "all targets: $((SECONDS - t0)) s wall, $jobs at a time"
"$py" "$here/report.py" "$cr" "$out" "${targets[@]}"
