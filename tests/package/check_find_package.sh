#!/usr/bin/env bash
# Installs the build tree into a scratch prefix and builds/runs an outside project that
# uses find_package(vipsodom).
set -euo pipefail
build_dir="$1"; source_dir="$2"
work="$build_dir/package-check"
rm -rf "$work"
cmake --install "$build_dir" --prefix "$work/prefix" >/dev/null
cmake -S "$source_dir/tests/package/consumer" -B "$work/consumer" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$work/prefix" >/dev/null
cmake --build "$work/consumer" >/dev/null
"$work/consumer/consumer"
