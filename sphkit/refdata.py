"""Where reference data is read from (never copied into the project).

Order: an explicit path, then ``$SPHKIT_REFDATA``, then ``../shared/refdata`` beside the
current directory or beside the repository. A missing folder or file raises
:class:`RefDataMissing` saying what was looked for and how to point at it.
"""

from __future__ import annotations

import os
from pathlib import Path

ENV = "SPHKIT_REFDATA"


class RefDataMissing(FileNotFoundError):
    pass


def candidates(explicit=None):
    out = []
    if explicit:
        out.append(Path(explicit))
    if os.environ.get(ENV):
        out.append(Path(os.environ[ENV]))
    out.append(Path.cwd().parent / "shared" / "refdata")
    out.append(Path(__file__).resolve().parents[2] / "shared" / "refdata")
    return out


def root(explicit=None) -> Path:
    for c in candidates(explicit):
        if c.is_dir():
            return c
    raise RefDataMissing(
        "reference data not found; looked in: " + ", ".join(str(c) for c in candidates(explicit))
        + f". Set {ENV}=/path/to/refdata or pass --refdata.")


def path(*parts, explicit=None) -> Path:
    base = root(explicit)
    p = base.joinpath(*parts)
    if not p.exists():
        raise RefDataMissing(f"reference file missing: {p} (reference data root: {base})")
    return p


def read_table(p: Path):
    """A CSV with a header row, or a whitespace table with '#' comments; returns (names, array)."""
    import numpy as np

    text = Path(p).read_text().splitlines()
    rows = [ln for ln in text if ln.strip() and not ln.lstrip().startswith("#")]
    if "," in rows[0]:
        names = [s.strip() for s in rows[0].split(",")]
        data = np.array([[float(v) for v in ln.split(",")] for ln in rows[1:]])
    else:
        data = np.array([[float(v) for v in ln.split()] for ln in rows])
        names = [f"c{k}" for k in range(data.shape[1])]
    return names, data
