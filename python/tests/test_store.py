"""ortholab.load on a sweep's results store (results.sqlite, docs/sweep.md):
a shard or sweep without a summary yet gives the summary's frame from the
store's rows, each result verified.

Run: PYTHONPATH=build/python /usr/bin/python3 -m pytest python/tests"""

import json
import os
import shutil
import sqlite3

import pytest

import ortholab

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
EXP = os.path.join(ROOT, "experiments", "spring_1dof_impedance.json")

SCHEMA = """
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE runs(idx INTEGER PRIMARY KEY, id TEXT NOT NULL, status TEXT NOT NULL,
  message TEXT NOT NULL DEFAULT '', params TEXT NOT NULL, identity TEXT NOT NULL,
  result TEXT NOT NULL, timing TEXT NOT NULL DEFAULT '',
  folder INTEGER NOT NULL DEFAULT 0);
CREATE TABLE metric_values(idx INTEGER NOT NULL, key TEXT NOT NULL, value REAL,
  PRIMARY KEY(idx, key)) WITHOUT ROWID;
"""


def store_from_folders(out):
    """results.sqlite of a sweep of run folders (schema 1), unless the sweep
    wrote one itself; then its run folders and summary are removed."""
    summary = json.load(open(os.path.join(out, "summary.json")))
    db_path = os.path.join(out, "results.sqlite")
    if not os.path.exists(db_path):
        head = summary["head"]
        db = sqlite3.connect(db_path)
        db.executescript(SCHEMA)
        db.executemany("INSERT INTO meta VALUES(?, ?)", [
            ("store_schema", "1"), ("result_schema", "1"),
            ("plan_identity", "test"), ("plan_size", str(head["size"])),
            ("paths", json.dumps(head["paths"])), ("shard", "0/1"),
            ("ortholab_version", "test")])
        for v in summary["variants"]:
            text = open(os.path.join(out, v["id"], "result.json")).read()
            params = [v["params"][p] for p in head["paths"]]
            db.execute("INSERT INTO runs VALUES(?, ?, ?, ?, ?, ?, ?, '', 0)",
                       (v["index"], v["id"], v["status"], v["message"],
                        json.dumps(params),
                        json.dumps(json.loads(text)["identity"]), text))
        db.commit()
        db.close()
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
    store_from_folders(sweep_dir)
    from_store = ortholab.load(sweep_dir)
    assert list(from_store.columns) == list(from_summary.columns)
    assert list(from_store["id"]) == list(from_summary["id"])
    assert list(from_store["index"]) == [0, 1, 2]
    assert list(from_store["controller.kd"]) == [400, 800, 1600]
    assert list(from_store["status"]) == ["ok"] * 3
    assert list(from_store["ah"]) == list(from_summary["ah"])


def test_load_refuses_an_edited_row_naming_the_store(sweep_dir):
    if os.path.exists(os.path.join(sweep_dir, "summary.json")):
        store_from_folders(sweep_dir)
    db = sqlite3.connect(os.path.join(sweep_dir, "results.sqlite"))
    vid, text = db.execute("SELECT id, result FROM runs WHERE idx = 1").fetchone()
    r = json.loads(text)
    r["metrics"]["ah"] = 0.0
    edited = json.dumps(r)
    db.execute("UPDATE runs SET result = ? WHERE idx = 1", (edited,))
    db.commit()
    try:
        with pytest.raises(ortholab.InputError) as e:
            ortholab.load(sweep_dir)
        assert "results.sqlite (variant " + vid + ")" in str(e.value)
    finally:
        db.execute("UPDATE runs SET result = ? WHERE idx = 1", (text,))
        db.commit()
        db.close()
