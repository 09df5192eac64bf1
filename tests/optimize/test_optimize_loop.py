"""The generative loop's machinery on an analytic problem (ZDT1 with a constraint)."""

import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from twin.design.optimize import Archive, Preferences, RunConfig, pareto, run
from twin.design.optimize.toy import ZDT1Evaluator
from twin.errors import EvaluationError


def _genomes(archive):
    return sorted((tuple(np.round(c.genome, 12)), c.objectives["f1"], c.objectives["f2"]) for c in archive.candidates())


def test_seeded_run_is_deterministic_and_front_is_non_dominated(tmp_path):
    cfg = RunConfig(pop=12, gen=6, seed=3)
    a = run(ZDT1Evaluator(n_var=3), tmp_path / "a", cfg)
    b = run(ZDT1Evaluator(n_var=3), tmp_path / "b", cfg)
    assert _genomes(a) == _genomes(b)
    assert len(a) > 12
    front = pareto(a)
    F = np.array([[c.objectives["f1"], c.objectives["f2"]] for c in front])
    assert len(F) >= 2 and all(c.feasible for c in front)
    for i in range(len(F)):
        dominated = np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1)
        assert not dominated.any()
    # the constraint f1 >= 0.1 holds on the front
    assert F[:, 0].min() >= 0.1 - 1e-12


def test_worker_count_does_not_change_the_result(tmp_path):
    cfg = RunConfig(pop=8, gen=3, seed=5)
    one = run(ZDT1Evaluator(n_var=3), tmp_path / "one", cfg, workers=1)
    two = run(ZDT1Evaluator(n_var=3), tmp_path / "two", cfg, workers=2)
    assert _genomes(one) == _genomes(two)


def test_failed_candidates_are_recorded_and_the_run_goes_on(tmp_path):
    a = run(ZDT1Evaluator(n_var=3, fail_below=0.3), tmp_path / "r", RunConfig(pop=10, gen=4, seed=0))
    failed = [c for c in a.candidates() if c.reason]
    assert failed and all(not c.feasible and "below 0.3" in c.reason for c in failed)
    assert any(c.feasible for c in a.candidates())


def test_dask_local_cluster_gives_the_same_result(tmp_path):
    from dask.distributed import LocalCluster

    cfg = RunConfig(pop=8, gen=3, seed=2)
    ref = run(ZDT1Evaluator(n_var=3), tmp_path / "ref", cfg)
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None) as cluster:
        a = run(ZDT1Evaluator(n_var=3), tmp_path / "dask", cfg, scheduler=cluster.scheduler_address)
    assert _genomes(a) == _genomes(ref)


def test_unreachable_scheduler_fails_fast_naming_it(tmp_path):
    t0 = time.monotonic()
    with pytest.raises(EvaluationError, match="tcp://127.0.0.1:9"):
        run(ZDT1Evaluator(), tmp_path / "x", RunConfig(pop=4, gen=1), scheduler="tcp://127.0.0.1:9")
    assert time.monotonic() - t0 < 30


def test_foreign_or_corrupt_archive_is_refused(tmp_path):
    junk = tmp_path / "archive.sqlite"
    junk.write_text("not a database at all")
    with pytest.raises(EvaluationError, match="not a twin archive"):
        Archive(junk)
    import sqlite3

    other = tmp_path / "other.sqlite"
    con = sqlite3.connect(other)
    con.execute("create table pieces (id text)")
    con.commit()
    con.close()
    with pytest.raises(EvaluationError, match="not a twin archive"):
        Archive(other)


def test_resume_after_kill_continues_from_the_archive(tmp_path):
    out = tmp_path / "run"
    cfg = dict(pop=8, gen=4, seed=7)
    script = textwrap.dedent(
        f"""
        from pathlib import Path
        from twin.design.optimize import run, RunConfig
        from twin.design.optimize.toy import ZDT1Evaluator
        run(ZDT1Evaluator(n_var=3, sleep=0.05), Path({str(out)!r}), RunConfig(**{cfg!r}))
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script])
    db = out / "archive.sqlite"
    deadline = time.monotonic() + 60
    n = 0
    while time.monotonic() < deadline:  # wait until part of the run is archived
        time.sleep(0.1)
        if db.exists():
            try:
                n = len(Archive(db, create=False))
            except EvaluationError:
                continue
            if n >= 10:
                break
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert 10 <= n < 8 * 5, "the kill should land mid-run"
    before = len(Archive(db, create=False))
    resumed = run(ZDT1Evaluator(n_var=3), out, resume=True)
    full = run(ZDT1Evaluator(n_var=3), tmp_path / "full", RunConfig(**cfg))
    assert _genomes(resumed) == _genomes(full)
    assert len(resumed) > before


def test_reference_point_steers_the_search(tmp_path):
    target = {"f1": 0.8, "f2": 0.1}
    plain = run(ZDT1Evaluator(n_var=2), tmp_path / "plain", RunConfig(pop=16, gen=10, seed=1))
    pref = run(ZDT1Evaluator(n_var=2), tmp_path / "pref", RunConfig(pop=16, gen=10, seed=1,
                                                                   preferences=Preferences(ref_points=[target])))

    def mean_dist(a):  # of what the last generations asked for
        late = [c for c in a.candidates() if c.gen >= 7 and c.feasible]
        F = np.array([[c.objectives["f1"], c.objectives["f2"]] for c in late])
        return np.linalg.norm(F - [target["f1"], target["f2"]], axis=1).mean()

    assert mean_dist(pref) < 0.8 * mean_dist(plain)


def test_continue_with_changed_preferences_from_the_archive(tmp_path):
    out = tmp_path / "run"
    run(ZDT1Evaluator(n_var=2), out, RunConfig(pop=10, gen=3, seed=0))
    n1 = len(Archive(out / "archive.sqlite", create=False))
    roi = Preferences(roi={"f1": [0.5, 0.7]})
    a = run(ZDT1Evaluator(n_var=2), out, new_preferences=roi)
    assert len(a) > n1
    assert len(a.get_meta("phases")) == 2
    late = [c for c in a.candidates() if c.id > n1 and c.feasible]
    inside = np.mean([0.5 <= c.objectives["f1"] <= 0.7 for c in late])
    assert inside > 0.5
