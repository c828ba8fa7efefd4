"""The run store (sim/campaign/runs.py): Parquet tracks (and the older .npz still read), run files
checked against the campaign before they count, a checked manifest, and the folder's lock."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from skyscout.sim.campaign.runs import (
    campaign_lock,
    old_track_path,
    read_checked_run,
    read_manifest,
    read_track,
    run_path,
    track_path,
    write_run,
)
from skyscout.sim.config.yamlio import InputError

TRACK = {"t_s": np.arange(5) * 0.1, "pos_n_m": np.linspace(0, 1, 5), "xte_m": np.array([0.0, -1.5, np.nan, 2, 3])}


def _rec(index=3, seed=11, **kw) -> dict:
    return {"index": index, "seed": seed, "status": "ok", "passed": True, "metrics": {"xte_max_m": 1.0},
            "failed_checks": [], "runs_hash": "abc", **kw}


def test_a_track_is_a_parquet_file_pyarrow_reads(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    write_run(tmp_path, _rec(), TRACK)
    p = track_path(tmp_path, 3)
    assert p.name == "run_00003.parquet"
    table = pq.read_table(p)
    assert table.column_names == list(TRACK)
    for k, v in TRACK.items():
        np.testing.assert_array_equal(table.column(k).to_numpy(), v)
        np.testing.assert_array_equal(read_track(tmp_path, 3)[k], v)


def test_an_older_folders_npz_track_is_still_read(tmp_path):
    old_track_path(tmp_path, 4).parent.mkdir(parents=True)
    np.savez(old_track_path(tmp_path, 4), **TRACK)
    back = read_track(tmp_path, 4)
    assert set(back) == set(TRACK) and np.array_equal(back["pos_n_m"], TRACK["pos_n_m"])


def test_a_corrupt_track_is_no_track(tmp_path):
    write_run(tmp_path, _rec(), TRACK)
    p = track_path(tmp_path, 3)
    p.write_bytes(p.read_bytes()[:40])
    assert read_track(tmp_path, 3) is None
    assert read_track(tmp_path, 9) is None  # none at all


@pytest.mark.parametrize("text, why", [
    ('{"index": 3, "seed": 11, "sta', "not valid JSON"),
    ("", "not valid JSON"),
    ("[1, 2]", "not a run record"),
    (json.dumps(_rec(seed=12)), "flown with another seed (12, this campaign's is 11)"),
    (json.dumps(_rec(index=4)), "the record of another run (index 4)"),
    (json.dumps(_rec(runs_hash="other")), "another campaign's run (runs_hash differs)"),
    (json.dumps({**_rec(), "passed": "yes"}), "incomplete record (passed missing or of the wrong kind)"),
    ("[" * 100_000, "not valid JSON"),
])
def test_a_run_file_counts_only_when_it_is_this_campaigns(tmp_path, text, why):
    run_path(tmp_path, 3).parent.mkdir(parents=True)
    run_path(tmp_path, 3).write_text(text)
    rec, reason = read_checked_run(tmp_path, 3, 11, "abc")
    assert rec is None and why in reason


def test_a_good_run_file_counts_and_a_missing_one_is_just_missing(tmp_path):
    write_run(tmp_path, _rec(), None)
    assert read_checked_run(tmp_path, 3, 11, "abc") == (_rec(), None)
    old = {k: v for k, v in _rec().items() if k != "runs_hash"}  # written before the hash was stored
    write_run(tmp_path, old, None)
    assert read_checked_run(tmp_path, 3, 11, "abc") == (old, None)
    assert read_checked_run(tmp_path, 5, 11, "abc") == (None, None)


def _manifest(**kw) -> dict:
    return {"format": "skyscout-campaign/1", "n_runs": 2, "master_seed": 1, "run_seeds": [5, 6], "campaign": {},
            "base_scenario": {}, "base_file": "b.yaml", "config_hash": "h", **kw}


@pytest.mark.parametrize("content, pattern", [
    (None, r"{d}: not a campaign folder \(no manifest.json\)"),
    ('{"format": "skyscout-campaign/1", "n_', r"{m}:1: not valid JSON: .*"),
    ("[]", r"{m}:1: not a campaign manifest \(a JSON object\)"),
    (json.dumps(_manifest(format="x")), r"{m}: format: expected skyscout-campaign/1 \(got 'x'\)"),
    (json.dumps({k: v for k, v in _manifest().items() if k != "run_seeds"}), r"{m}: run_seeds: missing or not list.*"),
    (json.dumps(_manifest(n_runs="2")), r"{m}: n_runs: missing or not int .*\(got '2'\)"),
    (json.dumps(_manifest(run_seeds=[5])), r"{m}: run_seeds: expected n_runs \(2\) whole numbers.*"),
    (b"\xff\xfe{}", r"{m}: is not UTF-8 text.*"),
])
def test_a_corrupt_manifest_is_one_line(tmp_path, content, pattern):
    import re

    if isinstance(content, str):
        (tmp_path / "manifest.json").write_text(content)
    elif content is not None:
        (tmp_path / "manifest.json").write_bytes(content)
    with pytest.raises(InputError) as err:
        read_manifest(tmp_path)
    (line,) = [str(p) for p in err.value.problems]
    want = pattern.replace("{d}", re.escape(str(tmp_path))).replace("{m}", re.escape(str(tmp_path / "manifest.json")))
    assert re.fullmatch(want, line), line


def test_a_file_is_not_a_campaign_folder(tmp_path):
    (tmp_path / "f").write_text("x")
    for path, why in ((tmp_path / "f", "is a file, not a campaign folder"), (tmp_path / "no", "no such campaign")):
        with pytest.raises(InputError, match=why):
            read_manifest(path)


def test_the_lock_refuses_a_second_holder_at_once(tmp_path):
    with campaign_lock(tmp_path):
        assert (tmp_path / ".lock").read_text().strip() == str(os.getpid())
        with pytest.raises(InputError) as err:
            with campaign_lock(tmp_path):
                pass
        (p,) = err.value.problems
        assert str(p) == (f"{tmp_path}: another campaign is running in this folder (pid {os.getpid()}): wait for "
                          "it to end, or choose another --out")
    with campaign_lock(tmp_path):  # released at the end of the block
        pass


def test_a_lock_left_by_a_killed_process_does_not_block(tmp_path):
    """GIVEN a process that holds the lock and is killed with SIGKILL THEN the next campaign gets
    the lock (the kernel released it), although the lock file and its pid are still there."""
    code = ("import sys, time; from pathlib import Path; from skyscout.sim.campaign.runs import campaign_lock\n"
            f"with campaign_lock(Path({str(tmp_path)!r})):\n    print('held', flush=True); time.sleep(600)\n")
    holder = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(InputError, match=f"pid {holder.pid}"):
            with campaign_lock(tmp_path):
                pass
    finally:
        os.kill(holder.pid, signal.SIGKILL)
        holder.wait()
    assert Path(tmp_path / ".lock").read_text().strip() == str(holder.pid)
    with campaign_lock(tmp_path):
        pass


# ----- the run writer (a campaign's run files, beside its dispatch loop) -----------------------------
def test_the_run_writer_writes_what_write_run_writes(tmp_path):
    """GIVEN runs put to a RunWriter WHEN it closes THEN each run's JSON, track and log are those
    write_run gives (read back equal), and a run without a log has no log file."""
    from skyscout.sim.campaign.runs import RunWriter, log_path

    with RunWriter(tmp_path / "w") as w:
        for i in range(5):
            w.put(_rec(index=i, seed=i), TRACK, "some output\n" if i == 2 else "")
    for i in range(5):
        write_run(tmp_path / "one", _rec(index=i, seed=i), TRACK, "some output\n" if i == 2 else "")
        assert run_path(tmp_path / "w", i).read_bytes() == run_path(tmp_path / "one", i).read_bytes()
        assert read_checked_run(tmp_path / "w", i, i, "abc")[0] == _rec(index=i, seed=i)
        back = read_track(tmp_path / "w", i)
        assert all(np.array_equal(back[k], v, equal_nan=True) for k, v in TRACK.items())
        assert log_path(tmp_path / "w", i).exists() == (i == 2)


def test_the_run_writer_makes_a_groups_tracks_durable_before_any_of_its_json_exists(tmp_path, monkeypatch):
    """GIVEN a group of runs WHEN the writer writes it THEN it fsyncs the tracks and logs (and
    their folder) while none of the group's JSONs exists, then the JSONs and the folder: a run
    file that survives a power cut has its track."""
    from skyscout.sim.campaign import runs

    calls = []
    real = runs.sync_paths

    def spy(paths):
        calls.append(([Path(p).name for p in paths], sorted(p.name for p in (tmp_path / "runs").glob("*.json"))))
        real(paths)

    monkeypatch.setattr(runs, "sync_paths", spy)
    w = runs.RunWriter(tmp_path)
    with w._cv:  # hold the writer until all three runs are queued: one group
        for i in range(3):
            w._queue.append((_rec(index=i, seed=i), TRACK, "log\n" if i == 1 else ""))
        w._cv.notify()
    w.close()
    assert calls == [(["run_00000.parquet", "run_00001.log", "run_00001.parquet", "run_00002.parquet"], []),
                     (["run_00000.json", "run_00001.json", "run_00002.json"],
                      ["run_00000.json", "run_00001.json", "run_00002.json"])]


def test_a_failed_write_stops_the_writer_and_is_raised_with_the_files_before_it_kept(tmp_path, disk_full_at):
    """GIVEN the disk fills at run 2's JSON WHEN the writer writes runs 0..4 THEN close raises
    that OSError (naming the file), runs 0 and 1 are complete, 2..4 have no run file and no
    temporary file is left; a put after the failure raises it too."""
    disk_full_at("run_00002.json")
    from skyscout.sim.campaign.runs import RunWriter

    w = RunWriter(tmp_path)
    for i in range(5):
        w.put(_rec(index=i, seed=i), TRACK)
    with pytest.raises(OSError, match="No space left") as exc:
        w.flush()
    assert "run_00002" in str(exc.value)
    with pytest.raises(OSError, match="No space left"):
        w.put(_rec(index=5, seed=5), TRACK)
    with pytest.raises(OSError, match="No space left"):
        w.close()
    assert [read_checked_run(tmp_path, i, i, "abc")[0] is not None for i in range(5)] == [True, True, False, False,
                                                                                           False]
    assert not [p for p in (tmp_path / "runs").iterdir() if ".tmp-" in p.name]


def test_read_track_reads_the_columns_asked_for_as_numpys_own_arrays(tmp_path):
    """GIVEN a track WHEN only some columns are asked for THEN exactly those the file has come back,
    equal to the written ones and owning their memory (not views of pyarrow's buffers)."""
    write_run(tmp_path, _rec(), TRACK)
    back = read_track(tmp_path, 3, ("pos_n_m", "xte_m", "alt_m"))
    assert list(back) == ["pos_n_m", "xte_m"]
    assert all(np.array_equal(back[k], TRACK[k], equal_nan=True) and back[k].flags.owndata for k in back)
