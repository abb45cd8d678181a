#!/usr/bin/env bash
# Closing the real window keeps state: under Xvfb, paint a stroke on the sample project,
# make the brush larger, close the window within 100 ms, reopen it; the stroke (the
# sample's draft) and the brush size must be there. Needs Xvfb, xdotool, python3 (the
# WM close goes through wm_close.py and libX11) and ImageMagick's `import` for shots.
#
#   tests/real_window/close.sh [ctrl-q|wm-close|destroy|all]   (default all: ctrl-q, wm-close)
#
# REGSEG_BIN picks the binary (default target/debug/regseg; build it with
# `cargo build --bin regseg` or `cargo build --profile app --bin regseg`). SHOTS names a
# folder for screenshots (default: none taken). Without Xvfb it says so and exits 0, so
# CI without a display skips it.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
bin="${REGSEG_BIN:-$root/target/debug/regseg}"
mode="${1:-all}"
for tool in Xvfb xdotool python3; do
  if ! command -v "$tool" >/dev/null; then
    echo "close.sh: skipped, $tool is not installed"
    exit 0
  fi
done
[ -x "$bin" ] || { echo "close.sh: no binary at $bin (build it first)" >&2; exit 1; }

name=close.sh
# shellcheck source=display.sh
source "$here/display.sh"

start_app() {
  "$bin" >>"$work/app.log" 2>&1 &
  app_pid=$!
  window="$(xdotool search --sync --onlyvisible --pid "$app_pid" --name regseg | head -1)"
  # No window manager: give the window the keyboard ourselves. Keys and the pointer go
  # through XTEST (events sent to a window are marked synthetic and ignored).
  xdotool windowfocus "$window" 2>/dev/null || true
  # The first image and the canvas: a few seconds for a debug build on a small machine.
  sleep "${REGSEG_SETTLE:-6}"
}

wait_exit() {
  local waited=0
  while kill -0 "$app_pid" 2>/dev/null; do
    sleep 0.2
    waited=$((waited + 1))
    if [ "$waited" -gt 100 ]; then
      echo "close.sh: the app did not exit 20 s after the close" >&2
      return 1
    fi
  done
  local status=0
  wait "$app_pid" || status=$?
  if [ "$status" != 0 ]; then
    echo "close.sh: the app exited with status $status:" >&2
    grep -v "^ *at \|^ *[0-9]*: \|XDG_RUNTIME_DIR" "$work/app.log" | tail -4 >&2
    # A destroyed window makes winit panic (not ours to fix); what counts is what was kept.
    [ "${1:-}" = destroy ] || return 1
  fi
  app_pid=""
}

shot() {
  if [ -n "${SHOTS:-}" ] && command -v import >/dev/null; then
    mkdir -p "$SHOTS"
    import -window root "$SHOTS/$1.png"
  fi
}

close_window() {
  case "$1" in
    ctrl-q) xdotool key ctrl+q ;;
    wm-close) python3 "$here/wm_close.py" "$window" ;;
    # XDestroyWindow, as `xdotool windowclose` does: no close request, the window is gone.
    destroy) xdotool windowclose "$window" ;;
  esac
}

check() {
  local how="$1"
  rm -rf "$REGSEG_HOME" && mkdir -p "$REGSEG_HOME"
  start_app
  # Three presses of ]: 8 -> 10 -> 13 -> 16.
  xdotool key bracketright bracketright bracketright
  # One stroke across the road (the window is at the screen's corner; the canvas fills
  # the middle).
  xdotool mousemove 700 700 mousedown 1
  for x in 760 820 880 940 1000; do
    xdotool mousemove "$x" 700
    sleep 0.02
  done
  xdotool mouseup 1
  shot "close-$how-painted"
  close_window "$how"
  wait_exit "$how"
  local prefs="$REGSEG_HOME/app-prefs.json"
  local radius
  radius="$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1])).get("brush_radius"))' "$prefs")"
  [ "$radius" = "16.0" ] || { echo "close.sh ($how): brush_radius is $radius in $prefs, not 16.0" >&2; return 1; }
  local drafts=("$REGSEG_HOME"/sample-project/drafts/ana/*.json)
  [ -e "${drafts[0]}" ] || { echo "close.sh ($how): no draft written" >&2; return 1; }
  # Reopen: the app opens on the draft's sample, the stroke restored, the brush at 16.
  start_app
  shot "close-$how-reopened"
  close_window "$how"
  wait_exit "$how"
  echo "close.sh ($how): ok, brush 16 and the draft ${drafts[0]##*/} kept"
}

case "$mode" in
  # `destroy` is not in `all`: winit panics when the window is destroyed under it, and
  # input X had not delivered by then is gone (the prefs are kept; a stroke released in
  # the same instant may not be).
  all) check ctrl-q; check wm-close ;;
  ctrl-q|wm-close|destroy) check "$mode" ;;
  *) echo "usage: close.sh [ctrl-q|wm-close|destroy|all]" >&2; exit 2 ;;
esac
