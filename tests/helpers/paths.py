"""The repository's root and the real city models' folder."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def _city_models() -> Path:
    """SKYPOINT_CITIES, else shared/data/cities beside this checkout, else
    beside the checkout it was cloned from or is a worktree of (a scratch clone
    or a `git worktree` has no shared/ of its own)."""
    if "SKYPOINT_CITIES" in os.environ:
        return Path(os.environ["SKYPOINT_CITIES"])
    here = REPO.parent / "shared" / "data" / "cities"
    if here.is_dir():
        return here
    origin = subprocess.run(["git", "-C", str(REPO), "config", "--get", "remote.origin.url"],
                            capture_output=True, text=True).stdout.strip()
    common = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--path-format=absolute", "--git-common-dir"],
                            capture_output=True, text=True).stdout.strip()
    for checkout in (origin, common and str(Path(common).parent)):
        if checkout and Path(checkout).is_dir():
            beside = Path(checkout).resolve().parent / "shared" / "data" / "cities"
            if beside.is_dir():
                return beside
    return here


CITIES = _city_models()
