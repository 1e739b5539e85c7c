"""The input files a run read, with digests of their contents, so that a completed run is
reused only while they are unchanged.

A run file's root attribute ``input_files`` (JSON) maps each input by the scenario key it
came from (``earthquake.files[0]``, ``train.vehicle``, ``train.vehicle_fmu``) to its path
(absolute, as the run found it: a record file or mapping file reached through a symbolic
link is kept as the link, the vehicle parameter file and the vehicle FMU as the targets the
run names them by) and the SHA-256 of its bytes. ``cosim study --resume`` and
``cosim batch`` read it back: a run whose record file, vehicle parameter file or vehicle
FMU has changed at the same path since (or is gone) is run again, where comparing the
scenario alone would have kept it; ``--resume`` also finds the inputs again as a run would
now and runs again a run that would read other files (a relative record name found in
another folder).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from pathlib import Path

__all__ = ["ATTRIBUTE", "changed_inputs", "file_change", "file_digest", "input_record",
           "recorded_inputs"]

ATTRIBUTE = "input_files"
"""Root attribute of a run file holding :func:`input_record`'s JSON."""

_CHUNK = 1 << 20


def file_digest(path: str | Path) -> str:
    """SHA-256 of the bytes of the file ``path``, as hexadecimal digits.

    Raises
    ------
    OSError
        The file cannot be read.
    """
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(_CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def input_record(files: Mapping[str, str | Path]) -> str:
    """The JSON of :data:`ATTRIBUTE` for ``files`` (scenario key → file): each file's
    absolute path and :func:`file_digest`."""
    entries = {}
    for key, path in files.items():
        found = Path(path).absolute()
        entries[key] = {"path": str(found), "sha256": file_digest(found)}
    return json.dumps(entries, sort_keys=True)


def recorded_inputs(stored: object) -> list[tuple[str, str, str]]:
    """The inputs a run file's :data:`ATTRIBUTE` records, ``(key, path, sha256)`` sorted by
    key.

    Raises
    ------
    ValueError
        ``stored`` is not such a record.
    """
    try:
        entries = json.loads(stored)
        return sorted((str(k), str(v["path"]), str(v["sha256"])) for k, v in entries.items())
    except (ValueError, TypeError, KeyError, AttributeError) as exc:
        raise ValueError(f"the run file's {ATTRIBUTE} attribute is not a record of its "
                         "inputs") from exc


def file_change(path: str, digest: str) -> str | None:
    """How the file ``path`` differs from the bytes of SHA-256 ``digest`` now: ``None`` if
    it holds them, else why not (gone or unreadable, or other bytes)."""
    try:
        now = file_digest(path)
    except OSError as exc:
        return f"cannot be read now ({exc.strerror or exc})"
    return None if now == digest else "has changed since the run read it"


def changed_inputs(stored: object, now: Mapping[str, str | Path] | None = None) -> list[str]:
    """What has changed among the inputs of a run since it read them: one line per file
    that is gone, unreadable or holds other bytes now (empty: all as they were), and, with
    ``now`` (scenario key → file, as a run would find its inputs now), per input a run
    would now read from another file or not at all, or read in addition.

    ``stored`` is the run file's :data:`ATTRIBUTE` (``None`` when it has none); no record,
    or text that is not one, counts as one change (the run cannot be shown to have read
    the same inputs).
    """
    if stored is None:
        return [f"the run file has no {ATTRIBUTE} record (written before runs recorded "
                "their inputs)"]
    try:
        items = recorded_inputs(stored)
    except ValueError as exc:
        return [str(exc)]
    changes = []
    if now is not None:
        then = {key: path for key, path, _ in items}
        found = {key: str(Path(path).absolute()) for key, path in now.items()}
        for key in sorted(then.keys() | found.keys()):
            if then.get(key) != found.get(key):
                changes.append(f"{key}: a run now reads {found.get(key, 'no file')}, this "
                               f"one read {then.get(key, 'no file')}")
    for key, path, digest in items:
        change = file_change(path, digest)
        if change is not None:
            changes.append(f"{key}: {path} {change}")
    return changes
