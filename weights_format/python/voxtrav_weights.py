"""Reader and writer of voxtrav model files (`.vxw`), as specified in weights_format/SPEC.md.

numpy only, for training export (run with Debian's /usr/bin/python3). The C++ reader in
weights_format/ is the runtime's; both implement the same normative text, and the round-trip
tests in tests/weights_format check each against the other.

    model = Model(arch=Architecture(...), tensors={"enc0.weight": np.ndarray, ...},
                  scales={"enc0.weight": np.ndarray}, metadata={"provenance.dataset": "..."})
    write(path, model)
    model = read(path)   # raises FormatError naming the field and offset at fault
"""

from __future__ import annotations

import dataclasses
import os
import re
import struct
from typing import Dict, List, Optional, Tuple, Union

import numpy as np

# The format's numbers, as weights_format/include/voxtrav/weights_format/model_file.hpp defines them
# (tests/sim_pipeline/python_packages compares each with the compiled C++ value).
MAGIC = b"VOXTRAVW"
FORMAT_MAJOR, FORMAT_MINOR = 1, 0
QUANT_MAJOR, QUANT_MINOR = 1, 0
HEADER_BYTES = 64
ALIGN = 64
MAX_HEADER = 16 << 20
MAX_ENTRIES = 4096
MAX_VALUE = 1 << 20
MAX_ELEMENTS = 1 << 28
MAX_LEVELS = 8
# Architecture{}'s input window: the runtime's network window (runtime/.../map/window.hpp,
# kWindowNx x kWindowNy x kWindowNz) at the map's default voxel edge. voxtrav_train reads both here.
DEFAULT_INPUT_DIMS = (80, 80, 40)
DEFAULT_RESOLUTION_M = 0.1

DTYPES = {1: np.dtype("<f4"), 2: np.dtype("i1"), 3: np.dtype("<i4")}
DTYPE_CODES = {np.dtype("<f4"): 1, np.dtype("i1"): 2, np.dtype("<i4"): 3}
META_INT, META_DOUBLE, META_STRING, META_INTS, META_DOUBLES = 1, 2, 3, 4, 5
_NAME = re.compile(r"^[a-z0-9_.]{1,255}$")

MetaValue = Union[int, float, str, List[int], List[float]]


class FormatError(ValueError):
    """A file that breaks SPEC.md; the message names the field and the file offset."""


class UnsupportedVersion(FormatError):
    """A file written for a newer major format or quantization scheme."""


# --- XXH64 (xxHash, seed 0), pure Python over numpy-free bytes --------------------------------

_P1 = 11400714785074694791
_P2 = 14029467366897019727
_P3 = 1609587929392839161
_P4 = 9650029242287828579
_P5 = 2870177450012600261
_M = (1 << 64) - 1


def _rotl(x: int, r: int) -> int:
    return ((x << r) | (x >> (64 - r))) & _M


def _round(acc: int, lane: int) -> int:
    acc = (acc + lane * _P2) & _M
    return (_rotl(acc, 31) * _P1) & _M


def _merge(acc: int, val: int) -> int:
    acc ^= _round(0, val)
    return (acc * _P1 + _P4) & _M


def xxh64(data: bytes, seed: int = 0) -> int:
    """XXH64 of `data` (the reference algorithm; verified against libxxhash in the tests)."""
    n = len(data)
    p = 0
    if n >= 32:
        v1 = (seed + _P1 + _P2) & _M
        v2 = (seed + _P2) & _M
        v3 = seed & _M
        v4 = (seed - _P1) & _M
        lanes = struct.unpack_from("<%dQ" % ((n // 32) * 4), data)
        for i in range(0, len(lanes), 4):
            v1 = _round(v1, lanes[i])
            v2 = _round(v2, lanes[i + 1])
            v3 = _round(v3, lanes[i + 2])
            v4 = _round(v4, lanes[i + 3])
        p = (n // 32) * 32
        h = (_rotl(v1, 1) + _rotl(v2, 7) + _rotl(v3, 12) + _rotl(v4, 18)) & _M
        for v in (v1, v2, v3, v4):
            h = _merge(h, v)
    else:
        h = (seed + _P5) & _M
    h = (h + n) & _M
    while p + 8 <= n:
        (k,) = struct.unpack_from("<Q", data, p)
        h ^= _round(0, k)
        h = (_rotl(h, 27) * _P1 + _P4) & _M
        p += 8
    if p + 4 <= n:
        (k,) = struct.unpack_from("<I", data, p)
        h ^= (k * _P1) & _M
        h = (_rotl(h, 23) * _P2 + _P3) & _M
        p += 4
    while p < n:
        h ^= (data[p] * _P5) & _M
        h = (_rotl(h, 11) * _P1) & _M
        p += 1
    h ^= h >> 33
    h = (h * _P2) & _M
    h ^= h >> 29
    h = (h * _P3) & _M
    h ^= h >> 32
    return h


# --- architecture ---------------------------------------------------------------------------


@dataclasses.dataclass
class Architecture:
    input_dims: Tuple[int, int, int] = DEFAULT_INPUT_DIMS
    resolution_m: float = DEFAULT_RESOLUTION_M
    input_channels: int = 1
    encoder_channels: List[int] = dataclasses.field(default_factory=lambda: [8, 16, 32, 64, 128])
    encoder_kernel: List[int] = dataclasses.field(default_factory=lambda: [4] * 5)
    encoder_stride: List[int] = dataclasses.field(default_factory=lambda: [2] * 5)
    decoder_channels: List[int] = dataclasses.field(default_factory=lambda: [64, 32, 16, 8, 8])
    decoder_kernel: List[int] = dataclasses.field(default_factory=lambda: [2] * 5)
    decoder_skip: List[int] = dataclasses.field(default_factory=lambda: [1, 1, 0, 0, 0])
    prune_threshold: float = 0.0
    output_channels: int = 1
    output_meaning: str = "total"
    activation: str = "elu"
    mode: str = "fp32"

    @property
    def levels(self) -> int:
        return len(self.encoder_channels)

    def to_metadata(self) -> Dict[str, MetaValue]:
        return {
            "arch.input.dims": [int(d) for d in self.input_dims],
            "arch.input.resolution_m": float(self.resolution_m),
            "arch.input.channels": int(self.input_channels),
            "arch.encoder.channels": list(self.encoder_channels),
            "arch.encoder.kernel": list(self.encoder_kernel),
            "arch.encoder.stride": list(self.encoder_stride),
            "arch.decoder.channels": list(self.decoder_channels),
            "arch.decoder.kernel": list(self.decoder_kernel),
            "arch.decoder.skip": list(self.decoder_skip),
            "arch.decoder.prune_threshold": float(self.prune_threshold),
            "arch.output.channels": int(self.output_channels),
            "arch.output.meaning": self.output_meaning,
            "arch.activation": self.activation,
            "quant.mode": self.mode,
        }

    @staticmethod
    def from_metadata(meta: Dict[str, MetaValue]) -> "Architecture":
        def need(key, kind):
            if key not in meta:
                raise FormatError(f"required metadata key '{key}' is missing")
            v = meta[key]
            if kind is list and not isinstance(v, list):
                raise FormatError(f"metadata '{key}' is not an array")
            if kind is not list and not isinstance(v, kind):
                raise FormatError(f"metadata '{key}' is not {kind.__name__}")
            return v

        dims = need("arch.input.dims", list)
        if len(dims) != 3:
            raise FormatError(f"metadata 'arch.input.dims' has {len(dims)} entries, not 3")
        a = Architecture(
            input_dims=tuple(int(d) for d in dims),
            resolution_m=need("arch.input.resolution_m", float),
            input_channels=need("arch.input.channels", int),
            encoder_channels=need("arch.encoder.channels", list),
            encoder_kernel=need("arch.encoder.kernel", list),
            encoder_stride=need("arch.encoder.stride", list),
            decoder_channels=need("arch.decoder.channels", list),
            decoder_kernel=need("arch.decoder.kernel", list),
            decoder_skip=need("arch.decoder.skip", list),
            prune_threshold=need("arch.decoder.prune_threshold", float),
            output_channels=need("arch.output.channels", int),
            output_meaning=need("arch.output.meaning", str),
            activation=need("arch.activation", str),
            mode=need("quant.mode", str),
        )
        a.validate()
        return a

    def validate(self) -> None:
        n = self.levels
        if not 1 <= n <= MAX_LEVELS:
            raise FormatError(f"arch.encoder.channels has {n} levels, not 1..{MAX_LEVELS}")
        for key in ("encoder_kernel", "encoder_stride", "decoder_channels", "decoder_kernel",
                    "decoder_skip"):
            if len(getattr(self, key)) != n:
                raise FormatError(f"arch.{key.replace('_', '.', 1)} must have {n} entries")
        for i, d in enumerate(self.input_dims):
            if not 1 <= d <= 1024:
                raise FormatError(f"arch.input.dims[{i}] = {d} is outside 1..1024")
        if not (np.isfinite(self.resolution_m) and 0 < self.resolution_m <= 10):
            raise FormatError(f"arch.input.resolution_m = {self.resolution_m} is not in (0, 10]")
        for i in range(n):
            if not 2 <= self.encoder_kernel[i] <= 4:
                raise FormatError(f"arch.encoder.kernel[{i}] = {self.encoder_kernel[i]} is not 2..4")
            if self.encoder_stride[i] != 2:
                raise FormatError(f"arch.encoder.stride[{i}] = {self.encoder_stride[i]} is not 2")
            if self.decoder_kernel[i] not in (2, 4):
                raise FormatError(f"arch.decoder.kernel[{i}] = {self.decoder_kernel[i]} is not 2 or 4")
            for key in ("encoder_channels", "decoder_channels"):
                c = getattr(self, key)[i]
                if not 1 <= c <= 1024:
                    raise FormatError(f"arch.{key.replace('_', '.', 1)}[{i}] = {c} is outside 1..1024")
            if self.decoder_skip[i] not in (0, 1):
                raise FormatError(f"arch.decoder.skip[{i}] = {self.decoder_skip[i]} is not 0 or 1")
            if self.decoder_skip[i]:
                partner = n - 2 - i
                if partner < 0:
                    raise FormatError(f"arch.decoder.skip[{i}] = 1 but level {i} has no encoder partner")
                if self.decoder_channels[i] != self.encoder_channels[partner]:
                    raise FormatError(
                        f"arch.decoder.skip[{i}] = 1 needs arch.decoder.channels[{i}] "
                        f"({self.decoder_channels[i]}) == arch.encoder.channels[{partner}] "
                        f"({self.encoder_channels[partner]})")
        expected = {"total": 1, "orientation": 18, "motion_direction": 4}
        if expected.get(self.output_meaning) != self.output_channels:
            raise FormatError(f"arch.output.channels = {self.output_channels} does not match "
                              f"arch.output.meaning '{self.output_meaning}'")
        if self.activation != "elu":
            raise FormatError(f"arch.activation '{self.activation}' is not 'elu'")
        if self.mode not in ("fp32", "int8"):
            raise FormatError(f"quant.mode '{self.mode}' is not 'fp32' or 'int8'")

    def layers(self) -> List[Tuple[str, int, int, int]]:
        """(layer name, out channels, kernel volume, in channels), in SPEC.md order."""
        n = self.levels
        out = []
        for i in range(n):
            cin = self.input_channels if i == 0 else self.encoder_channels[i - 1]
            out.append((f"enc{i}", self.encoder_channels[i], self.encoder_kernel[i] ** 3, cin))
        for j in range(n):
            cin = self.encoder_channels[n - 1] if j == 0 else self.decoder_channels[j - 1]
            out.append((f"dec{j}", self.decoder_channels[j], self.decoder_kernel[j] ** 3, cin))
            out.append((f"dec{j}.prune", 1, 1, self.decoder_channels[j]))
        out.append(("head", self.output_channels, 1, self.decoder_channels[n - 1]))
        return out

    def expected_tensors(self) -> Dict[str, Tuple[np.dtype, Tuple[int, ...]]]:
        q = self.mode == "int8"
        wt, bt = (DTYPES[2], DTYPES[3]) if q else (DTYPES[1], DTYPES[1])
        out = {}
        for name, cout, kvol, cin in self.layers():
            out[name + ".weight"] = (wt, (cout, kvol, cin))
            out[name + ".bias"] = (bt, (cout,))
        return out


@dataclasses.dataclass
class Model:
    arch: Architecture
    tensors: Dict[str, np.ndarray]
    scales: Dict[str, np.ndarray] = dataclasses.field(default_factory=dict)
    metadata: Dict[str, MetaValue] = dataclasses.field(default_factory=dict)
    format_version: Tuple[int, int] = (FORMAT_MAJOR, FORMAT_MINOR)
    quant_version: Tuple[int, int] = (QUANT_MAJOR, QUANT_MINOR)


def _pad(n: int, a: int) -> int:
    return (n + a - 1) // a * a


# --- writer ---------------------------------------------------------------------------------


def _encode_meta(key: str, value: MetaValue) -> Tuple[int, bytes]:
    if isinstance(value, bool):
        raise FormatError(f"metadata '{key}': bool is not a metadata type")
    if isinstance(value, (int, np.integer)):
        return META_INT, struct.pack("<q", int(value))
    if isinstance(value, (float, np.floating)):
        return META_DOUBLE, struct.pack("<d", float(value))
    if isinstance(value, str):
        return META_STRING, value.encode("utf-8")
    if isinstance(value, (list, tuple)):
        if all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in value):
            return META_INTS, struct.pack("<%dq" % len(value), *[int(v) for v in value])
        return META_DOUBLES, struct.pack("<%dd" % len(value), *[float(v) for v in value])
    raise FormatError(f"metadata '{key}': unsupported value type {type(value).__name__}")


def to_bytes(model: Model) -> bytes:
    """Serializes `model` (validating names and sizes; the architecture is the reader's job)."""
    meta = dict(model.metadata)
    meta.update(model.arch.to_metadata())
    entries = []
    for key, value in meta.items():
        if not _NAME.match(key):
            raise FormatError(f"metadata key '{key}' is not [a-z0-9_.]+")
        t, v = _encode_meta(key, value)
        if len(v) > MAX_VALUE:
            raise FormatError(f"metadata '{key}' is too large")
        kb = key.encode()
        entry = struct.pack("<HBBI", len(kb), t, 0, len(v)) + kb + v
        entries.append(entry + b"\0" * (_pad(len(entry), 8) - len(entry)))
    tensors = []
    for name, array in model.tensors.items():
        if not _NAME.match(name):
            raise FormatError(f"tensor name '{name}' is not [a-z0-9_.]+")
        a = np.ascontiguousarray(array)
        dt = a.dtype.newbyteorder("<") if a.dtype.byteorder == ">" else a.dtype
        if dt not in DTYPE_CODES:
            raise FormatError(f"tensor '{name}': dtype {a.dtype} is not float32, int8 or int32")
        a = a.astype(dt.newbyteorder("<"), copy=False)
        if not 1 <= a.ndim <= 4:
            raise FormatError(f"tensor '{name}': rank {a.ndim} is not 1..4")
        scales = model.scales.get(name)
        scales = np.zeros(0, "<f4") if scales is None else np.asarray(scales, "<f4")
        if scales.size not in (0, a.shape[0]):
            raise FormatError(f"tensor '{name}': {scales.size} scales for dims[0] = {a.shape[0]}")
        tensors.append((name.encode(), DTYPE_CODES[np.dtype(dt)], a, scales))
    header_size = HEADER_BYTES + sum(len(e) for e in entries)
    header_size += sum(_pad(64 + len(n) + 4 * s.size, 8) for n, _, _, s in tensors)
    data_offset = _pad(header_size, ALIGN)
    table, data = [], []
    pos = data_offset
    for name, code, a, scales in tensors:
        raw = a.tobytes()
        dims = list(a.shape) + [0] * (4 - a.ndim)
        entry = struct.pack("<HBBI4QQQQ", len(name), code, a.ndim, scales.size, *dims, pos,
                            len(raw), xxh64(raw)) + name + scales.tobytes()
        table.append(entry + b"\0" * (_pad(len(entry), 8) - len(entry)))
        data.append(raw + b"\0" * (_pad(len(raw), ALIGN) - len(raw)))
        pos += _pad(len(raw), ALIGN)
    data_size = pos - data_offset
    fmaj, fmin = model.format_version
    qmaj, qmin = model.quant_version
    header = struct.pack("<8sHHHHIIIIQQQQ", MAGIC, fmaj, fmin, qmaj, qmin, header_size,
                         len(entries), len(tensors), 0, data_offset, data_size,
                         data_offset + data_size, 0)
    head = header + b"".join(entries) + b"".join(table)
    assert len(head) == header_size
    head = head[:56] + struct.pack("<Q", xxh64(head)) + head[64:]
    return head + b"\0" * (data_offset - header_size) + b"".join(data)


def write(path: str, model: Model) -> None:
    """Writes atomically (temporary file + rename)."""
    blob = to_bytes(model)
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(blob)
    os.replace(tmp, path)


# --- reader ---------------------------------------------------------------------------------


def from_bytes(b: bytes) -> Model:
    size = len(b)
    if size < HEADER_BYTES:
        raise FormatError(f"file is {size} bytes, shorter than the 64-byte header")
    if b[:8] != MAGIC:
        raise FormatError("bad magic at offset 0 (not a voxtrav model file)")
    (fmaj, fmin, qmaj, qmin, header_size, meta_count, tensor_count, flags, data_offset, data_size,
     file_size, checksum) = struct.unpack_from("<HHHHIIIIQQQQ", b, 8)
    if fmaj > FORMAT_MAJOR:
        raise UnsupportedVersion(f"file format {fmaj}.{fmin} (offset 8) is newer than this "
                                 f"reader's {FORMAT_MAJOR}.x")
    if fmaj == 0:
        raise FormatError("format_major 0 at offset 8 is not a released version")
    if qmaj > QUANT_MAJOR:
        raise UnsupportedVersion(f"quantization scheme {qmaj}.{qmin} (offset 12) is newer than "
                                 f"this reader's {QUANT_MAJOR}.x")
    if qmaj == 0:
        raise FormatError("quant_major 0 at offset 12 is not a released version")
    if not HEADER_BYTES <= header_size <= min(MAX_HEADER, size):
        raise FormatError(f"header_size {header_size} (offset 16) is out of range")
    if file_size != size:
        raise FormatError(f"file_size {file_size} (offset 48) != actual size {size} (truncated?)")
    actual = xxh64(b[:56] + b"\0" * 8 + b[64:header_size])
    if actual != checksum:
        raise FormatError(f"header checksum mismatch (offset 56: stored {checksum:016x}, "
                          f"computed {actual:016x})")
    if flags != 0:
        raise FormatError(f"flags {flags} (offset 28) are not 0")
    if meta_count > MAX_ENTRIES or not 1 <= tensor_count <= MAX_ENTRIES:
        raise FormatError("metadata_count (offset 20) or tensor_count (offset 24) out of range")
    if data_offset != _pad(header_size, ALIGN):
        raise FormatError(f"data_offset {data_offset} (offset 32) != pad64(header_size)")
    if data_size % ALIGN or data_offset > size or data_size != size - data_offset:
        raise FormatError(f"data_size {data_size} (offset 40) does not end at the file's end")
    pos = HEADER_BYTES
    meta: Dict[str, MetaValue] = {}
    for e in range(meta_count):
        if pos + 8 > header_size:
            raise FormatError(f"metadata entry {e} at offset {pos} runs past header_size")
        key_size, t, reserved, value_size = struct.unpack_from("<HBBI", b, pos)
        if not 1 <= key_size <= 255 or not 1 <= t <= 5 or reserved:
            raise FormatError(f"metadata entry {e} at offset {pos}: bad key_size or type")
        if value_size > MAX_VALUE or pos + 8 + key_size + value_size > header_size:
            raise FormatError(f"metadata entry {e} at offset {pos}: value runs past header_size")
        key = b[pos + 8:pos + 8 + key_size].decode("ascii", "replace")
        if not _NAME.match(key):
            raise FormatError(f"metadata entry {e} at offset {pos}: key '{key}' is not [a-z0-9_.]+")
        v = b[pos + 8 + key_size:pos + 8 + key_size + value_size]
        if (t in (1, 2) and value_size != 8) or (t in (4, 5) and value_size % 8):
            raise FormatError(f"metadata '{key}' at offset {pos}: value_size {value_size} is wrong")
        if t == META_INT:
            value: MetaValue = struct.unpack("<q", v)[0]
        elif t == META_DOUBLE:
            value = struct.unpack("<d", v)[0]
        elif t == META_STRING:
            value = v.decode("utf-8", "replace")
        elif t == META_INTS:
            value = list(struct.unpack("<%dq" % (value_size // 8), v))
        else:
            value = list(struct.unpack("<%dd" % (value_size // 8), v))
        floats = [value] if t == META_DOUBLE else (value if t == META_DOUBLES else [])
        if not all(np.isfinite(floats)):
            raise FormatError(f"metadata '{key}' at offset {pos} holds a NaN or Inf")
        if key in meta:
            raise FormatError(f"metadata key '{key}' at offset {pos} appears twice")
        meta[key] = value
        pos = _pad(pos + 8 + key_size + value_size, 8)
    tensors: Dict[str, np.ndarray] = {}
    scales: Dict[str, np.ndarray] = {}
    extents = []
    for e in range(tensor_count):
        if pos + 64 > header_size:
            raise FormatError(f"tensor entry {e} at offset {pos} runs past header_size")
        (name_size, code, rank, scale_count, d0, d1, d2, d3, offset, nbytes,
         checksum) = struct.unpack_from("<HBBI4QQQQ", b, pos)
        if not 1 <= name_size <= 255 or pos + 64 + name_size + 4 * scale_count > header_size:
            raise FormatError(f"tensor entry {e} at offset {pos}: name or scales run past header_size")
        name = b[pos + 64:pos + 64 + name_size].decode("ascii", "replace")
        if not _NAME.match(name):
            raise FormatError(f"tensor entry {e} at offset {pos}: name '{name}' is not [a-z0-9_.]+")
        if code not in DTYPES:
            raise FormatError(f"tensor '{name}' at offset {pos + 2}: dtype {code} is not 1..3")
        if not 1 <= rank <= 4:
            raise FormatError(f"tensor '{name}' at offset {pos + 3}: rank {rank} is not 1..4")
        dims = [d0, d1, d2, d3]
        elements = 1
        for d in range(4):
            if d < rank:
                if dims[d] < 1 or elements * dims[d] > MAX_ELEMENTS:
                    raise FormatError(f"tensor '{name}' at offset {pos + 8 + 8 * d}: dims[{d}] = "
                                      f"{dims[d]} is 0 or makes more than 2^28 elements")
                elements *= dims[d]
            elif dims[d]:
                raise FormatError(f"tensor '{name}' at offset {pos + 8 + 8 * d}: unused dims[{d}] is not 0")
        dt = DTYPES[code]
        if nbytes != elements * dt.itemsize:
            raise FormatError(f"tensor '{name}' at offset {pos + 48}: size {nbytes} != {elements} x {dt.itemsize}")
        if offset % ALIGN or offset < data_offset or offset > size or nbytes > size - offset:
            raise FormatError(f"tensor '{name}' at offset {pos + 40}: data offset {offset} is "
                              f"unaligned or outside the data section")
        if scale_count not in (0, dims[0]):
            raise FormatError(f"tensor '{name}' at offset {pos + 4}: scale_count {scale_count} is not 0 or dims[0]")
        sc = np.frombuffer(b, "<f4", scale_count, pos + 64 + name_size).copy()
        if scale_count and not (np.all(np.isfinite(sc)) and np.all(sc > 0)):
            raise FormatError(f"tensor '{name}': a scale is not finite and > 0")
        raw = b[offset:offset + nbytes]
        actual = xxh64(raw)
        if actual != checksum:
            raise FormatError(f"tensor '{name}' data at offset {offset}: checksum mismatch "
                              f"(stored {checksum:016x}, computed {actual:016x})")
        array = np.frombuffer(raw, dt).reshape(dims[:rank]).copy()
        if code == 1 and not np.all(np.isfinite(array)):
            bad = int(np.flatnonzero(~np.isfinite(array.ravel()))[0])
            raise FormatError(f"tensor '{name}' element {bad} at offset {offset + 4 * bad} is NaN or Inf")
        if name in tensors:
            raise FormatError(f"tensor '{name}' at offset {pos} appears twice")
        tensors[name] = array
        if scale_count:
            scales[name] = sc
        extents.append((offset, nbytes, name))
        pos = _pad(pos + 64 + name_size + 4 * scale_count, 8)
    if pos != header_size:
        raise FormatError(f"tensor table ends at offset {pos}, header_size says {header_size}")
    extents.sort()
    for (o1, n1, a1), (o2, _, a2) in zip(extents, extents[1:]):
        if o1 + n1 > o2:
            raise FormatError(f"tensors '{a1}' and '{a2}' overlap at offset {o2}")
    arch = Architecture.from_metadata(meta)
    expected = arch.expected_tensors()
    for name, (dt, shape) in expected.items():
        if name not in tensors:
            raise FormatError(f"tensor '{name}' required by the architecture is missing")
        if tensors[name].shape != shape:
            raise FormatError(f"tensor '{name}' has shape {tensors[name].shape}, the architecture needs {shape}")
        if tensors[name].dtype != dt:
            raise FormatError(f"tensor '{name}' is {tensors[name].dtype}, quant.mode '{arch.mode}' needs {dt}")
        wants_scales = arch.mode == "int8" and name.endswith(".weight")
        if wants_scales != (name in scales):
            raise FormatError(f"tensor '{name}' must {'' if wants_scales else 'not '}have per-channel scales")
    for name in tensors:
        if name not in expected:
            raise FormatError(f"tensor '{name}' is not part of the architecture")
    if arch.mode == "int8":
        keys = ["quant.input_scale"] + [f"quant.{layer}.output_scale" for layer, *_ in arch.layers()]
        for key in keys:
            v = meta.get(key)
            if not isinstance(v, float) or not v > 0:
                raise FormatError(f"metadata '{key}' is missing or not a float > 0")
    free = {k: v for k, v in meta.items() if not k.startswith("arch.") and k != "quant.mode"}
    return Model(arch, tensors, scales, free, (fmaj, fmin), (qmaj, qmin))


def read(path: str) -> Model:
    with open(path, "rb") as f:
        return from_bytes(f.read())
