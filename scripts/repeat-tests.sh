#!/usr/bin/env bash
# Find races by repetition: run the given integration test files N times in a row, with the
# machine idle and with a busy loop pinned to each core, and report every failure with its
# output. A race that fails one run in ten shows here, not by luck in CI.
#
#   scripts/repeat-tests.sh [N] [LOADS] [TEST_FILE ...]
#
#   N          repetitions per load (default 20)
#   LOADS      comma-separated, from: none, cpu (default none,cpu); cpu pins one busy loop
#              (default policy) to each core with taskset
#   TEST_FILE  files of tests/tests/ without .rs (default: faults pipeline remote)
#
# HIL_REPEAT_PAUSE=FILE: before each repetition, wait while FILE exists, and hold
# FILE.busy while one runs, so a developer can build between repetitions without loading
# them (touch FILE, wait for FILE.busy to go, build, remove FILE).
#
# Each run's log is ${HIL_REPEAT_LOGS:-target/repeat-tests}/<load>-<i>.log. The report
# lists, per test, its passes and failures under each load, then each failure: its log
# and the lines of its panic. Exit code 0 when every test passed every time.
set -euo pipefail
cd "$(dirname "$0")/.."
N="${1:-20}"
LOADS="${2:-none,cpu}"
shift 2 || shift $# || true
FILES=("$@")
[ ${#FILES[@]} -gt 0 ] || FILES=(faults pipeline remote)
LOGS="${HIL_REPEAT_LOGS:-target/repeat-tests}"
rm -rf "$LOGS"
mkdir -p "$LOGS"

ARGS=(--no-fail-fast)
for f in "${FILES[@]}"; do ARGS+=(--test "$f"); done

# Build once, unloaded (and set up the venv): the load is for the tests, not the compiler.
scripts/test.sh "${ARGS[@]}" --no-run >/dev/null 2>&1 || scripts/test.sh "${ARGS[@]}" --no-run

LOAD=()
stop_load() { for p in "${LOAD[@]}"; do kill "$p" 2>/dev/null || true; done; LOAD=(); }
trap stop_load EXIT
IFS=, read -r -a load_list <<<"$LOADS"
for load in "${load_list[@]}"; do
  case "$load" in
    none) ;;
    cpu)
      for c in $(seq 0 $(( $(nproc) - 1 ))); do
        taskset -c "$c" bash -c 'while :; do :; done' &
        LOAD+=("$!")
      done
      ;;
    *) echo "unknown load '$load' (allowed: none, cpu)" >&2; exit 2 ;;
  esac
  for i in $(seq "$N"); do
    if [ -n "${HIL_REPEAT_PAUSE:-}" ]; then
      while [ -e "$HIL_REPEAT_PAUSE" ]; do sleep 2; done
      touch "$HIL_REPEAT_PAUSE.busy"
    fi
    start=$(date +%s)
    log="$LOGS/$load-$i.log"
    if scripts/test.sh "${ARGS[@]}" >"$log" 2>&1; then rc=0; else rc=$?; fi
    [ -z "${HIL_REPEAT_PAUSE:-}" ] || rm -f "$HIL_REPEAT_PAUSE.busy"
    echo "$load $i/$N: exit $rc in $(( $(date +%s) - start )) s" >&2
  done
  stop_load
done
trap - EXIT

python3 - "$LOGS" "$N" "$LOADS" <<'EOF'
import collections, glob, os, re, sys
logs, n, loads = sys.argv[1], int(sys.argv[2]), sys.argv[3].split(",")
tally = collections.defaultdict(lambda: collections.Counter())
failures = []
for load in loads:
    for i in range(1, n + 1):
        path = f"{logs}/{load}-{i}.log"
        text = open(path, errors="replace").read()
        binary = "?"
        for line in text.splitlines():
            m = re.match(r"\s*Running tests/(\S+)\.rs", line)
            if m:
                binary = m.group(1)
            m = re.match(r"test (\S+) \.\.\. (ok|FAILED)", line)
            if m:
                tally[f"{binary}::{m.group(1)}"][(load, m.group(2))] += 1
        # Each failing test's captured output: "---- name stdout ----" up to the next one.
        for m in re.finditer(r"^---- (\S+) stdout ----\n(.*?)(?=^---- |^failures:$)", text, re.S | re.M):
            lines = [l for l in m.group(2).splitlines() if l.strip() and not l.startswith("note:")]
            at = next((j for j, l in enumerate(lines) if "panicked at" in l), 0)
            # The panic's location and its message (the lines after it).
            detail = lines[at:at + 6]
            failures.append((load, i, m.group(1), path, detail))
        if not re.search(r"^test result:", text, re.M):
            failures.append((load, i, "(no test ran: build or setup failed)", path, text.splitlines()[-5:]))
print(f"{len(tally)} tests; {n} runs each under: {', '.join(loads)}")
print(f"{'test':<90} " + " ".join(f"{l:>12}" for l in loads))
for t in sorted(tally):
    cells = [f"{tally[t][(l, 'ok')]}/{tally[t][(l, 'ok')] + tally[t][(l, 'FAILED')]}" for l in loads]
    print(f"{t:<90} " + " ".join(f"{c:>12}" for c in cells))
if failures:
    print(f"\n{len(failures)} failures:")
    for load, i, name, path, detail in failures:
        print(f"- {load} run {i}: {name} ({path})")
        for l in detail:
            print(f"    {l}")
short = [t for t in tally if sum(tally[t].values()) != n * len(loads)]
if short:
    print(f"\n{len(short)} tests did not run every time: {', '.join(sorted(short))}")
sys.exit(1 if failures or short else 0)
EOF
