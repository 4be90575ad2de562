//! The command line's arguments, as clap parses them: syntax only. Every rule on their values
//! lives in the library's requests (`fruitcount::request`), shared with Python.

use clap::{Args, Parser, Subcommand};
use fruitcount::sim::camera::ViewParams;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "fruitcount",
    version,
    about = "Count fruit in the ICUAS 2024 greenhouse with a simulated UAV"
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Subcommand)]
pub(crate) enum Command {
    /// Render the simulated RGB-D camera: colour PNG, depth .npy and the frame's ground truth.
    Render(RenderArgs),
    /// Count fruit in one RGB-D frame read from files.
    Count(CountArgs),
    /// Plan a mission: the viewpoints' tour, its path and its time-optimal trajectory.
    Plan(PlanArgs),
    /// Fly a whole mission in the simulator: plan, fly, take frames, count, return, score.
    Mission(MissionArgs),
    /// Fly many random missions (the paper's scheduler) in parallel and print the paper's
    /// tables; results go to a JSON-lines file that later runs resume.
    Eval(EvalArgs),
    /// Count fruit in a ROS 2 recording (MCAP): colour and depth images paired by stamp,
    /// counted per frame, and with odometry located in the greenhouse and merged.
    Replay(ReplayArgs),
    /// Learn the detector's colours, sizes and scene from labelled photos (COCO boxes) and
    /// write them as a parameters file for count, mission and replay.
    Calibrate(CalibrateArgs),
    /// Count live as a ROS 2 node (DDS, or Zenoh with RMW_IMPLEMENTATION=rmw_zenoh_cpp; no
    /// ROS installation needed): colour and depth images, camera info, odometry and the
    /// mission in; detections, markers, the running count and /fruit_count out.
    Node(NodeArgs),
    /// Serve the simulated greenhouse over ROS 2 (DDS, or Zenoh with
    /// RMW_IMPLEMENTATION=rmw_zenoh_cpp) as the competition served Gazebo:
    /// camera, odometry, tf, clock and the mission out; the organisers' tracker inputs and
    /// /fruit_count in; the referee's score at the end.
    Sim(SimArgs),
}

#[derive(Args)]
pub(crate) struct SimArgs {
    /// The mission: `<Plant> <bed>...`, e.g. `Tomato 2 3 8`; may be left out with a --scenario
    /// that has its own mission.
    #[arg(allow_negative_numbers = true, value_name = "PLANT BED")]
    pub(crate) mission: Vec<String>,
    /// Serve over ROS 2 (the only transport so far; required).
    #[arg(long)]
    pub(crate) ros2: bool,
    /// A built-in scenario (eval_1..eval_6, default) or a scenario TOML file instead of a
    /// generated world.
    #[arg(long)]
    pub(crate) scenario: Option<String>,
    /// Seed of the generated world (without --scenario) and of the image noise.
    #[arg(long, default_value_t = 0)]
    pub(crate) seed: u64,
    /// Procedurally generated plants (seeded by --seed) instead of the 22 ICUAS models.
    #[arg(long)]
    pub(crate) procedural: bool,
    /// How the seeded world is made: organisers (like the organisers' evaluation worlds, for
    /// the mission flown; the default), uniform (the 22 models uniformly in random slots), or
    /// an organisers-generator TOML file (its settings over the fit; see docs/world.md).
    #[arg(long, value_name = "organisers|uniform|FILE.toml")]
    pub(crate) world: Option<String>,
    /// Wind gusts: standard deviation of the gust force, newtons (0: calm).
    #[arg(long, default_value_t = 0.0)]
    pub(crate) wind: f64,
    /// Odometry noise: standard deviation of the position error, metres (0: exact).
    #[arg(long, default_value_t = 0.0)]
    pub(crate) odometry_noise: f64,
    /// The camera: a shipped profile (ideal, realsense_d435, harsh) or a profile TOML file.
    #[arg(long, value_name = "NAME|FILE.toml")]
    pub(crate) camera: Option<String>,
    /// Inject the faults of this profile into the served world (TOML: one table per kind
    /// with its rate, e.g. data/faults/field.toml; see docs/reliability.md): frames dropped or
    /// corrupted on the camera topics, odometry frozen or jumping, gusts, a weak rotor, a
    /// camera clock offset.
    #[arg(long, value_name = "FILE.toml")]
    pub(crate) faults: Option<PathBuf>,
    /// One fault over the profile: `kind=rate` or `kind.key=value`, e.g. `--fault
    /// frame_drop=0.5`, `--fault odometry_freeze.duration_s=2`; may be repeated.
    #[arg(long = "fault", value_name = "KIND=RATE")]
    pub(crate) fault: Vec<String>,
    /// Sim time per wall second: 1 is real time; above 1 needs a stack on /clock
    /// (use_sim_time).
    #[arg(long, default_value_t = 1.0)]
    pub(crate) rate: f64,
    /// Camera frames per second of sim time (0: no camera).
    #[arg(long, default_value_t = 30.0, value_name = "HZ")]
    pub(crate) camera_hz: f64,
    /// The ROS 2 domain, 0..232 (default: ROS_DOMAIN_ID, else 0). The middleware is DDS, or
    /// Zenoh with RMW_IMPLEMENTATION=rmw_zenoh_cpp (its router at tcp/localhost:7447, or
    /// ZENOH_CONFIG_OVERRIDE / ZENOH_SESSION_CONFIG_URI).
    #[arg(long, value_name = "ID")]
    pub(crate) domain_id: Option<String>,
    /// Rename one of the world's topics, ROS 2's `from:=to` (repeatable).
    #[arg(long, short = 'r', value_name = "FROM:=TO")]
    pub(crate) remap: Vec<String>,
    /// Stop after this many seconds of wall time (default: when the run ends).
    #[arg(long, value_name = "SECONDS")]
    pub(crate) duration: Option<f64>,
    /// Record the run as a ROS 2 bag (MCAP): everything published, the tracker inputs and the
    /// count taken, and the true state, at their sim times (for Foxglove, ROS 2 tools and
    /// `fruitcount replay`).
    #[arg(long, value_name = "FILE.mcap")]
    pub(crate) record: Option<PathBuf>,
    /// Print the summary at the end as one JSON object.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args)]
pub(crate) struct NodeArgs {
    /// The ROS 2 domain, 0..232 (default: ROS_DOMAIN_ID, else 0). The middleware is DDS, or
    /// Zenoh with RMW_IMPLEMENTATION=rmw_zenoh_cpp (its router at tcp/localhost:7447, or
    /// ZENOH_CONFIG_OVERRIDE / ZENOH_SESSION_CONFIG_URI).
    #[arg(long, value_name = "ID")]
    pub(crate) domain_id: Option<String>,
    /// Rename one of the node's topics, ROS 2's `from:=to` (repeatable), e.g. `--remap
    /// /red/odometry:=/uav/odom`.
    #[arg(long, short = 'r', value_name = "FROM:=TO")]
    pub(crate) remap: Vec<String>,
    /// Take time from /clock (ROS 2's use_sim_time) for the node's timers.
    #[arg(long)]
    pub(crate) use_sim_time: bool,
    /// Count colour alone (no depth camera): the plant plane from the cards' width.
    #[arg(long)]
    pub(crate) no_depth: bool,
    /// The mission, e.g. "Tomato 2 3 8" (default: the first valid one on /red/plants_beds).
    #[arg(long)]
    pub(crate) mission: Option<String>,
    /// Count only this fruit (default: the mission's species).
    #[arg(long)]
    pub(crate) fruit: Option<String>,
    /// Detector parameters (TOML, as for `count`).
    #[arg(long)]
    pub(crate) params: Option<PathBuf>,
    /// Largest stamp difference of a colour/depth pair, seconds.
    #[arg(long, default_value_t = 0.02)]
    pub(crate) pair_tolerance: f64,
    /// Stop after this many seconds (default: run until stopped).
    #[arg(long, value_name = "SECONDS")]
    pub(crate) duration: Option<f64>,
    /// Stop once /fruit_count has been published.
    #[arg(long)]
    pub(crate) exit_after_count: bool,
    /// Record what the node takes and publishes into this ROS 2 bag (MCAP, the bag format of
    /// `mission --record`; written as FILE.part until the node stops)
    #[arg(long, value_name = "FILE.mcap")]
    pub(crate) record: Option<PathBuf>,
    /// Print the summary at the end as one JSON object.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args)]
pub(crate) struct CalibrateArgs {
    /// The folder of the photos (PNG or JPEG); the labels' file names are relative to it.
    #[arg(long, value_name = "DIR")]
    pub(crate) images: PathBuf,
    /// The labels: COCO JSON, as Roboflow, CVAT and Label Studio export it.
    #[arg(long, value_name = "FILE.json")]
    pub(crate) labels: PathBuf,
    /// A category's species, for categories not named after one: CATEGORY=tomato, =pepper,
    /// =eggplant, or =ignore (repeatable).
    #[arg(long, value_name = "CATEGORY=SPECIES")]
    pub(crate) map: Vec<String>,
    /// Parameters to start from (TOML, as for `count`; default: the defaults).
    #[arg(long)]
    pub(crate) params: Option<PathBuf>,
    /// Where to write the calibrated parameters (TOML).
    #[arg(long, value_name = "FILE.toml")]
    pub(crate) out: PathBuf,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args)]
pub(crate) struct ReplayArgs {
    /// The recording (.mcap, ROS 2 CDR messages).
    pub(crate) file: PathBuf,
    /// The colour topic (sensor_msgs/msg/Image rgb8, bgr8, rgba8 or bgra8, or a JPEG/PNG
    /// CompressedImage; default: the first such topic).
    #[arg(long, value_name = "TOPIC")]
    pub(crate) rgb_topic: Option<String>,
    /// The depth topic (sensor_msgs/msg/Image 32FC1 metres or 16UC1 millimetres, or a
    /// compressedDepth CompressedImage, registered to the colour camera; default: the first).
    #[arg(long, value_name = "TOPIC")]
    pub(crate) depth_topic: Option<String>,
    /// Count the colour images alone, for a recording without a depth camera: the plant
    /// plane's distance from the cards' width.
    #[arg(long)]
    pub(crate) no_depth: bool,
    /// The odometry topic (nav_msgs/msg/Odometry; default: /red/odometry, else the only one).
    #[arg(long, value_name = "TOPIC")]
    pub(crate) odom_topic: Option<String>,
    /// Count only this fruit (tomato, pepper or eggplant; default: the recording's mission on
    /// /red/plants_beds, else all three).
    #[arg(long)]
    pub(crate) fruit: Option<String>,
    /// Detector parameters (TOML, as for `count`).
    #[arg(long)]
    pub(crate) params: Option<PathBuf>,
    /// Largest stamp difference of a colour/depth pair, seconds.
    #[arg(long, default_value_t = 0.02)]
    pub(crate) pair_tolerance: f64,
    /// Draw the frames (up to about 48, evenly spread) with their detections boxed (PNG).
    #[arg(long, value_name = "FILE.png")]
    pub(crate) sheet: Option<PathBuf>,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args)]
pub(crate) struct EvalArgs {
    /// How many missions (missions 0..N of the seed).
    #[arg(long, required_unless_present = "summarize")]
    pub(crate) missions: Option<u64>,
    /// The evaluation seed: mission i of seed S is always the same mission.
    #[arg(long, default_value_t = 0)]
    pub(crate) seed: u64,
    /// Threads (default: all cores).
    #[arg(long)]
    pub(crate) jobs: Option<usize>,
    /// How missions are flown: default (the project's) or paper (Szolc et al.'s: stop and
    /// hover at each viewpoint).
    #[arg(long, default_value = "default")]
    pub(crate) strategy: String,
    /// The settings of every mission (TOML: strategy, pass_speed, dwell, standoff,
    /// height_offset, wind, odometry_noise, [detector], [camera]; see docs/scale.md).
    #[arg(long, value_name = "FILE.toml")]
    pub(crate) settings: Option<PathBuf>,
    /// One setting over the defaults (or over --settings), e.g. `--set pass_speed=1.0`; may be
    /// repeated.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
    /// The camera of every mission: a shipped profile (ideal, realsense_d435, harsh) or a
    /// camera profile TOML file (written into the settings; --set camera.KEY=VALUE over it).
    #[arg(long, value_name = "NAME|FILE.toml")]
    pub(crate) camera: Option<String>,
    /// How every mission's world is made: organisers (the default), uniform, or a generator
    /// TOML file (written into the settings; --set generator.KEY=VALUE over it).
    #[arg(long, value_name = "organisers|uniform|FILE.toml")]
    pub(crate) world: Option<String>,
    /// Inject the faults of this profile (TOML: one table per kind with its rate, e.g.
    /// data/faults/field.toml; see docs/reliability.md).
    #[arg(long, value_name = "FILE.toml")]
    pub(crate) faults: Option<PathBuf>,
    /// One fault over the profile: `kind=rate` or `kind.key=value`, e.g. `--fault
    /// frame_drop=0.5`, `--fault odometry_freeze.duration_s=2`; may be repeated.
    #[arg(long = "fault", value_name = "KIND=RATE")]
    pub(crate) fault: Vec<String>,
    /// Append one JSON line per finished mission here; missions already in it are skipped.
    #[arg(long)]
    pub(crate) out: Option<PathBuf>,
    /// Write the figures (PNG) into this folder.
    #[arg(long)]
    pub(crate) plots: Option<PathBuf>,
    /// Record missions as ROS 2 bags (MCAP, as `mission --record`) into this existing folder,
    /// as mission_NNNN.mcap; missions resumed from --out are not flown, so not recorded.
    #[arg(long, value_name = "DIR")]
    pub(crate) record_dir: Option<PathBuf>,
    /// Which missions --record-dir records: indices and ranges, e.g. `0,7,10-19` (default: all).
    #[arg(long, value_name = "LIST", requires = "record_dir")]
    pub(crate) record_missions: Option<String>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub(crate) json: bool,
    /// Print the tables of existing results files (no mission is flown); with several, side
    /// by side, and how each fares against the first on the missions they share.
    #[arg(long, value_name = "FILE.jsonl", num_args = 1.., conflicts_with_all = ["missions", "out", "jobs"])]
    pub(crate) summarize: Vec<PathBuf>,
}

#[derive(Args)]
pub(crate) struct MissionArgs {
    /// The mission: `<Plant> <bed>...`, e.g. `Tomato 2 3 8` (separate words or one string).
    /// May be left out with a --scenario that has its own mission.
    #[arg(allow_negative_numbers = true, value_name = "PLANT BED")]
    pub(crate) mission: Vec<String>,
    /// Seed of the generated world (without --scenario), of the image noise and of
    /// the disturbances.
    #[arg(long, default_value_t = 0)]
    pub(crate) seed: u64,
    /// Fly in a built-in scenario (eval_1..eval_6, default) or a scenario TOML file instead of a
    /// generated world.
    #[arg(long)]
    pub(crate) scenario: Option<String>,
    /// Procedurally generated plants (seeded by --seed) instead of the 22 ICUAS models.
    #[arg(long)]
    pub(crate) procedural: bool,
    /// How the seeded world is made: organisers (like the organisers' evaluation worlds, for
    /// the mission flown; the default), uniform (the 22 models uniformly in random slots), or
    /// an organisers-generator TOML file (its settings over the fit; see docs/world.md).
    #[arg(long, value_name = "organisers|uniform|FILE.toml")]
    pub(crate) world: Option<String>,
    /// Wind gusts: standard deviation of the gust force, newtons (0: calm).
    #[arg(long, default_value_t = 0.0)]
    pub(crate) wind: f64,
    /// Odometry noise: standard deviation of the position error, metres (0: exact).
    #[arg(long, default_value_t = 0.0)]
    pub(crate) odometry_noise: f64,
    /// How the mission is flown: default (the project's) or paper (Szolc et al.'s: stop and
    /// hover at each viewpoint), as in `fruitcount eval`.
    #[arg(long, default_value = "default")]
    pub(crate) strategy: String,
    /// Fly-through capture: also take the camera's frames at this rate (Hz, up to the 50 Hz
    /// control rate) along the whole flight; those that hold a mission bed face are counted,
    /// and each bed is fused in 3-D from all its frames, as `replay` fuses a recording's.
    #[arg(long, value_name = "HZ", conflicts_with = "ros2")]
    pub(crate) stream: Option<f64>,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    pub(crate) json: bool,
    /// Write the simulated flight at 50 Hz as CSV.
    #[arg(long)]
    pub(crate) trace: Option<PathBuf>,
    /// Draw the flight from above and from the side over the greenhouse (PNG).
    #[arg(long)]
    pub(crate) plot: Option<PathBuf>,
    /// The camera: a shipped profile (ideal, realsense_d435, harsh) or a camera profile TOML
    /// file (sensor, exposure, white balance, blur, noise, JPEG; see docs/cameras.md).
    #[arg(long, value_name = "NAME|FILE.toml")]
    pub(crate) camera: Option<String>,
    /// Inject the faults of this profile (TOML: one table per kind with its rate, e.g.
    /// data/faults/field.toml; see docs/reliability.md).
    #[arg(long, value_name = "FILE.toml")]
    pub(crate) faults: Option<PathBuf>,
    /// One fault over the profile: `kind=rate` or `kind.key=value`, e.g. `--fault
    /// frame_drop=0.5`, `--fault odometry_freeze.duration_s=2`; may be repeated.
    #[arg(long = "fault", value_name = "KIND=RATE")]
    pub(crate) fault: Vec<String>,
    /// Record the mission as a ROS 2 bag (MCAP: camera images, odometry, path, detections,
    /// count and a 3-D scene) for Foxglove, ROS 2 tools and `fruitcount replay`; with --ros2,
    /// what the stack and its counter take and send (written as FILE.part until it stops).
    #[arg(long, value_name = "FILE.mcap")]
    pub(crate) record: Option<PathBuf>,
    /// Fly as a ROS 2 stack, a client of `fruitcount sim --ros2` (or of any world on the
    /// competition's topics): the mission from /red/plants_beds unless given, the tracker's
    /// inputs out, the counter as `fruitcount node` on sim time.
    #[arg(long)]
    pub(crate) ros2: bool,
    /// With --ros2: the ROS 2 domain, 0..232 (default: ROS_DOMAIN_ID, else 0); DDS, or Zenoh
    /// with RMW_IMPLEMENTATION=rmw_zenoh_cpp.
    #[arg(long, value_name = "ID", requires = "ros2")]
    pub(crate) domain_id: Option<String>,
    /// With --ros2: remap a topic of the stack or of its counter, ROS 2's `from:=to` (e.g.
    /// `-r /red/odometry:=/uav/odom`); may be repeated.
    #[arg(
        short = 'r',
        long = "remap",
        value_name = "FROM:=TO",
        requires = "ros2"
    )]
    pub(crate) remap: Vec<String>,
}

#[derive(Args)]
pub(crate) struct PlanArgs {
    /// The species to count: Tomato, Pepper or Eggplant.
    pub(crate) plant: String,
    /// The beds to inspect (1..27; any order, no repeats).
    #[arg(required = true, allow_negative_numbers = true)]
    pub(crate) beds: Vec<i64>,
    /// Print one JSON object (order, length, duration, viewpoints, waypoints, 100 Hz trajectory).
    #[arg(long)]
    pub(crate) json: bool,
    /// Write the greenhouse from above with the route (SVG).
    #[arg(long)]
    pub(crate) svg: Option<PathBuf>,
    /// Write the 100 Hz trajectory as CSV.
    #[arg(long)]
    pub(crate) csv: Option<PathBuf>,
    /// Camera distance from the plant plane at the viewpoints, metres.
    #[arg(long, default_value_t = ViewParams::default().standoff_m)]
    pub(crate) standoff: f64,
    /// Camera height above the plant centre at the viewpoints, metres.
    #[arg(long, default_value_t = ViewParams::default().height_above_plant_m)]
    pub(crate) height: f64,
    /// Largest speed when passing a viewpoint, m/s (0 stops there; default: as `mission` passes
    /// them with the camera, as fast as its exposure allows: the tracker's 5 m/s for the ideal
    /// camera)
    #[arg(long)]
    pub(crate) view_speed: Option<f64>,
    /// The camera the views are fitted to and chosen for, as `mission --camera` takes it: a
    /// shipped profile (ideal, realsense_d435, harsh) or a camera profile TOML file.
    #[arg(long, value_name = "NAME|FILE.toml")]
    pub(crate) camera: Option<String>,
}

#[derive(Args)]
pub(crate) struct CountArgs {
    /// The colour image (PNG or JPEG).
    #[arg(long)]
    pub(crate) rgb: PathBuf,
    /// The depth image, registered to the colour image: .npy (float32 metres, NaN = no return;
    /// or uint16 millimetres), a 16-bit PNG in millimetres, or an 8-bit PNG in whole metres
    /// (0 = no return). Without it, the plant plane is taken at the detector's
    /// reference_depth_m and the detections have no depth.
    #[arg(long)]
    pub(crate) depth: Option<PathBuf>,
    /// Count only this fruit (tomato, pepper or eggplant).
    #[arg(long)]
    pub(crate) fruit: Option<String>,
    /// Detector parameters (TOML; absent fields keep their defaults, see data/detector.toml).
    #[arg(long)]
    pub(crate) params: Option<PathBuf>,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args)]
#[command(group(clap::ArgGroup::new("where").required(true).args(["bed", "pose"])))]
pub(crate) struct RenderArgs {
    /// Look at this bed (1..27) from its standard viewpoint.
    #[arg(long, requires = "side")]
    pub(crate) bed: Option<i64>,
    /// Which aisle to look from: west (camera at low x, looking +x) or east.
    #[arg(long)]
    pub(crate) side: Option<String>,
    /// Explicit level UAV body pose `x,y,z,yaw` (metres, radians; yaw 0 looks along +x).
    #[arg(long, allow_hyphen_values = true)]
    pub(crate) pose: Option<String>,
    /// Camera distance from the plant plane for --bed, metres.
    #[arg(long, default_value_t = ViewParams::default().standoff_m)]
    pub(crate) standoff: f64,
    /// Camera height above the plant centre for --bed, metres.
    #[arg(long, default_value_t = ViewParams::default().height_above_plant_m)]
    pub(crate) height: f64,
    /// A built-in scenario (eval_1..eval_6, default) or a scenario TOML file.
    #[arg(long)]
    pub(crate) scenario: Option<String>,
    /// Seed of a generated world (instead of --scenario).
    #[arg(long)]
    pub(crate) seed: Option<u64>,
    /// With --seed: procedurally generated plants instead of the 22 ICUAS models.
    #[arg(long)]
    pub(crate) procedural: bool,
    /// With --seed: the world made for this mission (`"Pepper 4 5 19"`), as `mission` with the
    /// same seed flies it; without it the organisers-like generator draws a mission of its own.
    #[arg(long, value_name = "\"PLANT BED...\"")]
    pub(crate) mission: Option<String>,
    /// With --seed: how the world is made: organisers (like the organisers' evaluation worlds, for
    /// the mission flown; the default), uniform (the 22 models uniformly in random slots), or
    /// an organisers-generator TOML file (its settings over the fit; see docs/world.md).
    #[arg(long, value_name = "organisers|uniform|FILE.toml")]
    pub(crate) world: Option<String>,
    /// Write the colour image here (PNG).
    #[arg(long)]
    pub(crate) rgb: Option<PathBuf>,
    /// Write the depth image here (.npy, float32 metres, NaN = no return).
    #[arg(long)]
    pub(crate) depth: Option<PathBuf>,
    /// Write the frame's ground truth here (JSON).
    #[arg(long)]
    pub(crate) truth: Option<PathBuf>,
    /// Write the visible fruit as COCO boxes here (JSON, as labelling tools export).
    #[arg(long, value_name = "FILE.json")]
    pub(crate) coco: Option<PathBuf>,
    /// Seed of the image noise.
    #[arg(long, default_value_t = 0)]
    pub(crate) noise_seed: u64,
    /// Render without image noise.
    #[arg(long)]
    pub(crate) no_noise: bool,
    /// Render without the UAV's propellers.
    #[arg(long)]
    pub(crate) no_propellers: bool,
    /// The camera: a shipped profile (ideal, realsense_d435, harsh) or a camera profile TOML
    /// file (sensor, exposure, white balance, blur, noise, JPEG; see docs/cameras.md).
    #[arg(long, value_name = "NAME|FILE.toml")]
    pub(crate) camera: Option<String>,
    /// The UAV's velocity during the exposure `vx,vy,vz` (world frame, m/s): motion blur with a
    /// camera whose exposure time is not 0.
    #[arg(long, allow_hyphen_values = true, value_name = "VX,VY,VZ")]
    pub(crate) velocity: Option<String>,
}
