"""A campaign's directory: rows journaled as they finish, resumable, one canonical table.

``Study.run(out=DIR)`` keeps, in ``DIR``:

- ``campaign.json``: the settings that decide the rows (:meth:`Study.result_settings
  <uvms_osc.robustness.Study.result_settings>`: the scenario, the controller's model, the
  laws, scales, cases, seed, horizon, step and families), written once when the campaign
  starts, with the package version and git commit;
- ``rows.jsonl``: the journal. One JSON object per finished run, appended as each chunk
  finishes, flushed and fsynced, never rewritten: ``scale, case, law, seed`` (the case's
  seed, :func:`~.sampling.case_seed`), ``status`` and the row's numbers. JSON floats are
  Python's shortest round-trip ``repr``, so a row read back is bitwise the row written;
- ``cases.csv``: the table, written from the journal at the end (and when Ctrl-C stops the
  campaign), in the canonical order (scale as listed, then case, then law as listed) with
  deterministic formatting (:func:`format_value`), so it is byte for byte the same however
  the rows were computed, in what order they finished, and across resumes;
- ``runs/``: the runs kept in full (``keep_runs``), each saved before its row is journaled.

``--resume`` (``Study.run(out=DIR, resume=True)``) reads the journal and runs only what is
missing. The settings must match ``campaign.json`` (a mismatch is a :class:`ValueError`
naming the setting); a last line cut short by a crash is dropped; rows whose chunk was lost
(status ``"error: chunk failed: ..."``: infrastructure, not a result) are run again; the
journal's last row of a key wins.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import os

__all__ = ["CampaignStore", "format_value", "write_table", "CHUNK_FAILED"]

#: The status prefix of a run whose chunk was lost (the worker died every time it ran it, or
#: the chunk raised outside any one run): on resume such runs are run again.
CHUNK_FAILED = "error: chunk failed: "

_FORMAT = 1  # version of the directory layout


def format_value(v) -> str:
    """A table cell as text: floats as Python's shortest round-trip ``repr`` (``nan`` as an
    empty cell, as pandas writes it; ``inf``, ``-inf``), integers in decimal, strings as is."""
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float) or hasattr(v, "dtype"):
        x = float(v)
        if math.isnan(x):
            return ""
        if hasattr(v, "dtype") and v.dtype.kind in "iu":
            return str(int(v))
        return repr(x)
    return str(v)


def write_table(rows, columns, path: str) -> None:
    """Write ``rows`` (dicts, in order) as a CSV with ``columns``, atomically (a temporary
    file, then a rename)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for r in rows:
        w.writerow([format_value(r.get(c)) for c in columns])
    tmp = f"{path}.tmp"
    with open(tmp, "w", newline="") as f:
        f.write(buf.getvalue())
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _plain(x):
    """JSON-normal form (tuples become lists, numpy scalars numbers), for comparisons."""
    return json.loads(json.dumps(x, default=_json_default))


def _json_default(o):
    if hasattr(o, "tolist"):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _first_difference(want, got, path: str):
    """The path of the first place where two plain-data settings differ, and the values."""
    if isinstance(want, dict) and isinstance(got, dict):
        for k in list(want) + [k for k in got if k not in want]:
            if k not in got or k not in want:
                return f"{path}.{k}" if path else k, want.get(k, "<absent>"), got.get(k, "<absent>")
            d = _first_difference(want[k], got[k], f"{path}.{k}" if path else k)
            if d:
                return d
        return None
    if isinstance(want, list) and isinstance(got, list) and len(want) == len(got):
        for i, (a, b) in enumerate(zip(want, got)):
            d = _first_difference(a, b, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if want == got else (path, want, got)


def _row_json(row: dict) -> str:
    return json.dumps({k: _scalar(v) for k, v in row.items()}, allow_nan=True, separators=(",", ":"))


def _scalar(v):
    if hasattr(v, "dtype"):
        return v.item()
    return v


class CampaignStore:
    """The directory of one campaign (see the module docstring).

    ``open`` checks or writes ``campaign.json`` and reads the journal; :attr:`done` maps
    each finished ``(scale, case, law)`` to its row.
    """

    def __init__(self, out: str, settings: dict, resume: bool, provenance: dict | None = None):
        self.out = str(out)
        self.settings = _plain(settings)
        self.done: dict = {}
        self._file: io.TextIOWrapper | None = None
        os.makedirs(self.out, exist_ok=True)
        meta_path, journal = self.path("campaign.json"), self.path("rows.jsonl")
        exists = os.path.exists(meta_path) or os.path.exists(journal)
        if exists and not resume:
            raise ValueError(
                f"out: {self.out} already holds a campaign (campaign.json, rows.jsonl); "
                "resume it (--resume, run(resume=True)) or write to another directory"
            )
        if resume and os.path.exists(meta_path):
            with open(meta_path) as f:
                try:
                    stored = json.load(f)
                except json.JSONDecodeError as exc:
                    raise ValueError(f"resume: {meta_path}: not valid JSON ({exc})") from None
            if stored.get("format") != _FORMAT:
                raise ValueError(
                    f"resume: {meta_path}: format {stored.get('format')!r}, this version writes {_FORMAT}"
                )
            diff = _first_difference(stored.get("settings"), self.settings, "")
            if diff:
                where, was, now = diff
                raise ValueError(
                    f"resume: setting {where!r} differs: {meta_path} has {_short(was)}, this campaign "
                    f"has {_short(now)}; resume with the same settings or write to another directory"
                )
            prov = provenance or {}
            for key in ("package_version", "git_commit"):
                if prov.get(key) != stored.get(key):
                    logging.getLogger(__name__).warning(
                        "resume: %s was %r when the campaign started, now %r; the rows may differ "
                        "from an uninterrupted run if the numbers changed",
                        key,
                        stored.get(key),
                        prov.get(key),
                    )
        else:
            meta = {"format": _FORMAT, "settings": self.settings, **(provenance or {})}
            tmp = f"{meta_path}.tmp"
            with open(tmp, "w") as f:
                json.dump(meta, f, indent=2, default=_json_default)
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, meta_path)
        if resume and os.path.exists(journal):
            self._read_journal(journal)
        self._file = open(journal, "a")

    def path(self, *parts) -> str:
        return os.path.join(self.out, *parts)

    def _read_journal(self, journal: str) -> None:
        with open(journal, "rb") as f:
            data = f.read()
        end = data.rfind(b"\n") + 1
        if end < len(data):
            # a crash cut the last line short: drop it (its run is done again)
            logging.getLogger(__name__).warning(
                "resume: %s: dropping an incomplete last line (%d bytes)", journal, len(data) - end
            )
            with open(journal, "r+b") as f:
                f.truncate(end)
                f.flush()
                os.fsync(f.fileno())
        for n, line in enumerate(data[:end].decode().splitlines(), 1):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
                key = (float(row["scale"]), int(row["case"]), str(row["law"]))
            except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
                raise ValueError(f"resume: {journal} line {n}: not a row ({exc})") from None
            self.done[key] = row
        # a lost chunk is not a result: run it again
        self.done = {
            k: r for k, r in self.done.items() if not str(r.get("status", "")).startswith(CHUNK_FAILED)
        }

    def append(self, rows) -> None:
        """Journal finished rows: one line each, flushed and fsynced before returning."""
        if not rows:
            return
        if self._file is None:
            raise ValueError(f"{self.out}: the campaign's journal is closed")
        self._file.write("".join(_row_json(r) + "\n" for r in rows))
        self._file.flush()
        os.fsync(self._file.fileno())
        for r in rows:
            self.done[(float(r["scale"]), int(r["case"]), str(r["law"]))] = r

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def _short(v, limit: int = 120) -> str:
    s = json.dumps(v, default=_json_default)
    return s if len(s) <= limit else s[: limit - 3] + "..."
