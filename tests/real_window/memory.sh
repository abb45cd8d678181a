#!/usr/bin/env bash
# Resident memory of the real window while navigating: under Xvfb, the sample project,
# M (the model loaded, the first proposals), then N fifty times; prints VmRSS after the
# window opens, after M and after every 10 N, and the share of the GPU driver's
# mappings (Mesa's lavapipe/llvmpipe libraries and their device memory, from smaps).
#
#   tests/real_window/memory.sh [N presses, default 50]
#
# REGSEG_BIN picks the binary (default target/app/regseg, the `app` profile; else
# target/debug/regseg). Without Xvfb it says so and exits 0.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
presses="${1:-50}"
bin="${REGSEG_BIN:-$root/target/app/regseg}"
[ -x "$bin" ] || bin="$root/target/debug/regseg"
for tool in Xvfb xdotool; do
  command -v "$tool" >/dev/null || { echo "memory.sh: skipped, $tool is not installed"; exit 0; }
done
name=memory.sh
# shellcheck source=display.sh
source "$here/display.sh"

rss() { awk '/^VmRSS/ {print int($2 / 1024)}' "/proc/$app_pid/status"; }
# Resident kB of the driver's mappings: its libraries and device-memory maps.
driver() {
  awk '/^[0-9a-f]+-[0-9a-f]+ / {drv = ($6 ~ /lvp|llvmpipe|gallium|LLVM|vulkan|dri/)}
       /^Rss:/ && drv {sum += $2} END {print int(sum / 1024)}' "/proc/$app_pid/smaps"
}
say() { echo "$1: RSS $(rss) MB, driver mappings $(driver) MB"; }

"$bin" gui >"$work/app.log" 2>&1 &
app_pid=$!
window="$(timeout 60 xdotool search --sync --onlyvisible --pid "$app_pid" --name regseg | head -1)"
xdotool windowfocus "$window" 2>/dev/null || true
xdotool mousemove 10 990
sleep "${REGSEG_SETTLE:-8}"
say "opened"
xdotool key m
sleep "${REGSEG_MODEL_WAIT:-40}"
say "after M"
for i in $(seq 1 "$presses"); do
  xdotool key n
  sleep "${REGSEG_STEP:-1.5}"
  if [ $((i % 10)) = 0 ]; then say "after $i N"; fi
done
