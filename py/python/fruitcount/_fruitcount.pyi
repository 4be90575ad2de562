"""Type stubs of the compiled module ``fruitcount._fruitcount``."""

import os
from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

FruitName = Literal["tomato", "pepper", "eggplant"]
Params = dict[str, Any] | str | os.PathLike[str] | None

__version__: str

class Detection:
    """One detected fruit."""

    @property
    def species(self) -> FruitName: ...
    @property
    def center_px(self) -> tuple[float, float]:
        """Pixel centroid (u, v), image index coordinates."""
    @property
    def area_px(self) -> int: ...
    @property
    def bbox(self) -> tuple[int, int, int, int]:
        """(x0, y0, x1, y1), half-open."""
    @property
    def depth_m(self) -> float | None:
        """Median depth of the fruit's pixels with a return, metres."""
    @property
    def position_m(self) -> tuple[float, float, float] | None:
        """The centroid back-projected at the median depth, in the camera's optical frame
        (x right, y down, z forward), metres."""

class FrameResult:
    """The fruit counted in one frame."""

    @property
    def counts(self) -> dict[str, int]:
        """Fruit per species (only the species counted)."""
    @property
    def fruits(self) -> list[Detection]: ...
    @property
    def total(self) -> int: ...
    @property
    def plane_depth_m(self) -> float | None:
        """Depth of the nearest plant plane, or None when the frame shows no plant within
        ``plane_max_depth_m``."""

def count_fruits(
    rgb: npt.NDArray[np.uint8],
    depth: npt.NDArray[np.float32] | npt.NDArray[np.float64] | npt.NDArray[np.uint16],
    *,
    fruit: FruitName | str | None = None,
    params: Params = None,
    bgr: bool = False,
) -> FrameResult:
    """Count the fruit of the plant bed nearest to the camera in one RGB-D frame.

    Args:
        rgb: ``(H, W, 3) uint8``, C- or non-contiguous; red, green, blue (``bgr=True`` for
            OpenCV's channel order).
        depth: ``(H, W)`` depth along the optical axis: float32/float64 metres with NaN (or
            0) for no return, or uint16 millimetres with 0 for no return (ROS ``16UC1``).
        fruit: count only this species (case-insensitive); None counts all three.
        params: detector parameters: a dict of fields to override (see ``default_params()``;
            nested ranges merge field by field), or the path of a TOML file like
            ``data/detector.toml``.
        bgr: the colour channels are blue, green, red.

    The GIL is released while the detector runs.

    Raises:
        TypeError: an argument of the wrong type or dtype.
        ValueError: wrong shapes, sizes that differ, an empty image, an unknown fruit or an
            invalid parameter.
    """

def count_fruits_batch(
    rgbs: Sequence[npt.NDArray[np.uint8]],
    depths: Sequence[npt.NDArray[Any]],
    *,
    fruit: FruitName | str | None = None,
    params: Params = None,
    bgr: bool = False,
) -> list[FrameResult]:
    """``count_fruits`` over many frames, spread over all cores (GIL released); results in
    input order. Errors name the frame's index."""

def default_params() -> dict[str, Any]:
    """The detector's default parameters (the fields of ``data/detector.toml``)."""

class RenderedView:
    """A frame of the project's simulator of the ICUAS 2024 greenhouse."""

    @property
    def rgb(self) -> npt.NDArray[np.uint8]:
        """(480, 640, 3) uint8."""
    @property
    def depth(self) -> npt.NDArray[np.float32]:
        """(480, 640) float32 metres, NaN = no return."""
    @property
    def truth(self) -> dict[str, Any]:
        """Every visible fruit and the pixel count of each kind of surface."""
    @property
    def bed_counts(self) -> dict[str, int]:
        """Visible fruit of the viewed bed, per species."""
    @property
    def pose(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """The UAV body pose: ((x, y, z) metres, (roll, pitch, yaw) radians, ZYX), in the
        world frame (ENU); the camera is mounted as ``fruitcount replay`` assumes by default."""

def render_bed(
    bed: int,
    side: Literal["west", "east"] | str,
    *,
    scenario: str | None = None,
    seed: int | None = None,
    procedural: bool = False,
    standoff_m: float = 3.0,
    height_m: float = 0.7,
    noise_seed: int = 0,
    noise: bool = True,
    propellers: bool = True,
) -> RenderedView:
    """Render the view of one side of a bed (1..27) from the west or east aisle, in a built-in
    scenario (``scenarios()``), a scenario file, or a seeded random configuration."""

def scenarios() -> list[str]:
    """The built-in scenarios: eval_1 … eval_6 and default."""

def solve_tsp(
    costs: npt.ArrayLike, *, seed: int = 0x5EED, exact_max: int = 15
) -> tuple[list[int], float]:
    """The planner's closed tour from node 0 through every node of a square cost matrix:
    Held–Karp up to ``exact_max`` nodes besides node 0, else the seeded iterated 2-opt/Or-opt
    local search. Returns the visiting order (starting with 0) and the tour's cost."""

def parametrize_path(
    waypoints: npt.ArrayLike,
    velocity: Sequence[float],
    acceleration: Sequence[float],
    *,
    sample_hz: float = 1000.0,
) -> dict[str, Any]:
    """TOPP-RA on the natural cubic spline through ``waypoints`` (N, D) under per-coordinate
    limits, from rest to rest. Returns ``duration_s``, ``compute_s`` (the parametrisation
    alone), ``knots`` (the spline's chord-length parameters) and the ``velocity`` and
    ``acceleration`` of every coordinate sampled at ``sample_hz``."""

def plan_mission(plant: str, beds: Sequence[int]) -> dict[str, Any]:
    """Plans a mission in the ICUAS greenhouse: the report of ``fruitcount plan --json``
    (order, length_m, duration_s, viewpoints, waypoints, trajectory) plus ``costs``, the tour's
    cost matrix in seconds (node 0 the start, then the viewpoints in bed order)."""

class MissionResult:
    """A mission flown in the project's simulator: the referee's figures, the count and the
    score (what ``fruitcount mission --json`` prints), and the flight at 50 Hz."""

    @property
    def plant(self) -> str:
        """The species counted, capitalised (``"Tomato"``)."""
    @property
    def beds(self) -> list[int]:
        """The beds, ascending."""
    @property
    def world(self) -> str:
        """The world flown in (``"scenario eval_4"``, ``"random seed 3"``)."""
    @property
    def count(self) -> int:
        """Fruit counted (both sides of every bed fused)."""
    @property
    def truth(self) -> int:
        """True fruit of the species on the beds."""
    @property
    def per_bed(self) -> list[dict[str, int]]:
        """Per bed: ``bed``, ``count``, ``truth``, ``west``, ``east``, ``merged``."""
    @property
    def time_s(self) -> float:
        """Mission time, from the start to the return within 0.2 m after the report."""
    @property
    def distance_m(self) -> float:
        """3-D path length flown (the simulated pose, not the plan)."""
    @property
    def collisions(self) -> int:
        """Collision events (new contacts with trays, posts, pipes; leaving the arena)."""
    @property
    def void(self) -> str | None:
        """Why the run is void (over a shelf unit, crashed, time limit), or None."""
    @property
    def points(self) -> dict[str, float]:
        """The score terms ``fruit``, ``time``, ``distance``, ``collision`` and ``total``."""
    @property
    def trace(self) -> npt.NDArray[np.float64]:
        """The flight at 50 Hz, (N, 14): see ``trace_columns``."""
    @property
    def trace_columns(self) -> list[str]:
        """``t_s``, position, roll/pitch/yaw, velocity, the tracked reference position and yaw."""
    def to_dict(self) -> dict[str, Any]:
        """The whole report (with ``collision_events``, ``flight`` and ``frames``)."""

def run_mission(
    mission: str,
    *,
    seed: int = 0,
    scenario: str | None = None,
    procedural: bool = False,
    wind_n: float = 0.0,
    odometry_noise_m: float = 0.0,
    strategy: Literal["default", "paper"] | str = "default",
    record: str | os.PathLike[str] | None = None,
) -> MissionResult:
    """Flies a whole mission (``"Tomato 2 3 8"``) in the simulator: plan, fly (rapier, the
    cascaded controller), take frames at the actual pose, count, fuse both sides, return,
    score. The plants are a seeded random configuration unless ``scenario`` (a built-in name or
    a file) is given; ``wind_n`` and ``odometry_noise_m`` add seeded disturbances;
    ``strategy="paper"`` stops and hovers at each viewpoint, as ``evaluate`` does. ``record``
    writes the mission as a ROS 2 bag (MCAP; see ``replay``). The GIL is released. Malformed
    missions and unknown scenarios raise ``ValueError``, an unwritable ``record`` ``OSError``."""

def evaluate(
    n: int, *, seed: int = 0, strategy: Literal["default", "paper"] | str = "default", jobs: int | None = None
) -> dict[str, Any]:
    """Flies missions 0..n of the paper's scheduler for ``seed`` (random species, 1..27
    random beds, a random plant configuration each) in parallel on ``jobs`` threads (default
    all cores), with the GIL released. Returns ``{"summary": ..., "records": [...]}``: the
    summary has ``missions``, ``mean`` (``fruit``, ``time``, ``distance``, ``collision``,
    ``total``), ``missing_beds``, ``with_collisions``, ``counting_errors``, ``voided`` (each
    ``missions`` and ``share``) and the mean time, distance and bed count; the records are
    the lines ``fruitcount eval --out`` writes, by index."""

def replay(
    path: str | os.PathLike[str],
    *,
    rgb_topic: str | None = None,
    depth_topic: str | None = None,
    odom_topic: str | None = None,
    fruit: Literal["tomato", "pepper", "eggplant"] | str | None = None,
    pair_tolerance_s: float = 0.02,
    partial_ok: bool = False,
    sheet: str | os.PathLike[str] | None = None,
) -> dict[str, Any]:
    """Counts fruit in a ROS 2 recording (MCAP with CDR messages), as ``fruitcount replay``:
    ``sensor_msgs/msg/Image`` colour (rgb8, bgr8, rgba8, bgra8) and depth (32FC1 metres,
    16UC1 millimetres), or ``sensor_msgs/msg/CompressedImage`` (JPEG/PNG colour,
    ``compressedDepth`` depth), paired by stamp (mutual nearest) within ``pair_tolerance_s``; the topics default to the
    first of each kind. Every pair is counted (``fruit``, default: the species of the
    recording's ``/red/plants_beds``, else all). With ``nav_msgs/msg/Odometry`` (default
    ``/red/odometry``) each frame's fruit are located in the greenhouse (the camera mount from
    ``/tf_static``, else the ICUAS airframe's; the intrinsics from ``camera_info``) and views of
    one fruit merged: ``count`` and ``per_bed``. Returns the report as a dict (``frames``,
    ``count``, ``per_bed``, ``recorded_count``, ``stopped``, ...). A missing file raises
    ``FileNotFoundError``; a file that is not MCAP, a topic that does not exist, an unsupported
    encoding or colour without depth raise ``ValueError``; so does a damaged file, unless
    ``partial_ok`` returns what was read with ``stopped`` saying where it ended. ``sheet``
    writes a PNG of the frames (up to about 48) with their detections boxed. The GIL is
    released."""
