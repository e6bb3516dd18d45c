#!/usr/bin/env bash
# Makes the gallery in docs/design.md: every image is one `oabvh render` command.
# Run from the repository root with the shared meshes beside it (or set MESHES).
set -euo pipefail
M="${MESHES:-../shared/meshes}"
O=docs/gallery
cargo build --release -q -p oabvh-cli
oabvh() { ./target/release/oabvh "$@"; }
S=(--width 512 --height 512)
oabvh render "$M/sponza.obj" -o $O/sponza-normals.png --camera inside "${S[@]}"
oabvh render "$M/sponza.obj" -o $O/sponza-cost-obb.png --mode cost --camera inside --scale-max 300 "${S[@]}"
oabvh render "$M/sponza.obj" -o $O/sponza-cost-aabb.png --mode cost --camera inside --scale-max 300 --hull aabb "${S[@]}"
oabvh render "$M/sponza.obj" -o $O/sponza-boxes.png --mode boxes --depth 8 "${S[@]}"
oabvh render "$M/curtains.obj" -o $O/curtains-normals.png "${S[@]}"
oabvh render "$M/curtains.obj" -o $O/curtains-cost-obb.png --mode cost --climb-out --scale-max 150 "${S[@]}"
oabvh render "$M/curtains.obj" -o $O/curtains-cost-aabb.png --mode cost --climb-out --scale-max 150 --hull aabb "${S[@]}"
oabvh render "$M/curtains.obj" -o $O/curtains-boxes.png --mode boxes "${S[@]}"
oabvh render "$M/curtains.obj" -o $O/curtains-boxes-obb-d10.png --mode boxes --depth 10 "${S[@]}"
oabvh render "$M/curtains.obj" -o $O/curtains-boxes-aabb-d10.png --mode boxes --depth 10 --hull aabb "${S[@]}"
oabvh render "$M/sponza.obj" -o $O/sponza-subtree.png --root-path 0110 "${S[@]}"
oabvh render "$M/sponza.obj" -o $O/sponza-subtree-boxes.png --root-path 0110 --mode boxes --depth 4 "${S[@]}"
