#!/usr/bin/env bash
# Writes the signed-log seeds (fuzz/seeds/event_log/signed, fuzz/seeds/event_line/signed)
# by driving the real CLI on a fresh project made of the fuzz fixtures: max registers his
# key and the roster, ana submits, two reviewers vote, ana rotates her key, ben submits,
# max revokes ben's key. Every line after the first is signed, so the fuzzer starts from
# lines that pass the signature, chain and key checks (make_seeds.py's come from the
# unsigned sample project). Run from anywhere: fuzz/make_signed_seeds.sh [REGSEG_BINARY]
set -euo pipefail
cd "$(dirname "$0")"
regseg=${1:-../target/release/regseg}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export HOME=$work/home XDG_DATA_HOME=$work/home/.local/share
p=$work/project
mkdir -p "$p"/{samples,events,masks,drafts,images} "$HOME"
cp fixtures/project.json "$p/"
cp fixtures/samples.jsonl "$p/samples/"
# A 1600 x 900 mask: a road-like trapezoid.
python3 - "$work/mask.png" <<'PY'
import struct, sys, zlib
w, h = 1600, 900
rows = []
for y in range(h):
    row = bytearray(w)
    if y >= 600:
        t = (y - 600) / 290
        a, b = int(700 - 200 * t), int(900 + 200 * t)
        row[a:b] = b"\xff" * (b - a)
    rows.append(b"\0" + bytes(row))
def chunk(k, d):
    return struct.pack(">I", len(d)) + k + d + struct.pack(">I", zlib.crc32(k + d) & 0xFFFFFFFF)
png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 0, 0, 0, 0))
png += chunk(b"IDAT", zlib.compress(b"".join(rows))) + chunk(b"IEND", b"")
open(sys.argv[1], "wb").write(png)
PY
"$regseg" key "$p" --user max --register
for m in ana:annotator ben:annotator rev-kim:reviewer rev-lee:reviewer; do
  "$regseg" roster "$p" --user max --set "${m%%:*}" --roles "${m##*:}"
done
"$regseg" submit "$p" --user ana --sample 7f9f9a6427b06faf4f9dcaa5bf2fec69 --mask "$work/mask.png"
"$regseg" vote "$p" --user rev-kim --sample 7f9f9a6427b06faf4f9dcaa5bf2fec69 --accept
"$regseg" vote "$p" --user rev-lee --sample 7f9f9a6427b06faf4f9dcaa5bf2fec69 --send-back \
  --comment "kerb missed" --pin 700,650
"$regseg" key "$p" --user ana --rotate
"$regseg" submit "$p" --user ben --sample 3e4595e2e68df3b2c3ebc6ec653d23c2 --mask "$work/mask.png"
"$regseg" key "$p" --user max --revoke ben
"$regseg" verify "$p"
# event_log's parts, NUL-separated, in its order: max, ana, ben, rev-kim, rev-lee.
python3 - "$p/events" <<'PY'
import sys
ev = sys.argv[1]
logs = [open(f"{ev}/{u}.jsonl", "rb").read() for u in ["max", "ana", "ben", "rev-kim", "rev-lee"]]
open("seeds/event_log/signed", "wb").write(b"\0".join(logs))
open("seeds/event_line/signed", "wb").write(logs[1])
open("seeds/log_line_caps/signed", "wb").write(b"\x3f" + logs[1])
PY
echo "wrote fuzz/seeds/event_log/signed, fuzz/seeds/event_line/signed and fuzz/seeds/log_line_caps/signed"
