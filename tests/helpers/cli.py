"""`python -m skypoint` in a subprocess, and the tiny database the CLI tests share."""
from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path


def skypoint(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "skypoint", *args], capture_output=True, text=True, cwd=cwd)


def make_tiny_db(folder: Path, sky: bool = True, path_override=None, extra: tuple[str, ...] = ()) -> Path:
    """The townscape's first 24 frames (every 4th) at 160x96, preprocessed with 32 sky elements
    (extra: more preprocess arguments)."""
    from skypoint.samples.townscape import townscape_sample
    from skypoint.samples.writer import write_sample

    s = townscape_sample()
    p = s.path
    p2 = path_override or dataclasses.replace(p, eyes=p.eyes[:24:4], targets=p.targets[:24:4], resolution=(160, 96))
    files = write_sample(dataclasses.replace(s, path=p2), folder)
    db = folder / "t.db"
    args = ["preprocess", str(files["scene"]), "--path", str(files["path"]), "--db", str(db), "--elements", "32", "--quiet"]
    if sky:
        args += ["--sky", str(files["sky"])]
    r = skypoint(*args, *extra)
    assert r.returncode == 0, r.stderr
    return db
