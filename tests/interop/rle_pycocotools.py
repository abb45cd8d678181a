"""The pycocotools side of tests/dataset/rle_interop.rs.

Usage: rle_pycocotools.py DIR

Reads DIR/cases.json, written by the Rust test: for each case, a mask file (row-major 0/1
bytes, height x width) and our RLE of it in both JSON forms. For each case it
  * decodes our compressed string with pycocotools and compares with the mask,
  * converts our list form with pycocotools (frPyObjects), compares the string it makes
    with ours and its decoding with the mask,
  * encodes the mask with pycocotools and records its string, area and bbox,
and writes DIR/results.json for the Rust side to check against its own codec.
"""

import json
import sys
from pathlib import Path

import numpy as np
from pycocotools import mask as coco_mask


def main() -> None:
    folder = Path(sys.argv[1])
    cases = json.loads((folder / "cases.json").read_text())
    results = []
    for case in cases:
        h, w = case["height"], case["width"]
        raw = np.fromfile(folder / case["mask_file"], dtype=np.uint8)
        mask = np.asfortranarray(raw.reshape(h, w))

        ours = dict(case["rle"])
        ours["counts"] = ours["counts"].encode("ascii")
        decoded_string = coco_mask.decode(ours)

        from_list = coco_mask.frPyObjects(case["rle_list"], h, w)
        decoded_list = coco_mask.decode(from_list)

        theirs = coco_mask.encode(mask)
        results.append(
            {
                "name": case["name"],
                "string_decodes_to_mask": bool(np.array_equal(decoded_string, mask)),
                "list_decodes_to_mask": bool(np.array_equal(decoded_list, mask)),
                "list_as_string": from_list["counts"].decode("ascii"),
                "counts": theirs["counts"].decode("ascii"),
                "size": [int(s) for s in theirs["size"]],
                "area": int(coco_mask.area(theirs)),
                "bbox": [float(v) for v in coco_mask.toBbox(theirs)],
            }
        )
    (folder / "results.json").write_text(json.dumps(results))


if __name__ == "__main__":
    main()
