# Sourced by the real-window checks: a work folder, an Xvfb display of our own (Xvfb picks
# a free number and writes it to the pipe), a data home inside the work folder, and a
# cleanup that stops the app ($app_pid) and Xvfb. $name is the calling script's name.
work="$(mktemp -d)"
xvfb_pid=""
app_pid=""
cleanup() {
  [ -n "$app_pid" ] && kill "$app_pid" 2>/dev/null || true
  [ -n "$xvfb_pid" ] && kill "$xvfb_pid" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
exec 3<> <(:)
Xvfb -displayfd 3 -screen 0 1600x1000x24 -nolisten tcp >"$work/xvfb.log" 2>&1 &
xvfb_pid=$!
read -r -t 10 display <&3 || { echo "$name: Xvfb did not start" >&2; exit 1; }
export DISPLAY=":$display" REGSEG_HOME="$work/home"
mkdir -p "$REGSEG_HOME"
unset USER # the sample project opens as `ana`
