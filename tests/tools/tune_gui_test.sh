#!/usr/bin/env bash
# cmn-map tune in a real window on a virtual X display: the window appears with the photo and its
# coarse map, [s] saves the map, [q] quits with exit 0.   tune_gui_test.sh BIN_DIR SOURCE_DIR
set -euo pipefail
if [ -n "${CMN_UNDER_EMULATION:-}" ]; then
  # Exit 77 is ctest's "skipped" here (SKIP_RETURN_CODE); the reason goes where test-arm64 looks.
  echo "tune_gui_test.sh: Skipped"
  echo "under emulation ($CMN_UNDER_EMULATION): Qt under qemu-user finds no xcb platform plugin, the window cannot open"
  echo "[  SKIPPED ] CmnMapTune.WindowSavesAndQuits"
  exit 77
fi
bin="$1/cmn-map"
photo="$2/configs/maps/hand_drawn_exp120.jpg"
work=$(mktemp -d)
xvfb_pid=""
tune_pid=""
cleanup() {
  [ -n "$tune_pid" ] && kill "$tune_pid" 2>/dev/null || true
  [ -n "$xvfb_pid" ] && kill "$xvfb_pid" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT

Xvfb -displayfd 3 -screen 0 1600x1000x24 -nolisten tcp 3>"$work/display" 2>"$work/xvfb.log" &
xvfb_pid=$!
for _ in $(seq 50); do [ -s "$work/display" ] && break; sleep 0.1; done
export DISPLAY=":$(cat "$work/display")"
export XDG_RUNTIME_DIR="$work"

"$bin" tune "$photo" --out "$work/room.cmap" --cells-across 60 >"$work/tune.log" 2>&1 &
tune_pid=$!
window=$(timeout 30 xdotool search --sync --name "cmn-map tune" | head -n 1)
[ -n "$window" ] || { echo "no tune window appeared"; cat "$work/tune.log"; exit 1; }

sleep 1
xdotool key --window "$window" s 2>/dev/null
for _ in $(seq 100); do [ -s "$work/room.cmap" ] && break; sleep 0.1; done
[ -s "$work/room.cmap" ] || { echo "[s] did not save"; cat "$work/tune.log"; exit 1; }

xdotool key --window "$window" q 2>/dev/null
rc=0
for _ in $(seq 100); do kill -0 "$tune_pid" 2>/dev/null || break; sleep 0.1; done
wait "$tune_pid" || rc=$?
tune_pid=""
[ "$rc" -eq 0 ] || { echo "tune exited with $rc"; cat "$work/tune.log"; exit 1; }

info=$("$1/cmn-map" info --json "$work/room.cmap")
echo "$info"
grep -q '"cols":60' <<<"$info" || { echo "saved map is not 60 cells across"; exit 1; }
grep -q '"free_regions":1' <<<"$info" || { echo "saved map is not one free region"; exit 1; }
grep -q 'saved' "$work/tune.log"
echo "tune GUI test passed"
