"""Times pycocotools on the masks `cargo bench --bench codecs` writes to target/bench-masks/.

Usage: .venv/bin/python benches/rle_pycocotools_bench.py [DIR]

For each mask (`<name>.u8`: row-major 0/1 bytes; `<name>.json`: size and our RLE string)
it checks that pycocotools produces the same string as ours, then prints the median of
  encode      mask.encode on a Fortran-ordered array: pycocotools' C encoder plus its
              string compression, with no conversion (its best case; compare with our
              rle_encode_to_string, which starts from row-major data),
  encode_c    the same from the row-major array, with the np.asfortranarray copy that
              such data needs first,
  decode      mask.decode of the string (compare with our rle_from_string + rle_decode).
Run it right after the Rust bench, so both are measured on the same machine state.
"""

import json
import statistics
import sys
import timeit
from pathlib import Path

import numpy as np
from pycocotools import mask as coco_mask


def median_ms(fn, repeat=50):
    fn()  # warm up
    runs = timeit.repeat(fn, number=1, repeat=repeat)
    return 1000 * statistics.median(runs)


def main() -> None:
    default = Path(__file__).resolve().parent.parent / "target" / "bench-masks"
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else default
    metas = sorted(folder.glob("*.json"))
    if not metas:
        sys.exit(f"no masks in {folder}: run `cargo bench --bench codecs` first")
    for meta_file in metas:
        meta = json.loads(meta_file.read_text())
        h, w = meta["height"], meta["width"]
        rows = np.fromfile(meta_file.with_suffix(".u8"), dtype=np.uint8).reshape(h, w)
        fortran = np.asfortranarray(rows)
        rle = coco_mask.encode(fortran)
        same = rle["counts"].decode("ascii") == meta["counts"]
        print(
            f"{meta_file.stem}: {h} x {w}, pycocotools string "
            f"{'identical to ours' if same else 'DIFFERS from ours'}"
        )
        print(f"  encode    {median_ms(lambda: coco_mask.encode(fortran)):8.3f} ms (median)")
        print(
            "  encode_c  "
            f"{median_ms(lambda: coco_mask.encode(np.asfortranarray(rows))):8.3f} ms (median)"
        )
        print(f"  decode    {median_ms(lambda: coco_mask.decode(rle)):8.3f} ms (median)")
        if not same:
            sys.exit(1)


if __name__ == "__main__":
    main()
