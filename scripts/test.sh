#!/usr/bin/env bash
# The whole test suite, from a fresh clone: unit, integration, property and doc tests, and every
# bench run once as a test so that benches keep compiling and running.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v cargo >/dev/null; then
  echo "cargo is needed (https://rustup.rs)" >&2
  exit 1
fi

cargo test --workspace --all-targets --profile ci
cargo test --workspace --doc --profile ci
