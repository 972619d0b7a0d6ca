#!/usr/bin/env bash
# Run the README's test command N times (default 3) with a busy loop on every core at the
# default scheduling policy, and report passes and failures per test.
#
#   scripts/test-under-load.sh [N] [extra arguments for scripts/test.sh]
#
# Logs go to ${HIL_LOAD_LOGS:-target/test-under-load}/run-<i>.log. Exit code 0 when every
# test passed in every run.
set -euo pipefail
cd "$(dirname "$0")/.."
N="${1:-3}"
shift || true
LOGS="${HIL_LOAD_LOGS:-target/test-under-load}"
mkdir -p "$LOGS"

# Build first, unloaded: the load is for the tests, not the compiler.
scripts/test.sh --no-run >/dev/null 2>&1 || scripts/test.sh --no-run

LOAD=()
stop_load() { for p in "${LOAD[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap stop_load EXIT
for _ in $(seq "$(nproc)"); do
  (while :; do :; done) &
  LOAD+=("$!")
done
echo "load: ${#LOAD[@]} busy loops (default policy), one per core" >&2

for i in $(seq "$N"); do
  start=$(date +%s)
  # --no-fail-fast: a failing test binary must not hide the tests of the others.
  if scripts/test.sh --no-fail-fast "$@" >"$LOGS/run-$i.log" 2>&1; then rc=0; else rc=$?; fi
  echo "run $i/$N: exit $rc in $(( $(date +%s) - start )) s ($LOGS/run-$i.log)" >&2
done
stop_load
trap - EXIT

python3 - "$LOGS" "$N" <<'EOF'
import re, sys, collections
logs, n = sys.argv[1], int(sys.argv[2])
runs = collections.defaultdict(lambda: [0, 0])
binary = "?"
for i in range(1, n + 1):
    for line in open(f"{logs}/run-{i}.log", errors="replace"):
        # "Running unittests src/lib.rs (target/release/deps/report-0123abcd)"
        m = re.match(r"\s*Running (.*)", line)
        if m:
            # Several packages have a test file of the same name: keep the build hash.
            d = re.search(r"deps/([A-Za-z0-9_]+?)-([0-9a-f]{6})[0-9a-f]*\)", m.group(1))
            binary = f"{d.group(1)}[{d.group(2)}]" if d else m.group(1)
            continue
        m = re.match(r"test (\S+) \.\.\. (ok|FAILED)", line)
        if m:
            runs[f"{binary} {m.group(1)}"][0 if m.group(2) == "ok" else 1] += 1
failed = {t: c for t, c in runs.items() if c[1]}
print(f"{len(runs)} tests, {n} runs under load")
for t, (ok, bad) in sorted(runs.items(), key=lambda x: (-x[1][1], x[0])):
    if bad or ok != n:
        print(f"  {ok} passed / {bad} failed  {t}")
if not failed:
    short = [t for t, c in runs.items() if c[0] != n]
    print("every test passed in every run" if not short else f"{len(short)} tests did not run every time")
sys.exit(1 if failed or any(c[0] != n for c in runs.values()) else 0)
EOF
