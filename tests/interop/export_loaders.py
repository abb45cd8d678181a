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
      `val_masks_new/gt_img_ann_{split}_{idx}.png` with Pillow as the loader does
      (`Image.open(p).convert("L")`, foreground where the value is > 0); with images, opens
      `imgs/<img>` as it does (`convert("RGB")`) and checks the mask has the image's size;
      records the same per command token.
"""

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
from PIL import Image


def mask_digest(mask: np.ndarray) -> str:
    return hashlib.sha256(np.packbits(mask.astype(bool), axis=None).tobytes()).hexdigest()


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
                mask_path = folder / "val_masks_new" / f"gt_img_ann_{split}_{idx}.png"
                mask = np.array(Image.open(mask_path).convert("L"))
                if with_images:
                    with open(folder / "imgs" / sample["img"], "rb") as f:
                        img = Image.open(f).convert("RGB")
                    assert img.size == (mask.shape[1], mask.shape[0]), (sample["img"], img.size)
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
