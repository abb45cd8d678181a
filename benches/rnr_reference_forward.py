#!/usr/bin/env python3
"""The RNR model in plain PyTorch (torch.nn only, no torchvision), built the way the
reference implementation is (DeepLab ResNet at output stride 16 with multi-grid layer4,
`conv_3x3` level convs, `nn.LSTM`, a DETR-style pre-norm encoder layer around
`nn.MultiheadAttention`, torchvision-style ASPP, the `conv_upsample.deconv` Sequential),
with the same parameter names as `tests/data/reference/rnr_*_state_dict.tsv`.

Two uses:

  --bench [--preset rnr|demo] [--threads 2] [--repeat 10]
      times one 448 x 448 forward pass (batch 1, eval, no_grad) and prints the median,
      to compare with `cargo bench --bench model_forward` in the same run.

  --check MODEL.safetensors --out IO.safetensors [--seed 0] [--real-words 12]
      loads a regseg model file (its config from the header, every tensor by name,
      strictly), runs it on seeded random inputs and writes inputs and logits, so the Rust
      side can check that it computes the same (tests/model/model_files.rs,
      `reference_pytorch_agrees`).

Only numpy and torch are needed. The wheel that `./dev setup` puts under
third_party/libtorch-cpu lacks the NVIDIA libraries; `benches/torch_stub_libs.py` makes it
importable anyway (see there).
"""

import argparse
import json
import math
import statistics
import struct
import sys
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

PRESETS = {
    "rnr": dict(arch="tbm", backbone="resnet101", channels=512, word_dim=300, heads=8,
                ff_dim=512, dropout=0.25, aspp_channels=1024, aspp_rates=[6, 12, 24],
                head_widths=[512, 256, 128], image_size=448, max_words=40),
    "demo": dict(arch="tbm", backbone="resnet18", channels=128, word_dim=300, heads=8,
                 ff_dim=256, dropout=0.25, aspp_channels=256, aspp_rates=[6, 12, 24],
                 head_widths=[128, 64, 32], image_size=224, max_words=40),
}

BLOCKS = {"resnet18": (False, [2, 2, 2, 2]), "resnet34": (False, [3, 4, 6, 3]),
          "resnet50": (True, [3, 4, 6, 3]), "resnet101": (True, [3, 4, 23, 3])}


class Bottleneck(nn.Module):
    expansion = 4

    def __init__(self, inplanes, planes, stride, dilation, downsample):
        super().__init__()
        self.conv1 = nn.Conv2d(inplanes, planes, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(planes)
        self.conv2 = nn.Conv2d(planes, planes, 3, stride, dilation, dilation, bias=False)
        self.bn2 = nn.BatchNorm2d(planes)
        self.conv3 = nn.Conv2d(planes, planes * 4, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(planes * 4)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = downsample

    def forward(self, x):
        idt = x if self.downsample is None else self.downsample(x)
        y = self.relu(self.bn1(self.conv1(x)))
        y = self.relu(self.bn2(self.conv2(y)))
        return self.relu(self.bn3(self.conv3(y)) + idt)


class BasicBlock(nn.Module):
    expansion = 1

    def __init__(self, inplanes, planes, stride, dilation, downsample):
        super().__init__()
        self.conv1 = nn.Conv2d(inplanes, planes, 3, stride, dilation, dilation, bias=False)
        self.bn1 = nn.BatchNorm2d(planes)
        self.conv2 = nn.Conv2d(planes, planes, 3, 1, dilation, dilation, bias=False)
        self.bn2 = nn.BatchNorm2d(planes)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = downsample

    def forward(self, x):
        idt = x if self.downsample is None else self.downsample(x)
        y = self.relu(self.bn1(self.conv1(x)))
        return self.relu(self.bn2(self.conv2(y)) + idt)


def make_layer(block, inplanes, planes, blocks, stride, dilations):
    downsample = None
    if stride != 1 or inplanes != planes * block.expansion:
        downsample = nn.Sequential(
            nn.Conv2d(inplanes, planes * block.expansion, 1, stride, bias=False),
            nn.BatchNorm2d(planes * block.expansion))
    layers = [block(inplanes, planes, stride, dilations[0], downsample)]
    for i in range(1, blocks):
        layers.append(block(planes * block.expansion, planes, 1, dilations[i], None))
    return nn.Sequential(*layers)


def positionalencoding2d(d_model, height, width):
    pe = torch.zeros(d_model, height, width)
    d_model = int(d_model / 2)
    div_term = torch.exp(torch.arange(0.0, d_model, 2) * -(math.log(10000.0) / d_model))
    pos_w = torch.arange(0.0, width).unsqueeze(1)
    pos_h = torch.arange(0.0, height).unsqueeze(1)
    pe[0:d_model:2, :, :] = torch.sin(pos_w * div_term).transpose(0, 1).unsqueeze(1).repeat(1, height, 1)
    pe[1:d_model:2, :, :] = torch.cos(pos_w * div_term).transpose(0, 1).unsqueeze(1).repeat(1, height, 1)
    pe[d_model::2, :, :] = torch.sin(pos_h * div_term).transpose(0, 1).unsqueeze(2).repeat(1, 1, width)
    pe[d_model + 1::2, :, :] = torch.cos(pos_h * div_term).transpose(0, 1).unsqueeze(2).repeat(1, 1, width)
    return pe


def positionalencoding1d(d_model, length):
    pe = torch.zeros(length, d_model)
    position = torch.arange(0, length).unsqueeze(1).float()
    div_term = torch.exp(torch.arange(0, d_model, 2, dtype=torch.float) * -(math.log(10000.0) / d_model))
    pe[:, 0::2] = torch.sin(position * div_term)
    pe[:, 1::2] = torch.cos(position * div_term)
    return pe


class EncoderLayer(nn.Module):
    """DETR's TransformerEncoderLayer, normalize_before=True."""

    def __init__(self, d, heads, ff, dropout):
        super().__init__()
        self.self_attn = nn.MultiheadAttention(d, heads, dropout=dropout)
        self.linear1 = nn.Linear(d, ff)
        self.dropout = nn.Dropout(dropout)
        self.linear2 = nn.Linear(ff, d)
        self.norm1 = nn.LayerNorm(d)
        self.norm2 = nn.LayerNorm(d)
        self.dropout1 = nn.Dropout(dropout)
        self.dropout2 = nn.Dropout(dropout)

    def forward(self, src, key_padding_mask, pos):
        src2 = self.norm1(src)
        q = k = src2 + pos
        src2 = self.self_attn(q, k, value=src2, key_padding_mask=key_padding_mask)[0]
        src = src + self.dropout1(src2)
        src2 = self.norm2(src)
        src2 = self.linear2(self.dropout(F.relu(self.linear1(src2))))
        return src + self.dropout2(src2)


class Encoder(nn.Module):
    def __init__(self, layer, d):
        super().__init__()
        self.layers = nn.ModuleList([layer])
        self.norm = nn.LayerNorm(d)

    def forward(self, x, key_padding_mask, pos):
        for layer in self.layers:
            x = layer(x, key_padding_mask, pos)
        return self.norm(x)


class ASPPPooling(nn.Sequential):
    def __init__(self, cin, cout):
        super().__init__(nn.AdaptiveAvgPool2d(1), nn.Conv2d(cin, cout, 1, bias=False),
                         nn.BatchNorm2d(cout), nn.ReLU())

    def forward(self, x):
        size = x.shape[-2:]
        for m in self:
            x = m(x)
        return F.interpolate(x, size=size, mode="bilinear", align_corners=False)


class ASPP(nn.Module):
    def __init__(self, cin, rates, cout, dropout):
        super().__init__()
        mods = [nn.Sequential(nn.Conv2d(cin, cout, 1, bias=False), nn.BatchNorm2d(cout), nn.ReLU())]
        for r in rates:
            mods.append(nn.Sequential(nn.Conv2d(cin, cout, 3, padding=r, dilation=r, bias=False),
                                      nn.BatchNorm2d(cout), nn.ReLU()))
        mods.append(ASPPPooling(cin, cout))
        self.convs = nn.ModuleList(mods)
        self.project = nn.Sequential(nn.Conv2d(len(mods) * cout, cout, 1, bias=False),
                                     nn.BatchNorm2d(cout), nn.ReLU(), nn.Dropout2d(dropout))

    def forward(self, x):
        return self.project(torch.cat([c(x) for c in self.convs], dim=1))


class Upsample(nn.Module):
    def __init__(self, cin, widths, dropout):
        super().__init__()
        mods = []
        c = cin
        for w in widths:
            mods.append(nn.Sequential(nn.Conv2d(c, w, 3, padding=1, bias=False), nn.BatchNorm2d(w),
                                      nn.ReLU(), nn.Dropout2d(dropout)))
            mods.append(nn.Upsample(scale_factor=2, mode="bilinear", align_corners=True))
            c = w
        mods.append(nn.Sequential(nn.Conv2d(c, 1, 3, padding=1, bias=False)))
        self.deconv = nn.Sequential(*mods)

    def forward(self, x):
        return self.deconv(x)


class TextEncoder(nn.Module):
    def __init__(self, word_dim, c, vocab_size=None):
        super().__init__()
        if vocab_size:
            self.embedding = nn.Embedding(vocab_size, word_dim)
        self.lstm = nn.LSTM(word_dim, c, batch_first=True)

    def forward(self, words):
        return self.lstm(words)[0]


class RNR(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg
        bottleneck, blocks = BLOCKS[cfg["backbone"]]
        block = Bottleneck if bottleneck else BasicBlock
        e = block.expansion
        self.conv1 = nn.Conv2d(3, 64, 7, 2, 3, bias=False)
        self.bn1 = nn.BatchNorm2d(64)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, 2, 1)
        self.layer1 = make_layer(block, 64, 64, blocks[0], 1, [1] * blocks[0])
        self.layer2 = make_layer(block, 64 * e, 128, blocks[1], 2, [1] * blocks[1])
        self.layer3 = make_layer(block, 128 * e, 256, blocks[2], 2, [1] * blocks[2])
        self.layer4 = make_layer(block, 256 * e, 512, blocks[3], 1, [2, 4, 8][:blocks[3]])
        c = cfg["channels"]
        self.c = c
        chans = [128 * e, 256 * e, 512 * e]
        self.conv_3x3 = nn.ModuleDict({
            f"layer{i + 2}": nn.Sequential(nn.Conv2d(chans[i], c, 3, 2, 1), nn.BatchNorm2d(c),
                                           nn.LeakyReLU())
            for i in range(3)})
        emb = cfg.get("embedding", {"kind": "glove"})
        self.text_encoder = TextEncoder(cfg["word_dim"], c,
                                        emb.get("vocab_size") if emb["kind"] == "learned" else None)
        self.tbm = cfg["arch"] == "tbm"
        if self.tbm:
            self.transformer_encoder = Encoder(
                EncoderLayer(c, cfg["heads"], cfg["ff_dim"], cfg["dropout"]), c)
            self.conv_fuse = nn.Sequential(nn.Conv2d(2 * c, c, 3, padding=1), nn.BatchNorm2d(c),
                                           nn.LeakyReLU())
        else:
            self.conv_fuse = nn.Sequential(nn.Conv2d(2 * c, c, 1), nn.BatchNorm2d(c), nn.LeakyReLU())
        self.aspp_decoder = ASPP(3 * c, cfg["aspp_rates"], cfg["aspp_channels"], cfg["dropout"])
        self.conv_upsample = Upsample(cfg["aspp_channels"], cfg["head_widths"], cfg["dropout"])
        self.size = cfg["image_size"]
        self.grid = self.size // 32

    def forward(self, image, words, word_mask):
        with torch.no_grad():
            x = self.maxpool(self.relu(self.bn1(self.conv1(image))))
            l2 = self.layer2(self.layer1(x))
            l3 = self.layer3(l2)
            l4 = self.layer4(l3)
        g = self.grid
        levels = [self.conv_3x3[f"layer{i + 2}"](F.adaptive_max_pool2d(f, (2 * g, 2 * g)))
                  for i, f in enumerate([l2, l3, l4])]
        L = self.text_encoder(words)  # [B,T,C]
        b, t, c = L.shape
        m = word_mask.float().unsqueeze(-1)

        def masked_mean(x):
            return (x * m).sum(1) / m.sum(1).clamp(min=1)

        fused = []
        if self.tbm:
            pos = torch.cat([positionalencoding2d(c, g, g).flatten(1).t(),
                             positionalencoding1d(c, t)], 0).unsqueeze(1).to(image.device)
            kpm = torch.cat([torch.zeros(b, g * g, dtype=torch.bool, device=image.device),
                             ~word_mask], 1)
            for v in levels:
                seq = torch.cat([v.flatten(2).permute(2, 0, 1), L.permute(1, 0, 2)], 0)
                out = self.transformer_encoder(seq, kpm, pos)
                img = out[:g * g].permute(1, 2, 0).reshape(b, c, g, g)
                txt = masked_mean(out[g * g:].permute(1, 0, 2))
                fused.append(self.conv_fuse(torch.cat(
                    [img, txt[:, :, None, None].expand(b, c, g, g)], 1)))
        else:
            avg = masked_mean(L)
            for v in levels:
                fused.append(self.conv_fuse(torch.cat(
                    [v, avg[:, :, None, None].expand(b, c, g, g)], 1)))
        y = self.conv_upsample(self.aspp_decoder(torch.cat(fused, 1)))
        return F.interpolate(y, size=(self.size, self.size), mode="bilinear", align_corners=True)


DT = {"F32": np.float32, "I64": np.int64, "BOOL": np.bool_}


def read_safetensors(path):
    b = open(path, "rb").read()
    n = struct.unpack("<Q", b[:8])[0]
    header = json.loads(b[8:8 + n])
    meta = header.pop("__metadata__", {}) or {}
    base = 8 + n
    out = {}
    for k, v in header.items():
        s, e = v["data_offsets"]
        out[k] = torch.from_numpy(np.frombuffer(b[base + s:base + e], dtype=DT[v["dtype"]])
                                  .reshape(v["shape"]).copy())
    return out, meta


def write_safetensors(path, tensors):
    header, blobs, off = {}, [], 0
    names = {np.dtype(np.float32): "F32", np.dtype(np.int64): "I64", np.dtype(np.bool_): "BOOL"}
    for k, t in tensors.items():
        a = np.ascontiguousarray(t.detach().cpu().numpy())
        raw = a.tobytes()
        header[k] = {"dtype": names[a.dtype], "shape": list(a.shape),
                     "data_offsets": [off, off + len(raw)]}
        blobs.append(raw)
        off += len(raw)
    h = json.dumps(header).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)) + h + b"".join(blobs))


def check(args):
    tensors, meta = read_safetensors(args.check)
    cfg_json = json.loads(meta["regseg.config"])
    cfg = dict(cfg_json)
    cfg["image_size"] = cfg_json["preprocessing"]["image_size"]
    cfg["max_words"] = cfg_json["preprocessing"]["max_words"]
    model = RNR(cfg).eval()
    sd = model.state_dict()
    missing = sorted(set(sd) - set(tensors))
    unexpected = sorted(set(tensors) - set(sd) - {"vocabulary.vectors"})
    if missing or unexpected:
        sys.exit(f"names differ: missing {missing[:10]}, unexpected {unexpected[:10]}")
    for k in sd:
        if tuple(sd[k].shape) != tuple(tensors[k].shape):
            sys.exit(f"{k}: {tuple(sd[k].shape)} vs {tuple(tensors[k].shape)}")
    model.load_state_dict({k: tensors[k] for k in sd}, strict=True)
    g = torch.Generator().manual_seed(args.seed)
    s, t = cfg["image_size"], cfg["max_words"]
    image = torch.randn(1, 3, s, s, generator=g)
    words = torch.randn(1, t, cfg["word_dim"], generator=g)
    mask = torch.zeros(1, t, dtype=torch.bool)
    mask[0, :args.real_words] = True
    # A second command (other words, one more of them) on the same image: the difference
    # of the two outputs isolates the text path, which is small next to the image's part.
    words_b = torch.randn(1, t, cfg["word_dim"], generator=g)
    mask_b = torch.zeros(1, t, dtype=torch.bool)
    mask_b[0, :min(args.real_words + 1, t)] = True
    with torch.no_grad():
        logits = model(image, words, mask)
        logits_b = model(image, words_b, mask_b)
    write_safetensors(args.out, {"image": image, "words": words, "word_mask": mask,
                                 "logits": logits, "words_b": words_b, "word_mask_b": mask_b,
                                 "logits_b": logits_b})
    print(f"wrote {args.out}: logits {tuple(logits.shape)}, max |logit| {logits.abs().max():.4g}")


def bench(args):
    torch.set_num_threads(args.threads)
    cfg = PRESETS[args.preset]
    torch.manual_seed(0)
    model = RNR(cfg).eval()
    s, t = cfg["image_size"], cfg["max_words"]
    image = torch.randn(1, 3, s, s)
    words = torch.randn(1, t, cfg["word_dim"])
    mask = torch.zeros(1, t, dtype=torch.bool)
    mask[0, :12] = True
    times = []
    with torch.no_grad():
        for i in range(args.warmup + args.repeat):
            t0 = time.perf_counter()
            torch.sigmoid(model(image, words, mask))
            if i >= args.warmup:
                times.append(time.perf_counter() - t0)
    print(json.dumps({"preset": args.preset, "threads": torch.get_num_threads(),
                      "torch": torch.__version__, "median_s": statistics.median(times),
                      "min_s": min(times), "runs": len(times)}))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bench", action="store_true")
    p.add_argument("--preset", default="rnr", choices=sorted(PRESETS))
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--repeat", type=int, default=10)
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--check")
    p.add_argument("--out")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--real-words", type=int, default=12)
    args = p.parse_args()
    if args.check:
        if not args.out:
            p.error("--check needs --out")
        check(args)
    elif args.bench:
        bench(args)
    else:
        p.error("give --bench or --check")


if __name__ == "__main__":
    main()
