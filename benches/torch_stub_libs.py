#!/usr/bin/env python3
"""Makes the PyTorch wheel under third_party/libtorch-cpu importable from Python on a
machine without the NVIDIA libraries, for `rnr_reference_forward.py`.

`./dev setup` installs the CUDA wheel with --no-deps and without `nvidia/*` (the Rust side
only links libtorch_cpu). `import torch` then fails on libcudnn.so.9, libcublas.so.13, ...
This writes empty stand-ins for those libraries: each defines, with the right symbol
versions, the symbols torch's libraries import from it, as functions that are never called
(no CUDA device is used). Needs gcc, nm and readelf. Usage: `torch_stub_libs.py [OUT
[SITE]]`, SITE being the folder holding the `torch` package (default
third_party/libtorch-cpu). `tests/model/reference_torch.rs` does this by itself for the
cross-check `reference_pytorch_agrees`; by hand:

    python3 benches/torch_stub_libs.py /tmp/torchstub
    LD_LIBRARY_PATH=/tmp/torchstub:third_party/libtorch-cpu/nvidia/cu13/lib \\
    PYTHONPATH=third_party/libtorch-cpu .venv/bin/python benches/rnr_reference_forward.py --bench

(`.venv` has numpy and torch's pure-Python dependencies: `./dev setup`.)
"""

import collections
import glob
import os
import re
import subprocess
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "third_party", "libtorch-cpu")


def run(*args):
    return subprocess.run(args, capture_output=True, text=True, check=True).stdout


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "/tmp/torchstub"
    root = sys.argv[2] if len(sys.argv) > 2 else ROOT
    os.makedirs(out, exist_ok=True)
    lib = os.path.join(root, "torch", "lib")
    libs = glob.glob(os.path.join(lib, "*.so")) + glob.glob(os.path.join(root, "torch", "_C*.so"))
    missing = set()
    for l in libs:
        for line in run("ldd", l).splitlines():
            m = re.match(r"\s*(\S+) => not found", line)
            if m:
                missing.add(m.group(1))
    # Which symbol version belongs to which missing library.
    ver2file = {}
    for l in libs:
        cur = None
        for line in run("readelf", "-V", "-W", l).splitlines():
            m = re.search(r"File: (\S+)", line)
            if m:
                cur = m.group(1)
                continue
            m = re.search(r"Name: (\S+)", line)
            if m and cur in missing:
                ver2file[m.group(1)] = cur
    syms = collections.defaultdict(set)
    for l in libs:
        for line in run("nm", "-D", "--undefined-only", l).splitlines():
            p = line.split()
            name, _, ver = p[-1].partition("@")
            ver = ver.lstrip("@")
            if ver in ver2file:
                syms[ver2file[ver]].add((name, ver))
            elif not ver and p[0] == "U" and name.startswith(("cuFile", "cusparseLt", "nccl", "nvshmem", "cu")):
                # Unversioned CUDA symbols: any library of the search scope may define them.
                syms["libnccl.so.2" if "libnccl.so.2" in missing else sorted(missing)[0]].add((name, None))
    for so in sorted(missing):
        src, versions = [], set()
        for i, (name, ver) in enumerate(sorted(syms.get(so, ()), key=lambda x: (x[0], x[1] or ""))):
            if ver:
                versions.add(ver)
                src.append(f"void stub_{i}(void){{}}\n__asm__(\".symver stub_{i},{name}@@{ver}\");\n")
            else:
                src.append(f"void {name}(void){{}}\n")
        c = os.path.join(out, so + ".c")
        with open(c, "w") as f:
            f.write("".join(src))
        args = ["gcc", "-shared", "-fPIC", "-o", os.path.join(out, so), c, f"-Wl,-soname,{so}"]
        if versions:
            vs = os.path.join(out, so + ".map")
            with open(vs, "w") as f:
                f.write("".join(f"{v} {{ }};\n" for v in sorted(versions)))
            args.append(f"-Wl,--version-script={vs}")
        subprocess.run(args, check=True)
        print(f"{so}: {len(syms.get(so, ()))} symbols")


if __name__ == "__main__":
    main()
