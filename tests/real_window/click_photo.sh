#!/usr/bin/env bash
# The click tool on a real photo, in a real window: makes a one-sample project of the
# Talk2Car example frame (tests/data/talk2car, CC BY-NC-SA 4.0; scaled to 1600 x 900,
# the first test command's record with the command and box of the car in this frame),
# opens it under Xvfb, chooses the click tool (key C) and clicks the points given in
# image pixels, a screenshot after each. Needs Xvfb, xdotool, python3 with Pillow
# (.venv) and ImageMagick.
#
#   SHOTS=DIR tests/real_window/click_photo.sh [x,y,+|- ...]
#
# With PREANNOTATE=1 it first asks for the model's proposal (key M) and takes
# model-bar-photo.png: the Model bar's notice that a model of synthetic scenes proposes on
# a photo.
# Default clicks: "region" behind the silver car, then "not region" on the road nearer
# us (the screenshot in README.md and docs/click_region.md). REGSEG_BIN picks the binary (default
# target/debug/regseg). The window is 1440 x 900 at the screen's corner and the canvas
# shows the image at 70 %: image (x, y) is at screen (311 + 0.7 x, 206 + 0.7 y), 20 px lower under the
# Model bar's notice.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
bin="${REGSEG_BIN:-$root/target/debug/regseg}"
py="${PYTHON:-$root/.venv/bin/python}"
for tool in Xvfb xdotool import; do
  command -v "$tool" >/dev/null || { echo "click_photo.sh: skipped, $tool is not installed"; exit 0; }
done
[ -x "$bin" ] || { echo "click_photo.sh: no binary at $bin (build it first)" >&2; exit 1; }
shots="${SHOTS:?set SHOTS to a folder for the screenshots}"
mkdir -p "$shots"
clicks=("$@")
[ ${#clicks[@]} -gt 0 ] || clicks=(1010,565,+ 1000,660,-)

name=click_photo.sh
# shellcheck source=display.sh
source "$here/display.sh"

# The project: the frame at Talk2Car's size and one command about the silver car.
mkdir -p "$work/t2c/imgs"
"$py" - "$root/tests/data/talk2car" "$work/t2c" <<'PY'
import json, sys
from PIL import Image
src, out = sys.argv[1], sys.argv[2]
Image.open(f"{src}/example_frame.png").convert("RGB").resize((1600, 900), Image.LANCZOS).save(f"{out}/imgs/img_test_0.png")
d = json.load(open(f"{src}/test_commands.json"))
c = dict(d["commands"][0])
c.update(command="You can park up ahead behind the silver car, next to that lightpost with the orange sign on it",
         t2c_img="img_test_0.png")
c["2d_box"] = [958, 479, 97, 59]
json.dump({"scene_tokens": [c["scene_token"]], "commands": [c]}, open(f"{out}/test_commands.json", "w"))
PY
"$bin" import talk2car --commands "$work/t2c/test_commands.json" --images "$work/t2c/imgs" \
  --out "$work/photo" --user maya --copy-images >"$work/import.log"

"$bin" gui "$work/photo" --user maya >>"$work/app.log" 2>&1 &
app_pid=$!
window="$(xdotool search --sync --onlyvisible --pid "$app_pid" --name regseg | head -1)"
xdotool windowfocus "$window" 2>/dev/null || true
sleep "${REGSEG_SETTLE:-8}"
top=206
if [ "${PREANNOTATE:-0}" = 1 ]; then
  # The model's proposal first: the shipped model learned only from synthetic scenes and
  # this project's image is a photo, so the Model bar says so (issue 27).
  xdotool key m
  sleep "${REGSEG_MODEL_WAIT:-20}"
  import -window root "$shots/model-bar-photo.png"
  # The notice's two lines push the canvas down 20 px.
  top=226
fi
xdotool key c
sleep 2
import -window root "$shots/click-photo-0.png"
k=0
for c in "${clicks[@]}"; do
  IFS=, read -r x y kind <<<"$c"
  sx=$(python3 -c "print(round(311 + 0.7 * $x))")
  sy=$(python3 -c "print(round($top + 0.7 * $y))")
  xdotool mousemove "$sx" "$sy"
  if [ "$kind" = "+" ]; then xdotool click 1; else xdotool click 3; fi
  k=$((k + 1))
  # The answer comes from a worker; a debug build on a small machine takes a while.
  sleep "${REGSEG_CLICK_WAIT:-3}"
  import -window root "$shots/click-photo-$k.png"
done
echo "click_photo.sh: $k clicks, screenshots in $shots"
