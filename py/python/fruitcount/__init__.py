"""fruitcount: count fruit on greenhouse plant beds in RGB-D frames.

The detector of Szolc et al. (ICUAS 2024: HSV thresholds, the nearest plant plane by depth,
morphology, connected components and a distance-transform split of touching fruit), written in
Rust on its own image kernels. Typical use::

    import fruitcount
    result = fruitcount.count_fruits(rgb, depth)      # rgb (H, W, 3) uint8, depth (H, W) metres
    result.counts                                     # {'tomato': 3, 'pepper': 0, 'eggplant': 0}

The project's simulator of the competition greenhouse (``render_bed``), its planner
(``plan_mission``, ``solve_tsp``, ``parametrize_path``) and whole simulated missions
(``run_mission("Tomato 2 3 8", record="m.mcap")``) are reachable too, and ``replay`` counts
fruit in ROS 2 recordings (MCAP), and ``Node`` counts live as a ROS 2 node; ``Sim`` serves the simulated greenhouse over ROS 2 and
``Stack`` flies the project's strategy in it. ``calibrate`` learns the detector's colours and sizes
from a folder of labelled photos (COCO boxes). ``evaluate`` and ``sweep`` run missions at scale, in this process
or on any ``concurrent.futures.Executor`` or Dask cluster (``python -m fruitcount sweep``).
"""

from ._fruitcount import (
    Detection,
    FrameResult,
    MissionResult,
    Node,
    RenderedView,
    ResultsLog,
    Sim,
    Stack,
    __version__,
    calibrate,
    check_settings,
    count_fruits,
    count_fruits_batch,
    default_params,
    fly_scheduled,
    parametrize_path,
    plan_mission,
    render_bed,
    replay,
    run_mission,
    scenarios,
    simd_path,
    solve_tsp,
    summarize_lines,
)
from ._scale import evaluate, sweep

__all__ = [
    "Detection",
    "FrameResult",
    "MissionResult",
    "Node",
    "RenderedView",
    "ResultsLog",
    "Sim",
    "Stack",
    "__version__",
    "calibrate",
    "check_settings",
    "count_fruits",
    "count_fruits_batch",
    "default_params",
    "evaluate",
    "fly_scheduled",
    "parametrize_path",
    "plan_mission",
    "render_bed",
    "replay",
    "run_mission",
    "scenarios",
    "simd_path",
    "solve_tsp",
    "summarize_lines",
    "sweep",
]
