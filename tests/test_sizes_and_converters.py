"""Issue 43, items 2 and 5: sizes that cannot fit are refused in one line within seconds, and
convert-tsplib writes only what the loader accepts, refusing what it does not read."""

from __future__ import annotations

import json
import time

import pytest
from helpers import ROOT, cli_here

from allocbench.instances.instance_file import load_instance


def _one_line_error(proc, *words):
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("allocbench: error: ") and "Traceback" not in proc.stderr
    for word in words:
        assert word in lines[0], lines[0]


def test_generate_refuses_a_size_this_machine_cannot_hold(tmp_path):
    start = time.perf_counter()
    _one_line_error(cli_here("generate", "--layout", "uniform", "--n-uavs", "2", "--n-tasks", "2", "--zones",
                             "1000000", "--out", tmp_path), "--zones", "zone graph of 1,000,000 zones", "GiB")
    _one_line_error(cli_here("generate", "--layout", "uniform", "--n-uavs", "1000000", "--n-tasks", "1000000",
                             "--out", tmp_path), "--n-uavs/--n-tasks", "1000000 x 1000000 cost matrix")
    assert time.perf_counter() - start < 30 and not list(tmp_path.iterdir())


def _tsp(tmp_path, body, header="NAME : t\nTYPE : TSP\nEDGE_WEIGHT_TYPE : EUC_2D\n", name="t.tsp", bom=False):
    path = tmp_path / name
    text = header + "NODE_COORD_SECTION\n" + body + "EOF\n"
    path.write_bytes(("\ufeff" if bom else "").encode() + text.encode("utf-8"))
    return path


NODES = "1 0 0\n2 10 0\n3 10 10\n4 0 10\n"


@pytest.mark.parametrize("body, words", [
    ("1 0 0\n2 nan 0\n3 1 1\n", ("line 6: node 2", "finite")),
    ("1 0 0\n2 inf 0\n3 1 1\n", ("line 6: node 2", "finite")),
    ("1 0 0\n2 1e300 0\n3 1 1\n", ("line 6: node 2", "at most")),
    ("1 0 0 5\n2 1 1 5\n", ("line 5", "two coordinates")),
    ("1 0 0\n", ("1 node", "at least one other node")),
])
def test_convert_tsplib_refuses_what_the_loader_would_refuse(tmp_path, body, words):
    out = tmp_path / "out"
    _one_line_error(cli_here("convert-tsplib", _tsp(tmp_path, body), "--salesmen", "1", "--to", out), *words)
    assert not out.exists() or not list(out.iterdir())


@pytest.mark.parametrize("kind, words", [("ATSP", "asymmetric TSP"), ("CVRP", "CVRPLIB capacitated VRP")])
def test_convert_tsplib_says_which_formats_it_does_not_read(tmp_path, kind, words):
    header = f"NAME : t\nTYPE : {kind}\nEDGE_WEIGHT_TYPE : EUC_2D\n"
    _one_line_error(cli_here("convert-tsplib", _tsp(tmp_path, NODES, header), "--salesmen", "1", "--to", tmp_path),
                    "TYPE", words)


def test_convert_tsplib_refuses_more_salesmen_than_cities_at_once(tmp_path):
    start = time.perf_counter()
    _one_line_error(cli_here("convert-tsplib", _tsp(tmp_path, NODES), "--salesmen", "1000000000", "--to", tmp_path),
                    "1000000000 salesmen for 3 cities")
    assert time.perf_counter() - start < 10


def test_convert_tsplib_reads_a_bom_and_a_utf8_name_and_writes_what_loads(tmp_path):
    header = "NAME : städte\nTYPE : TSP\nEDGE_WEIGHT_TYPE : EUC_2D\n"
    proc = cli_here("convert-tsplib", _tsp(tmp_path, NODES, header, bom=True), "--salesmen", "2", "--to", tmp_path / "o")
    assert proc.returncode == 0, proc.stderr
    written = tmp_path / "o" / "städte-m2.json"
    instance = load_instance(written)
    assert instance.problem == "routing" and len(instance.tasks) == 3
    assert json.loads(written.read_text())["objective"] == "makespan"
    eil51 = ROOT / "data" / "tsplib" / "eil51.tsp"
    assert cli_here("convert-tsplib", eil51, "--salesmen", "2", "--to", tmp_path / "e").returncode == 0


# Issue 43, items 4, 6 and 8: a full disk, a store cut short, a forged store


def _small_sweep(tmp_path, out, *extra):
    from helpers import PAPER
    return cli_here("run", "--instances", PAPER, "--solvers", "lsa", "random-search", "--runs", "2", "--out", out,
                    "--no-plots", "--quiet", *extra)


def test_a_store_cut_short_is_one_line_and_keeps_every_whole_run(tmp_path):
    import os
    out = tmp_path / "out"
    assert _small_sweep(tmp_path, out).returncode == 0
    store = out / "store.sqlite"
    os.truncate(store, store.stat().st_size - 1000)
    for suffix in ("-wal", "-shm"):
        (out / f"store.sqlite{suffix}").unlink(missing_ok=True)
    again = _small_sweep(tmp_path, out)
    assert again.returncode in (0, 2) and "Traceback" not in again.stderr, again.stderr
    if again.returncode == 2:  # the cut reached the schema: one line that says so
        assert again.stderr.strip().count("\n") == 0 and "store" in again.stderr
    else:  # the cut reached rows only: they are run again, the whole ones kept
        assert "kept from the store" in again.stderr


def test_a_full_disk_is_not_called_a_damaged_store(tmp_path):
    import subprocess
    mount = tmp_path / "tiny"
    mount.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=250k", "tmpfs", str(mount)], capture_output=True).returncode:
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    try:
        from helpers import ROOT as root
        proc = cli_here("run", "--instances", root / "instances" / "random", "--solvers", "lsa", "random-search",
                        "--runs", "5", "--out", mount / "o", "--no-plots", "--quiet")
        assert proc.returncode == 2 and "Traceback" not in proc.stderr
        error = [line for line in proc.stderr.splitlines() if line.startswith("allocbench: error:")]
        assert len(error) == 1 and "disk holding the result store is full" in error[0]
        assert "damaged" not in error[0] and "--fresh" not in error[0]
        import sqlite3
        with sqlite3.connect(mount / "o" / "store.sqlite") as db:
            assert db.execute("SELECT count(*) FROM runs").fetchone()[0] > 0  # the runs it stored are kept
    finally:
        subprocess.run(["umount", str(mount)], capture_output=True)


def test_a_forged_cost_below_the_proven_optimum_is_never_a_success(tmp_path):
    import sqlite3

    import pandas as pd
    from helpers import reseal
    out = tmp_path / "out"
    assert _small_sweep(tmp_path, out).returncode == 0
    with sqlite3.connect(out / "store.sqlite") as db:
        key, cost = db.execute("SELECT run_key, cost FROM runs WHERE solver = 'random-search' LIMIT 1").fetchone()
        db.execute("UPDATE runs SET cost = ? WHERE run_key = ?", (float(cost) * 0.5, key))
    reseal(out / "store.sqlite")  # the forger recomputes the checksum: the row is trusted as stored
    rep = cli_here("report", out, "--no-plots")
    assert "Traceback" not in rep.stderr
    results = pd.read_csv(out / "results.csv")
    forged = results[results["run_key"] == key].iloc[0]
    assert str(forged["success"]) != "True"  # below the proven optimum: flagged, never a success
    below = results[(results["gap"] < -1e-9)]
    assert not below["success"].astype(str).eq("True").any()


def test_a_baseline_nested_too_deep_is_one_line(tmp_path):
    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000 + "]" * 100_000)
    _one_line_error(cli_here("check", "--baseline", path), "nested deeper")
