#!/usr/bin/env bash
# Screenshot of the Model tab's comparison in a real window (Xvfb): a project of
# roughened synthetic scenes (60 train, 30 val, 640 x 360, every sample accepted), two
# training runs of it in the data home (the shipped model fine-tuned 4 epochs at lr 1e-4;
# a new demo model 8 epochs at lr 1e-3), then the app opens as max on the Dashboard's
# Model tab and compares the shipped model and both runs' best models on the val split.
# Takes about ten minutes on two cores with the release build (the training).
#
#   REGSEG_BIN=target/release/regseg tests/real_window/model_compare.sh OUT_DIR
#
# Needs Xvfb, xdotool and ImageMagick's `import`; without them it says so and exits 0.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
bin="$(realpath "${REGSEG_BIN:-$root/target/debug/regseg}")"
out="${1:?usage: model_compare.sh OUT_DIR}"
for tool in Xvfb xdotool import; do
  if ! command -v "$tool" >/dev/null; then
    echo "model_compare.sh: skipped, $tool is not installed"
    exit 0
  fi
done
[ -x "$bin" ] || { echo "model_compare.sh: no binary at $bin (build it first)" >&2; exit 1; }
mkdir -p "$out"
out="$(cd "$out" && pwd)"

name=model_compare.sh
# shellcheck source=display.sh
source "$here/display.sh"

cd "$work"
"$bin" synth --out tr --scenes 60 --seed 31 --split train --size 640x360 --roughen >/dev/null
"$bin" synth --out va --scenes 30 --seed 32 --split val --size 640x360 --roughen >/dev/null
mkdir imgs
cp tr/imgs/* va/imgs/* imgs/
"$bin" import talk2car --commands tr/talk2car_w_rpn_no_duplicates.json \
  va/talk2car_w_rpn_no_duplicates.json --images imgs --out team --masks accepted \
  --user max --copy-images --name team >/dev/null
runs="$REGSEG_HOME/runs/team"
"$bin" train --project team --init "$root/assets/models/demo.model" \
  --out "$runs/20261224-193000" --epochs 4 --schedule poly --lr 1e-4 --threads 2
"$bin" train --project team --preset demo --seed 1 \
  --out "$runs/20261224-194500" --epochs 8 --schedule poly --lr 1e-3 --threads 2
"$bin" model compare --project team --split val

"$bin" gui team --user max --view dashboard >>"$work/app.log" 2>&1 &
app_pid=$!
window="$(xdotool search --sync --onlyvisible --pid "$app_pid" --name regseg | head -1)"
xdotool windowfocus "$window" 2>/dev/null || true
sleep "${REGSEG_SETTLE:-8}"
# The Model tab, then "Compare them on the accepted val samples" (1440 x 900 window).
xdotool mousemove ${MODEL_TAB_XY:-486 44} click 1
sleep 3
xdotool mousemove ${COMPARE_XY:-140 139} click 1
sleep "${REGSEG_COMPARE_WAIT:-150}"
import -window root -crop 1440x900+0+0 +repage "$out/model-compare.png"
echo "model_compare.sh: $out/model-compare.png"
