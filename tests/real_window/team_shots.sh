#!/usr/bin/env bash
# Screenshots of the team features in a real window (Xvfb): the maintainer's Quality tab
# and a reviewer's queue holding a review trap that reads as any other revision. A copy
# of the sample project gets ten gold samples, ten traps, trap votes and gold attempts
# through the CLI; then the app opens as max (Dashboard, Quality tab) and as rev-mo (who
# lands in Review with the traps in the queue), and `import -window root` takes each.
#
#   tests/real_window/team_shots.sh OUT_DIR
#
# REGSEG_BIN picks the binary (default target/debug/regseg). Needs Xvfb, xdotool and
# ImageMagick's `import`; without them it says so and exits 0.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
bin="${REGSEG_BIN:-$root/target/debug/regseg}"
out="${1:?usage: team_shots.sh OUT_DIR}"
for tool in Xvfb xdotool import; do
  if ! command -v "$tool" >/dev/null; then
    echo "team_shots.sh: skipped, $tool is not installed"
    exit 0
  fi
done
[ -x "$bin" ] || { echo "team_shots.sh: no binary at $bin (build it first)" >&2; exit 1; }
mkdir -p "$out"
out="$(cd "$out" && pwd)"

name=team_shots.sh
# shellcheck source=display.sh
source "$here/display.sh"

p="$work/p"
cp -r "$root/dataset/sample" "$p"
"$bin" export "$p" --format png --images none --out "$work/export" >/dev/null
# Ten accepted samples (the export's index: token first, sorted).
mapfile -t gold < <(tail -n +2 "$work/export/index.csv" | cut -d, -f1 | head -10)
for i in "${!gold[@]}"; do
  g="${gold[$i]}"
  "$bin" gold "$p" --user max --add "$g" >/dev/null
  kinds=(shift:40 erode:12 dilate:16 hole:40 wrong_lane)
  "$bin" gold "$p" --user max --trap "$g" --kind "${kinds[$((i % 5))]}" >/dev/null
done
# rev-kim catches eight traps, rev-lee five; rev-mo has not looked yet.
for i in "${!gold[@]}"; do
  g="${gold[$i]}"
  for who in rev-kim rev-lee; do
    limit=8; [ "$who" = rev-lee ] && limit=5
    if [ "$i" -lt "$limit" ]; then
      "$bin" vote "$p" --user "$who" --sample "$g" --send-back --comment "off the road" >/dev/null
    else
      "$bin" vote "$p" --user "$who" --sample "$g" --accept >/dev/null
    fi
  done
done
# ana paints the gold mask on seven, another sample's on three; ben the other way round.
for i in "${!gold[@]}"; do
  g="${gold[$i]}"
  other="${gold[$(((i + 1) % 10))]}"
  a="$g"; [ "$i" -ge 7 ] && a="$other"
  b="$other"; [ "$i" -ge 7 ] && b="$g"
  "$bin" submit "$p" --user ana --sample "$g" --mask "$work/export/masks/$a.png" >/dev/null || true
  "$bin" submit "$p" --user ben --sample "$g" --mask "$work/export/masks/$b.png" >/dev/null || true
done
"$bin" status "$p" --quality --user max

shot() { # user, view or "", sample or "", file, clicks X,Y...
  local user="$1" view="$2" sample="$3" file="$4"
  shift 4
  local args=(gui "$p" --user "$user")
  [ -n "$view" ] && args+=(--view "$view")
  [ -n "$sample" ] && args+=(--sample "$sample")
  "$bin" "${args[@]}" >>"$work/app.log" 2>&1 &
  app_pid=$!
  local window
  window="$(xdotool search --sync --onlyvisible --pid "$app_pid" --name regseg | head -1)"
  xdotool windowfocus "$window" 2>/dev/null || true
  sleep "${REGSEG_SETTLE:-8}"
  for xy in "$@"; do
    case "$xy" in
      # scroll:N: N wheel steps down where the pointer is.
      scroll:*) xdotool click --repeat "${xy#scroll:}" --delay 50 5 ;;
      *) xdotool mousemove ${xy/,/ } click 1 ;;
    esac
    sleep 3
  done
  # The window (1440 x 900) out of the 1600 x 1000 screen.
  import -window root -crop 1440x900+0+0 +repage "$out/$file"
  kill "$app_pid" 2>/dev/null || true
  wait "$app_pid" 2>/dev/null || true
  app_pid=""
}
# The Quality tab's button in the 1440 x 900 window (the dashboard's second row of tabs).
shot max dashboard "" team-quality.png "${QUALITY_TAB_XY:-359,44}"
# Further down the tab: the chart per category and the open assignments.
shot max dashboard "" team-quality-chart.png "${QUALITY_TAB_XY:-359,44}" 700,500 scroll:30
# rev-mo lands in Review; the first trap is opened, among the other revisions.
shot rev-mo "" "${gold[0]}" team-review-trap.png
echo "team_shots.sh: $out/team-quality.png $out/team-quality-chart.png $out/team-review-trap.png"
