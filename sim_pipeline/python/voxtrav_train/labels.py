"""Label files written by `voxtrav-sim label` (docs/sim_pipeline.md, "Label files") and their
aggregation in the window frame.

The file's labels_c18 / labels_c4 are in the world frame. A crop rotated by yaw = s * 360 / H
(s whole heading steps, H = 36 headings) sees world heading h as window heading h - s, so the
window-frame aggregates are recomputed here from the raw success counts with exactly the rules of
sim_pipeline/src/labels/labels.cpp (Aggregate): poses that could not be placed are excluded from
the denominators; stand failures and prescreened poses count as zero successes; c18 bin k folds
headings k and k + 18; c4 bins are the linear commands' motion directions (+x, +y, -x, -y, each
+-45 deg). With s = 0 they equal the file's labels (tests/sim_pipeline/train).
"""

from __future__ import annotations

import dataclasses

import h5py
import numpy as np

from .constants import NUM_COMMANDS, STATUS_PLACED, STATUS_PRESCREENED, STATUS_STAND_FAILED

CMD_DIR = np.array([0.0, np.pi, 0.5 * np.pi, -0.5 * np.pi])  # forward, backward, left, right


@dataclasses.dataclass
class PatchLabels:
    path: str
    occupancy: np.ndarray      # bool [nx, ny, nz] (transposed from the file's [nz, ny, nx])
    origin: np.ndarray         # metres, min corner of voxel (0, 0, 0)
    resolution: float
    support: np.ndarray        # int32 [N, 3] (ix, iy, iz)
    evaluated: np.ndarray      # bool [N]
    pose_status: np.ndarray    # uint8 [N, H]
    successes: np.ndarray      # uint8 [N, H, 6]
    trials: int
    source: str

    @property
    def headings(self) -> int:
        return self.pose_status.shape[1]


def _text(v) -> str:
    return v.decode() if isinstance(v, (bytes, np.bytes_)) else str(v)


def read(path: str) -> PatchLabels:
    with h5py.File(path, "r") as f:
        occ = f["occupancy"]
        return PatchLabels(
            path=path,
            occupancy=np.ascontiguousarray(np.transpose(occ[:] != 0, (2, 1, 0))),
            origin=np.asarray(occ.attrs["origin"] if "origin" in occ.attrs else f.attrs["origin"], dtype=np.float64),
            resolution=float(occ.attrs["resolution"] if "resolution" in occ.attrs else f.attrs["resolution"]),
            support=f["support"][:].astype(np.int32),
            evaluated=f["support_evaluated"][:] == 1,
            pose_status=f["pose_status"][:],
            successes=f["successes"][:],
            trials=int(f.attrs["trials"]),
            source=_text(f.attrs.get("source", f.attrs.get("backend", ""))),
        )


def digest(L: PatchLabels) -> str:
    """SHA-256 (first 16 hex digits) of a label file's content: occupancy, support voxels, the
    evaluated mask, pose status and success counts (not the HDF5 bytes, which carry object times)."""
    import hashlib
    h = hashlib.sha256()
    for a in (L.occupancy, L.support, L.evaluated, L.pose_status, L.successes):
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    h.update(f"{L.resolution!r},{L.trials}".encode())
    return h.hexdigest()[:16]


def aggregate(L: PatchLabels, shift: int, rows: np.ndarray | None = None):
    """(c1 [n], c18 [n, 18], c4 [n, 4]) in the window frame of a crop turned by `shift` heading
    steps, for support rows `rows` (default all). NaN where undefined; unevaluated rows are NaN."""
    if rows is None:
        rows = np.arange(len(L.support))
    H = L.headings
    st = L.pose_status[rows]
    valid = (st == STATUS_PLACED) | (st == STATUS_STAND_FAILED) | (st == STATUS_PRESCREENED)
    succ = L.successes[rows].astype(np.float64) * valid[:, :, None]
    tri = valid.astype(np.float64) * L.trials  # per heading per command
    h = (np.arange(H) - shift) % H             # window heading of each world heading
    s1 = succ.sum(axis=(1, 2))
    t1 = tri.sum(axis=1) * NUM_COMMANDS
    c1 = np.where(t1 > 0, s1 / np.maximum(t1, 1), 0.0)
    bin18 = (h * 36 // H) % 18            # 10-degree heading steps folded front/back
    m18 = np.eye(18)[bin18]               # [H, 18] one-hot: heading -> orientation bin
    s18 = succ.sum(axis=2) @ m18
    t18 = (tri * NUM_COMMANDS) @ m18
    yaw = 2.0 * np.pi * h / H
    s4 = np.zeros((len(rows), 4))
    t4 = np.zeros((len(rows), 4))
    for cmd in range(4):
        d = np.arctan2(np.sin(yaw + CMD_DIR[cmd]), np.cos(yaw + CMD_DIR[cmd]))
        m4 = np.eye(4)[np.rint(d / (0.5 * np.pi)).astype(np.int64) & 3]  # [H, 4]
        s4 += succ[:, :, cmd] @ m4
        t4 += tri @ m4
    undefined = np.where(t1[:, None] > 0, np.nan, 0.0)
    c18 = np.where(t18 > 0, s18 / np.maximum(t18, 1), undefined)
    c4 = np.where(t4 > 0, s4 / np.maximum(t4, 1), undefined)
    ev = L.evaluated[rows]
    c1 = np.where(ev, c1, np.nan)
    c18[~ev] = np.nan
    c4[~ev] = np.nan
    return c1.astype(np.float32), c18.astype(np.float32), c4.astype(np.float32)
