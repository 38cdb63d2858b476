#!/usr/bin/env python3
"""Feeds mutated real critic checkpoints and experience bags to every command that reads them.

Makes a small real bag (`ntk_sac collect`) and critic (`ntk_sac pretrain`), then writes mutated
copies of each -- random byte flips, truncations, junk, and targeted damage (non-finite weights,
overlapping offsets, duplicate keys, absurd metadata, damaged indexes, nested chunks, huge length
fields, non-finite rewards, path-like task names, a FIFO) -- and runs `ntk`, `train --critic-init`
and `pretrain --init` on each checkpoint, `pretrain --bag` and `ntk` on each bag. Every run is
counted as one of:
  clean error       exit status 1 or 2 with a message, no sanitizer report
  crash             killed by a signal, exit 134/139, a sanitizer report or std::terminate
  hang              still running after --timeout seconds
  accepted garbage  exit 0 on input that must be refused, or nan/inf in the output
  accepted          exit 0 on input that is still a valid file (a flipped weight bit, a cut bag
                    read up to the damage with a warning)
Usage: scripts/attack_files.py NTK_SAC_BINARY [--checkpoints 300] [--bags 200] [--seed 1]
Exits 1 if any run crashed, hung or accepted garbage.
"""
import argparse
import collections
import json
import os
import random
import re
import shutil
import struct
import subprocess
import sys
import tempfile

ALL_CHECKPOINT_COMMANDS = {"ntk", "train", "pretrain_init"}
ALL_BAG_COMMANDS = {"pretrain_bag", "ntk"}


def run(cmd, timeout):
    """(outcome-relevant status, output): status None on timeout."""
    try:
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, timeout=timeout,
                           stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return None, ""
    return p.returncode, (p.stdout + p.stderr).decode("utf-8", "replace")


def classify(status, output, must_refuse):
    if status is None:
        return "hang"
    if status < 0 or status in (134, 139) or "Sanitizer" in output or "runtime error:" in output \
            or "terminate called" in output:
        return "crash"
    if status != 0:
        return "clean error" if output.strip() else "crash"
    if must_refuse or re.search(r"\b(-?nan|-?inf)\b", output, re.IGNORECASE):
        return "accepted garbage"
    return "accepted"


# ---- safetensors --------------------------------------------------------------------------------

def split_checkpoint(b):
    n = struct.unpack("<Q", b[:8])[0]
    return json.loads(b[8:8 + n]), b[8 + n:]


def join_checkpoint(header_text, data):
    h = header_text.encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    return struct.pack("<Q", len(h)) + h + data


def checkpoint_mutations(base, rng):
    """Yields (label, bytes or None for special files, commands that must refuse it)."""
    header, data = split_checkpoint(base)
    tensors = sorted((k for k in header if k != "__metadata__"),
                     key=lambda k: header[k]["data_offsets"][0])
    every = ALL_CHECKPOINT_COMMANDS

    def with_header(change):
        h = json.loads(json.dumps(header))
        change(h)
        return join_checkpoint(json.dumps(h), data)

    def with_meta(key, value):
        return with_header(lambda h: h["__metadata__"].__setitem__(key, value))

    def non_finite(value):
        b = bytearray(base)
        start = len(base) - len(data)
        at = start + 4 * rng.randrange(len(data) // 4)
        b[at:at + 4] = struct.pack("<f", value) if value == value else bytes.fromhex(
            rng.choice(["0000c07f", "0100807f", "ffffffff"]))  # qNaN, sNaN, negative NaN
        return bytes(b)

    def overlap(h):
        a, b = rng.sample(tensors, 2)
        h[b]["data_offsets"] = h[a]["data_offsets"]

    def fractional(h):
        t = rng.choice(tensors)
        h[t]["shape"] = [float(d) + 0.5 for d in h[t]["shape"]]

    targeted = [
        ("nan/inf weight", lambda: non_finite(rng.choice([float("nan"), float("inf"),
                                                           -float("inf")])), every),
        ("metadata hidden 256,100000000", lambda: with_meta("hidden", "256,100000000"), every),
        ("metadata hidden 256,65536,65536", lambda: with_meta("hidden", "256,65536,65536"), every),
        ("metadata 300 hidden layers", lambda: with_meta("hidden", ",".join(["16"] * 300)), every),
        ("metadata obs_dim 6", lambda: with_meta("obs_dim", "6"), every),
        ("metadata task of another task", lambda: with_meta("task", "cartpole_balance"), {"ntk"}),
        ("overlapping data_offsets", lambda: with_header(overlap), every),
        ("fractional shape", lambda: with_header(fractional), every),
        ("shape product wraps", lambda: with_header(lambda h: h[rng.choice(tensors)].__setitem__(
            "shape", [2 ** 62, 4])), every),
        ("offsets as strings", lambda: with_header(lambda h: h[rng.choice(tensors)].__setitem__(
            "data_offsets", [str(x) for x in h[rng.choice(tensors)]["data_offsets"]])), every),
        ("duplicate key", lambda: join_checkpoint(
            json.dumps(header)[:-1] + ', "__metadata__": {"hidden": "16,16"}}', data), every),
        ("extra tensor", lambda: join_checkpoint(json.dumps(dict(header, **{"Q3.0.weight": {
            "dtype": "F32", "shape": [1], "data_offsets": [len(data), len(data) + 4]}})),
            data + b"\0\0\0\0"), every),
        ("NUL-padded header", lambda: (lambda h: struct.pack("<Q", len(h)) + h + data)(
            json.dumps(header).encode() + b"\0" * 8), every),
        ("BOM before the header", lambda: (lambda h: struct.pack("<Q", len(h)) + h + data)(
            b"\xef\xbb\xbf" + json.dumps(header).encode()), every),
        ("truncated", lambda: base[:rng.randrange(len(base))], every),
        ("junk appended", lambda: base + bytes(rng.randrange(256) for _ in range(
            rng.randrange(1, 64))), every),
        ("empty file", lambda: b"", every),
        ("swapped tensors of one size (a valid file)", lambda: with_header(
            lambda h: swap_same_size(h, tensors, rng)), set()),
        ("activation tanh (a valid file)", lambda: with_meta("activation", "tanh"), set()),
    ]
    for label, make, refuse in targeted:
        yield label, make(), refuse
    yield "FIFO", "fifo", every
    yield "directory", "dir", every
    while True:
        b = bytearray(base)
        where = rng.choice(["anywhere", "header"])
        end = len(base) if where == "anywhere" else len(base) - len(data)
        for _ in range(rng.randrange(1, 5)):
            b[rng.randrange(end)] ^= 1 << rng.randrange(8)
        yield "bits flipped " + where, bytes(b), set()


def swap_same_size(h, tensors, rng):
    by_size = collections.defaultdict(list)
    for t in tensors:
        by_size[tuple(h[t]["shape"])].append(t)
    pairs = [v for v in by_size.values() if len(v) >= 2]
    a, b = rng.sample(rng.choice(pairs), 2)
    h[a]["data_offsets"], h[b]["data_offsets"] = h[b]["data_offsets"], h[a]["data_offsets"]


# ---- bags ---------------------------------------------------------------------------------------

def records(b, start, end):
    """(record start, header fields, data start, data length) of the records in b[start:end]."""
    pos = start
    while pos + 4 <= end:
        hlen = struct.unpack_from("<I", b, pos)[0]
        fields, f = {}, pos + 4
        while f < pos + 4 + hlen:
            flen = struct.unpack_from("<I", b, f)[0]
            name, _, value = bytes(b[f + 4:f + 4 + flen]).partition(b"=")
            fields[name] = value
            f += 4 + flen
        dlen = struct.unpack_from("<I", b, pos + 4 + hlen)[0]
        yield pos, fields, pos + 8 + hlen, dlen
        pos += 8 + hlen + dlen


def messages(b):
    """Data start of every message record (inside the chunks)."""
    out = []
    for _, fields, data, dlen in records(b, 13, len(b)):
        if fields.get(b"op") == b"\x05":
            out += [d for _, f, d, _ in records(b, data, data + dlen) if f.get(b"op") == b"\x02"]
    return out


def field_offsets(b, msg):
    """Offsets of the length fields and the reward in one ntk_sac/Transition message."""
    p = msg + 12
    p += 4 + struct.unpack_from("<I", b, p)[0]  # frame_id
    p += 4 + struct.unpack_from("<I", b, p)[0]  # task
    p += 8
    obs = p
    p += 4 + 4 * struct.unpack_from("<I", b, p)[0]
    act = p
    p += 4 + 4 * struct.unpack_from("<I", b, p)[0]
    reward = p
    return {"observation": obs, "action": act, "reward": reward, "next_observation": reward + 8}


def nested_chunks(depth=20000):
    def field(name, value):
        return struct.pack("<I", len(name) + 1 + len(value)) + name + b"=" + value
    head = field(b"op", b"\x03") + field(b"index_pos", b"\0" * 8) + field(
        b"conn_count", b"\0" * 4) + field(b"chunk_count", b"\0" * 4)
    out = [b"#ROSBAG V2.0\n", struct.pack("<I", len(head)), head, b"\0\0\0\0"]
    fixed = field(b"op", b"\x05") + field(b"compression", b"none")
    size = 4 + len(fixed) + 9 + 4 + 4
    for i in range(depth):
        inside = (depth - 1 - i) * size
        fields = fixed + field(b"size", struct.pack("<I", inside))
        out += [struct.pack("<I", len(fields)), fields, struct.pack("<I", inside)]
    return b"".join(out)


def bag_mutations(base, rng):
    msgs = messages(base)
    index_pos = struct.unpack_from("<Q", base, base.index(b"index_pos=") + 10)[0]
    every = ALL_BAG_COMMANDS

    def patched(offset, value):
        b = bytearray(base)
        b[offset:offset + len(value)] = value
        return bytes(b)

    def in_message(name, value):
        return patched(field_offsets(base, rng.choice(msgs))[name], value)

    def renamed(task):
        return base.replace(b"cartpole_swingup", task)

    targeted = [
        ("nested chunks", lambda: nested_chunks(), every),
        ("NaN reward", lambda: in_message("reward", struct.pack("<d", float("nan"))), every),
        ("inf reward", lambda: in_message("reward", struct.pack("<d", float("inf"))), every),
        ("NaN next_observation", lambda: patched(field_offsets(base, rng.choice(msgs))[
            "next_observation"] + 4, struct.pack("<f", float("nan"))), every),
        ("task ../../etc/passwd", lambda: renamed(b"../../etc/passwd"), every),
        ("task of another task", lambda: renamed(b"cartpole_balance"), {"ntk"}),
        ("unknown task (a valid bag, warned)", lambda: renamed(b"foo_bar_baz_quxx"), set()),
        ("index_pos zeroed (recovered)", lambda: patched(base.index(b"index_pos=") + 10,
                                                         b"\0" * 8), set()),
        ("200 junk bytes in the index", lambda: patched(
            index_pos, bytes(rng.randrange(256) for _ in range(200))), set()),
        ("empty file", lambda: b"", every),
    ]
    for label, make, refuse in targeted:
        yield label, make(), refuse
    yield "FIFO", "fifo", every
    while True:
        kind = rng.choice(["bits flipped", "bits flipped in the index", "length field 2^30+1",
                           "truncated"])
        if kind == "truncated":
            yield kind, base[:rng.randrange(len(base))], set()
        elif kind == "length field 2^30+1":
            name = rng.choice(["observation", "action", "next_observation"])
            yield kind + " (" + name + ")", in_message(name, struct.pack("<I", 2 ** 30 + 1)), set()
        else:
            b = bytearray(base)
            lo = index_pos if kind.endswith("index") else 13
            for _ in range(rng.randrange(1, 5)):
                b[rng.randrange(lo, len(b))] ^= 1 << rng.randrange(8)
            yield kind, bytes(b), set()


# ---- driver -------------------------------------------------------------------------------------

def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("binary")
    ap.add_argument("--checkpoints", type=int, default=300)
    ap.add_argument("--bags", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--timeout", type=float, default=60)
    ap.add_argument("--json", help="write the counts and the findings here")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    tmp = tempfile.mkdtemp(prefix="ntk_sac_attack_")
    t = args.binary
    bag = os.path.join(tmp, "base.bag")
    critic = os.path.join(tmp, "base.safetensors")
    setup = [[t, "collect", "--task", "cartpole_swingup", "--episodes", "2", "--action-repeat", "8",
              "--out", bag],
             [t, "pretrain", "--bag", bag, "--hidden", "16,16", "--epochs", "1", "--batch", "16",
              "--probe-n", "8", "--out", critic]]
    for cmd in setup:
        status, out = run(cmd, 600)
        if status != 0:
            sys.exit("attack: setup failed: " + " ".join(cmd) + "\n" + out)
    out_critic = os.path.join(tmp, "out.safetensors")
    checkpoint_commands = {
        "ntk": lambda f: [t, "ntk", "--critic", f, "--bag", bag, "--n", "8"],
        "train": lambda f: [t, "train", "--task", "cartpole_swingup", "--steps", "20", "--hidden",
                            "16,16", "--batch", "8", "--seed-steps", "10", "--eval-episodes", "0",
                            "--critic-init", f, "--out", os.path.join(tmp, "run")],
        "pretrain_init": lambda f: [t, "pretrain", "--bag", bag, "--init", f, "--epochs", "1",
                                    "--batch", "16", "--probe-n", "8", "--out", out_critic],
    }
    bag_commands = {
        "pretrain_bag": lambda f: [t, "pretrain", "--bag", f, "--hidden", "16,16", "--epochs", "1",
                                   "--batch", "16", "--probe-n", "8", "--out", out_critic],
        "ntk": lambda f: [t, "ntk", "--critic", critic, "--bag", f, "--n", "8"],
    }
    counts = {"checkpoints": collections.Counter(), "bags": collections.Counter()}
    findings = []
    for kind, base_file, mutations, commands, n in [
            ("checkpoints", critic, checkpoint_mutations, checkpoint_commands, args.checkpoints),
            ("bags", bag, bag_mutations, bag_commands, args.bags)]:
        with open(base_file, "rb") as f:
            base = f.read()
        for i, (label, content, refuse) in zip(range(n), mutations(base, rng)):
            path = os.path.join(tmp, "m%d%s" % (i, os.path.splitext(base_file)[1]))
            if content == "fifo":
                os.mkfifo(path)
            elif content == "dir":
                os.mkdir(path)
            else:
                with open(path, "wb") as f:
                    f.write(content)
            for name, cmd in commands.items():
                shutil.rmtree(os.path.join(tmp, "run"), ignore_errors=True)
                status, out = run(cmd(path), args.timeout)
                outcome = classify(status, out, name in refuse)
                counts[kind][outcome] += 1
                if outcome in ("crash", "hang", "accepted garbage"):
                    findings.append({"file": kind, "mutation": label, "command": name,
                                     "outcome": outcome, "status": status,
                                     "output": out.strip().splitlines()[-3:]})
                    keep = os.path.join(tmp, "finding_%d_%s%s" % (
                        len(findings), name, os.path.splitext(base_file)[1]))
                    if os.path.isfile(path):
                        shutil.copy(path, keep)
            if os.path.isdir(path):
                os.rmdir(path)
            else:
                os.remove(path)
        print("%s: %d files x %d commands: %s" % (kind, n, len(commands), ", ".join(
            "%s %d" % (k, v) for k, v in sorted(counts[kind].items()))))
    for f in findings:
        print("finding: %(file)s, %(mutation)s, %(command)s: %(outcome)s (status %(status)s): "
              "%(output)s" % f)
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"counts": counts, "findings": findings}, f, indent=1)
    print("attack: files in", tmp if findings else "(removed)")
    if not findings:
        shutil.rmtree(tmp)
    sys.exit(1 if findings else 0)


if __name__ == "__main__":
    main()
