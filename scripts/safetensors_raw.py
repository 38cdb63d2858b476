"""A safetensors file (docs/checkpoints.md) with the standard library only: each tensor as
(dtype, shape, bytes) and the string metadata. ntk_sac_torch builds PyTorch tensors on it; tests
compare files with it where PyTorch may be missing."""
import json
import struct


def read(path):
    """({name: (dtype, shape, raw bytes)}, metadata) of a safetensors file."""
    data = open(path, "rb").read()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8:8 + n])
    meta = header.pop("__metadata__", {})
    body = data[8 + n:]
    tensors = {}
    for name, t in header.items():
        begin, end = t["data_offsets"]
        tensors[name] = (t["dtype"], tuple(t["shape"]), body[begin:end])
    return tensors, meta
