#!/usr/bin/env bash
# The project's test command. Sets up the pinned Python tools the tests use (rerun-sdk of
# the same version as the Rust crate, the hdrhistogram decoder, iceoryx2's Python package
# and this repository's hil_client) in a venv outside the clone, then runs every test of
# the workspace in the release profile.
#
# One build: `cargo build --release` (the quick start's first command) builds every
# package of the workspace, the cross-host link included, and `cargo test --release`
# reuses all of it (the workspace-hack crate, kept by `cargo hakari`, gives every shared
# dependency one set of features whatever subset of the workspace is built: without it
# the link's Zenoh and the client's examples compiled 187 crates a second time). The
# process binaries the integration tests start are built first, as the quick start builds
# them: `cargo test --test NAME` builds only that file's package, and would run stale ones.
# Arguments go to `cargo test`.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${HIL_VENV:-$HOME/.cache/hil-venv}"
if ! "$VENV/bin/python" -c 'import sys, rerun, hdrh, iceoryx2, PIL, flit_core, fmpy, pythonfmu; sys.exit(rerun.__version__ != "0.36.3")' 2>/dev/null; then
  echo "setting up $VENV (rerun-sdk 0.36.3, hdrhistogram, iceoryx2 0.10.0) ..." >&2
  python3 -m venv "$VENV"
  "$VENV/bin/pip" install --quiet --disable-pip-version-check -r scripts/requirements.txt
fi
# The TLS test of the cross-host link makes its certificates with openssl's CLI.
if ! command -v openssl >/dev/null 2>&1; then
  echo "installing openssl (the link's TLS test makes certificates with it) ..." >&2
  if [ "$(id -u)" = 0 ]; then
    (apt-get update -qq && apt-get install -y -qq openssl) >&2
  else
    echo "openssl is missing and this is not root: install it (apt-get install openssl)" >&2
    exit 2
  fi
fi
# The doctor's timer test is compared with cyclictest (Debian package rt-tests).
if ! command -v cyclictest >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  echo "installing rt-tests (cyclictest, the doctor's reference) ..." >&2
  (apt-get update -qq && apt-get install -y -qq --no-install-recommends rt-tests) >&2 || \
    echo "rt-tests could not be installed: the cyclictest comparison will be skipped" >&2
fi
# hil bench realtime's loads (its test runs the cpu one): stress-ng (Debian package).
if ! command -v stress-ng >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  echo "installing stress-ng (hil bench realtime's loads) ..." >&2
  (apt-get update -qq && apt-get install -y -qq --no-install-recommends stress-ng) >&2 || \
    echo "stress-ng could not be installed: the realtime bench test will fail" >&2
fi
# The client is part of this repository: install the checkout's own, every time.
"$VENV/bin/pip" install --quiet --disable-pip-version-check --no-deps --no-build-isolation ./python
"$VENV/bin/rerun" analytics disable >/dev/null 2>&1 || true
export HIL_PYTHON="$VENV/bin/python"
cargo build --release
# The Rust client's examples are flown by the tests (tests/tests/external.rs).
cargo build --release --examples
cargo test --release "$@"
