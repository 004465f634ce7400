#!/usr/bin/env bash
# The Python module's tests (python/tests, pytest), as tools/test.sh runs them: a virtual
# environment under target/ (made once) with maturin, numpy and pytest; the wheel built
# in python/Cargo.toml's quick-to-compile `python-test` profile into the workspace's
# target directory; the wheel installed; pytest against it and the CLI that `cargo test
# --workspace` built (the tests compare the two, bit for bit). Idempotent; installs
# python3-venv where it is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

venv=target/python-venv
if ! command -v python3 >/dev/null || ! python3 -c 'import ensurepip, venv' >/dev/null 2>&1; then
    echo "beatnote python tests: installing python3-venv (virtual environments)" >&2
    if ! command -v apt-get >/dev/null; then
        echo "beatnote python tests: no apt-get here; install Python 3.9 or later with its venv module by hand" >&2
        exit 1
    fi
    sudo_cmd=()
    [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
    "${sudo_cmd[@]}" apt-get update -qq
    DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq python3 python3-venv >/dev/null
fi
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
if ! "$venv/bin/python" -c 'import maturin, numpy, pytest' >/dev/null 2>&1; then
    "$venv/bin/python" -m pip install -q --disable-pip-version-check 'maturin>=1,<2' numpy pytest
fi

export CARGO_TARGET_DIR="$PWD/target"
# The CLI the tests compare the module with: `cargo test --workspace` builds it (for the
# CLI's own tests); built the same way here when this script runs alone (any other cargo
# selection would unify features differently and compile the renderer once more).
[ -x target/debug/beatnote ] || cargo test -q --workspace --no-run
rm -rf target/wheels
"$venv/bin/maturin" build --profile python-test --quiet -m python/Cargo.toml -i "$venv/bin/python" -o target/wheels
"$venv/bin/python" -m pip install -q --disable-pip-version-check --force-reinstall --no-deps target/wheels/beatnote-*.whl
# The tests import the installed wheel (python/ is not on their path).
BEATNOTE_CLI="$PWD/target/debug/beatnote" "$venv/bin/python" -m pytest -q -p no:cacheprovider \
    --rootdir python python/tests
