#!/usr/bin/env bash
# Checks that a refactor moves no pixel: renders every built-in with every technique (discrete,
# CPU, 32x32) with two binaries and compares every channel of the EXRs exactly (oiiotool from
# openimageio-tools; the files' bytes differ run to run by their timestamp, so cmp cannot).
# The techniques are the new binary's table (`volshadow techniques`, the first column).
# Usage: tools/pixels_unchanged.sh OLD_VOLSHADOW NEW_VOLSHADOW DIR   (exit 1 if any differs)
set -euo pipefail
old=$1
new=$2
dir=$3
size=32
techniques=$("$new" techniques | tail -n +2 | cut -d' ' -f1)
mkdir -p "$dir/old" "$dir/new"
differ=0
for scene in synthetic cloud engine balls mixed; do
  for t in $techniques; do
    for side in old new; do
      bin=$old
      [ "$side" = new ] && bin=$new
      "$bin" render "builtin:$scene" -o "$dir/$side/$scene-$t.exr" --set "technique.name=$t" \
        --set "render.width=$size" --set "render.height=$size" >/dev/null
    done
    # --fail 0: any channel of any pixel that differs at all fails.
    if oiiotool "$dir/old/$scene-$t.exr" "$dir/new/$scene-$t.exr" --fail 0 --failpercent 0 \
      --warn 0 --diff >/dev/null 2>&1; then
      echo "same    $scene $t"
    else
      echo "DIFFERS $scene $t"
      differ=1
    fi
  done
done
exit $differ
