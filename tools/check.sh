#!/usr/bin/env bash
# Runs every test of the project: the README's test command, and what CI runs.
# Needs only the Rust toolchain and Python 3 (>= 3.9); installs the Python
# packages it needs into ./.venv (created on first use).
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

step "cargo fmt --check"
cargo fmt --all -- --check

step "cargo clippy (all targets, warnings denied)"
cargo clippy --workspace --all-targets --release -- -D warnings
step "zfd-math, zfd-pmsm, zfd-core and zfd-control without std (what a drive's microcontroller builds)"
NO_STD_CRATES=(-p zfd-math -p zfd-pmsm -p zfd-core -p zfd-control)
cargo clippy "${NO_STD_CRATES[@]}" --no-default-features --release -- -D warnings
# on a bare-metal target, where std does not exist at all, when it is installed
# (rustup target add thumbv7em-none-eabihf); the host check above always runs
if rustup target list --installed 2>/dev/null | grep -qx thumbv7em-none-eabihf; then
  cargo build "${NO_STD_CRATES[@]}" --no-default-features --release --target thumbv7em-none-eabihf
else
  echo "(thumbv7em-none-eabihf not installed: the bare-metal build is skipped)"
fi

step "cargo test (release: the simulations are too slow in debug)"
cargo test --workspace --release

step "cargo doc (warnings denied; the public API, then with the private items a contributor reads)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --document-private-items

step "benches build"
cargo bench --workspace --no-run

step "Python environment (.venv)"
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check -r tools/requirements-dev.txt

step "generated closed-form model is up to date"
.venv/bin/python tools/gen_closed_form.py --check

step "Python package and tests (zfd built by maturin into .venv; pytest: bindings against the reference data and the CLI, examples, the CLI's MCAP logs read by an independent reader)"
cargo build --release --bin zfd
.venv/bin/python -m pip install --quiet --disable-pip-version-check --no-build-isolation .
ZFD_BIN="${CARGO_TARGET_DIR:-$PWD/target}/release/zfd" .venv/bin/python -m pytest -q tests/python

echo
echo "all checks passed"
