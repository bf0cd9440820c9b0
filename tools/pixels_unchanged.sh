#!/usr/bin/env bash
# Checks that a refactor moves no pixel: renders every built-in with every technique through two
# binaries and compares every channel of the EXRs exactly (oiiotool from openimageio-tools; the
# files' bytes differ run to run by their timestamp, so cmp cannot). The scenes and techniques
# are the new binary's (`volshadow scenes`, `volshadow techniques`).
# Usage: tools/pixels_unchanged.sh OLD_VOLSHADOW NEW_VOLSHADOW DIR [FORM...]   (exit 1 if any differs)
# FORM: discrete (CPU, 32x32), exact-shadows and exact (CPU, 12x12: the exact modes cost
# seconds a frame), gpu (the GLSL path on the default GL context, 32x32); default: all four.
set -euo pipefail
old=$1
new=$2
dir=$3
shift 3
forms=("$@")
[ ${#forms[@]} -gt 0 ] || forms=(discrete exact-shadows exact gpu)
scenes=$("$new" scenes | cut -d' ' -f1)
techniques=$("$new" techniques | tail -n +2 | cut -d' ' -f1)

# The render flags of one form.
form_flags() {
  case "$1" in
    discrete) echo "--set render.width=32 --set render.height=32" ;;
    exact-shadows | exact) echo "--mode $1 --set render.width=12 --set render.height=12" ;;
    gpu) echo "--backend gpu --set render.width=32 --set render.height=32" ;;
    *) echo "pixels_unchanged: unknown form '$1'" >&2; exit 2 ;;
  esac
}

differ=0
for form in "${forms[@]}"; do
  flags=$(form_flags "$form")
  mkdir -p "$dir/$form/old" "$dir/$form/new"
  for scene in $scenes; do
    name=${scene#builtin:}
    for t in $techniques; do
      for side in old new; do
        bin=$old
        [ "$side" = new ] && bin=$new
        # shellcheck disable=SC2086  # the form's flags are words
        "$bin" render "$scene" -o "$dir/$form/$side/$name-$t.exr" --set "technique.name=$t" \
          $flags >/dev/null
      done
      # --fail 0: any channel of any pixel that differs at all fails.
      if oiiotool "$dir/$form/old/$name-$t.exr" "$dir/$form/new/$name-$t.exr" --fail 0 \
        --failpercent 0 --warn 0 --diff >/dev/null 2>&1; then
        echo "same    $form $name $t"
      else
        echo "DIFFERS $form $name $t"
        differ=1
      fi
    done
  done
done
exit $differ
