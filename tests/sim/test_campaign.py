"""Campaign files, their refusals, the table on disk and a small campaign on a LocalCluster."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from offboard_vtol.config import ConfigError, load_scenario
from offboard_vtol.logs.record import summarize
from sim_bridge.campaign.report import write_report
from sim_bridge.campaign.run import run_campaign
from sim_bridge.campaign.spec import apply, load_campaign
from sim_bridge.campaign.work import fly_chunk
from sim_bridge.runner import run_scenario
from tests.conftest import CONFIGS

SCEN = CONFIGS / "scenarios" / "paper_sim_b.yaml"


def campaign_file(tmp_path, parameters, name="c", **extra):
    doc = {"name": name, "scenario": str(SCEN), "duration": 2.0, "settle_s": 0.5, "runs": 4, "seed": 3, "chunk": 2}
    doc.update(extra)
    doc["parameters"] = parameters
    p = tmp_path / f"{name}.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def test_the_shipped_campaigns_load():
    for f in sorted((CONFIGS / "campaigns").glob("*.yaml")):
        c = load_campaign(f)
        assert c.total >= 100 and c.parameters, f


def test_grids_multiply_and_draws_are_seeded(tmp_path):
    p = campaign_file(
        tmp_path,
        {
            "vehicle.rotors.tilt_deg": {"grid": [15, 20]},
            "trajectory.omega_2": {"linspace": [1.0, 1.2, 3]},
            "sim.mismatch.mass_scale": {"uniform": [0.9, 1.1]},
            "sim.mismatch.rotor_tau_scale": {"log_uniform": [0.5, 2.0]},
            "sim.mismatch.wind[1]": {"normal": [0.0, 1.0], "clip": [-0.5, 0.5]},
        },
        runs=5,
    )
    c = load_campaign(p)
    t = c.table()
    assert c.total == len(t) == 2 * 3 * 5
    assert [r["run"] for r in t] == list(range(30))
    assert sorted({r["vehicle.rotors.tilt_deg"] for r in t}) == [15.0, 20.0]
    assert sorted({round(r["trajectory.omega_2"], 6) for r in t}) == [1.0, 1.1, 1.2]
    m = np.array([r["sim.mismatch.mass_scale"] for r in t])
    assert m.min() >= 0.9 and m.max() <= 1.1
    w = np.array([r["sim.mismatch.wind[1]"] for r in t])
    assert w.min() >= -0.5 and w.max() <= 0.5
    assert t == load_campaign(p).table()  # the same file, the same runs
    sc, st = c.scenario(t[7])
    assert abs(math.degrees(sc.vehicle.rotors.tilt[0])) == pytest.approx(t[7]["vehicle.rotors.tilt_deg"])
    assert st.mismatch.wind[1] == pytest.approx(t[7]["sim.mismatch.wind[1]"]) and st.seed == t[7]["seed"]


@pytest.mark.parametrize(
    "params, key, words",
    [
        ({"vehicle.masss": {"uniform": [0.9, 1.1]}}, "parameters.vehicle.masss", "has no key 'masss'"),
        ({"trajectory.omega_2.x": {"uniform": [1, 2]}}, "parameters.trajectory.omega_2.x", "not under a mapping"),
        ({"sim.mismatch.mass_scale": {"uniform": [1.1, 1.1]}}, "uniform", "empty range"),
        ({"sim.mismatch.mass_scale": {"grid": []}}, "grid", "empty range"),
        ({"sim.mismatch.mass_scale": {"uniform": [0.9, 1.1], "grid": [1]}}, "sim.mismatch.mass_scale", "exactly one"),
        ({"sim.mismatch.mass_scale": {"normal": [1.0, 0.0]}}, "normal", "std > 0"),
        ({"controller.ell": {"uniform": [1.5, 2.5]}}, "parameters.controller.ell", "ell"),
        ({"controller.lambda_2": {"uniform": [2.0, 12.0]}}, "parameters.controller.lambda_2", "Prop 2"),
        ({"sim.mismatch.mass_scale": {"uniform": [-0.5, 1.1]}}, "parameters.sim.mismatch.mass_scale", "> 0"),
        ({"sim.mismatch.wind[3]": {"uniform": [0, 1]}}, "parameters.sim.mismatch.wind[3]", "no element 3"),
    ],
)
def test_bad_campaigns_are_refused_before_any_run_with_file_key_and_value(tmp_path, params, key, words):
    p = campaign_file(tmp_path, params)
    with pytest.raises(ConfigError) as e:
        load_campaign(p)
    assert e.value.file == str(p) and key in e.value.key and words in str(e.value), str(e.value)


def test_other_refusals(tmp_path):
    with pytest.raises(ConfigError, match="unknown metric"):
        load_campaign(campaign_file(tmp_path, {"sim.seed": {"grid": [1]}}, **{"pass": {"max_err": 1.0}}))
    with pytest.raises(ConfigError, match="an empty campaign"):
        load_campaign(campaign_file(tmp_path, {}))
    with pytest.raises(ConfigError, match="settle_s"):
        load_campaign(campaign_file(tmp_path, {"sim.seed": {"grid": [1]}}, settle_s=5.0))
    with pytest.raises(ConfigError, match="the base scenario does not load"):
        load_campaign(campaign_file(tmp_path, {"sim.seed": {"grid": [1]}}, scenario="nope.yaml"))
    cli = subprocess.run(
        [
            sys.executable,
            "-m",
            "sim_bridge.cli",
            "campaign",
            str(campaign_file(tmp_path, {"vehicle.masss": {"grid": [1]}})),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert cli.returncode == 2 and "parameters.vehicle.masss" in cli.stderr and "Traceback" not in cli.stderr


def test_apply_sets_nested_and_indexed_keys():
    doc = {"vehicle": {"rotors": {"count": 6}}, "sim": {}}
    apply(doc, "vehicle.rotors.count", 4)
    apply(doc, "sim.mismatch.com_offset[2]", 0.01)
    apply(doc, "sim.mismatch.noise.rate", 0.1)
    assert doc == {
        "vehicle": {"rotors": {"count": 4}},
        "sim": {"mismatch": {"com_offset": [0.0, 0.0, 0.01], "noise": {"rate": 0.1}}},
    }


def test_a_run_that_diverges_is_a_row_and_a_refused_run_too(tmp_path):
    c = load_campaign(campaign_file(tmp_path, {"sim.mismatch.rotor_tau_scale": {"grid": [1.0, 20.0]}}, duration=5.0))
    rows = fly_chunk(c, c.table()[:: c.runs])
    assert [r["status"] for r in rows] == ["completed", "diverged"]
    assert "attitude past 90 deg" in rows[1]["reason"] and rows[1]["max_ex_m"] is not None
    bad = dict(c.table()[0], **{"sim.mismatch.rotor_tau_scale": -1.0})
    (r,) = fly_chunk(c, [bad])
    assert r["status"] == "refused" and "rotor_tau_scale" in r["reason"] and r["passed"] is False


def test_a_row_is_what_vtol_sim_run_gives_for_its_replay_file(tmp_path):
    """The replay file of a run flies, in the single-run path, to the campaign row's numbers."""
    p = campaign_file(
        tmp_path,
        {"sim.mismatch.mass_scale": {"uniform": [0.9, 1.1]}, "sim.mismatch.noise.rate": {"uniform": [0.0, 0.01]}},
        runs=2,
        duration=6.0,
        settle_s=5.0,
    )
    c = load_campaign(p)
    res = run_campaign(c, tmp_path / "out", workers=1, progress=False)
    rows = res.table.to_pylist()
    s, written = write_report(c, tmp_path / "out", rows, res, figures=False)
    replay = [w for w in written if w.suffix == ".yaml"][0]
    row = next(r for r in rows if replay.name == f"run-{r['run']:07d}.yaml")
    sc = load_scenario(replay)
    mine = summarize(sc, run_scenario(sc))
    assert mine["max_ex_after_5s_m"] == pytest.approx(row["max_ex_m"], rel=1e-9)
    assert mine["max_theta_c_deg"] == pytest.approx(row["max_theta_c_deg"], rel=1e-12)
    assert s["worst"][0]["replay"].startswith("vtol-sim run ")


def test_local_cluster_campaign_resume_and_refusals_of_the_folder(tmp_path):
    """GIVEN a 12-run campaign WHEN it is stopped (Ctrl-C) after its first chunk THEN runs.parquet holds
    the finished runs; --resume flies only the rest and the table equals an uninterrupted one."""
    p = campaign_file(tmp_path, {"sim.mismatch.mass_scale": {"uniform": [0.9, 1.1]}}, runs=12, duration=1.0)
    c = load_campaign(p)
    out = tmp_path / "out"

    def stop(_n):
        raise KeyboardInterrupt

    r1 = run_campaign(c, out, workers=2, progress=False, on_part=stop)
    assert r1.status == "interrupted" and 2 <= r1.table.num_rows < 12
    assert pq.read_table(out / "runs.parquet").num_rows == r1.table.num_rows
    with pytest.raises(FileExistsError, match="--resume"):
        run_campaign(c, out, workers=1, progress=False)
    r2 = run_campaign(c, out, workers=2, progress=False, resume=True)
    assert r2.status == "completed" and r2.skipped == r1.table.num_rows and r2.flown == 12 - r2.skipped
    t = pq.read_table(out / "runs.parquet").to_pylist()
    assert [r["run"] for r in t] == list(range(12))
    ref = fly_chunk(c, c.table())
    drop = lambda rows: [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]
    assert drop(t) == drop(ref)
    other = load_campaign(campaign_file(tmp_path, {"sim.mismatch.mass_scale": {"uniform": [0.8, 1.1]}}, runs=12))
    with pytest.raises(FileExistsError, match="another campaign"):
        run_campaign(other, out, workers=1, progress=False, resume=True)
    assert json.loads((out / "campaign.json").read_text())["name"] == "c"


def _exc_info_from(filename: str, name: str, body: str):
    ns: dict = {}
    exec(compile(f"def {name}():\n    {body}\n", filename, "exec"), ns)
    try:
        ns[name]()
    except Exception:
        return sys.exc_info()
    raise AssertionError("no exception")


def test_the_interrupted_sync_filter_drops_only_distributeds_cancel_traceback():
    """Ctrl-C inside distributed's sync() leaves a callback failing in its own cancel (NameError),
    which tornado logs: that record is dropped; a NameError elsewhere, or another error there, is not."""
    import logging

    from sim_bridge.campaign.run import InterruptedSyncFilter

    f = InterruptedSyncFilter()

    def record(exc_info):
        return logging.LogRecord("tornado.application", logging.ERROR, "x", 1, "callback", None, exc_info)

    site = "/venv/lib/python3.11/site-packages/distributed/utils.py"
    assert not f.filter(record(_exc_info_from(site, "cancel", "future")))
    assert f.filter(record(_exc_info_from(site, "cancel", "1 / 0")))  # another error in cancel
    assert f.filter(record(_exc_info_from("/app/ours.py", "cancel", "future")))  # not distributed's
    assert f.filter(record(_exc_info_from(site, "other", "future")))
    assert f.filter(record(None))
