#!/usr/bin/env python3
"""Writes the fuzzers' fixtures (fuzz/fixtures/) and seed corpora (fuzz/seeds/<target>/)
from real files of the repository: the sample project (dataset/sample/), the vendored
Talk2Car and RNR files (tests/data/talk2car/), an export of the sample project made by
regseg itself (its manifest, RNR file, and the RLE strings of its RefCOCO instances,
written by the crate's own encoder) and the demo model's safetensors header.

    python3 fuzz/make_seeds.py EXPORT_DIR

where EXPORT_DIR is `regseg export <copy of dataset/sample> --out EXPORT_DIR
--format refcoco,rnr --images none --include all-latest`. Run once; the output is
committed (a few files per target, well under 1 MB in all)."""
import hashlib, json, os, struct, sys

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
export = sys.argv[1]
sample = os.path.join(root, "dataset/sample")
fz = os.path.join(root, "fuzz")


def read(p, mode="rb"):
    with open(p, mode) as f:
        return f.read()


def write(rel, data):
    p = os.path.join(fz, rel)
    os.makedirs(os.path.dirname(p), exist_ok=True)
    with open(p, "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def lines(p, n):
    return read(p).split(b"\n")[:n]


# events: the first lines of each log (max's whole), and the samples they name.
users = ["max", "ana", "ben", "rev-kim", "rev-lee"]
logs = {u: lines(os.path.join(sample, f"events/{u}.jsonl"), 5) for u in users}
named = set()
for u in users:
    for l in logs[u]:
        if l.strip():
            s = json.loads(l).get("sample")
            if s:
                named.add(s)
samples = [l for l in read(os.path.join(sample, "samples/samples.jsonl")).split(b"\n") if l]
fixture = [l for l in samples if json.loads(l)["token"] in named][:12]
write("fixtures/samples.jsonl", b"\n".join(fixture) + b"\n")
write("fixtures/project.json", read(os.path.join(sample, "project.json")))
write("seeds/event_log/logs", b"\0".join(b"\n".join(logs[u]) for u in users))
write("seeds/event_log/one_submit", logs["ana"][0] + b"\n")
write("seeds/event_log/torn", b"\0" + logs["ana"][0] + b"\n" + logs["ana"][1][:40])

# event_line: one log alone (ana's as it is, another user's lines in it, a torn line).
ana = lines(os.path.join(sample, "events/ana.jsonl"), 5)
write("seeds/event_line/ana", b"\n".join(ana) + b"\n")
write("seeds/event_line/rev-kim", b"\n".join(lines(os.path.join(sample, "events/rev-kim.jsonl"), 6)) + b"\n")
write("seeds/event_line/max", b"\n".join(lines(os.path.join(sample, "events/max.jsonl"), 3)) + b"\n")
write("seeds/event_line/torn", (b"\n".join(ana[:2]))[:600])

# log_line_caps: a first byte (the capped reader's cap, 1 to 256 bytes), then a log: ana's,
# a torn one, and a comment with more pins than a line may carry beside a long junk line.
write("seeds/log_line_caps/ana", b"\x3f" + b"\n".join(ana) + b"\n")
write("seeds/log_line_caps/torn", b"\x3f" + (b"\n".join(ana[:2]))[:600])
pinned = json.loads(ana[0])
pinned.update(kind="comment", text="t", pins=[{"x": 1.0, "y": 1.0}] * 300)
write("seeds/log_line_caps/pins", b"\x10" + json.dumps(pinned, separators=(",", ":")).encode() + b"\n" + b"x" * 300 + b"\nshort\n")

# samples.jsonl and project.json
write("seeds/samples_jsonl/sample", b"\n".join(samples[:6]) + b"\n")
write("seeds/samples_jsonl/one", samples[0] + b"\n")
write("seeds/project_json/sample", read(os.path.join(sample, "project.json")))
pj = json.loads(read(os.path.join(sample, "project.json")))
pj["roster"].append({"name": "ana", "roles": ["annotator", "reviewer"]})
pj["image_roots"]["regseg_test"] = "../other"
pj["settings"]["model"] = {"file": "models/x.model"}
write("seeds/project_json/more", json.dumps(pj, indent=2))

# masks: three real mask PNGs (the smallest ones).
masks = sorted(os.listdir(os.path.join(sample, "masks")),
               key=lambda m: os.path.getsize(os.path.join(sample, "masks", m)))
write(f"seeds/mask_png/{masks[0][:12]}.png", read(os.path.join(sample, "masks", masks[0])))
# The same mask at 64 x 36 in the formats a mask PNG may come in (1-bit as regseg writes
# it, 8-bit grey, grey + alpha, 16-bit, RGB, RGBA, palette): small inputs run fast.
import io
from PIL import Image
small = Image.open(os.path.join(sample, "masks", masks[0])).convert("L").resize((64, 36), Image.NEAREST)
small = small.point(lambda v: 255 if v else 0)
for mode in ["1", "L", "LA", "I;16", "RGB", "RGBA", "P"]:
    buf = io.BytesIO()
    small.convert(mode).save(buf, format="PNG")
    write(f"seeds/mask_png/small_{mode.replace(';', '')}.png", buf.getvalue())

# drafts: the record with @SHA@ for the mask's hash, NUL, the mask PNG.
png = read(os.path.join(sample, "masks", masks[0]))
record = {"v": 1, "token": "aba3dffa03a427439e86dcb7d4246c77", "png_sha256": "@SHA@",
          "width": 1600, "height": 900, "base_revision": 1, "time_spent": 12.5,
          "saved_at": "2026-12-13T10:23:22.970Z"}
write("seeds/draft/draft", json.dumps(record, indent=2).encode() + b"\0" + png)
record["base_revision"] = None
write("seeds/draft/no_base", json.dumps(record).encode() + b"\0" + png)

# Talk2Car and RNR files: a few records of each (the image part: a real JPEG).
t2c = json.loads(read(os.path.join(root, "tests/data/talk2car/test_commands.json")))
small = {"scene_tokens": t2c["scene_tokens"][:2], "commands": t2c["commands"][:3]}
jpg = read(os.path.join(sample, "images/img_val_0.jpg"))[:2048]
write("seeds/talk2car/commands", json.dumps(small))
rnr_test = json.loads(read(os.path.join(root, "tests/data/talk2car/talk2car_test_regseg.json")))
write("seeds/talk2car/rnr_test", json.dumps({"test": dict(list(rnr_test["test"].items())[:4])}))
rnr = json.loads(read(os.path.join(export, "talk2car_w_rpn_no_duplicates.json")))
small = {k: dict(list(v.items())[:3]) if isinstance(v, dict) else v for k, v in rnr.items()}
write("seeds/talk2car/rnr_trainval", json.dumps(small).encode() + b"\0" + jpg)

# RLE strings from regseg's own encoder (the export's RefCOCO instances).
inst = json.loads(read(os.path.join(export, "instances.json")))
segs = [a["segmentation"] for a in inst["annotations"]]
segs.sort(key=lambda s: len(s["counts"]))
for i, s in enumerate(segs[:3] + segs[-1:]):
    h, w = s["size"]
    write(f"seeds/rle/string{i}", f"{h} {w}\n{s['counts']}")
write("seeds/rle/json", json.dumps(segs[0]))
write("seeds/rle/list", json.dumps({"size": [3, 4], "counts": [2, 5, 0, 5]}))

# The export's manifest.
write("seeds/manifest/manifest.json", read(os.path.join(export, "manifest.json")))

# The demo model's safetensors header (8-byte length + JSON header), with the data cut:
# and a small complete file with a learned vocabulary and one tensor.
model = read(os.path.join(root, "assets/models/demo.model"))
n = struct.unpack("<Q", model[:8])[0]
write("seeds/model_header/demo_header", model[: 8 + n])
header = json.loads(model[8 : 8 + n])
meta = header["__metadata__"]
cfg = json.loads(meta["regseg.config"])
cfg["word_dim"] = 2
small_meta = dict(meta)
small_meta["regseg.config"] = json.dumps(cfg)
small_meta["regseg.vocabulary"] = json.dumps(
    {"kind": "vectors", "dim": 2, "words": ["car", "left"], "unknown_row": None})
tensors = {"vocabulary.vectors": {"dtype": "F32", "shape": [2, 2], "data_offsets": [0, 16]},
           "__metadata__": small_meta}
h = json.dumps(tensors).encode()
write("seeds/model_header/vectors", struct.pack("<Q", len(h)) + h + struct.pack("<4f", 1, 2, 3, 4))
small_meta["regseg.vocabulary"] = json.dumps(
    {"kind": "learned", "dim": 2, "words": ["<pad>", "<unk>", "car"], "unknown_row": 1})
h = json.dumps({"__metadata__": small_meta}).encode()
write("seeds/model_header/learned", struct.pack("<Q", len(h)) + h)

# GloVe lines: mode byte (even: text, (byte >> 1) % 4 + 1 dimensions), then lines.
write("seeds/glove/dim3", b"\x04the 0.418 0.24968 -0.41242\ncar -0.1 2e-3 0.5\nleft 1 2 3\n"
      b"turn NaN inf -0\nbad 1 2\nthe 1 2 3\n\xff\xfe 1 2 3\nleft right 1 2 3\r\n")
write("seeds/glove/dim1", b"\x00car 1.5\n<unk> 0\n\n \n")
# Odd mode byte: the GloVe cache (a safetensors file).
gmeta = {"regseg.format": "regseg-glove-subset"}
h = json.dumps({"vectors": {"dtype": "F32", "shape": [2, 1], "data_offsets": [0, 8]},
                "__metadata__": {"words": json.dumps(["car", "left"])}}).encode()
write("seeds/glove/cache", b"\x01" + struct.pack("<Q", len(h)) + h + struct.pack("<2f", 1, 2))
