"""Write the shipped Foxglove layout of the live view (spinner_lab/data/foxglove_layout.json).

Built with foxglove-sdk's typed layouts, so that a panel or field name the app does not know
fails here instead of in the viewer. Panels: the camera (JPEG) with the tracker's detections;
phi and its one-revolution mean, and the shadow simulation's predicted phi when the run has
one; the folded mean between the in-phase (0) and anti-phase (pi/3) lines, with the order
parameter R of all spinners; Omega 1 and Omega 2; gamma measured vs set; the shaker's state and
the sync mode over time; the set-point parameters. Run after changing a topic or field of the view:

    python tools/write_foxglove_layout.py [OUT]
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from foxglove.layouts import (
    ImageAnnotationSettings,
    ImageConfig,
    ImageModeConfig,
    ImagePanel,
    Layout,
    ParametersPanel,
    PlotConfig,
    PlotPanel,
    PlotSeries,
    SplitContainer,
    SplitItem,
    StateTransitionsConfig,
    StateTransitionsPanel,
    StateTransitionsSeries,
)

OUT = Path(__file__).resolve().parents[1] / "ros2_ws/src/spinner_lab/spinner_lab/data/foxglove_layout.json"


def _plot(title: str, *paths: tuple[str, str], **config) -> PlotPanel:
    return PlotPanel(title=title, config=PlotConfig(
        paths=[PlotSeries(value=v, label=label, enabled=True, timestamp_method="headerStamp") for v, label in paths],
        show_legend=True, **config))


def layout() -> Layout:
    camera = ImagePanel(title="Camera and detections", config=ImageConfig(image_mode=ImageModeConfig(
        image_topic="/camera/view/compressed",
        annotations={"/camera/view/detections": ImageAnnotationSettings(visible=True)})))
    phi = _plot("phi and its one-revolution mean (rad)", ("/sync/state.phi_rad", "phi"),
                ("/sync/state.phi_mean_rad", "one-revolution mean"),
                ("/shadow/error.phi_predicted_rad[0]", "shadow's prediction (the earliest covering the frame)"))
    folded = _plot("folded mean phase (rad): 0 in-phase, pi/3 anti-phase; order parameter R (0..1)",
                   ("/sync/state.phi_mean_folded_rad", "folded mean"),
                   ("/sync/state.order_parameter", "order parameter R, all spinners"),
                   min_y_value=0.0, max_y_value=math.pi / 3)
    speeds = _plot("Omega 1 and Omega 2 (rad/s)", ("/spinners/state.spinners[0].omega_rad_s", "Omega 1"),
                   ("/spinners/state.spinners[1].omega_rad_s", "Omega 2"))
    gamma = _plot("gamma measured vs set (g)", ("/shaker/state.gamma_meas_g", "measured"),
                  ("/shaker/state.gamma_set_g", "set (ramp)"), ("/shaker/state.gamma_target_g", "target"))
    states = StateTransitionsPanel(title="shaker state and sync mode", config=StateTransitionsConfig(paths=[
        StateTransitionsSeries(value="/shaker/state.state", label="shaker state (0 idle, 1 ramping, 2 holding, "
                               "3 stopping, 4 fault)", timestamp_method="headerStamp"),
        StateTransitionsSeries(value="/sync/state.mode_name", label="sync mode", timestamp_method="headerStamp")]))
    left = SplitContainer(direction="column", items=[SplitItem(content=camera, proportion=2),
                                                     SplitItem(content=states), SplitItem(content=ParametersPanel())])
    right = SplitContainer(direction="column", items=[SplitItem(content=p) for p in (phi, folded, speeds, gamma)])
    return Layout(content=SplitContainer(direction="row", items=[SplitItem(content=left), SplitItem(content=right)]))


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else OUT
    out.write_text(json.dumps(json.loads(layout().to_json()), indent=2) + "\n")
    print(out)


if __name__ == "__main__":
    main()
