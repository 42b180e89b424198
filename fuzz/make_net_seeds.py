#!/usr/bin/env python3
"""Writes the seed corpora of fuzz_net_file and fuzz_checkpoint: small network files in the container of
nets/net_format.h (the real ones are megabytes; a fuzzer mutates small files far faster). Rerun from the
repository root after a change to the container or the checkpoint entries: python3 fuzz/make_net_seeds.py"""
import os
import struct

MAGIC = b"PNPBNET\x1a"


def fnv1a(data):
    h = 1469598103934665603
    for b in data:
        h = ((h ^ b) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def net_file(kind, meta, payload, checksum=True):
    """The bytes write_net_file writes (entries in std::map order, 'kind' among them)."""
    meta = dict(meta, kind=kind)
    out = MAGIC + struct.pack("<II", 1, len(meta))
    for key in sorted(meta):
        k, v = key.encode(), meta[key]
        v = v if isinstance(v, bytes) else v.encode()
        out += struct.pack("<I", len(k)) + k + struct.pack("<Q", len(v)) + v
    out += struct.pack("<Q", len(payload)) + payload
    return out + struct.pack("<Q", fnv1a(out)) if checksum else out


# TrainConfig::to_toml() of a small valid config (the record a checkpoint is checked against).
CONFIG = """name = "seed"
arch = "grouped"
corr_type = "point"
preset = "paper"
cluster_size = 16
seed = 5
samples = 80
batch_size = 8
lr = 0.001
lr_milestones = [0.80000000000000004]
lr_gamma = 0.10000000000000001
noise_max_px = 15.0
outlier_max = 0.29999999999999999
threads = 1
log_every = 10
checkpoint_every = 10
val_every = 0
curve_start = 0
val_samples = 16
val_seed = 77
val_outlier_ratio = 0.10000000000000001
val_noise_px = [5.0, 15.0]
out = "seed.pnw"
log = "seed.csv"
checkpoint = "seed.ckpt"
"""

CHECKPOINT = {
    "config": CONFIG,
    "step": "4",
    "elapsed_s": "1.25",
    "loss_sum": "0x1.999999999999ap-4",
    "loss_count": "4",
    "adam_step": "4",
    # The real state is 2 floats per parameter (megabytes): a short one reaches every check before its size.
    "adam_state": b"\x00\x00\x80\x3f" * 4,
}

WEIGHTS = {
    "arch": "grouped",
    "corr_type": "point",
    "preset": "paper",
    "normalisation": "protocol-v1",
    "seed": "5",
    "samples_seen": "2400",
    "steps": "300",
    "cluster_size": "16",
    "train_config": CONFIG,
}


def write(folder, name, data):
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, name), "wb") as f:
        f.write(data)


nets = "fuzz/corpus/fuzz_net_file"
write(nets, "weights", net_file("weights", WEIGHTS, b"PK\x03\x04 a LibTorch archive"))
write(nets, "checkpoint", net_file("checkpoint", CHECKPOINT, b"PK\x03\x04"))
write(nets, "empty", net_file("weights", {}, b""))
write(nets, "truncated", net_file("weights", WEIGHTS, b"payload")[:60])

# fuzz_checkpoint appends the checksum itself: its inputs end before it.
ckpts = "fuzz/corpus/fuzz_checkpoint"
write(ckpts, "checkpoint", net_file("checkpoint", CHECKPOINT, b"PK\x03\x04", checksum=False))
early = {k: v for k, v in CHECKPOINT.items() if k not in ("loss_sum", "loss_count")}
write(ckpts, "no_loss_window", net_file("checkpoint", early, b"", checksum=False))
libtorch = {k: v for k, v in CHECKPOINT.items() if k not in ("adam_state", "adam_step")}
write(ckpts, "libtorch_trainer", net_file("checkpoint", dict(libtorch, optimizer="archive"), b"", checksum=False))
write(ckpts, "weights", net_file("weights", WEIGHTS, b"", checksum=False))
