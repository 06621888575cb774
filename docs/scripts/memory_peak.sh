#!/bin/sh
# The memory estimate of `pipesph check` against the measured peak resident set
# (docs/performance.md, "Memory"): the 2D and 3D Poiseuille cases at about 1e5 and 1e6
# particles, one thread, 72 steps (2D) or 2 steps (3D) with three snapshots and two
# checkpoints. Needs GNU time (/usr/bin/time). Usage: docs/scripts/memory_peak.sh [PIPESPH] [DIR]
set -e
B=${1:-target/release/pipesph}
DIR=${2:-/tmp/pipesph-memory}
C2=cases/poiseuille_2d.toml
C3=cases/poiseuille_3d.toml
mkdir -p "$DIR"
run() {
    tag=$1; case=$2; shift 2
    rm -rf "$DIR/$tag"
    estimate=$("$B" check "$case" "$@" | sed -n 's/^memory *about //p')
    count=$("$B" check "$case" "$@" | sed -n 's/^particles *\([0-9]*\) total.*/\1/p')
    /usr/bin/time -f "%M" -o "$DIR/$tag.rss" "$B" run "$case" --out "$DIR/$tag" --quiet --threads 1 "$@" 2>/dev/null
    peak_kib=$(cat "$DIR/$tag.rss")
    echo "$tag: $count particles, estimate $estimate, peak $(echo "scale=1; $peak_kib / 1024" | bc) MiB"
}
run 2d_1e5 $C2 --set particles.spacing_m=3.125e-6 --set 'domain.upper_m=[1.0e-3,1.0e-3]' --set time.end_s=2e-4 --set time.output_interval_s=1e-4
run 2d_1e6 $C2 --set particles.spacing_m=1.0e-6 --set 'domain.upper_m=[1.0e-3,1.0e-3]' --set time.end_s=2e-5 --set time.output_interval_s=1e-5
run 3d_1e5 $C3 --set 'domain.upper_m=[1.25e-3,1.0e-3,1.25e-3]' --set time.end_s=3.6e-4 --set time.output_interval_s=1.8e-4
run 3d_1e6 $C3 --set 'domain.upper_m=[3.75e-3,1.0e-3,3.75e-3]' --set time.end_s=3.6e-4 --set time.output_interval_s=1.8e-4
