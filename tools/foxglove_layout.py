"""Write ``docs/foxglove-layout.json``: a Foxglove layout for the project's topics (live or from an MCAP).

A 3D panel following base_link (the vehicle's pose, the reference pose and path, the force arrow),
plots of the position error, the cone angles and the planner's rates from ``/control/internals``,
and a raw view of the internals. Built with foxglove-sdk's layout classes, so it stays valid for
the app; ``tests/logs/test_live.py`` checks the committed file is what this writes.

    .venv/bin/python tools/foxglove_layout.py [--out docs/foxglove-layout.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def layout_json() -> str:
    import foxglove.layouts as fl

    def series(path: str, label: str) -> fl.PlotSeries:
        return fl.PlotSeries(value=path, label=label, enabled=True)

    three_d = fl.ThreeDeePanel(
        title="vehicle, reference and force (world ENU)",
        config=fl.ThreeDeeConfig(
            follow_tf="base_link",
            topics={
                "/vehicle/pose": fl.BaseRendererPoseTopicSettings(visible=True),
                "/reference/pose": fl.BaseRendererPoseTopicSettings(visible=True),
                "/reference/path": fl.BaseRendererPosesTopicSettings(visible=True),
                "/control/force": fl.BaseRendererSceneUpdateTopicSettings(visible=True),
            },
        ),
    )
    error = fl.PlotPanel(
        title="position error e_x [m]",
        config=fl.PlotConfig(
            paths=[series(f"/control/internals.e_x[{i}]", f"e_x {a}") for i, a in enumerate("xyz")], show_legend=True
        ),
    )
    cone = fl.PlotPanel(
        title="theta_c, theta_n [rad]",
        config=fl.PlotConfig(
            paths=[series("/control/internals.theta_c", "theta_c"), series("/control/internals.theta_n", "theta_n")],
            show_legend=True,
        ),
    )
    rates = fl.PlotPanel(
        title="planner rates omega_p [rad/s]",
        config=fl.PlotConfig(
            paths=[series(f"/control/internals.omega_p[{i}]", f"omega_p {a}") for i, a in enumerate("xyz")],
            show_legend=True,
        ),
    )
    raw = fl.RawMessagesPanel(title="internals", config=fl.RawMessagesConfig(topic_path="/control/internals"))
    plots = fl.SplitContainer(
        direction="column",
        items=[fl.SplitItem(content=error), fl.SplitItem(content=cone), fl.SplitItem(content=rates)],
    )
    right = fl.SplitContainer(direction="column", items=[fl.SplitItem(proportion=3, content=plots),
                                                         fl.SplitItem(proportion=1, content=raw)])  # fmt: skip
    layout = fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[fl.SplitItem(proportion=3, content=three_d), fl.SplitItem(proportion=2, content=right)],
        )
    )
    return json.dumps(json.loads(layout.to_json()), indent=2, sort_keys=True) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "foxglove-layout.json"))
    a = ap.parse_args()
    Path(a.out).write_text(layout_json())
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
