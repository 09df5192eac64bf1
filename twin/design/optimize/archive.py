"""The run archive: every evaluated candidate, written as it is evaluated.

A real SQLite database through SQLAlchemy (a PostgreSQL URL works too).  Two tables:

``meta``        key → JSON value: ``schema`` (``"twin.archive/1"``), the run
                configuration (objective and constraint names, seed, population,
                generations, algorithm, preferences, scene ...).
``candidates``  one row per evaluated genome: generation, index in the generation,
                genome hash, genome, objectives, constraints, feasibility, failure
                reason, file paths, evaluation seconds.

Each candidate is committed in its own transaction the moment its evaluation returns,
so a run killed at any moment loses at most the candidates being evaluated; a resumed run
replays the (deterministic) algorithm and takes every candidate it finds here instead
of evaluating it again.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from twin.errors import EvaluationError

__all__ = ["ARCHIVE_SCHEMA", "Archive", "Candidate", "genome_hash", "solution_id"]

ARCHIVE_SCHEMA = "twin.archive/1"


def genome_hash(x: Iterable[float]) -> str:
    """A stable key for a genome (rounded to 12 significant digits, so float noise does not split it)."""
    arr = np.asarray(list(x), dtype=float)
    text = ",".join(f"{v:.12g}" for v in arr)
    return hashlib.sha1(text.encode()).hexdigest()


@dataclass
class Candidate:
    """One evaluated genome.

    Attributes:
        genome: decision vector (d,) in the problem's bounds.
        objectives: name → value (minimised).
        constraints: name → value (``<= 0`` is satisfied).
        feasible: all constraints satisfied and the evaluation succeeded.
        reason: why it failed or is infeasible ("" when fine).
        files: name → path of files the evaluation wrote.
        seconds: evaluation wall time.
        gen, idx: where the algorithm asked for it (first time).
        id: archive row id.
    """

    genome: list[float]
    objectives: dict[str, float]
    constraints: dict[str, float]
    feasible: bool
    reason: str = ""
    files: dict[str, str] = field(default_factory=dict)
    seconds: float = 0.0
    gen: int = -1
    idx: int = -1
    id: int | None = None


def solution_id(c: Candidate) -> str:
    """A candidate's name in reports and commands (``c0042``: its archive row id)."""
    return f"c{c.id:04d}"


class Archive:
    """Open (creating if needed) the archive at ``url`` (path or SQLAlchemy URL)."""

    def __init__(self, url: str | Path, create: bool = True):
        import sqlalchemy as sa

        self.url = _to_url(url)
        path = _sqlite_path(self.url)
        if path is not None and not create and not path.exists():
            raise EvaluationError(f"{path}: no such archive")
        if path is not None and path.exists():
            head = path.read_bytes()[:16]
            if head and head != b"SQLite format 3\x00":
                raise EvaluationError(f"{path}: not a twin archive (not an SQLite database)")
        self.engine = sa.create_engine(self.url)
        if self.url.startswith("sqlite"):
            # WAL + synchronous=NORMAL: every commit survives a killed process (only an OS
            # crash could lose the last ones), at a fraction of the cost of a full fsync.
            @sa.event.listens_for(self.engine, "connect")
            def _pragmas(dbapi_conn, _record):
                cur = dbapi_conn.cursor()
                cur.execute("PRAGMA journal_mode=WAL")
                cur.execute("PRAGMA synchronous=NORMAL")
                cur.close()
        md = sa.MetaData()
        self.meta_t = sa.Table(
            "meta", md, sa.Column("key", sa.String(64), primary_key=True), sa.Column("value", sa.Text, nullable=False)
        )
        self.cand_t = sa.Table(
            "candidates",
            md,
            sa.Column("id", sa.Integer, primary_key=True, autoincrement=True),
            sa.Column("gen", sa.Integer, nullable=False),
            sa.Column("idx", sa.Integer, nullable=False),
            sa.Column("hash", sa.String(40), nullable=False, unique=True),
            sa.Column("genome", sa.Text, nullable=False),
            sa.Column("objectives", sa.Text, nullable=False),
            sa.Column("constraints", sa.Text, nullable=False),
            sa.Column("feasible", sa.Boolean, nullable=False),
            sa.Column("reason", sa.Text, nullable=False, default=""),
            sa.Column("files", sa.Text, nullable=False, default="{}"),
            sa.Column("seconds", sa.Float, nullable=False, default=0.0),
            sa.Column("created", sa.Float, nullable=False),
        )
        try:
            insp = sa.inspect(self.engine)
            tables = set(insp.get_table_names())
            if tables and not {"meta", "candidates"} <= tables:
                raise EvaluationError(f"{self.url}: not a twin archive (tables {sorted(tables)})")
            if not tables:
                if not create:
                    raise EvaluationError(f"{self.url}: empty database, not a twin archive")
                md.create_all(self.engine)
                self.set_meta("schema", ARCHIVE_SCHEMA)
            schema = self.get_meta("schema")
        except sa.exc.DatabaseError as exc:
            raise EvaluationError(f"{self.url}: not a twin archive ({exc.orig})") from None
        if schema != ARCHIVE_SCHEMA:
            raise EvaluationError(f"{self.url}: archive schema {schema!r} is not supported (expected {ARCHIVE_SCHEMA!r})")
        # this process is the archive's only writer during a run: keep a hash index in memory
        self._index: dict[str, Candidate] = {genome_hash(c.genome): c for c in self.candidates()}

    # -- meta -------------------------------------------------------------------------
    def set_meta(self, key: str, value: Any) -> None:
        import sqlalchemy as sa

        with self.engine.begin() as c:
            c.execute(sa.delete(self.meta_t).where(self.meta_t.c.key == key))
            c.execute(sa.insert(self.meta_t).values(key=key, value=json.dumps(value)))

    def get_meta(self, key: str, default: Any = None) -> Any:
        import sqlalchemy as sa

        with self.engine.connect() as c:
            row = c.execute(sa.select(self.meta_t.c.value).where(self.meta_t.c.key == key)).first()
        return default if row is None else json.loads(row[0])

    # -- candidates ---------------------------------------------------------------------
    def add(self, cand: Candidate) -> Candidate:
        """Commit one candidate (its own transaction); a genome already stored is kept as is."""
        import sqlalchemy as sa

        h = genome_hash(cand.genome)
        if h in self._index:
            return self._index[h]
        with self.engine.begin() as c:
            res = c.execute(
                sa.insert(self.cand_t).values(
                    gen=cand.gen,
                    idx=cand.idx,
                    hash=h,
                    genome=json.dumps([float(v) for v in cand.genome]),
                    objectives=json.dumps(_finite(cand.objectives)),
                    constraints=json.dumps(_finite(cand.constraints)),
                    feasible=bool(cand.feasible),
                    reason=cand.reason,
                    files=json.dumps(cand.files),
                    seconds=float(cand.seconds),
                    created=time.time(),
                )
            )
            cand.id = int(res.inserted_primary_key[0])
        self._index[h] = cand
        return cand

    def lookup(self, genome: Iterable[float]) -> Candidate | None:
        """The stored candidate with this genome, or None."""
        return self._index.get(genome_hash(genome))

    def candidates(self) -> list[Candidate]:
        import sqlalchemy as sa

        with self.engine.connect() as c:
            rows = c.execute(sa.select(self.cand_t).order_by(self.cand_t.c.id)).all()
        return [_row(r) for r in rows]

    def __len__(self) -> int:
        import sqlalchemy as sa

        with self.engine.connect() as c:
            return int(c.execute(sa.select(sa.func.count()).select_from(self.cand_t)).scalar_one())

    def close(self) -> None:
        self.engine.dispose()


def _finite(d: dict[str, float]) -> dict[str, float | None]:
    return {k: (float(v) if v is not None and np.isfinite(v) else None) for k, v in d.items()}


def _row(r) -> Candidate:
    def inf(d):
        return {k: (float("inf") if v is None else v) for k, v in d.items()}

    return Candidate(
        genome=json.loads(r.genome),
        objectives=inf(json.loads(r.objectives)),
        constraints=inf(json.loads(r.constraints)),
        feasible=bool(r.feasible),
        reason=r.reason or "",
        files=json.loads(r.files or "{}"),
        seconds=float(r.seconds or 0.0),
        gen=int(r.gen),
        idx=int(r.idx),
        id=int(r.id),
    )


def _to_url(url: str | Path) -> str:
    s = str(url)
    return s if "://" in s else f"sqlite:///{Path(s).resolve()}"


def _sqlite_path(url: str) -> Path | None:
    if url.startswith("sqlite:///"):
        return Path(url[len("sqlite:///"):])
    return None
