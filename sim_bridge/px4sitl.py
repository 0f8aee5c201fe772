"""A PX4 SITL process for ``vtol-sim hil``: a private ROMFS with the vehicle's airframe, started and stopped.

PX4 SITL is not part of this project: point :class:`Px4Sitl` at a ``px4`` binary and its ROMFS
``etc/`` directory (``PX4_SITL_BIN``, ``PX4_SITL_ETC``; ``build/px4_sitl_default/bin/px4`` and
``build/px4_sitl_default/etc`` of a PX4 v1.14/v1.15 build). The ROMFS is copied into a working
directory, the airframe of :func:`~sim_bridge.hil.px4_airframe` is written into its
``init.d-posix/airframes/`` and selected with ``PX4_SYS_AUTOSTART``, so the build itself is never
touched. ``px4 -d -i N -w WORK ETC`` then boots that airframe, whose simulator module connects
to ``vtol-sim hil`` on TCP 4560+N.

PX4 blocked in lockstep (no HIL_SENSOR coming) does not always exit on SIGTERM: :meth:`Px4Sitl.stop`
sends SIGTERM, waits, then SIGKILL.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
from pathlib import Path

from .hil.airframe import AIRFRAME_ID

__all__ = ["Px4Sitl", "px4_from_env", "ENV_BIN", "ENV_ETC"]

ENV_BIN = "PX4_SITL_BIN"
ENV_ETC = "PX4_SITL_ETC"


def px4_from_env() -> tuple[Path, Path] | None:
    """``(binary, etc)`` from ``PX4_SITL_BIN`` / ``PX4_SITL_ETC`` (etc defaults to ``BIN/../../etc``), or None."""
    b = os.environ.get(ENV_BIN)
    if not b:
        return None
    binary = Path(b)
    etc = Path(os.environ.get(ENV_ETC) or binary.resolve().parent.parent / "etc")
    return binary, etc


class Px4Sitl:
    """One PX4 SITL instance flying ``airframe`` (the text of an airframe file) from ``workdir``."""

    def __init__(
        self,
        binary,
        etc,
        workdir,
        airframe: str,
        instance: int = 0,
        name: str = "vtol",
        airframe_id: int = AIRFRAME_ID,
        env: dict | None = None,
    ):
        self.binary = Path(binary).resolve()
        self.etc_src = Path(etc).resolve()
        if not self.binary.is_file() or not os.access(self.binary, os.X_OK):
            raise FileNotFoundError(f"{ENV_BIN}: {self.binary} is not an executable PX4 binary")
        if not (self.etc_src / "init.d-posix" / "rcS").is_file():
            raise FileNotFoundError(f"{ENV_ETC}: {self.etc_src} is not PX4's ROMFS etc/ (no init.d-posix/rcS)")
        self.workdir = Path(workdir).resolve()
        self.instance = instance
        self.airframe, self.airframe_id, self.name = airframe, airframe_id, name
        self.env = dict(env or {})
        self.proc: subprocess.Popen | None = None
        self.log_path = self.workdir / f"px4-{instance}.log"

    def prepare(self) -> Path:
        """The private ROMFS with the airframe; returns its ``etc``."""
        etc = self.workdir / "etc"
        if etc.exists():
            shutil.rmtree(etc)
        shutil.copytree(self.etc_src, etc, symlinks=True)
        frames = etc / "init.d-posix" / "airframes"
        clash = sorted(p.name for p in frames.glob(f"{self.airframe_id}_*"))
        if clash:
            raise FileExistsError(f"airframe id {self.airframe_id} is taken in {self.etc_src}: {clash}")
        f = frames / f"{self.airframe_id}_{self.name}"
        f.write_text(self.airframe)
        f.chmod(0o755)
        (self.workdir / "work").mkdir(parents=True, exist_ok=True)
        return etc

    def start(self) -> subprocess.Popen:
        etc = self.prepare()
        env = dict(os.environ)
        env.update({"PX4_SYS_AUTOSTART": str(self.airframe_id), "HEADLESS": "1"})
        env.pop("PX4_SIMULATOR", None)
        env.pop("PX4_SIM_MODEL", None)
        env.update(self.env)
        self._log = open(self.log_path, "w")
        self.proc = subprocess.Popen(
            [str(self.binary), "-d", "-i", str(self.instance), "-w", str(self.workdir / "work"), str(etc)],
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,  # its own process group: stopped together with its shell children
        )
        return self.proc

    @property
    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, grace: float = 3.0) -> int | None:
        """SIGTERM, then SIGKILL after ``grace`` seconds; returns the exit code."""
        p = self.proc
        if p is None:
            return None
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
            try:
                p.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                p.wait()
        self._log.close()
        return p.returncode

    def kill(self) -> None:
        """Die now (SIGKILL): what a crash looks like to the simulator."""
        if self.proc is not None and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()

    def log_text(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""
