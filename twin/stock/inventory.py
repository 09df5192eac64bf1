"""The inventory of reclaimed sheets: a real database through SQLAlchemy 2.

``Inventory.open(url)`` takes an SQLAlchemy URL (``sqlite:///twin.db``,
``postgresql+psycopg://user@host/db`` ...) or a plain file path (→ SQLite), migrates the
schema to the latest version (:mod:`twin.stock.migrations`) and gives the operations the
stages need.  Only portable types and SQL are used (``JSON``, ``Float``, ``String``,
``DateTime``), so a PostgreSQL URL works without code changes.

Tables (latest schema): ``pieces`` (every :class:`twin.records.Piece` field, the outline
and marker pose as JSON, ``state``, ``reserved_by``, ``parent_id``, ``source``,
timestamps), ``classifications`` (the :class:`twin.records.Classification` as JSON plus
indexed ``type``/``length``/``width``/``area``), ``events`` (the history: one row per
transition or change) and ``schema_version``.

Life-cycle (:data:`TRANSITIONS`)::

    available → reserved (by a design id) → cut → folded → assembled
    reserved → available (release)

An illegal transition raises :class:`twin.errors.InventoryError` naming the piece, its
state and the allowed next states.  An offcut (:meth:`Inventory.add_offcut`) is a new
available piece whose ``parent_id`` names the cut piece it came from.

Every write is one transaction: a batch (an import, a reservation of many pieces) either
changes every row or none; validation, classification and marker placement happen before
the transaction opens, and duplicate ids are checked against the database inside it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import difflib
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import sqlalchemy as sa
from sqlalchemy.engine import Connection, Engine

from twin.errors import InventoryError, StockError, where
from twin.records.stock import PIECE_TYPES, UNKNOWN, Classification, Piece, PieceState, StockItem
from twin.stock.lifecycle import TRANSITIONS, LifecycleMixin, chunks as _chunks
from twin.stock.migrations import (
    LATEST_VERSION,
    classifications_table,
    events_table,
    metadata,
    open_engine,
    pieces_table,
    to_url,
    utcnow,
)

__all__ = ["Inventory", "TRANSITIONS", "to_url", "metadata", "pieces_table", "classifications_table", "events_table"]

_P, _C, _E = pieces_table, classifications_table, events_table
_EPS = 1e-9  # relative slack on range queries, so 0.7/1000 matches a stored 0.0007


def _state(value: Any) -> PieceState:
    try:
        return PieceState(value.value if isinstance(value, PieceState) else value)
    except ValueError:
        valid = ", ".join(s.value for s in PieceState)
        raise InventoryError(f"unknown state {value!r}; valid states are {valid}") from None


def _as_list(v: Any) -> list | None:
    if v is None:
        return None
    if isinstance(v, (str, PieceState)):
        return [v]
    return list(v)


_CLASS_FIELDS = {f.name for f in dataclasses.fields(Classification)} | {"schema"}


def _classification(d: dict[str, Any]) -> Classification:
    """A stored classification; a fast path for the current schema (``Record.from_dict``
    resolves type hints on every call, ~1 ms a record), the general one otherwise."""
    if d.get("schema") != Classification.SCHEMA or not set(d) <= _CLASS_FIELDS:
        return Classification.from_dict(d)
    return Classification(
        piece_id=d["piece_id"], type=d["type"], main_axis=tuple(float(v) for v in d["main_axis"]),
        inscribed_quad=tuple((float(x), float(y)) for x, y in d["inscribed_quad"]),
        inscribed_ratio=float(d["inscribed_ratio"]), area=float(d["area"]), length=float(d["length"]),
        width=float(d["width"]), end_widths=tuple(float(v) for v in d["end_widths"]),
        partitionable=bool(d.get("partitionable", False)))


def _iso(v: Any) -> Any:
    return v.isoformat() if hasattr(v, "isoformat") else v


class Inventory(LifecycleMixin):
    """The piece inventory in an SQLAlchemy database (see the module docstring).

    Use :meth:`open`; close with :meth:`close` or a ``with`` block.
    """

    def __init__(self, engine: Engine, url: str):
        self.engine = engine
        self.url = url

    # ------------------------------------------------------------------ opening

    @classmethod
    def open(cls, db: str | Path, create: bool = True) -> "Inventory":
        """Open (and migrate) the inventory at ``db``, a path or SQLAlchemy URL.

        Args:
            db: ``"twin.db"``, ``"sqlite:///twin.db"``, ``"postgresql+psycopg://..."``.
            create: create a missing SQLite file; with ``False`` a missing file is an
                :class:`InventoryError` (read-only commands use this).
        """
        engine, shown = open_engine(db, create)
        return cls(engine, shown)

    def close(self) -> None:
        self.engine.dispose()

    def __enter__(self) -> "Inventory":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Inventory({self.url!r})"

    def schema_version(self) -> int:
        from twin.stock.migrations import current_version

        with self.engine.connect() as conn:
            return current_version(conn)

    @contextlib.contextmanager
    def _tx(self) -> Iterator[Connection]:
        """One transaction (rolled back on any error); database errors become :class:`InventoryError`."""
        try:
            with self.engine.begin() as conn:
                yield conn
        except (sa.exc.IntegrityError, sa.exc.OperationalError) as exc:
            what = "the change conflicts with the inventory" if isinstance(exc, sa.exc.IntegrityError) else "database error"
            msg = str(exc.orig).splitlines()[0]
            raise InventoryError(f"{self.url}: {what} ({msg}); nothing was changed") from None

    # ------------------------------------------------------------------ rows ↔ records

    @staticmethod
    def _item(row: Any) -> StockItem:
        m = row._mapping
        piece = Piece(
            id=m["id"],
            outline=tuple((float(x), float(y)) for x, y in m["outline"]),
            thickness=m["thickness"],
            metal=m["metal"],
            colour=m["colour"],
            marker_id=m["marker_id"],
            marker_pose=tuple(float(v) for v in m["marker_pose"]) if m["marker_pose"] is not None else None,
            parent_id=m["parent_id"],
            scan=m["scan"],
        )
        cls = _classification(m["data"]) if m["data"] is not None else None
        extra = {"source": m["source"], "created_at": _iso(m["created_at"]), "updated_at": _iso(m["updated_at"])}
        return StockItem(piece=piece, classification=cls, state=PieceState(m["state"]),
                         reserved_by=m["reserved_by"], extra=extra)

    @staticmethod
    def _select():
        return sa.select(_P, _C.c.data).select_from(_P.outerjoin(_C, _C.c.piece_id == _P.c.id))

    @staticmethod
    def _piece_row(p: Piece, now: Any, source: str | None) -> dict[str, Any]:
        return {
            "id": p.id, "outline": [[x, y] for x, y in p.outline], "thickness": p.thickness,
            "metal": p.metal, "colour": p.colour, "marker_id": p.marker_id,
            "marker_pose": list(p.marker_pose) if p.marker_pose is not None else None,
            "state": PieceState.AVAILABLE.value, "reserved_by": None, "created_at": now, "updated_at": now,
            "parent_id": p.parent_id, "scan": p.scan, "source": source,
        }

    @staticmethod
    def _class_row(c: Classification) -> dict[str, Any]:
        return {"piece_id": c.piece_id, "data": c.to_dict(), "type": c.type, "length": c.length,
                "width": c.width, "area": c.area, "partitionable": bool(c.partitionable)}

    def _missing(self, conn: Connection, pid: str) -> InventoryError:
        ids = [r[0] for r in conn.execute(sa.select(_P.c.id))]
        close = difflib.get_close_matches(pid, ids, n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else f" ({len(ids)} pieces in {self.url})"
        return InventoryError(f"no piece {pid!r} in the inventory{hint}")

    # ------------------------------------------------------------------ adding

    def add_pieces(
        self,
        pieces: Iterable[Piece],
        classifications: Sequence[Classification] | None = None,
        source: str | Path | None = None,
        allow_unknown: bool | None = None,
        locations: Sequence[str] | None = None,
        *,
        _events: Sequence[dict[str, Any]] = (),
    ) -> list[StockItem]:
        """Add pieces as ``available``, all or none, classifying those without a classification.

        Args:
            pieces: the pieces (validated here; outlines normalised to CCW).
            classifications: one per piece, same order; computed with
                :func:`twin.stock.classify.classify_many` when ``None``.
            source: where the pieces came from (a file name), stored and used in messages.
            allow_unknown: see :func:`twin.stock.validate.validate_piece`.
            locations: per-piece location prefixes for messages (file line, piece index).

        Returns:
            The added items, in order.

        Raises:
            StockError: a bad piece, or an id / marker id already in the file or inventory.
        """
        from twin.stock.io import place_missing_markers
        from twin.stock.validate import validate_pieces

        pieces = list(pieces)
        src = str(source) if source is not None else None
        if locations is None:
            locations = [f"{src + ', ' if src else ''}piece index {i}: " for i in range(len(pieces))]
        with self.engine.connect() as conn:
            existing = {r[0] for r in conn.execute(sa.select(_P.c.id))}
            markers = {m: p for p, m in conn.execute(sa.select(_P.c.id, _P.c.marker_id).where(_P.c.marker_id.is_not(None)))}
        pieces = validate_pieces(pieces, source=src, locations=locations, allow_unknown=allow_unknown,
                                 existing_ids=existing, existing_markers=markers)
        pieces = place_missing_markers(pieces, locations)
        classes = self._classify(pieces, classifications, locations)
        ids = [p.id for p in pieces]
        order = self._parents_first(pieces, existing, locations)
        pieces = [pieces[i] for i in order]
        classes = [classes[i] for i in order]
        locations = [locations[i] for i in order]
        now = utcnow()
        with self._tx() as conn:
            # re-check inside the transaction: another writer may have added since
            clash = next((r for chunk in _chunks([p.id for p in pieces])
                          for r in conn.execute(sa.select(_P.c.id).where(_P.c.id.in_(chunk)))), None)
            if clash:
                i = [p.id for p in pieces].index(clash[0])
                raise StockError(f"{locations[i]}{where(piece=clash[0])}id {clash[0]!r} is already in the inventory; "
                                 "ids must be unique")
            if pieces:
                conn.execute(_P.insert(), [self._piece_row(p, now, src) for p in pieces])
                conn.execute(_C.insert(), [self._class_row(c) for c in classes])
                conn.execute(_E.insert(), [
                    {"piece_id": p.id, "at": now, "event": "added", "from_state": None,
                     "to_state": PieceState.AVAILABLE.value, "design_id": None,
                     "detail": {"source": src, "parent_id": p.parent_id}} for p in pieces])
            if _events:  # events on other pieces that belong to this change (offcut → parent)
                conn.execute(_E.insert(), [{"at": now, "from_state": None, "to_state": None, "design_id": None,
                                            "detail": None} | e for e in _events])
        return self.get_many(ids)

    @staticmethod
    def _parents_first(pieces: Sequence[Piece], existing: set[str], locations: Sequence[str]) -> list[int]:
        """Insertion order with every parent before its offcuts; unknown parents and cycles raise."""
        index = {p.id: i for i, p in enumerate(pieces)}
        depth: dict[int, int] = {}
        for i, p in enumerate(pieces):
            chain, j = [], i
            while j not in depth:
                chain.append(j)
                parent = pieces[j].parent_id
                if parent is None or parent in existing:
                    depth[j] = 0
                    break
                if parent not in index:
                    raise StockError(f"{locations[j]}{where(piece=pieces[j].id)}parent_id {parent!r} is neither in the "
                                     "inventory nor in this batch; an offcut's parent must exist")
                if index[parent] in chain:
                    raise StockError(f"{locations[j]}{where(piece=pieces[j].id)}parent_id {parent!r} makes a cycle "
                                     "of offcuts; a piece cannot descend from itself")
                j = index[parent]
            for k in reversed(chain):
                if k not in depth:
                    depth[k] = depth[index[pieces[k].parent_id]] + 1
        return sorted(range(len(pieces)), key=lambda i: depth[i])

    @staticmethod
    def _classify(pieces: Sequence[Piece], classifications: Sequence[Classification] | None,
                  locations: Sequence[str]) -> list[Classification]:
        if classifications is None:
            if not pieces:
                return []
            from twin.stock.classify import classify_many

            return list(classify_many(pieces))
        classes = list(classifications)
        if len(classes) != len(pieces):
            raise InventoryError(f"{len(classes)} classifications for {len(pieces)} pieces; give one per piece")
        for p, c, loc in zip(pieces, classes, locations):
            if c.piece_id != p.id:
                raise InventoryError(f"{loc}{where(piece=p.id)}classification is for piece {c.piece_id!r}")
            if c.type not in PIECE_TYPES:
                raise InventoryError(f"{loc}{where(piece=p.id)}classification type {c.type!r} is not one of "
                                     f"{', '.join(PIECE_TYPES)}")
        return classes

    def import_file(self, path: str | Path, allow_unknown: bool | None = None) -> list[StockItem]:
        """Read a stock file (JSON/CSV) and add every piece, or none (see :meth:`add_pieces`)."""
        from twin.stock.io import read_stock

        pieces, locs = read_stock(path, allow_unknown=allow_unknown)
        return self.add_pieces(pieces, source=str(path), allow_unknown=allow_unknown, locations=locs)

    def add_offcut(
        self,
        parent_id: str,
        outline: Sequence[Sequence[float]],
        piece_id: str | None = None,
        marker_id: int | None = None,
        marker_pose: Sequence[float] | None = None,
        colour: str | None = None,
        classification: Classification | None = None,
    ) -> StockItem:
        """Add an offcut of a cut piece: a new available piece linked to its parent.

        Args:
            parent_id: the piece it was cut from (state cut, folded or assembled).
            outline: the offcut's outline in its own frame (m), shape (n, 2).
            piece_id: its id; default ``<parent>-o<n>`` (n = 1, 2, ...).
            marker_id: the fiducial put on it, if any (a pose is placed when not given).
            colour: default the parent's; metal and thickness are the parent's.
            classification: computed when ``None``.
        """
        parent = self.get(parent_id)
        if parent.state not in (PieceState.CUT, PieceState.FOLDED, PieceState.ASSEMBLED):
            raise InventoryError(f"piece {parent_id} is {parent.state.value}; an offcut comes from a cut piece "
                                 "(mark it cut first)")
        if piece_id is None:
            with self.engine.connect() as conn:
                taken = {r[0] for r in conn.execute(sa.select(_P.c.id).where(_P.c.id.like(f"{parent_id}-o%")))}
            n = 1
            while f"{parent_id}-o{n}" in taken:
                n += 1
            piece_id = f"{parent_id}-o{n}"
        unknown = parent.piece.metal == UNKNOWN or parent.piece.thickness is None
        piece = Piece(id=piece_id, outline=tuple(tuple(v) for v in outline), thickness=parent.piece.thickness,
                      metal=parent.piece.metal, colour=colour or parent.piece.colour, marker_id=marker_id,
                      marker_pose=tuple(marker_pose) if marker_pose is not None else None, parent_id=parent_id)
        cls = [classification] if classification is not None else None
        (item,) = self.add_pieces([piece], cls, source=f"offcut of {parent_id}", allow_unknown=unknown or None,
                                  locations=[f"offcut of {parent_id}: "],
                                  _events=[{"piece_id": parent_id, "event": "offcut", "design_id": parent.reserved_by,
                                            "detail": {"offcut": piece_id}}])
        return item

    # ------------------------------------------------------------------ reading

    def get(self, piece_id: str) -> StockItem:
        """The item ``piece_id``; unknown ids raise :class:`InventoryError` with close matches."""
        with self.engine.connect() as conn:
            row = conn.execute(self._select().where(_P.c.id == piece_id)).first()
            if row is None:
                raise self._missing(conn, piece_id)
        return self._item(row)

    def get_many(self, ids: Sequence[str]) -> list[StockItem]:
        """Items in the order of ``ids``; any unknown id raises."""
        if not ids:
            return []
        with self.engine.connect() as conn:
            rows = {r._mapping["id"]: r for chunk in _chunks(list(ids))
                    for r in conn.execute(self._select().where(_P.c.id.in_(chunk)))}
            for pid in ids:
                if pid not in rows:
                    raise self._missing(conn, pid)
        return [self._item(rows[pid]) for pid in ids]

    def __len__(self) -> int:
        with self.engine.connect() as conn:
            return int(conn.execute(sa.select(sa.func.count()).select_from(_P)).scalar() or 0)

    def __contains__(self, piece_id: object) -> bool:
        with self.engine.connect() as conn:
            return conn.execute(sa.select(_P.c.id).where(_P.c.id == piece_id)).first() is not None

    def ids(self) -> list[str]:
        with self.engine.connect() as conn:
            return [r[0] for r in conn.execute(sa.select(_P.c.id).order_by(_P.c.id))]

    def query(
        self,
        metal: str | Iterable[str] | None = None,
        thickness: tuple[float | None, float | None] | None = None,
        state: str | PieceState | Iterable[str | PieceState] | None = None,
        type: str | Iterable[str] | None = None,
        min_length: float | None = None,
        max_length: float | None = None,
        min_width: float | None = None,
        max_width: float | None = None,
        min_area: float | None = None,
        max_area: float | None = None,
        colour: str | Iterable[str] | None = None,
        reserved_by: str | None = None,
        parent_id: str | None = None,
        partitionable: bool | None = None,
        limit: int | None = None,
    ) -> list[StockItem]:
        """Items matching every given filter, ordered by id.

        Args:
            metal, colour, state, type: one value or several (any of them matches).
            thickness: ``(lo, hi)`` in m, inclusive, either end ``None`` for open.
            min_length ... max_area: ranges on the classification (m, m^2), inclusive;
                ``length`` is along the main axis, ``width`` across it.
            reserved_by: design id holding the pieces.
            parent_id: offcuts of this piece.
        """
        from twin.stock.validate import valid_metals

        q = self._select()
        metals = _as_list(metal)
        if metals is not None:
            valid = valid_metals() + (UNKNOWN,)
            for m in metals:
                if m not in valid:
                    raise InventoryError(f"unknown metal {m!r}; valid metals are {', '.join(valid)}")
            q = q.where(_P.c.metal.in_(metals))
        colours = _as_list(colour)
        if colours is not None:
            q = q.where(_P.c.colour.in_(colours))
        states = _as_list(state)
        if states is not None:
            q = q.where(_P.c.state.in_([_state(s).value for s in states]))
        types = _as_list(type)
        if types is not None:
            for t in types:
                if t not in PIECE_TYPES:
                    raise InventoryError(f"unknown piece type {t!r}; valid types are {', '.join(PIECE_TYPES)}")
            q = q.where(_C.c.type.in_(types))
        if thickness is not None:
            lo, hi = thickness
            if lo is not None and hi is not None and lo > hi:
                raise InventoryError(f"thickness range {lo:g}–{hi:g} m is empty; the minimum exceeds the maximum")
            if lo is not None:
                q = q.where(_P.c.thickness >= lo * (1 - _EPS))
            if hi is not None:
                q = q.where(_P.c.thickness <= hi * (1 + _EPS))
        for col, lo, hi in ((_C.c.length, min_length, max_length), (_C.c.width, min_width, max_width),
                            (_C.c.area, min_area, max_area)):
            if lo is not None:
                q = q.where(col >= lo * (1 - _EPS))
            if hi is not None:
                q = q.where(col <= hi * (1 + _EPS))
        if reserved_by is not None:
            q = q.where(_P.c.reserved_by == reserved_by)
        if parent_id is not None:
            q = q.where(_P.c.parent_id == parent_id)
        if partitionable is not None:
            q = q.where(_C.c.partitionable == bool(partitionable))
        q = q.order_by(_P.c.id)
        if limit is not None:
            q = q.limit(limit)
        with self.engine.connect() as conn:
            return [self._item(r) for r in conn.execute(q)]

    def export_pieces(self, **filters: Any) -> list[Piece]:
        """The pieces (ordered by id) matching ``filters`` (see :meth:`query`), all by default."""
        return [it.piece for it in self.query(**filters)]

    def history(self, piece_id: str) -> list[dict[str, Any]]:
        """The events of a piece, oldest first: ``{"at", "event", "from_state", "to_state", "design_id", "detail"}``."""
        self.get(piece_id)
        with self.engine.connect() as conn:
            rows = conn.execute(sa.select(_E).where(_E.c.piece_id == piece_id).order_by(_E.c.id)).all()
        return [{"at": _iso(r.at), "event": r.event, "from_state": r.from_state, "to_state": r.to_state,
                 "design_id": r.design_id, "detail": r.detail} for r in rows]

    def summary(self) -> dict[str, Any]:
        """Counts by metal, colour, type and state, a thickness histogram (mm → n) and total area (m^2)."""
        items = self.query()
        cls = [it.classification for it in items if it.classification is not None]
        types = Counter(c.type for c in cls)
        states = Counter(it.state for it in items)
        thick = Counter("unknown" if it.piece.thickness is None else f"{it.piece.thickness * 1000:g}" for it in items)
        return {
            "pieces": len(items),
            "by_metal": dict(sorted(Counter(it.piece.metal for it in items).items())),
            "by_colour": dict(sorted(Counter(it.piece.colour for it in items).items())),
            "by_type": {t: types[t] for t in PIECE_TYPES if types[t]},
            "by_state": {s.value: states[s] for s in PieceState if states[s]},
            "thickness_mm": dict(sorted(thick.items(), key=lambda kv: float("inf") if kv[0] == "unknown" else float(kv[0]))),
            "partitionable": sum(bool(c.partitionable) for c in cls),
            "area_m2": round(sum(c.area for c in cls), 6),
            "offcuts": sum(it.piece.parent_id is not None for it in items),
        }

    def dump(self) -> dict[str, list[dict[str, Any]]]:
        """Every row of every table as JSON-able dicts (for checks that nothing changed)."""
        out = {}
        with self.engine.connect() as conn:
            for name in ("schema_version", "pieces", "classifications", "events"):
                t = sa.Table(name, sa.MetaData(), autoload_with=conn)
                key = list(t.primary_key.columns)
                rows = conn.execute(sa.select(t).order_by(*key)).all()
                out[name] = [{k: _iso(v) for k, v in r._mapping.items()} for r in rows]
        return out

    # ------------------------------------------------------------------ properties

    def set_properties(self, piece_id: str, metal: str | None = None, thickness: float | None = None,
                       colour: str | None = None) -> StockItem:
        """Set metal / thickness (m) / colour of a piece (a scanned one, typically) and re-classify it."""
        from twin.stock.validate import validate_colour, validate_metal, validate_thickness

        if metal is None and thickness is None and colour is None:
            raise InventoryError(f"piece {piece_id}: nothing to set; give metal, thickness or colour")
        item = self.get(piece_id)
        p = item.piece
        loc = where(piece=piece_id)
        changes: dict[str, list] = {}
        if metal is not None:
            changes["metal"] = [p.metal, validate_metal(metal, loc)]
        if thickness is not None:
            changes["thickness"] = [p.thickness, validate_thickness(thickness, loc)]
        if colour is not None:
            changes["colour"] = [p.colour, validate_colour(colour, loc)]
        new = replace(p, **{k: v[1] for k, v in changes.items()})
        from twin.stock.classify import classify

        cls = classify(new)
        now = utcnow()
        with self._tx() as conn:
            conn.execute(_P.update().where(_P.c.id == piece_id).values(
                metal=new.metal, thickness=new.thickness, colour=new.colour, updated_at=now))
            row = self._class_row(cls)
            if conn.execute(sa.select(_C.c.piece_id).where(_C.c.piece_id == piece_id)).first():
                conn.execute(_C.update().where(_C.c.piece_id == piece_id).values(**row))
            else:
                conn.execute(_C.insert().values(**row))
            conn.execute(_E.insert().values(piece_id=piece_id, at=now, event="set", from_state=item.state.value,
                                            to_state=item.state.value, design_id=None, detail={"changes": changes}))
        return self.get(piece_id)


__all__ += ["LATEST_VERSION"]
