"""Content digests of label and crop files, recorded in the repository instead of the data.

    /usr/bin/python3 -m voxtrav_train.digests record docs/training/digests.json FILE...
    /usr/bin/python3 -m voxtrav_train.digests check  docs/training/digests.json FILE...

Labels (.h5) digest with labels.digest, crops (.npz) with crops.digest (their content, not the
container bytes). `record` merges the given files' digests into the JSON (keyed by file name);
`check` exits 1 naming every given file whose digest differs from the recorded one or that has
none recorded.
"""

from __future__ import annotations

import json
import os
import sys

from . import crops as cr
from . import labels as lab


def digest(path: str) -> str:
    return cr.digest(cr.load(path))[:16] if path.endswith(".npz") else lab.digest(lab.read(path))


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if len(argv) < 3 or argv[0] not in ("record", "check"):
        print(__doc__, file=sys.stderr)
        return 2
    mode, table, files = argv[0], argv[1], argv[2:]
    known = {}
    if os.path.exists(table):
        with open(table) as f:
            known = json.load(f)
    got = {os.path.basename(p): digest(p) for p in files}
    if mode == "record":
        known.update(got)
        with open(table, "w") as f:
            json.dump(dict(sorted(known.items())), f, indent=1)
            f.write("\n")
        print(f"digests: recorded {len(got)} files in {table}")
        return 0
    bad = [f"{name}: {d} (recorded {known.get(name, 'nothing')})" for name, d in got.items() if known.get(name) != d]
    for b in bad:
        print(f"digests: {b}", file=sys.stderr)
    print(f"digests: {len(got) - len(bad)} of {len(got)} files match {table}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
