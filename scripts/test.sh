#!/usr/bin/env bash
# The whole test suite, from a fresh clone: unit, integration, property and doc tests, and every
# bench run once as a test so that benches keep compiling and running.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v cargo >/dev/null; then
  echo "cargo is needed (https://rustup.rs)" >&2
  exit 1
fi

# `ss` (iproute2) reads the nodes' sockets in the network-safety test.
if ! command -v ss >/dev/null; then
  if command -v apt-get >/dev/null; then
    (apt-get update -qq && apt-get install -y -qq iproute2) >/dev/null
  else
    echo "ss (iproute2) is needed by the socket test" >&2
    exit 1
  fi
fi

# OpenSSL's headers for DDS security (the `security` feature of `nodes`, on by default).
if ! [ -f /usr/include/openssl/ssl.h ] && command -v apt-get >/dev/null; then
  (apt-get update -qq && apt-get install -y -qq libssl-dev pkg-config) >/dev/null
fi

# candle's thread pool on one thread, as the binary runs it for small batches: the tests then
# exercise the configuration users run (and two test binaries never fight over the cores).
export RAYON_NUM_THREADS=1

# Built first as `cargo test` builds it (same targets, so the same features): `cargo test`
# builds a library only for the tests that link it, and the Python package's extension module
# (python/, a cdylib) is linked by none; its tests load the file this build writes.
cargo build --workspace --all-targets --profile ci
cargo test --workspace --all-targets --profile ci
cargo test --workspace --doc --profile ci

# The robot's agent node alone: inference only, and no candle in its build (a workspace build
# unifies features and would hide a training type leaking into it). A check, not a build: its
# own feature set rebuilds half the dependencies, 4.5 min of CI against 1 min for the check,
# and what it proves is that the node type-checks without them.
cargo check --profile ci -p nodes --bin mcaa-agent
if cargo tree -p nodes -e normal --prefix none | grep -q '^candle'; then
  echo "the agent node's build pulls in candle" >&2
  exit 1
fi

# The bags read and write bytes: they build with no DDS crate (msgs' DDS glue is its `dds`
# feature, which only the nodes turn on).
if cargo tree -p bags -e normal --prefix none | grep -qE '^(rustdds|ros2-client) '; then
  echo "the bags' build pulls in a DDS crate" >&2
  exit 1
fi
