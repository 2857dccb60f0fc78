#!/bin/sh
# Runs each fuzz target in turn for SECONDS (default 120) on one core, from the seeds in
# seeds/<target>/; crashes land in artifacts/<target>/. Prints libFuzzer's closing lines.
set -u
cd "$(dirname "$0")"
seconds=${1:-120}
for target in svg geojson obj stl off gltf mesh; do
    mkdir -p "corpus/$target"
    cargo +nightly fuzz run -O "$target" "corpus/$target" "seeds/$target" -- \
        -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
        > "corpus/$target.log" 2>&1
    echo "$target: exit $? $(grep -a -E '^Done|^#[0-9]+.*DONE|SUMMARY|panicked|Test unit written' "corpus/$target.log" | tr '\n' ' ')"
done
