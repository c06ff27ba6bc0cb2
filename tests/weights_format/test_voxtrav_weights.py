"""The Python model-file reader/writer (weights_format/python/voxtrav_weights.py) against the C++
one (voxtrav-model, given by $VOXTRAV_MODEL_TOOL), in both directions, plus XXH64 against
libxxhash. Run by ctest with Debian's /usr/bin/python3."""

import ctypes
import ctypes.util
import json
import os
import subprocess

import numpy as np
import pytest

import voxtrav_weights as vw

TOOL = os.environ.get("VOXTRAV_MODEL_TOOL", "voxtrav-model")


def tool(*args, check=True):
    return subprocess.run([TOOL, *args], capture_output=True, text=True, check=check)


def info(path):
    return json.loads(tool("info", "--json", path).stdout)


def tiny(mode="fp32"):
    return vw.Architecture(input_dims=(16, 16, 8), encoder_channels=[2, 4], encoder_kernel=[2, 3],
                           encoder_stride=[2, 2], decoder_channels=[2, 3], decoder_kernel=[2, 4],
                           decoder_skip=[1, 0], mode=mode)


def random_model(arch, seed=0):
    rng = np.random.default_rng(seed)
    tensors, scales, meta = {}, {}, {"provenance.dataset": "pytest", "provenance.epochs": 3}
    for name, (dt, shape) in arch.expected_tensors().items():
        if dt == np.dtype("<f4"):
            tensors[name] = rng.normal(0, 0.1, shape).astype("<f4")
        elif dt == np.dtype("i1"):
            tensors[name] = rng.integers(-127, 128, shape).astype("i1")
            scales[name] = rng.uniform(1e-3, 1e-2, shape[0]).astype("<f4")
        else:
            tensors[name] = rng.integers(-5000, 5000, shape).astype("<i4")
    if arch.mode == "int8":
        meta["quant.input_scale"] = 1 / 127
        for layer, *_ in arch.layers():
            meta[f"quant.{layer}.output_scale"] = 0.03
    return vw.Model(arch, tensors, scales, meta)


def real_sum(model, name):
    t = model.tensors[name].astype(np.float64)
    if name in model.scales:
        t = t * model.scales[name].astype(np.float64).reshape((-1,) + (1,) * (t.ndim - 1))
    return float(t.sum())


def test_xxh64_matches_libxxhash():
    assert vw.xxh64(b"") == 0xEF46DB3751D8E999
    lib = ctypes.CDLL(ctypes.util.find_library("xxhash") or "libxxhash.so.0")
    lib.XXH64.restype = ctypes.c_uint64
    lib.XXH64.argtypes = [ctypes.c_char_p, ctypes.c_size_t, ctypes.c_uint64]
    rng = np.random.default_rng(1)
    for n in list(range(0, 70)) + [1000, 4099]:
        data = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
        assert vw.xxh64(data) == lib.XXH64(data, n, 0), n


@pytest.mark.parametrize("mode", ["fp32", "int8"])
def test_cpp_writes_python_reads(tmp_path, mode):
    path = str(tmp_path / f"cpp_{mode}.vxw")
    tool("generate", path, "--mode", mode, "--seed", "5", "--skips", "m1")
    model = vw.read(path)
    assert model.arch.mode == mode
    assert model.arch.decoder_skip == [1, 1, 1, 1, 0]
    assert model.arch.encoder_channels == [8, 16, 32, 64, 128]
    assert model.metadata["provenance.seed"] == 5
    described = info(path)
    assert len(described["tensors"]) == len(model.tensors)
    for t in described["tensors"]:
        assert list(model.tensors[t["name"]].shape) == t["shape"]
        assert real_sum(model, t["name"]) == pytest.approx(t["sum"], rel=1e-6, abs=1e-6), t["name"]


@pytest.mark.parametrize("arch", [tiny("fp32"), tiny("int8"), vw.Architecture(mode="int8"),
                                  vw.Architecture(output_channels=18, output_meaning="orientation")])
def test_python_writes_cpp_reads(tmp_path, arch):
    model = random_model(arch, seed=2)
    path = str(tmp_path / "py.vxw")
    vw.write(path, model)
    result = tool("check", path, check=False)
    assert result.returncode == 0, result.stderr
    described = info(path)
    assert described["metadata"]["provenance.dataset"] == "pytest"
    assert described["metadata"]["arch.output.channels"] == arch.output_channels
    sums = {t["name"]: t["sum"] for t in described["tensors"]}
    assert set(sums) == set(model.tensors)
    for name in model.tensors:
        assert sums[name] == pytest.approx(real_sum(model, name), rel=1e-6, abs=1e-6), name
    # And back: Python reads its own file to the same arrays.
    again = vw.read(path)
    for name, array in model.tensors.items():
        np.testing.assert_array_equal(again.tensors[name], array)


def test_both_readers_refuse_the_same_damage(tmp_path):
    model = random_model(tiny(), seed=3)
    good = vw.to_bytes(model)
    cases = {
        "newer": vw.to_bytes(vw.Model(model.arch, model.tensors, model.scales, model.metadata,
                                      format_version=(2, 0))),
        "checksum": bytearray(good),
        "truncated": good[:-64],
        "magic": b"NOTVOXTW" + good[8:],
    }
    data_offset = int.from_bytes(good[32:40], "little")
    cases["checksum"][data_offset + 1] ^= 0x10  # inside the first tensor's data
    expected = {"newer": "newer than this reader", "checksum": "checksum mismatch",
                "truncated": "truncated", "magic": "bad magic"}
    for name, blob in cases.items():
        path = str(tmp_path / f"{name}.vxw")
        with open(path, "wb") as f:
            f.write(bytes(blob))
        with pytest.raises(vw.FormatError, match=expected[name]):
            vw.read(path)
        result = tool("check", path, check=False)
        assert result.returncode == 1, name
        assert expected[name] in result.stderr, result.stderr
    with pytest.raises(vw.UnsupportedVersion):
        vw.from_bytes(cases["newer"])


def test_architecture_rules_match_the_spec():
    a = tiny()
    a.decoder_skip = [1, 1]
    with pytest.raises(vw.FormatError, match=r"arch.decoder.skip\[1\] = 1"):
        a.validate()
    with pytest.raises(vw.FormatError, match="arch.output.channels = 4"):
        vw.Architecture(output_channels=4).validate()
    vw.Architecture(output_channels=4, output_meaning="motion_direction").validate()
