"""The life-cycle of a stock piece: the allowed state transitions and the batch operations.

::

    available → reserved (by a design id) → cut → folded → assembled
    reserved → available (release)

:class:`LifecycleMixin` gives :class:`twin.stock.inventory.Inventory` its ``reserve``,
``release`` and ``mark_*`` methods.  Each call is one transaction over all the ids given: an
illegal transition of any piece raises :class:`twin.errors.InventoryError` naming the piece, its
state and the allowed next states, and no row changes.  Every change writes one ``events`` row.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator

import sqlalchemy as sa

from twin.errors import InventoryError
from twin.records.stock import PieceState, StockItem
from twin.stock.migrations import events_table as _E
from twin.stock.migrations import pieces_table as _P
from twin.stock.migrations import utcnow

__all__ = ["TRANSITIONS", "LifecycleMixin", "chunks"]

#: Allowed next states of each state.
TRANSITIONS: dict[PieceState, tuple[PieceState, ...]] = {
    PieceState.AVAILABLE: (PieceState.RESERVED,),
    PieceState.RESERVED: (PieceState.AVAILABLE, PieceState.CUT),
    PieceState.CUT: (PieceState.FOLDED,),
    PieceState.FOLDED: (PieceState.ASSEMBLED,),
    PieceState.ASSEMBLED: (),
}


def chunks(ids: list[str], n: int = 500) -> Iterator[list[str]]:
    """``ids`` in slices of ``n``: SQLite limits the bound parameters of one statement."""
    for i in range(0, len(ids), n):
        yield ids[i:i + n]


class LifecycleMixin:
    """State transitions; the host class provides ``_tx()``, ``_missing(conn, id)`` and ``get_many(ids)``."""

    def _transition(self, ids: Iterable[str], to: PieceState, design_id: str | None = None,
                    require_design: str | None = None) -> list[StockItem]:
        ids = list(dict.fromkeys(ids))
        if not ids:
            return []
        now = utcnow()
        with self._tx() as conn:
            rows = {r.id: r for chunk in chunks(ids) for r in conn.execute(
                sa.select(_P.c.id, _P.c.state, _P.c.reserved_by).where(_P.c.id.in_(chunk)).with_for_update())}
            changes = []
            for pid in ids:
                if pid not in rows:
                    raise self._missing(conn, pid)
                cur = PieceState(rows[pid].state)
                holder = rows[pid].reserved_by
                if to is PieceState.RESERVED and cur is PieceState.RESERVED and holder == design_id:
                    continue  # already reserved by this design
                allowed = TRANSITIONS[cur]
                if to not in allowed:
                    nxt = ", ".join(s.value for s in allowed) or f"none ({cur.value} is final)"
                    by = f" by design {holder}" if cur is PieceState.RESERVED and holder else ""
                    raise InventoryError(f"piece {pid} is {cur.value}{by}; it cannot become {to.value} "
                                         f"(allowed next states: {nxt})")
                if require_design is not None and holder != require_design:
                    raise InventoryError(f"piece {pid} is {cur.value} for design {holder!r}, not {require_design!r}")
                new_holder = None if to is PieceState.AVAILABLE else (design_id if to is PieceState.RESERVED else holder)
                changes.append((pid, cur, holder, new_holder))
            for pid, cur, _old, new in changes:
                conn.execute(_P.update().where(_P.c.id == pid).values(state=to.value, reserved_by=new, updated_at=now))
            if changes:
                conn.execute(_E.insert(), [
                    {"piece_id": pid, "at": now, "event": to.value if to is not PieceState.AVAILABLE else "released",
                     "from_state": cur.value, "to_state": to.value, "design_id": new or old, "detail": None}
                    for pid, cur, old, new in changes])
        return self.get_many(ids)

    def reserve(self, ids: Iterable[str], design_id: str) -> list[StockItem]:
        """available → reserved by ``design_id`` (all or none; re-reserving for the same design is a no-op)."""
        if not isinstance(design_id, str) or not design_id.strip() or len(design_id) > 128:
            raise InventoryError(f"design id {design_id!r} is invalid; expected a non-empty text of at most 128 characters")
        return self._transition(ids, PieceState.RESERVED, design_id=design_id)

    def release(self, ids: Iterable[str]) -> list[StockItem]:
        """reserved → available (all or none)."""
        return self._transition(ids, PieceState.AVAILABLE)

    def mark_cut(self, ids: Iterable[str], design_id: str | None = None) -> list[StockItem]:
        """reserved → cut; with ``design_id``, the pieces must be reserved by that design."""
        return self._transition(ids, PieceState.CUT, require_design=design_id)

    def mark_folded(self, ids: Iterable[str]) -> list[StockItem]:
        """cut → folded."""
        return self._transition(ids, PieceState.FOLDED)

    def mark_assembled(self, ids: Iterable[str]) -> list[StockItem]:
        """folded → assembled."""
        return self._transition(ids, PieceState.ASSEMBLED)
