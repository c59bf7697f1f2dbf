"""Writers of crafted cram files with valid checksums: the container frame, the postcard
payload of a saved network, and the JSON payload of a learner checkpoint, so that tests can
store any size or count they like and still pass the checksum."""

from __future__ import annotations

import json
import struct
from collections.abc import Sequence
from typing import Any

NETWORK_MAGIC = b"CRAMNET\0"
CHECKPOINT_MAGIC = b"CRAMLRN\0"
U64 = (1 << 64) - 1


def fnv1a64(data: bytes) -> int:
    h = 0xCBF29CE484222325
    for byte in data:
        h = ((h ^ byte) * 0x100000001B3) & U64
    return h


def _crc32c_table() -> list[int]:
    table = []
    for i in range(256):
        c = i
        for _ in range(8):
            c = (c >> 1) ^ 0x82F63B78 if c & 1 else c >> 1
        table.append(c)
    return table


_CRC32C = _crc32c_table()


def crc32c(data: bytes) -> int:
    """CRC-32C (Castagnoli, reflected), the checksum of format version 2 files."""
    c = 0xFFFFFFFF
    for byte in data:
        c = _CRC32C[(c ^ byte) & 0xFF] ^ (c >> 8)
    return c ^ 0xFFFFFFFF


def frame(magic: bytes, payload: bytes, version: int = 1) -> bytes:
    """magic | version u32 LE | payload length u64 LE | payload | checksum of the payload: FNV-1a 64
    (u64) for version 1, CRC-32C (u32) from version 2 on."""
    checksum = struct.pack("<Q", fnv1a64(payload)) if version <= 1 else struct.pack("<I", crc32c(payload))
    return magic + struct.pack("<IQ", version, len(payload)) + payload + checksum


def unframe(data: bytes) -> bytes:
    (length,) = struct.unpack("<Q", data[12:20])
    return data[20 : 20 + length]


# -- postcard (the network file's payload) ----------------------------------------------------
def varint(n: int) -> bytes:
    """An unsigned LEB128 varint (postcard's encoding of u32, u64, usize and lengths); values
    above 2^64 - 1 are clipped to it."""
    n = min(max(n, 0), U64)
    out = bytearray()
    while True:
        byte, n = n & 0x7F, n >> 7
        out.append(byte | (0x80 if n else 0))
        if not n:
            return bytes(out)


def zigzag(i: int) -> bytes:
    """A signed varint (postcard's i64)."""
    i = max(min(i, (1 << 63) - 1), -(1 << 63))
    return varint(((i << 1) ^ (i >> 63)) & U64)


def f64(x: float) -> bytes:
    return struct.pack("<d", x)


def seq(items: Sequence[bytes], declared: int | None = None) -> bytes:
    """A sequence: its length (or a `declared` one, true or not), then the items."""
    return varint(len(items) if declared is None else declared) + b"".join(items)


def network_payload(
    *,
    layers: int = 25,
    index_dim: int = 2,
    state_dim: int = 1,
    outputs: int = 1,
    cell_sizes: Sequence[float] = (1.0, 1.0),
    offsets: int = 0,
    basis: int = 0,
    sigma: float = 0.1,
    max_cells: int = 1 << 20,
    reserve_cells: int = 4096,
    cell_layers: Sequence[int] = (),
    coords: Sequence[int] = (),
    weights: Sequence[float] = (),
    centres: Sequence[float] = (),
    declared: dict[str, int] | None = None,
) -> bytes:
    """The postcard payload of a network file: its `CramConfig`, then the cells' layers,
    coordinates, weights and centres (flattened). `declared` overrides the stored length of
    any of the sequences `cell_sizes`, `cell_layers`, `coords`, `weights`, `centres`."""
    d = declared or {}
    config = (
        varint(layers)
        + varint(index_dim)
        + varint(state_dim)
        + varint(outputs)
        + seq([f64(c) for c in cell_sizes], d.get("cell_sizes"))
        + varint(offsets)
        + varint(basis)
        + f64(sigma)
        + varint(max_cells)
        + varint(reserve_cells)
    )
    return (
        config
        + seq([varint(j) for j in cell_layers], d.get("cell_layers"))
        + seq([zigzag(k) for k in coords], d.get("coords"))
        + seq([f64(w) for w in weights], d.get("weights"))
        + seq([f64(c) for c in centres], d.get("centres"))
    )


def network_file(**fields: Any) -> bytes:
    return frame(NETWORK_MAGIC, network_payload(**fields))


# -- learner checkpoints (JSON payload) -------------------------------------------------------
def read_checkpoint_json(data: bytes) -> dict[str, Any]:
    return json.loads(unframe(data))


def frame_checkpoint(doc: Any) -> bytes:
    return frame(CHECKPOINT_MAGIC, json.dumps(doc, separators=(",", ":")).encode())
