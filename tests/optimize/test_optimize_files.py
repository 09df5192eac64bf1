"""A candidate's files: the fast compact JSON of records is the same text as their ``to_dict()``."""

from __future__ import annotations

import json

import numpy as np

from twin.records import GroupingParams
from twin.records._base import compact_json
from twin.records.formfind import FormFound, FormFoundPiece


def _ref(rec) -> str:
    return json.dumps(rec.to_dict(), separators=(",", ":"))


def _formfound(nan: bool = False) -> FormFound:
    p = FormFoundPiece(piece_id="P001", key="P001#1/2", cut_outline=((0.0, 0.0), (1.25, 0.0), (np.float64(1.25), 0.5)),
                       fold_lines=(((0.1, 0.0), (0.1, 0.5)),), faces_3d=(((0.0, 0.0, 0.0), (1.0, 0.0, 1e-17), (1.0, 1.0, 0.0)),),
                       fold_kinds=("mountain",), fold_angles=(float("nan") if nan else 0.3,))
    return FormFound(residuals={"max_planarity_mm": np.float64(0.25), "boundary_violations": np.int64(0)},
                     pieces=(p, p), vertices=((0.0, 1.0, 2.0), (1 / 3, -2.5e-9, 7.0)), faces=((0, 1, 2),),
                     face_piece=(0,), anchors=(np.int64(0),), supports=(0, 1), scene="canopy",
                     stats={"iters": [1, 2], "ok": True, 3: "x"})


def test_compact_json_matches_to_dict_text():
    ff = _formfound()
    fast = compact_json(ff, bare=("pieces",))
    assert fast == _ref(ff)
    assert '"schema"' not in json.dumps(json.loads(fast)["pieces"])  # the pieces bare, as to_dict writes them
    gp = GroupingParams()
    assert compact_json(gp) == _ref(gp)


def test_compact_json_nan_is_null_as_to_dict():
    ff = _formfound(nan=True)
    fast = compact_json(ff, bare=("pieces",))
    assert fast == _ref(ff)
    assert json.loads(fast)["pieces"][0]["fold_angles"] == [None]


def test_compact_json_override_without_bare_uses_to_dict():
    ff = _formfound()
    assert compact_json(ff) == _ref(ff)  # FormFound overrides to_dict: its own text
