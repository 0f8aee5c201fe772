"""A wheel built from the repository, installed in a fresh venv outside the checkout, runs
`vtol-check`, `vtol-sim run`, `vtol-sim serve` and `offboard-vtol fly` on its packaged example
configs (the dependencies come from the project's venv, added to the fresh one's path; the
project itself only from the wheel)."""

import os
import re
import site
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.sitl

ROOT = Path(__file__).resolve().parents[2]


def run(cmd, cwd, timeout=600, **kw):
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, **kw)


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    work = tmp_path_factory.mktemp("wheel")
    r = run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-w", str(work / "dist"),
             str(ROOT)], cwd=work)  # fmt: skip
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    wheel = next((work / "dist").glob("offboard_vtol-*.whl"))
    venv = work / "venv"
    assert run([sys.executable, "-m", "venv", str(venv)], cwd=work).returncode == 0
    py = venv / "bin" / "python"
    r = run([str(py), "-m", "pip", "install", "--no-deps", "--no-index", str(wheel)], cwd=work)
    assert r.returncode == 0, r.stderr[-2000:]
    # the dependencies (numpy, numba, pymavlink, ...) from the project's venv, after the wheel's own
    # site-packages, as plain path entries (its editable-install hooks are not processed from there)
    own = run([str(py), "-c", "import site; print(site.getsitepackages()[0])"], cwd=work).stdout.strip()
    Path(own, "zz_project_deps.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    return work, venv


def test_the_installed_wheel_runs_outside_the_checkout(fresh):
    work, venv = fresh
    bin_ = venv / "bin"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    where = run([str(bin_ / "python"), "-c", "import offboard_vtol, sim_bridge; print(offboard_vtol.__file__)"],
                cwd=work, env=env)  # fmt: skip
    assert str(venv) in where.stdout and str(ROOT) not in where.stdout, where.stdout + where.stderr
    cfg = run([str(bin_ / "python"), "-c", "from offboard_vtol.config import DATA; print(DATA)"], cwd=work, env=env)
    data = Path(cfg.stdout.strip())
    scen = data / "scenarios" / "paper_sim_b.yaml"
    assert scen.is_file() and str(venv) in str(data)
    r = run([str(bin_ / "vtol-check"), str(scen)], cwd=work, env=env)
    assert r.returncode == 0 and "paper_sim_b" in r.stdout, r.stdout + r.stderr
    r = run([str(bin_ / "vtol-sim"), "run", str(scen), "-o", str(work / "run"), "--duration", "2", "--no-progress",
             "--no-figures"], cwd=work, env=env)  # fmt: skip
    assert r.returncode == 0 and (work / "run" / "summary.json").is_file(), r.stdout + r.stderr
    sim = subprocess.Popen(
        [str(bin_ / "vtol-sim"), "serve", "--vehicle", str(data / "vehicles" / "hexa_tilt20.yaml"), "--instance", "37",
         "--lockstep", "--speed-factor", "4"],
        cwd=work, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
    )  # fmt: skip
    try:
        line = sim.stdout.readline()
        port = int(re.search(r"API udp \S+ -> 127\.0\.0\.1:(\d+)", line).group(1))
        r = run([str(bin_ / "offboard-vtol"), "fly", str(scen), "--connect", f"udpin:127.0.0.1:{port}", "--duration",
                 "3", "--log-dir", str(work / "flight"), "--no-figures"], cwd=work, env=env)  # fmt: skip
    finally:
        sim.send_signal(2)
        sim.wait(timeout=30)
    assert r.returncode == 0, r.stdout[-3000:]
    assert (work / "flight" / "summary.json").is_file() and (work / "flight" / "flight.tlog").is_file()
