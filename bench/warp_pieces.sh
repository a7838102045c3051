#!/usr/bin/env bash
# warp-lang for a GPU machine that lacks it, in two pieces that each fit a 64 MiB working tree.
# Its wheel is 150 MB; without its tests and examples, xz-compressed, it is 102 MB, cut in two:
#   .wp1/partA (40 MB, small enough to travel beside the 21 MB of MuJoCo wheels) and
#   .wp2/partB (62 MB, to travel alone). Both folders are kept out of git.
# Usage, from the project root:   bench/warp_pieces.sh [VERSION]       (default 1.20.1)
# On the GPU machine, two calls in a row (the second while the machine is still held):
#   1. carry .whl and .wp1:  ...install .whl as usual...; cp .wp1/partA /tmp/partA
#   2. carry .wp2:           cat /tmp/partA .wp2/partB | xz -d | tar -x -C /tmp/site
#                            && python3 -c "import warp"; then e.g. bench/gpu_session.sh OUT warp_landscape
set -eu
version=${1:-1.20.1}
root=$(git rev-parse --show-toplevel)
cd "$root"
for p in /.wp1/ /.wp2/; do grep -qx "$p" .git/info/exclude 2>/dev/null || echo "$p" >> .git/info/exclude; done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 --implementation cp \
  --platform manylinux_2_28_x86_64 --platform manylinux_2_34_x86_64 --platform manylinux_2_17_x86_64 \
  --platform manylinux2014_x86_64 -d "$work" "warp-lang==$version"
(cd "$work" && mkdir site && cd site && python3 -m zipfile -e ../warp_lang-*.whl . \
  && tar --exclude=warp/examples --exclude=warp/tests -cf - warp warp_lang-*.dist-info | xz -T0 -6 > ../warp_site.tar.xz)
mkdir -p .wp1 .wp2
rm -f .wp1/* .wp2/*
head -c 40000000 "$work/warp_site.tar.xz" > .wp1/partA
tail -c +40000001 "$work/warp_site.tar.xz" > .wp2/partB
cat .wp1/partA .wp2/partB | cmp - "$work/warp_site.tar.xz"
ls -la .wp1 .wp2
