"""Files that must never be half-written: atomic writes and checked checkpoints.

A checkpoint is JSON {"format", "sha256", "payload"}; sha256 is the hash of
the payload's canonical JSON, so a truncated or edited file is refused
instead of resumed. Floats survive exactly (JSON keeps repr's 17 digits).
"""

from __future__ import annotations

import hashlib
import json
import os
import pathlib
import tempfile

FORMAT = "kite_mj-checkpoint-1"


def atomic_write_text(path: pathlib.Path, text: str) -> None:
    """Write text to path so that readers see the old file or the new one, never a part."""
    path = pathlib.Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it private; give it a plain file's mode
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _digest(payload: dict) -> str:
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def write_checkpoint(path: pathlib.Path, payload: dict) -> None:
    atomic_write_text(path, json.dumps({"format": FORMAT, "sha256": _digest(payload), "payload": payload}))


class CheckpointError(ValueError):
    """A checkpoint that cannot be resumed: unreadable, corrupt or from another run."""


def read_checkpoint(path: pathlib.Path) -> dict:
    path = pathlib.Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CheckpointError(f"no checkpoint at {path}") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise CheckpointError(f"checkpoint {path} is unreadable or corrupt ({err}); it was left as it is") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or "payload" not in doc:
        raise CheckpointError(f"{path} is not a {FORMAT} file; it was left as it is")
    if _digest(doc["payload"]) != doc.get("sha256"):
        raise CheckpointError(f"checkpoint {path} fails its checksum (corrupt or edited); it was left as it is")
    return doc["payload"]
