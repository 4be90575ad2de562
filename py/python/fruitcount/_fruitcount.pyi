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
    """One detected fruit: its species, where it is in the image, and where in front of the
    camera."""

    @property
    def species(self) -> FruitName:
        """``"tomato"``, ``"pepper"`` or ``"eggplant"``."""
    @property
    def center_px(self) -> tuple[float, float]:
        """Pixel centroid (u, v), image index coordinates."""
    @property
    def area_px(self) -> int:
        """Number of pixels."""
    @property
    def bbox(self) -> tuple[int, int, int, int]:
        """(x0, y0, x1, y1), half-open."""
    @property
    def depth_m(self) -> float | None:
        """Median depth of the fruit's pixels with a return, metres (None without depth)."""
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
    def fruits(self) -> list[Detection]:
        """Every detection, by species then raster order."""
    @property
    def total(self) -> int:
        """Sum of the counts."""
    @property
    def plane_depth_m(self) -> float | None:
        """Depth of the nearest plant plane, metres (without depth: from the cards' width); None
        when the frame shows no plant within ``plane_max_depth_m``, or has neither depth nor a
        card to measure."""
    @property
    def plane_source(self) -> Literal["depth", "card", "reference", "open_scene"] | None:
        """Where the plant plane came from: ``"depth"`` (measured), ``"card"`` (no depth: from the
        plant cards' apparent width), ``"reference"`` (no depth and no card seen: taken at
        ``reference_depth_m``), ``"open_scene"`` (``scene = "open"``: no bed region or plane),
        or None when a frame with depth shows no plant plane."""
    @property
    def white_gains(self) -> tuple[float, float, float] | None:
        """The per-channel gains (red, green, blue) the colour constancy applied to the frame, or
        None when it left the frame as it was."""
    @property
    def empty_reason(self) -> Literal["no_plant_in_view", "no_plane_in_depth", "regions_too_small"] | None:
        """Why the frame gave no fruit before any was looked for: ``"no_plant_in_view"`` (no plant
        card or leaves), ``"no_plane_in_depth"`` or ``"regions_too_small"``; None otherwise."""

def count_fruits(
    rgb: npt.NDArray[np.uint8],
    depth: npt.NDArray[np.float32] | npt.NDArray[np.float64] | npt.NDArray[np.uint16] | None = None,
    *,
    fruit: FruitName | str | None = None,
    params: Params = None,
    bgr: bool = False,
) -> FrameResult:
    """Count the fruit of the plant bed nearest to the camera in one frame.

    Args:
        rgb: ``(H, W, 3) uint8``, C- or non-contiguous; red, green, blue (``bgr=True`` for
            OpenCV's channel order).
        depth: ``(H, W)`` depth along the optical axis, registered to ``rgb``: float32 or
            float64 metres with NaN (or 0) for no return, or uint16 millimetres with 0 for no
            return (ROS ``16UC1``). None for a colour-only camera: the plant plane is then
            taken at the detector's ``reference_depth_m`` and the detections have no depth.
        fruit: count only this species (case-insensitive); None counts all three.
        params: detector parameters: a dict of fields to override (see ``default_params()``;
            nested ranges merge field by field), or the path of a TOML file like
            ``data/detector.toml``.
        bgr: the colour channels are blue, green, red.

    Returns:
        A ``FrameResult``: ``counts`` per species, every detection, the plant plane's depth.

    Raises:
        TypeError: an argument of the wrong type or dtype.
        ValueError: wrong shapes, sizes that differ, an empty image, an unknown fruit or an
            invalid parameter.
        FileNotFoundError: a ``params`` file that does not exist.

    The GIL is released while the detector runs.

    Example:
        >>> view = fruitcount.render_bed(14, "west", scenario="eval_4")
        >>> fruitcount.count_fruits(view.rgb, view.depth).counts
        {'tomato': 0, 'pepper': 2, 'eggplant': 2}
    """

def count_fruits_batch(
    rgbs: Sequence[npt.NDArray[np.uint8]],
    depths: Sequence[npt.NDArray[Any]],
    *,
    fruit: FruitName | str | None = None,
    params: Params = None,
    bgr: bool = False,
) -> list[FrameResult]:
    """``count_fruits`` over many frames, spread over all cores (GIL released).

    Args:
        rgbs: the colour images, as for ``count_fruits``.
        depths: one depth image per colour image (None for a colour-only frame).
        fruit: count only this species; None counts all three.
        params: detector parameters, as for ``count_fruits``.
        bgr: the colour channels are blue, green, red.

    Returns:
        One ``FrameResult`` per frame, in input order.

    Raises:
        TypeError, ValueError: as ``count_fruits``, the message naming the frame's index.
    """

def simd_path() -> str:
    """The vector instructions the detector's kernels run on in this process.

    ``"avx2"`` on an x86-64 CPU that has AVX2, else ``"portable"`` (plain code for any CPU).
    The environment variable ``FRUITCOUNT_SIMD=portable``, set before the first frame is
    counted, forces the portable code. Both give the same results.

    Example:
        >>> fruitcount.simd_path() in ("avx2", "portable")
        True
    """

def default_params() -> dict[str, Any]:
    """The detector's default parameters, as a dict (the fields of ``data/detector.toml``).

    Example:
        >>> fruitcount.default_params()["fruit_min_area_px"]
        100.0
    """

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
        """What ``fruitcount render --truth`` writes: the scenario, the pose, the camera, the
        visible fruit per species, every visible fruit and the pixels of each kind of surface."""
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
    world: str | os.PathLike[str] | None = None,
    mission: str | None = None,
    procedural: bool = False,
    standoff_m: float = 3.0,
    height_m: float = 0.7,
    noise_seed: int = 0,
    noise: bool = True,
    propellers: bool = True,
    camera: str | os.PathLike[str] | dict[str, object] | None = None,
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> RenderedView:
    """Render the standard view of one side of a bed with the project's simulated camera.

    Args:
        bed: the bed, 1..27.
        side: the aisle the camera looks from, ``"west"`` or ``"east"``.
        scenario: a built-in scenario (``scenarios()``) or a scenario file.
        seed: or the seed of a generated world (not with ``scenario``).
        world: with ``seed``, how the world is generated: ``"organisers"`` (the default; its
            generator draws a mission for it too), ``"uniform"``, or a generator TOML file.
        mission: with ``seed``, the mission the world is made for (``"Pepper 4 5 19"``), as
            ``run_mission`` with the same seed flies it.
        procedural: with ``seed``, procedurally generated plants.
        standoff_m: camera distance from the plant plane, metres.
        height_m: camera height above the plant centre, metres.
        noise_seed: seed of the image noise.
        noise: image noise on.
        propellers: the UAV's propellers in the frame.
        camera: the camera: a shipped profile (``"ideal"``, ``"realsense_d435"``,
            ``"harsh"``), a camera profile TOML file, or a dict of profile fields (e.g.
            ``{"exposure_gain": 0.6, "defocus_sigma_px": 1.5}``); None for the ideal camera.
        velocity: the UAV's velocity during the exposure (world frame, m/s): motion blur with
            a camera whose ``exposure_time_s`` is not 0.

    Returns:
        A ``RenderedView``: colour, depth, ground truth and pose. Without ``scenario`` and
        ``seed``, the ``default`` scenario.

    Raises:
        ValueError: a bad bed or side, a scenario with a seed or a world, procedural plants
            or a mission without a seed, an unknown scenario or world, a mission that does not
            parse, a camera that is not a valid profile.
        FileNotFoundError: a scenario file that does not exist.

    Example:
        >>> fruitcount.render_bed(14, "west", scenario="eval_4").bed_counts
        {'tomato': 0, 'pepper': 2, 'eggplant': 2}
    """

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

def plan_mission(
    plant: str,
    beds: Sequence[int],
    *,
    camera: str | os.PathLike[str] | dict[str, object] | None = None,
) -> dict[str, Any]:
    """Plans a mission in the ICUAS greenhouse: the report of ``fruitcount plan --json``
    (order, length_m, duration_s, viewpoints, waypoints, trajectory, bound, and ``uncovered``
    when some face no pose covers) plus ``costs``, the tour's cost matrix in seconds: each leg's
    estimated flight time plus 1.5 s per metre of it (node 0 the start, then the viewpoints in
    bed order).

    Args:
        plant: Tomato, Pepper or Eggplant.
        beds: the beds (1..27, no repeats).
        camera: the camera the views are fitted to and chosen for, as for ``run_mission``: a
            shipped profile's name (``"realsense_d435"``), a profile file, or a dict; None for
            the ideal camera.

    Raises:
        ValueError: a bad mission or camera profile.
        TypeError: a camera of another type.
    """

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
    def complete(self) -> bool:
        """Whether every bed was counted from both sides with usable frames; when False the
        count is not to be trusted (see ``incomplete_beds``)."""
    @property
    def incomplete_beds(self) -> list[int]:
        """The beds not counted from both sides (empty when ``complete``)."""
    @property
    def faults(self) -> dict[str, object] | None:
        """The faults: ``injected`` (per-mission faults drawn at take-off) and ``noticed``
        (what the mission saw and did, with times); None without faults."""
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
    def bound(self) -> dict[str, dict[str, float]] | None:
        """The best this mission could score: ``views`` (no flight through the plan's views) and
        ``anywhere`` (no flight from anywhere a frame counts) each with ``distance_m``,
        ``time_s`` (lower bounds) and ``best`` (an exact count at those); None when a bed face
        has no view."""
    @property
    def trace(self) -> npt.NDArray[np.float64]:
        """The flight at 50 Hz, (N, 14): see ``trace_columns``."""
    @property
    def trace_columns(self) -> list[str]:
        """``t_s``, position, roll/pitch/yaw, velocity, the tracked reference position and yaw."""
    def to_dict(self) -> dict[str, Any]:
        """The whole report (with ``collision_events``, ``flight`` and ``frames``)."""

def run_mission(
    mission: str | None = None,
    *,
    seed: int = 0,
    scenario: str | None = None,
    world: str | os.PathLike[str] | None = None,
    procedural: bool = False,
    wind_n: float = 0.0,
    odometry_noise_m: float = 0.0,
    strategy: Literal["default", "paper"] | str = "default",
    record: str | os.PathLike[str] | None = None,
    camera: str | os.PathLike[str] | dict[str, object] | None = None,
    faults: str | os.PathLike[str] | dict[str, float] | None = None,
    stream_hz: float = 0.0,
) -> MissionResult:
    """Fly a whole mission in the simulator: plan, fly (rapier, the cascaded controller), take
    frames at the actual pose, count, fuse both sides, return, score.

    Args:
        mission: ``"<Plant> <bed>..."``, e.g. ``"Tomato 2 3 8"``; None for the scenario's own.
        seed: seeds the generated world (without ``scenario``), the image noise and the
            disturbances.
        scenario: a built-in scenario or a scenario file instead of a generated world.
        world: how the world is generated: ``"organisers"`` (like the organisers' evaluation
            worlds, made for this mission; the default), ``"uniform"`` (the 22 models
            uniformly in random slots), or an organisers-generator TOML file.
        procedural: procedurally generated plants instead of the 22 ICUAS models.
        wind_n: wind gusts, the standard deviation of the gust force, newtons.
        odometry_noise_m: the standard deviation of the odometry's position error, metres.
        strategy: ``"default"``, or ``"paper"`` (stop and hover at each viewpoint).
        record: also write the mission as a ROS 2 bag (MCAP; see ``replay``).
        camera: the camera, as for ``render_bed`` (its sensor and effects; motion blur follows
            the UAV's true motion at each frame).
        faults: faults to inject: a fault profile file (``data/faults/field.toml``) or a dict
            of ``kind`` or ``kind.key`` to a number (``{"frame_drop": 0.5}``); see
            docs/reliability.md.
        stream_hz: fly-through capture: also take the camera's frames at this rate along the
            whole flight (up to the 50 Hz control rate; 0: the views' frames alone), with
            the camera's faults; those that hold a mission bed face are counted, and each
            bed is fused in 3-D from all its frames (the report's ``stream``).

    Returns:
        A ``MissionResult``: the count, the referee's figures, the score and the 50 Hz trace.

    Raises:
        ValueError: a mission that does not parse, no mission without a scenario of its own,
            an unknown scenario, world or strategy, negative disturbances, a scenario with
            procedural plants or a world, a camera that is not a valid profile, an unknown fault kind or
            a rate outside 0..1, a ``stream_hz`` outside 0..50.
        FileNotFoundError: a scenario file, a fault profile or a ``record`` folder that does
            not exist.
        OSError: an unwritable ``record``.

    The GIL is released while the mission flies.

    Example:
        >>> m = fruitcount.run_mission(scenario="eval_4")
        >>> (m.plant, m.count == m.truth, m.collisions)
        ('Tomato', True, 0)
    """

def _evaluate(
    n: int,
    *,
    seed: int = 0,
    settings: dict[str, Any] | str | None = None,
    jobs: int | None = None,
    out: str | os.PathLike[str] | None = None,
) -> dict[str, Any]:
    """The in-process evaluation behind ``fruitcount.evaluate`` without an executor: missions
    0..n of ``seed`` on ``jobs`` threads of this process (default all cores), the GIL released,
    ``out`` appended to and resumed from as ``fruitcount eval --out`` does. Returns
    ``{"summary", "lines"}``: the tables, and the record lines of missions 0..n by index as
    written (``evaluate`` parses them)."""

def fly_scheduled(seed: int, index: int, settings: dict[str, Any] | str | None = None) -> str:
    """Fly mission ``index`` of evaluation seed ``seed`` with ``settings``: the pure task an
    executor runs (a thread, a process, a Dask worker; the GIL is released).

    Args:
        seed: the evaluation seed.
        index: the mission's index in it.
        settings: the settings of ``fruitcount.evaluate`` (None: the defaults).

    Returns:
        The mission's record line (JSON, no newline): byte for byte the line
        ``fruitcount eval`` writes for the same seed, index and settings.

    Raises:
        ValueError: invalid settings.

    Example:
        >>> json.loads(fruitcount.fly_scheduled(1, 0))["index"]
        0
    """

class ResultsLog:
    """A results file opened for an evaluation, appended to by the caller's process: its
    earlier lines checked against the run (the same seed and settings, the same schedule, no
    mission twice; a foreign file is refused, never truncated). An unterminated last line,
    left by a run stopped while writing, is cut off and its mission flown again (``warning``).

    ``ResultsLog(path, n, seed, settings=None)``; a missing file is created."""

    @property
    def done(self) -> list[int]:
        """The missions of 0..n already in the file, and those appended since."""
    @property
    def warning(self) -> str | None:
        """When opening cut off the incomplete last line of a run stopped while writing: a
        sentence saying so (that mission is flown again); else None."""
    def append(self, line: str) -> None:
        """Append one record line (as ``fly_scheduled`` returns it) and flush it."""
    def lines(self) -> list[tuple[int, str]]:
        """Every line of the file with its mission index, in file order."""
    def summary(self, n: int) -> dict[str, Any] | None:
        """Tables 1 and 2 of the file's missions 0..n (as ``summarize_lines``), read without
        keeping the lines; None when it has none."""

class Tally:
    """Tables 1 and 2 of record lines added one at a time: each line is kept as the few
    numbers the tables need, not as text, so a long run's memory stays small."""

    def add(self, line: str) -> None:
        """Add one record line."""
    def summary(self) -> dict[str, Any] | None:
        """The tables so far (as ``summarize_lines``); None before the first line."""

def summarize_lines(lines: Sequence[str]) -> dict[str, Any]:
    """Tables 1 and 2 of record lines: the summary ``fruitcount eval --json`` prints, plus
    ``text``, the tables as ``fruitcount eval`` prints them.

    Raises:
        ValueError: a line that is not a record, or no line.
    """

def sweep_figure(
    path: str | os.PathLike[str],
    title: str,
    x_label: str,
    series: Sequence[tuple[str, Sequence[tuple[float, float, float]]]],
) -> None:
    """Draw a sweep's figure as PNG: per line (label, points), the mean total score against a
    setting's value with its 95 % interval as error bars; points are (value, mean, half-width).

    Raises:
        ValueError: no point.
        OSError: an unwritable path.
    """

def check_settings(settings: dict[str, Any] | str | None = None) -> dict[str, Any]:
    """The settings, checked, with every key (defaults filled in).

    Raises:
        ValueError: an unknown key, a value of the wrong type or out of range.

    Example:
        >>> fruitcount.check_settings({"pass_speed": 1.0})["standoff"]
        3.0
    """

def calibrate(
    images: str | os.PathLike[str],
    labels: str | os.PathLike[str],
    *,
    map: dict[str, str] | None = None,
    params: Params = None,
    out: str | os.PathLike[str] | None = None,
) -> dict[str, Any]:
    """Learn the detector's colours, sizes and scene from labelled photos, as ``fruitcount
    calibrate``.

    The labels are COCO boxes (what Roboflow, CVAT and Label Studio export). Each species'
    HSV range is learned from the pixels inside its boxes against those around and outside
    them; the scene (the greenhouse's beds, or an open scene without white cards or beds), the
    colour constancy and the least fruit size are chosen by counting the photos. Boxes with
    ``iscrowd`` 1 may be counted or not.

    Args:
        images: the folder of the photos (PNG or JPEG); the labels' ``file_name`` are relative
            to it.
        labels: the COCO JSON file.
        map: ``{category: species}`` for categories not named after a species (``"tomato"``,
            ``"pepper"``, ``"eggplant"``, or ``"ignore"`` to leave a category out).
        params: the parameters to start from (a dict over the defaults or a TOML path).
        out: also write the calibrated parameters to this TOML file.

    Returns:
        The report as a dict: ``params`` (the calibrated parameters, for
        ``count_fruits(params=...)``), ``scene``, ``colour_constancy``, ``learned``, ``photos``
        (per photo: ``labelled``, ``before``, ``counted``), ``mean_error_before``,
        ``mean_error``.

    Raises:
        FileNotFoundError: a labels file or photo that does not exist.
        ValueError: labels that are not COCO, name no photo or a photo not in the folder, a
            box outside its photo, a category that maps to no species, a photo without a box.
            Nothing is written then.

    The GIL is released while calibrating.

    Example:
        >>> r = fruitcount.calibrate("photos", "labels.json", map={"ripe": "tomato"})
        >>> fruitcount.count_fruits(rgb, params=r["params"]).total
        3"""

class Node:
    """``fruitcount node`` from Python: the live counter as a ROS 2 node over DDS, on a thread of
    its own, with no ROS installation.

    It subscribes to the competition's camera, odometry and mission topics, counts every
    colour/depth pair as ``replay`` does, and publishes the detections, the running count and
    ``/fruit_count`` once every bed face of the mission is seen (see ``docs/ros2.md``).

    Args:
        domain_id: the ROS 2 domain, 0..232 (default: ``ROS_DOMAIN_ID``, else 0); DDS, or
            Zenoh with ``RMW_IMPLEMENTATION=rmw_zenoh_cpp`` in the environment.
        remap: topic remappings, ROS 2's ``"from:=to"``.
        use_sim_time: take time from ``/clock``.
        no_depth: count colour alone (no depth camera).
        mission: the mission, e.g. ``"Tomato 2 3 8"`` (default: the first valid one on
            ``/red/plants_beds``).
        fruit: count only this species (default: the mission's).
        params: detector parameters: a dict, or the path of a TOML file.
        pair_tolerance_s: the largest stamp difference of a colour/depth pair, seconds.
        record: record what the node takes and publishes into this ROS 2 bag (MCAP, as
            ``fruitcount node --record``); it appears when the node stops.

    Raises:
        ValueError: an argument out of its rules (the same as the command line's).

    Example:
        >>> with fruitcount.Node(mission="Tomato 2 3 8") as node:
        ...     count = node.wait(timeout=60)
    """

    @property
    def count(self) -> int | None:
        """The count so far: the distinct fruit of the species counted (None before the first
        frame is placed)."""
    @property
    def frames(self) -> int:
        """Colour/depth pairs counted so far."""
    @property
    def published(self) -> bool:
        """Whether ``/fruit_count`` has been published."""
    @property
    def running(self) -> bool:
        """Whether the node is running (it stops on ``stop()`` or on an error)."""
    @property
    def log(self) -> list[str]:
        """The node's log lines so far (``[INFO] …``, ``[WARN] …``), oldest first."""
    def wait(self, timeout: float | None = None) -> int | None:
        """Wait until ``/fruit_count`` is published and return the count; None when ``timeout``
        seconds pass first. The GIL is released while waiting, and Ctrl-C interrupts it.

        Raises:
            ValueError: the node stopped on an error (the domain could not be joined).
        """
    def stop(self) -> dict[str, Any]:
        """Stop the node and return its summary as a dict: ``mission``, ``frames``, ``unpaired``
        (``[colour, depth]`` images taken without a partner), ``dropped`` (colour images that
        did not count), ``count``, ``published``, ``latency_median_ms``, ``latency_p95_ms``,
        ``stopped``.

        Raises:
            ValueError: the node stopped on an error.
        """
    def __enter__(self) -> Node:
        """The node itself (``with fruitcount.Node(...) as node:``)."""
    def __exit__(self, *exc: object) -> bool:
        """Stop the node (as ``stop()``); exceptions are not suppressed."""

class Sim:
    """``fruitcount sim --ros2`` from Python: the simulated greenhouse served over ROS 2 (DDS)
    the way the competition served its Gazebo world, on a thread of its own, with no ROS
    installation.

    It publishes the camera, odometry, ``/tf``, ``/clock``, the mission (latched) and
    ``/red/challenge_started``; it takes the organisers' tracker inputs and ``/fruit_count``;
    the referee ends the run when the UAV is back at the start and publishes the score on
    ``/referee/score`` (see ``docs/ros2.md``). It stops by itself a second after the score.

    Args:
        mission: the mission, e.g. ``"Tomato 2 3 8"`` (default: the scenario's own).
        scenario: a built-in scenario (``eval_1`` .. ``eval_6``, ``default``) or a scenario
            TOML file.
        seed: the seed of a generated world (without ``scenario``).
        world: how a seeded world is made: ``"organisers"`` (the default), ``"uniform"``, or
            a generator TOML file.
        procedural: procedurally generated plants instead of the 22 ICUAS models.
        wind_n: wind gusts, the standard deviation of the gust force, N.
        odometry_noise_m: the odometry's position noise, m.
        camera: the camera: a shipped profile's name, a profile TOML file, or a dict of
            profile settings.
        faults: faults to inject: a fault profile TOML file, or a dict ``{"frame_drop": 0.3,
            "odometry_freeze.duration_s": 2}`` (see ``docs/reliability.md``).
        domain_id: the ROS 2 domain, 0..232 (default: ``ROS_DOMAIN_ID``, else 0); DDS, or
            Zenoh with ``RMW_IMPLEMENTATION=rmw_zenoh_cpp`` in the environment.
        remap: topic remappings, ROS 2's ``"from:=to"``.
        rate: sim seconds per wall second (sim time on ``/clock``).
        camera_hz: camera frames per second of sim time (0: no camera).
        record: record everything published and taken into this ROS 2 bag (MCAP).

    Raises:
        ValueError: an argument out of its rules (the same as the command line's).
        FileNotFoundError: a scenario file, a fault profile or a ``record`` folder that does
            not exist.

    Example:
        >>> with fruitcount.Sim(scenario="eval_4", rate=10, camera_hz=5) as sim:
        ...     summary = sim.wait(timeout=120)
    """

    @property
    def running(self) -> bool:
        """Whether the world is being served (it stops when the run ends, on ``stop()``, or on
        an error)."""
    @property
    def log(self) -> list[str]:
        """The world's log lines so far (``[INFO] [fruitcount_sim]: …``), oldest first."""
    def wait(self, timeout: float | None = None) -> dict[str, Any] | None:
        """Wait until the run ends and return the world's summary as a dict (``mission``,
        ``sim_time_s``, ``wall_s``, ``real_time_factor``, ``frames``, ``commands``, ``score``,
        ``stopped``, ``recording``, ``faults``); None when ``timeout`` seconds pass first. The
        GIL is released while waiting, and Ctrl-C interrupts it.

        Raises:
            ValueError: the world stopped on an error (the domain could not be joined).
        """
    def stop(self) -> dict[str, Any]:
        """Stop serving and return the summary (as ``wait``).

        Raises:
            ValueError: the world stopped on an error.
        """
    def __enter__(self) -> Sim:
        """The world itself (``with fruitcount.Sim(...) as sim:``)."""
    def __exit__(self, *exc: object) -> bool:
        """Stop serving (as ``stop()``); exceptions are not suppressed."""

class Stack:
    """``fruitcount mission --ros2`` from Python: the project's strategy as a ROS 2 stack, a
    client of ``Sim`` (or of any world on the competition's topics), on a thread of its own.

    It takes the mission from ``/red/plants_beds`` unless given, flies it through the
    organisers' tracker inputs, counts with ``Node``'s counter on sim time, and waits for the
    referee's score (see ``docs/ros2.md``).

    Args:
        mission: the mission, e.g. ``"Tomato 2 3 8"`` (default: the first valid one on
            ``/red/plants_beds``).
        domain_id: the ROS 2 domain, 0..232 (default: ``ROS_DOMAIN_ID``, else 0); DDS, or
            Zenoh with ``RMW_IMPLEMENTATION=rmw_zenoh_cpp`` in the environment.
        camera: the camera the world has (its intrinsics fit the viewpoints), as for ``Sim``.
        remap: topic remappings, ROS 2's ``"from:=to"``, of the stack's topics and its
            counter's.
        record: record what the stack and its counter take and send into this ROS 2 bag
            (MCAP); it appears when the stack stops.

    Raises:
        ValueError: an argument out of its rules (the same as the command line's).
        FileNotFoundError: a ``record`` folder that does not exist.

    Example:
        >>> with fruitcount.Sim(scenario="eval_4", rate=10, camera_hz=5) as sim:
        ...     with fruitcount.Stack() as stack:
        ...         flown = stack.wait(timeout=120)
    """

    @property
    def running(self) -> bool:
        """Whether the stack is flying (it stops at home with the score, on ``stop()``, or on
        an error)."""
    @property
    def log(self) -> list[str]:
        """The stack's and its counter's log lines so far (``[INFO] [fruitcount_mission]: …``),
        oldest first."""
    def wait(self, timeout: float | None = None) -> dict[str, Any] | None:
        """Wait until the stack is home and scored and return its summary as a dict
        (``mission``, ``legs``, ``triggered``, ``node``, ``score``, ``wall_s``, ``stopped``);
        None when ``timeout`` seconds pass first. The GIL is released while waiting, and
        Ctrl-C interrupts it.

        Raises:
            ValueError: the stack stopped on an error (no mission, the world did not answer).
        """
    def stop(self) -> dict[str, Any]:
        """Stop the stack and return its summary (as ``wait``).

        Raises:
            ValueError: the stack stopped on an error.
        """
    def __enter__(self) -> Stack:
        """The stack itself (``with fruitcount.Stack() as stack:``)."""
    def __exit__(self, *exc: object) -> bool:
        """Stop the stack (as ``stop()``); exceptions are not suppressed."""

def replay(
    path: str | os.PathLike[str],
    *,
    rgb_topic: str | None = None,
    depth_topic: str | None = None,
    no_depth: bool = False,
    odom_topic: str | None = None,
    fruit: Literal["tomato", "pepper", "eggplant"] | str | None = None,
    params: Params = None,
    pair_tolerance_s: float = 0.02,
    partial_ok: bool = False,
    sheet: str | os.PathLike[str] | None = None,
) -> dict[str, Any]:
    """Count fruit in a ROS 2 recording (MCAP with CDR messages), as ``fruitcount replay``.

    Colour (``sensor_msgs/msg/Image`` rgb8, bgr8, rgba8, bgra8, or a JPEG/PNG
    ``CompressedImage``) and depth (32FC1 metres, 16UC1 millimetres, or ``compressedDepth``) are
    paired by stamp (mutual nearest) and every pair is counted. With ``nav_msgs/msg/Odometry``
    each frame's fruit are located in the greenhouse (the camera mount from ``/tf_static``,
    else the ICUAS airframe's; the intrinsics from ``camera_info``) and views of one fruit
    merged.

    Args:
        path: the recording.
        rgb_topic: the colour topic (default: the first of its kind).
        depth_topic: the depth topic (default: the first of its kind).
        no_depth: count the colour images alone, for a recording without a depth camera (the
            plant plane's distance from the cards' width).
        odom_topic: the odometry topic (default: ``/red/odometry``, else the only one).
        fruit: count only this species (default: the recording's ``/red/plants_beds``
            mission, else all three).
        params: detector parameters: the path of a TOML file like ``data/detector.toml``.
        pair_tolerance_s: the largest stamp difference of a colour/depth pair, seconds.
        partial_ok: return what was read from a damaged file, with ``stopped`` saying where
            it ended, instead of raising.
        sheet: also write a PNG of the frames (up to about 48) with their detections boxed.

    Returns:
        The report as a dict: ``frames``, ``count``, ``per_bed``, ``recorded_count``,
        ``stopped``, ...

    Raises:
        FileNotFoundError: a file that does not exist.
        ValueError: a file that is not MCAP, a topic that does not exist, an unsupported
            encoding, colour without depth (unless ``no_depth``), a damaged file (unless
            ``partial_ok``).

    The GIL is released while the recording is read.

    Example:
        >>> fruitcount.run_mission("Tomato 2 3", record="m.mcap").count
        4
        >>> fruitcount.replay("m.mcap")["count"]
        4
    """

def scenarios() -> list[str]:
    """The built-in scenarios: eval_1 … eval_6 and default.

    Example:
        >>> fruitcount.scenarios()[:2]
        ['eval_1', 'eval_2']
    """
