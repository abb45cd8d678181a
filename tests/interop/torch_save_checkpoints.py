"""Writes a regseg model's weights as the RNR authors' files, with torch.save itself.

Usage: torch_save_checkpoints.py MODEL DIR. MODEL is a regseg model file (safetensors);
its backbone tensors (conv1, bn1, layer1..4) and the rest (the head) are written to DIR:

- deeplab-resnet.pth.tar / deeplab-resnet-legacy.pth.tar: a whole DeepLab checkpoint as
  the DeepLab training code saves it ({"epoch", "state_dict", "optimizer", "best_pred"},
  the state dict holding backbone.* plus aspp.* and decoder.* tensors), zip and legacy;
- rnr-joint.pth: the joint model's state dict, bare, with nn.DataParallel's module.
  prefixes (zip); rnr-joint-legacy.pth: under "state_dict" with the epoch, no prefixes
  (legacy). Two head tensors are views (a transpose, and slices of one shared storage), as
  a state dict may hold them;
- backbone.safetensors / head.safetensors: the same tensors as safetensors, the path the
  import took before;
- hostile.pth: a checkpoint whose state_dict is an object that would run a shell command
  if unpickled by Python (it writes DIR/PWNED); regseg must refuse it and run nothing.
"""

import collections
import json
import os
import struct
import sys
from pathlib import Path

import numpy as np
import torch

BACKBONE = ("conv1", "bn1", "layer1", "layer2", "layer3", "layer4")
DTYPES = {"F32": np.float32, "F16": np.float16, "I64": np.int64}


def read_safetensors(path):
    raw = Path(path).read_bytes()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8 : 8 + n])
    data = raw[8 + n :]
    out = collections.OrderedDict()
    for name, info in header.items():
        if name == "__metadata__" or name == "vocabulary.vectors":
            continue
        a, b = info["data_offsets"]
        arr = np.frombuffer(data[a:b], dtype=DTYPES[info["dtype"]]).reshape(info["shape"])
        out[name] = torch.from_numpy(arr.copy())
    return out


def write_safetensors(path, tensors):
    header, chunks, off = {}, [], 0
    for name, t in tensors.items():
        b = t.contiguous().numpy().tobytes()
        dtype = {torch.float32: "F32", torch.int64: "I64"}[t.dtype]
        header[name] = {"dtype": dtype, "shape": list(t.shape), "data_offsets": [off, off + len(b)]}
        chunks.append(b)
        off += len(b)
    h = json.dumps(header).encode()
    h += b" " * (-len(h) % 8)
    Path(path).write_bytes(struct.pack("<Q", len(h)) + h + b"".join(chunks))


class Hostile:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def main():
    model, out = sys.argv[1], Path(sys.argv[2])
    weights = read_safetensors(model)
    backbone = collections.OrderedDict(
        (n, t) for n, t in weights.items() if n.split(".")[0] in BACKBONE
    )
    head = collections.OrderedDict((n, t) for n, t in weights.items() if n not in backbone)
    write_safetensors(out / "backbone.safetensors", backbone)
    write_safetensors(out / "head.safetensors", head)

    # The DeepLab checkpoint: backbone.*, then ASPP and decoder tensors the import ignores.
    g = torch.Generator().manual_seed(0)
    deeplab = collections.OrderedDict(("backbone." + n, t) for n, t in backbone.items())
    for n, shape in [
        ("aspp.aspp1.atrous_conv.weight", (256, 2048, 1, 1)),
        ("aspp.aspp1.bn.weight", (256,)),
        ("aspp.aspp1.bn.num_batches_tracked", ()),
        ("decoder.conv1.weight", (48, 256, 1, 1)),
        ("decoder.last_conv.8.weight", (21, 256, 1, 1)),
        ("decoder.last_conv.8.bias", (21,)),
    ]:
        deeplab[n] = (
            torch.tensor(7) if n.endswith("num_batches_tracked") else torch.randn(shape, generator=g)
        )
    param = torch.nn.Parameter(torch.randn(4, generator=g))
    opt = torch.optim.SGD([param], lr=0.007, momentum=0.9)
    param.sum().backward()
    opt.step()
    checkpoint = {
        "epoch": 46,
        "state_dict": deeplab,
        "optimizer": opt.state_dict(),
        "best_pred": np.float64(0.7814),
    }
    torch.save(checkpoint, out / "deeplab-resnet.pth.tar")
    torch.save(checkpoint, out / "deeplab-resnet-legacy.pth.tar", _use_new_zipfile_serialization=False)

    # The joint model: two tensors as views of other storages.
    joint = collections.OrderedDict(head)
    w = joint["text_encoder.lstm.weight_ih_l0"]
    joint["text_encoder.lstm.weight_ih_l0"] = w.t().contiguous().t()
    b_ih, b_hh = joint["text_encoder.lstm.bias_ih_l0"], joint["text_encoder.lstm.bias_hh_l0"]
    shared = torch.cat([b_ih, b_hh])
    joint["text_encoder.lstm.bias_ih_l0"] = shared[: len(b_ih)]
    joint["text_encoder.lstm.bias_hh_l0"] = shared[len(b_ih) :]
    assert not joint["text_encoder.lstm.weight_ih_l0"].is_contiguous()
    assert joint["text_encoder.lstm.bias_hh_l0"].storage_offset() == len(b_ih)
    torch.save(
        collections.OrderedDict(("module." + n, t) for n, t in joint.items()), out / "rnr-joint.pth"
    )
    torch.save(
        {"epoch": 3, "state_dict": joint},
        out / "rnr-joint-legacy.pth",
        _use_new_zipfile_serialization=False,
    )

    torch.save({"state_dict": Hostile(out / "PWNED")}, out / "hostile.pth")


if __name__ == "__main__":
    main()
