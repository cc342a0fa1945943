"""The digest of the package's code as `make bench` timed it: every module's behaviour
(`plan.code_digest`: comments, docstrings and layout aside), so `results/bench.json` can say
whether it describes today's code."""

from __future__ import annotations

import hashlib
from pathlib import Path

from aif_sumo import plan

PACKAGE = Path(plan.__file__).resolve().parent


def package_digest() -> str:
    h = hashlib.sha256()
    for path in sorted(PACKAGE.rglob("*.py")):
        h.update(f"{path.relative_to(PACKAGE)} {plan.code_digest(path.read_text())}\n".encode())
    return h.hexdigest()[:16]
