#!/usr/bin/env bash
# Regenerate tests/golden/scenarios.json: every built-in scenario's trajectory digest and
# key flight figures as this build flies them. Only for a deliberate change of behaviour:
# name it in the commit that carries the new file (README, "Regression testing").
set -euo pipefail
cd "$(dirname "$0")/.."
HIL_UPDATE_GOLDEN=1 cargo test --release -p hil-tests --test golden -- --nocapture
git --no-pager diff --stat -- tests/golden/ || true
