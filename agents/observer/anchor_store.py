"""The observer's anchor store: every symbol it has anchored, with its models, persisted so a
killed observer restarts with everything it had.

One JSON file (self-describing, diffable, readable by any language): a format tag, the owner
agent id, and per symbol a list of models (re-anchoring a symbol adds one, paper Sec. VI), each
with its arrays (dtype, shape, base64 of the little-endian bytes), metadata, when (simulation
ns) and from whom it was anchored, and how often and when it was last matched. A SHA-256 over
the canonical content detects corruption that still parses.

Writes are atomic: the new content goes to a temporary file in the same directory, is
fsync'ed, and replaces the old file with ``os.replace`` (then the directory is fsync'ed), so a
kill at any instant leaves either the old or the new file, never a mix. A file that is
corrupt, foreign (another format or owner) or changed behind the store's back raises
AnchorStoreError and is never overwritten.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import tempfile
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from agents.observer.anchor_model import ModelPayload

FORMAT = "anchoring.observer.anchor_store"
FORMAT_VERSION = 1


class AnchorStoreError(RuntimeError):
    """The store file cannot be used as it is; the message says why and what to do."""


@dataclass(frozen=True)
class AnchorRecord:
    """One model of one symbol. Times are simulation nanoseconds."""

    symbol: str
    model: ModelPayload
    anchored_at_ns: int
    anchored_from: str
    match_count: int = 0
    last_matched_ns: int | None = None


class AnchorStore:
    """Symbols -> models, kept in memory and written through to ``path`` on every change."""

    def __init__(self, path: Path, agent_id: str, records: dict[str, list[AnchorRecord]], digest: str | None):
        self._path = path
        self._agent_id = agent_id
        self._records = records
        self._digest = digest  # of the file as last read or written; None: no file yet

    @classmethod
    def open(cls, path: str | os.PathLike, agent_id: str) -> AnchorStore:
        """Load the store at ``path`` owned by ``agent_id`` (an empty one if there is no file).
        Raises AnchorStoreError if the file is corrupt, foreign or owned by another agent."""
        path = Path(path)
        _remove_stale_temps(path)
        if not path.exists():
            return cls(path, agent_id, {}, None)
        records, digest = _read(path, agent_id)
        return cls(path, agent_id, records, digest)

    @property
    def path(self) -> Path:
        return self._path

    def symbols(self) -> list[str]:
        """The anchored symbols, sorted."""
        return sorted(symbol for symbol, records in self._records.items() if records)

    def models(self, symbol: str) -> list[AnchorRecord]:
        """The models of ``symbol`` in the order they were anchored (empty if none)."""
        return list(self._records.get(symbol, []))

    def add(self, symbol: str, model: ModelPayload, anchored_from: str, anchored_at_ns: int) -> AnchorRecord:
        """Anchor one more model under ``symbol`` and persist it before returning."""
        record = AnchorRecord(symbol, model, int(anchored_at_ns), anchored_from)
        records = dict(self._records)
        records[symbol] = [*records.get(symbol, []), record]
        self._commit(records)
        return record

    def record_match(self, symbol: str, model_index: int | None, matched_at_ns: int) -> None:
        """Count one successful detection by model ``model_index`` of ``symbol`` (the last
        model when None) and persist it."""
        models = self._records.get(symbol)
        if not models:
            raise KeyError(f"symbol {symbol!r} is not anchored")
        index = len(models) - 1 if model_index is None else model_index
        if not 0 <= index < len(models):
            raise IndexError(f"symbol {symbol!r} has {len(models)} models, no index {model_index}")
        updated = list(models)
        updated[index] = replace(
            models[index], match_count=models[index].match_count + 1, last_matched_ns=int(matched_at_ns)
        )
        self._commit(dict(self._records) | {symbol: updated})

    def _commit(self, records: dict[str, list[AnchorRecord]]) -> None:
        self._check_unchanged()
        text, digest = _serialize(self._agent_id, records)
        _atomic_write(self._path, text)
        self._records, self._digest = records, digest

    def _check_unchanged(self) -> None:
        """Refuse to overwrite a file someone else wrote or damaged since we read it."""
        if self._digest is None:
            if self._path.exists():
                raise AnchorStoreError(
                    f"{self._path}: a file appeared after the store was opened; "
                    f"not overwriting it (reopen the store to load it)"
                )
            return
        try:
            current = _digest_of_file(self._path)
        except OSError as error:
            raise AnchorStoreError(f"{self._path}: cannot read the store before writing: {error}") from None
        if current != self._digest:
            raise AnchorStoreError(
                f"{self._path}: the file changed since it was read; not overwriting it "
                f"(reopen the store to see the new content)"
            )


# ----------------------------------------------------------------------------- file format


def _array_json(array: np.ndarray) -> dict:
    little = array.astype(array.dtype.newbyteorder("<"), copy=False)
    return {
        "dtype": little.dtype.str,
        "shape": list(array.shape),
        "data": base64.b64encode(np.ascontiguousarray(little).tobytes()).decode("ascii"),
    }


def _array_from_json(value: dict, where: str) -> np.ndarray:
    try:
        dtype = np.dtype(value["dtype"])
        shape = tuple(int(n) for n in value["shape"])
        data = base64.b64decode(value["data"], validate=True)
        return np.frombuffer(data, dtype=dtype).reshape(shape).astype(dtype.newbyteorder("="))
    except (KeyError, TypeError, ValueError) as error:
        raise AnchorStoreError(f"{where}: not a valid array ({error})") from None


def _content(agent_id: str, records: dict[str, list[AnchorRecord]]) -> dict:
    return {
        "agent_id": agent_id,
        "symbols": {
            symbol: [
                {
                    "model": {
                        "arrays": {name: _array_json(a) for name, a in r.model.arrays.items()},
                        "metadata": dict(r.model.metadata),
                    },
                    "anchored_at_ns": r.anchored_at_ns,
                    "anchored_from": r.anchored_from,
                    "match_count": r.match_count,
                    "last_matched_ns": r.last_matched_ns,
                }
                for r in models
            ]
            for symbol, models in sorted(records.items())
            if models
        },
    }


def _canonical(content: dict) -> bytes:
    return json.dumps(content, sort_keys=True, separators=(",", ":"), allow_nan=False).encode("utf-8")


def _serialize(agent_id: str, records: dict[str, list[AnchorRecord]]) -> tuple[str, str]:
    content = _content(agent_id, records)
    checksum = hashlib.sha256(_canonical(content)).hexdigest()
    text = (
        json.dumps(
            {"format": FORMAT, "version": FORMAT_VERSION, "sha256": checksum, "content": content},
            indent=1,
            sort_keys=True,
            allow_nan=False,
        )
        + "\n"
    )
    return text, hashlib.sha256(text.encode("utf-8")).hexdigest()


def _digest_of_file(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _read(path: Path, agent_id: str) -> tuple[dict[str, list[AnchorRecord]], str]:
    hint = "move it away or delete it to start an empty store; it is never overwritten"
    try:
        raw = path.read_bytes()
    except OSError as error:
        raise AnchorStoreError(f"{path}: cannot read the anchor store: {error}") from None
    try:
        document = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise AnchorStoreError(f"{path}: corrupt anchor store, not JSON ({error}); {hint}") from None
    if not isinstance(document, dict) or document.get("format") != FORMAT:
        raise AnchorStoreError(f"{path}: not an anchor store (no format {FORMAT!r}); {hint}")
    if document.get("version") != FORMAT_VERSION:
        raise AnchorStoreError(
            f"{path}: anchor store version {document.get('version')!r}, this observer reads {FORMAT_VERSION}"
        )
    content = document.get("content")
    if not isinstance(content, dict) or hashlib.sha256(_canonical(content)).hexdigest() != document.get("sha256"):
        raise AnchorStoreError(f"{path}: corrupt anchor store (checksum mismatch); {hint}")
    if content.get("agent_id") != agent_id:
        raise AnchorStoreError(
            f"{path}: anchor store of agent {content.get('agent_id')!r}, not {agent_id!r}; "
            f"use a store path of its own per observer"
        )
    records: dict[str, list[AnchorRecord]] = {}
    for symbol, models in content.get("symbols", {}).items():
        records[symbol] = [_record(symbol, i, entry, path) for i, entry in enumerate(models)]
    return records, hashlib.sha256(raw).hexdigest()


def _record(symbol: str, index: int, entry: dict, path: Path) -> AnchorRecord:
    where = f"{path}: symbol {symbol!r} model {index}"
    try:
        arrays = {
            name: _array_from_json(value, f"{where} array {name!r}") for name, value in entry["model"]["arrays"].items()
        }
        payload = ModelPayload(arrays, dict(entry["model"]["metadata"]))
        return AnchorRecord(
            symbol,
            payload,
            int(entry["anchored_at_ns"]),
            str(entry["anchored_from"]),
            int(entry["match_count"]),
            entry["last_matched_ns"],
        )
    except (KeyError, TypeError, ValueError) as error:
        raise AnchorStoreError(f"{where}: malformed entry ({error})") from None


# ----------------------------------------------------------------------------- atomic write


def _atomic_write(path: Path, text: str) -> None:
    """Write temp + fsync + os.replace + fsync(dir): the file is the old or the new one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, temp_name = tempfile.mkstemp(prefix=_temp_prefix(path), dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(temp_name, path)
    except BaseException:
        Path(temp_name).unlink(missing_ok=True)
        raise
    directory = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(directory)
    finally:
        os.close(directory)


def _remove_stale_temps(path: Path) -> None:
    """Temporary files of this store left by a kill between mkstemp and os.replace."""
    if path.parent.is_dir():
        for leftover in path.parent.glob(f"{_temp_prefix(path)}*"):
            leftover.unlink(missing_ok=True)


def _temp_prefix(path: Path) -> str:
    return f".{path.name}.tmp-"
