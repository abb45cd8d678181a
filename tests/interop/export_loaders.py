"""The Python side of tests/dataset/export.rs: reads an export the way its consumers do.

Usage: export_loaders.py coco DIR OUT.json
       export_loaders.py rnr DIR OUT.json

coco: loads DIR/instances.json with pycocotools' COCO class, and for every entry of
      DIR/refs.json decodes its annotation with `annToMask`; records, per command token, the
      SHA-256 of the mask packed row-major (numpy.packbits), its size, pycocotools' own area
      and bbox of the RLE, and what the annotation says.
rnr:  reads the RNR files as the reference PyTorch data loader does (`json.load(f)[split]`,
      keys mapped to int, items fetched for idx in range(len(data))), checks that the image
      `imgs/<img>` exists (when the export has images) and reads
      `val_masks_new/gt_img_ann_{split}_{idx}.png`, foreground where the value is > 0 (the
      loader's `Image.open(p).convert("L")` then `> 0`; PIL is not in the test venv, so a
      small PNG reader below stands in for it); records the same per command token.
"""

import hashlib
import json
import struct
import sys
import zlib
from pathlib import Path

import numpy as np


def mask_digest(mask: np.ndarray) -> str:
    return hashlib.sha256(np.packbits(mask.astype(bool), axis=None).tobytes()).hexdigest()


def read_png_gray(path: Path) -> np.ndarray:
    """Grayscale (1/2/4/8-bit), non-interlaced PNG -> uint8 array of sample values."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path}: not a PNG"
    pos, idat, header = 8, b"", None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            break
        pos += 12 + length
    width, height, depth, color, _, _, interlace = header
    assert color == 0 and interlace == 0 and depth <= 8, f"{path}: {header}"
    raw = zlib.decompress(idat)
    stride = (width * depth + 7) // 8
    bpp = 1
    rows = np.zeros((height, stride), dtype=np.uint8)
    prev = np.zeros(stride, dtype=np.int32)
    for y in range(height):
        start = y * (stride + 1)
        ftype = raw[start]
        line = np.frombuffer(raw[start + 1 : start + 1 + stride], dtype=np.uint8).astype(np.int32)
        if ftype == 0:
            out = line
        elif ftype == 2:
            out = (line + prev) & 0xFF
        else:
            out = np.zeros(stride, dtype=np.int32)
            for x in range(stride):
                a = out[x - bpp] if x >= bpp else 0
                b = prev[x]
                c = prev[x - bpp] if x >= bpp else 0
                if ftype == 1:
                    p = a
                elif ftype == 3:
                    p = (a + b) // 2
                else:
                    pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                    p = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                out[x] = (line[x] + p) & 0xFF
        rows[y] = out
        prev = out
    if depth == 8:
        return rows[:, :width]
    bits = np.unpackbits(rows, axis=1)
    per = depth
    values = bits[:, : width * per].reshape(height, width, per)
    weights = (1 << np.arange(per - 1, -1, -1)).astype(np.uint8)
    return (values * weights).sum(axis=2).astype(np.uint8)


def coco(folder: Path) -> dict:
    from pycocotools import mask as mask_utils
    from pycocotools.coco import COCO

    api = COCO(str(folder / "instances.json"))
    refs = json.loads((folder / "refs.json").read_text())
    assert [c["name"] for c in api.loadCats(api.getCatIds())] == ["navigable_region"]
    out = {}
    for ref in refs:
        ann = api.anns[ref["ann_id"]]
        img = api.imgs[ann["image_id"]]
        assert ann["image_id"] == ref["image_id"]
        assert img["file_name"] == ref["file_name"]
        mask = api.annToMask(ann)
        rle = ann["segmentation"]
        out[ref["command_token"]] = {
            "sha256": mask_digest(mask),
            "shape": list(mask.shape),
            "image_size": [img["height"], img["width"]],
            "area": int(mask_utils.area(rle)),
            "bbox": [float(v) for v in mask_utils.toBbox(rle)],
            "ann_area": ann["area"],
            "ann_bbox": ann["bbox"],
            "split": ref["split"],
            "sent": ref["sentences"][0]["sent"],
            "raw": ref["sentences"][0]["raw"],
            "action_category": ref["action_category"],
            "referred_box": ref["referred_box"],
            "file_name": ref["file_name"],
        }
    return out


def rnr(folder: Path) -> dict:
    with_images = (folder / "imgs").is_dir()
    out = {}
    for file, splits in [
        ("talk2car_w_rpn_no_duplicates.json", ["train", "val"]),
        ("talk2car_test.json", ["test"]),
    ]:
        path = folder / file
        if not path.exists():
            continue
        for split in splits:
            with open(path, "rb") as f:
                data = json.load(f)[split]
                data = {int(k): v for k, v in data.items()}
            for idx in range(len(data)):
                sample = data[idx]
                if with_images:
                    assert (folder / "imgs" / sample["img"]).is_file(), sample["img"]
                mask = read_png_gray(folder / "val_masks_new" / f"gt_img_ann_{split}_{idx}.png")
                out[sample["command_token"]] = {
                    "split": split,
                    "idx": idx,
                    "sha256": mask_digest(mask > 0),
                    "shape": list(mask.shape),
                    "command": sample["command"],
                    "img": sample["img"],
                }
    return out


def main() -> None:
    mode, folder, result = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])
    results = coco(folder) if mode == "coco" else rnr(folder)
    result.write_text(json.dumps(results))


if __name__ == "__main__":
    main()
