"""
The resumable results file of a study: every evaluated candidate, keyed by its hash.

One JSON object per line (``evaluations.jsonl``): first a header naming the study's digest
(:attr:`~quad_control.study.study_file.Study.digest`: what decides a cost) and its
parameter names, then one line per candidate: its key, parameters, cost and the metrics its
cost used. A line is written whole and the file is flushed and fsync'ed after every batch,
so a study killed at any moment leaves only complete lines plus at most one cut last line,
which is ignored. On the next start the cached costs are served for the candidates the
optimiser proposes again: the optimiser is seeded and deterministic given its costs, so it
proposes the same candidates, gets the same costs (JSON keeps float64 exactly: ``repr``
round-trips) and ends with the result of an uninterrupted run.

The key is the sha256 of the digest and the candidate's float64 values in hexadecimal
(``float.hex``: exact, no rounding of the decimal text).
"""

from __future__ import annotations

import hashlib
import json
import os
from typing import Any, Iterable, Mapping, Optional, Sequence


class ResultsFileError(ValueError):
    """A results file of another study, or not a results file; one line."""


def candidate_key(digest: str, values: Iterable[float]) -> str:
    """Return the cache key of one candidate of the study with ``digest``."""
    text = digest + ':' + ','.join(float(v).hex() for v in values)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


class ResultsFile:
    """Evaluations of one study on disk, loaded on open, appended batch by batch."""

    def __init__(self, path: str, digest: str, names: Sequence[str]) -> None:
        self.path = path
        self.digest = digest
        self.names = list(names)
        self.entries: dict[str, dict[str, Any]] = {}
        self.cut_lines = 0
        self.needs_newline = False
        if os.path.exists(path):
            self._load()
        else:
            directory = os.path.dirname(os.path.abspath(path))
            os.makedirs(directory, exist_ok=True)
            self._append([{'study': digest, 'names': self.names}])

    def _load(self) -> None:
        with open(self.path, encoding='utf8') as stream:
            text = stream.read()
        self.needs_newline = bool(text) and not text.endswith('\n')
        lines = text.split('\n')
        try:
            header = json.loads(lines[0])
        except (json.JSONDecodeError, IndexError):
            raise ResultsFileError(f'{self.path}: not a results file (first line is not the '
                                   'study header); remove it or choose another --out') from None
        if not isinstance(header, dict) or header.get('study') != self.digest:
            raise ResultsFileError(
                f'{self.path}: results of another study or of an edited one (digest '
                f'{str(header.get("study", "?"))[:12] if isinstance(header, dict) else "?"}, '
                f'this study {self.digest[:12]}); remove it or choose another --out')
        if header.get('names') != self.names:
            raise ResultsFileError(f'{self.path}: parameters {header.get("names")} differ '
                                   f"from the study's {self.names}")
        for line in lines[1:]:
            if not line.strip():
                continue
            try:
                entry = json.loads(line)
                self.entries[entry['key']] = entry
            except (json.JSONDecodeError, KeyError, TypeError):
                self.cut_lines += 1  # a line cut by a kill: evaluated again

    def _append(self, rows: Sequence[Mapping[str, Any]]) -> None:
        text = ''.join(json.dumps(row, allow_nan=False) + '\n' for row in rows)
        with open(self.path, 'a', encoding='utf8') as stream:
            if self.needs_newline:  # start on a fresh line after a cut one
                stream.write('\n')
                self.needs_newline = False
            stream.write(text)
            stream.flush()
            os.fsync(stream.fileno())

    def get(self, key: str) -> Optional[dict[str, Any]]:
        """Return the entry of ``key`` or None."""
        return self.entries.get(key)

    def add(self, rows: Sequence[Mapping[str, Any]]) -> None:
        """Append evaluated candidates (each with ``key``, ``x``, ``cost``) in one write."""
        if not rows:
            return
        self._append(rows)
        for row in rows:
            self.entries[row['key']] = dict(row)
