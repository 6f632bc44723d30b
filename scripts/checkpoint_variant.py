#!/usr/bin/env python3
"""Writes a copy of a tilth checkpoint taken at a stage boundary with its scenario text
edited, so that the remaining stages run from the very same state with another setting
(docs/studies/ch6.md: the vane's rotation rate from one inserted bed):

    tilth run SCENARIO --out BASE --stop-before STAGE     # IN.tcp = BASE/checkpoint.tcp
    python3 scripts/checkpoint_variant.py IN.tcp OUT.tcp 'spin = "20 rpm"=>spin = "5 rpm"' ...
    tilth run --resume OUT.tcp --out RUN_DIR --threads 1

Each edit is OLD=>NEW and must occur exactly once in the scenario text. Only what the
remaining stages read from the scenario when they begin (a tool's motion, a stage's
duration) can change this way: the world's state (particles, bonds, contact models) is the
checkpoint's. The file layout is tilth-run's checkpoint.rs: TILTHCKP, format u32, header
length u64, header JSON, state length u64, state, FNV-1a 64 of all before it (little-endian).
"""
import json
import struct
import sys


def fnv1a64(data):
    h = 0xCBF29CE484222325
    for b in data:
        h ^= b
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def main():
    src, dst, edits = sys.argv[1], sys.argv[2], sys.argv[3:]
    buf = open(src, "rb").read()
    body, tail = buf[:-8], buf[-8:]
    assert buf[:8] == b"TILTHCKP", "not a tilth checkpoint"
    assert fnv1a64(body) == struct.unpack("<Q", tail)[0], "checksum mismatch"
    fmt = buf[8:12]
    hl = struct.unpack("<Q", buf[12:20])[0]
    header = json.loads(buf[20 : 20 + hl])
    rest = buf[20 + hl : -8]  # state length + state
    if header.get("stage_started", True):
        sys.exit("the checkpoint is inside a stage: only a stage-boundary checkpoint can take edits")
    text = header["scenario_text"]
    for e in edits:
        old, new = e.split("=>", 1)
        if text.count(old) != 1:
            sys.exit(f"{old!r} occurs {text.count(old)} times in the scenario text, not once")
        text = text.replace(old, new)
    header["scenario_text"] = text
    head = json.dumps(header, separators=(",", ":")).encode()
    out = b"TILTHCKP" + fmt + struct.pack("<Q", len(head)) + head + rest
    open(dst, "wb").write(out + struct.pack("<Q", fnv1a64(out)))


if __name__ == "__main__":
    main()
