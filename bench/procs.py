"""The processes of a session, read from /proc (Linux): what a stage or a Ray node that was
started in a session of its own leaves running."""

from __future__ import annotations

from pathlib import Path


def session(sid: int) -> list[int]:
    """The live (not zombie) processes of session `sid`."""
    alive = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # gone while we looked
            continue
        if int(fields[3]) == sid and fields[0] != "Z":
            alive.append(int(stat.parent.name))
    return alive
