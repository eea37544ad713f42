"""ortholab.load on a sweep's results store (results.sqlite, docs/sweep.md):
a shard or sweep without a summary yet gives the summary's frame from the
store's rows, each result verified.

Run: PYTHONPATH=build/python /usr/bin/python3 -m pytest python/tests"""

import json
import os
import shutil
import sqlite3
import zlib

import pytest

import ortholab

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
EXP = os.path.join(ROOT, "experiments", "spring_1dof_impedance.json")

# A store of an older ortholab (store_schema 1: rows uncompressed).
SCHEMA_1 = """
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE runs(idx INTEGER PRIMARY KEY, id TEXT NOT NULL, status TEXT NOT NULL,
  message TEXT NOT NULL DEFAULT '', params TEXT NOT NULL, identity TEXT NOT NULL,
  result TEXT NOT NULL, timing TEXT NOT NULL DEFAULT '',
  folder INTEGER NOT NULL DEFAULT 0);
CREATE TABLE metric_values(idx INTEGER NOT NULL, key TEXT NOT NULL, value REAL,
  PRIMARY KEY(idx, key)) WITHOUT ROWID;
"""


def stored_text(db, field, blob):
    """A compressed field of a store_schema 2 row as text (docs/sweep.md):
    NULL is "", an empty blob the field's dictionary, anything else raw
    deflate against it."""
    (zdict,) = db.execute("SELECT data FROM dicts WHERE field = ?",
                          (field,)).fetchone()
    if blob is None:
        return ""
    if len(blob) == 0:
        return bytes(zdict).decode()
    d = zlib.decompressobj(wbits=-15, zdict=bytes(zdict))
    return (d.decompress(bytes(blob)) + d.flush()).decode()


def stored_bytes(db, field, text):
    """`text` compressed as the store's writer compresses `field`."""
    (zdict,) = db.execute("SELECT data FROM dicts WHERE field = ?",
                          (field,)).fetchone()
    c = zlib.compressobj(9, zlib.DEFLATED, -15, zdict=bytes(zdict))
    return c.compress(text.encode()) + c.flush()


def drop_summary(out):
    """The sweep's run folders and summary removed: its store alone."""
    summary = json.load(open(os.path.join(out, "summary.json")))
    for v in summary["variants"]:
        shutil.rmtree(os.path.join(out, v["id"]), ignore_errors=True)
    os.remove(os.path.join(out, "summary.json"))
    os.remove(os.path.join(out, "summary.csv"))


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("store") / "s"
    ortholab.sweep(EXP, grid={"controller.kd": [400, 800, 1600]},
                   set={"duration": 0.2}, jobs=2, out=out)
    return str(out)


def test_load_on_a_store_gives_the_summarys_frame(sweep_dir):
    from_summary = ortholab.load(sweep_dir)
    drop_summary(sweep_dir)
    from_store = ortholab.load(sweep_dir)
    assert list(from_store.columns) == list(from_summary.columns)
    assert list(from_store["id"]) == list(from_summary["id"])
    assert list(from_store["index"]) == [0, 1, 2]
    assert list(from_store["controller.kd"]) == [400, 800, 1600]
    assert list(from_store["status"]) == ["ok"] * 3
    assert list(from_store["ah"]) == list(from_summary["ah"])


def test_load_refuses_an_edited_row_naming_the_store(sweep_dir):
    if os.path.exists(os.path.join(sweep_dir, "summary.json")):
        drop_summary(sweep_dir)
    db = sqlite3.connect(os.path.join(sweep_dir, "results.sqlite"))
    vid, blob = db.execute("SELECT id, result FROM runs WHERE idx = 1").fetchone()
    text = stored_text(db, "result", blob)
    assert json.loads(text)["status"] == "ok"
    r = json.loads(text)
    r["metrics"]["ah"] = 0.0
    edited = stored_bytes(db, "result", json.dumps(r))
    assert stored_text(db, "result", edited) == json.dumps(r)
    db.execute("UPDATE runs SET result = ? WHERE idx = 1", (edited,))
    db.commit()
    try:
        with pytest.raises(ortholab.InputError) as e:
            ortholab.load(sweep_dir)
        assert "results.sqlite (variant " + vid + ")" in str(e.value)
    finally:
        db.execute("UPDATE runs SET result = ? WHERE idx = 1", (blob,))
        db.commit()
        db.close()
    assert list(ortholab.load(sweep_dir)["index"]) == [0, 1, 2]


def test_load_refuses_a_store_of_schema_1_naming_meta_store_schema(tmp_path):
    out = tmp_path / "old"
    out.mkdir()
    open(out / "sweep.json", "w").write("{}")
    db = sqlite3.connect(str(out / "results.sqlite"))
    db.executescript(SCHEMA_1)
    db.executemany("INSERT INTO meta VALUES(?, ?)", [
        ("store_schema", "1"), ("result_schema", "1"), ("plan_identity", "p"),
        ("plan_size", "0"), ("paths", "[]"), ("shard", "0/1")])
    db.commit()
    db.close()
    with pytest.raises(ortholab.InputError) as e:
        ortholab.load(str(out))
    assert "meta.store_schema" in str(e.value)
    assert "got 1" in str(e.value)
