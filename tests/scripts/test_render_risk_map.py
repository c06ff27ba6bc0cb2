"""scripts/render-risk-map: a synthetic risk map renders to a 1300 x 600 PNG; malformed files
fail with a non-zero exit and a message naming the file, the line and the problem."""

import os
import pathlib
import struct
import subprocess
import sys

import pytest

SCRIPT = os.environ.get(
    "VOXTRAV_RENDER_RISK_MAP",
    str(pathlib.Path(__file__).resolve().parents[2] / "scripts" / "render-risk-map"))
HEADER = ("# voxtrav risk map frame=odom stamp_ns=1766000000123456789 resolution_m=0.1 "
          "base_x=0.25 base_y=0.05 base_z=0.55 base_yaw=0.5")


def run(*args):
    return subprocess.run([sys.executable, SCRIPT, *map(str, args)], capture_output=True,
                          text=True, timeout=60)


def png_size(path):
    data = pathlib.Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def synthetic_rows():
    """A 2 x 2 m patch of ground voxels at z = 0.05 plus a 3-voxel risky post at x = 0.55."""
    rows = []
    for ix in range(-10, 10):
        for iy in range(-10, 10):
            x, y = (ix + 0.5) * 0.1, (iy + 0.5) * 0.1
            rows.append(f"{x:.2f},{y:.2f},0.05,{0.1 + 0.02 * abs(iy):.3f},0.5")
    for iz in range(1, 4):
        rows.append(f"0.55,0.05,{iz * 0.1 + 0.05:.2f},0.95,1.0")
    return rows


def write(tmp_path, lines, name="map.csv"):
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


def test_renders_a_png_of_the_expected_size(tmp_path):
    csv = write(tmp_path, [HEADER, "x,y,z,risk_a,risk_b", *synthetic_rows()])
    out = tmp_path / "sub" / "map.png"
    r = run(csv, out)
    assert r.returncode == 0, r.stderr
    assert out.exists()
    assert png_size(out) == (1300, 600)
    assert out.stat().st_size > 10000  # two panels with content, not a blank canvas
    assert "403 voxels" in r.stdout


def test_unknown_pose_and_no_voxels_still_render(tmp_path):
    nan_header = HEADER.replace("base_x=0.25", "base_x=nan").replace("base_y=0.05", "base_y=nan")
    for name, lines in (("nan.csv", [nan_header, "x,y,z,risk", "0.05,0.05,0.05,0.5"]),
                        ("empty.csv", [HEADER, "x,y,z,risk"])):
        out = tmp_path / (name + ".png")
        r = run(write(tmp_path, lines, name), out)
        assert r.returncode == 0, r.stderr
        assert png_size(out) == (1300, 600)


@pytest.mark.parametrize("lines,line,message", [
    ([], 1, "empty file"),
    (["x,y,z,risk", "0,0,0,0.5"], 1, "expected a header"),
    ([HEADER.replace(" base_yaw=0.5", ""), "x,y,z,risk"], 1, "lacks base_yaw"),
    ([HEADER.replace("stamp_ns=1766000000123456789", "stamp_ns=soon"), "x,y,z,risk"], 1,
     "not an integer"),
    ([HEADER.replace("resolution_m=0.1", "resolution_m=0"), "x,y,z,risk"], 1, "positive"),
    ([HEADER], 2, "missing the column line"),
    ([HEADER, "x,y,risk"], 2, "expected columns"),
    ([HEADER, "x,y,z,risk", "0.05,0.05,0.05,0.5", "0.15,0.05"], 4, "2 values, expected 4"),
    ([HEADER, "x,y,z,risk", "0.05,abc,0.05,0.5"], 3, "'abc' is not a number"),
    ([HEADER, "x,y,z,risk", "0.05,0.05,nan,0.5"], 3, "coordinates must be finite"),
    ([HEADER, "x,y,z,risk", "0.05,0.05,0.05,1.5"], 3, "outside [0, 1]"),
])
def test_malformed_files_fail_with_a_message(tmp_path, lines, line, message):
    csv = write(tmp_path, lines) if lines else tmp_path / "map.csv"
    if not lines:
        csv.write_text("")
    out = tmp_path / "map.png"
    r = run(csv, out)
    assert r.returncode == 1
    assert f"{csv}:{line}: " in r.stderr, r.stderr
    assert message in r.stderr, r.stderr
    assert not out.exists()


def test_usage_and_missing_file(tmp_path):
    r = run()
    assert r.returncode == 2 and "usage" in r.stderr
    r = run(tmp_path / "absent.csv", tmp_path / "x.png")
    assert r.returncode == 1 and "cannot read" in r.stderr
