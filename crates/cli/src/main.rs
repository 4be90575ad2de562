//! `fruitcount`: the command line of the fruitcount project.
//!
//! A thin shell over the `fruitcount` library: it parses arguments, calls the library and
//! prints. Every failure becomes one `error: ...` line on stderr and a non-zero exit (2 for
//! bad input, 1 for a system failure such as an unwritable file).

use clap::{Args, Parser, Subcommand};
use fruitcount::count::CountReport;
use fruitcount::plan::MissionSpec;
use fruitcount::planner::PlanParams;
use fruitcount::sim::camera::{AisleSide, ViewParams};
use fruitcount::sim::{BedId, Camera, RenderOptions, Species};
use fruitcount::view::{self, ViewPose, WorldSource};
use fruitcount::vision::Fruit;
use fruitcount::{Error, Result};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "fruitcount",
    version,
    about = "Count fruit in the ICUAS 2024 greenhouse with a simulated UAV"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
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
}

#[derive(Args)]
struct ReplayArgs {
    /// The recording (.mcap, ROS 2 CDR messages).
    file: PathBuf,
    /// The colour topic (sensor_msgs/msg/Image rgb8, bgr8, rgba8 or bgra8, or a JPEG/PNG
    /// CompressedImage; default: the first such topic).
    #[arg(long, value_name = "TOPIC")]
    rgb_topic: Option<String>,
    /// The depth topic (sensor_msgs/msg/Image 32FC1 metres or 16UC1 millimetres, or a
    /// compressedDepth CompressedImage, registered to the colour camera; default: the first).
    #[arg(long, value_name = "TOPIC")]
    depth_topic: Option<String>,
    /// The odometry topic (nav_msgs/msg/Odometry; default: /red/odometry, else the only one).
    #[arg(long, value_name = "TOPIC")]
    odom_topic: Option<String>,
    /// Count only this fruit (tomato, pepper or eggplant; default: the recording's mission on
    /// /red/plants_beds, else all three).
    #[arg(long)]
    fruit: Option<String>,
    /// Detector parameters (TOML, as for `count`).
    #[arg(long)]
    params: Option<PathBuf>,
    /// Largest stamp difference of a colour/depth pair, seconds.
    #[arg(long, default_value_t = 0.02)]
    pair_tolerance: f64,
    /// Draw the frames (up to about 48, evenly spread) with their detections boxed (PNG).
    #[arg(long, value_name = "FILE.png")]
    sheet: Option<PathBuf>,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct EvalArgs {
    /// How many missions (missions 0..N of the seed).
    #[arg(long, required_unless_present = "summarize")]
    missions: Option<u64>,
    /// The evaluation seed: mission i of seed S is always the same mission.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Threads (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// How missions are flown: default (the project's) or paper (Szolc et al.'s: stop and
    /// hover at each viewpoint).
    #[arg(long, default_value = "default")]
    strategy: String,
    /// Append one JSON line per finished mission here; missions already in it are skipped.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write the figures (PNG) into this folder.
    #[arg(long)]
    plots: Option<PathBuf>,
    /// Record missions as ROS 2 bags (MCAP, as `mission --record`) into this existing folder,
    /// as mission_NNNN.mcap; missions resumed from --out are not flown, so not recorded.
    #[arg(long, value_name = "DIR")]
    record_dir: Option<PathBuf>,
    /// Which missions --record-dir records: indices and ranges, e.g. `0,7,10-19` (default: all).
    #[arg(long, value_name = "LIST", requires = "record_dir")]
    record_missions: Option<String>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    json: bool,
    /// Print the tables of existing results files (no mission is flown); with several, side
    /// by side, and how each fares against the first on the missions they share.
    #[arg(long, value_name = "FILE.jsonl", num_args = 1.., conflicts_with_all = ["missions", "out", "jobs"])]
    summarize: Vec<PathBuf>,
}

#[derive(Args)]
#[command(group(clap::ArgGroup::new("world").args(["scenario", "procedural"])))]
struct MissionArgs {
    /// The mission: `<Plant> <bed>...`, e.g. `Tomato 2 3 8` (separate words or one string).
    /// May be left out with a --scenario that has its own mission.
    #[arg(allow_negative_numbers = true, value_name = "PLANT BED")]
    mission: Vec<String>,
    /// Seed of the random plant configuration (without --scenario), of the image noise and of
    /// the disturbances.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Fly in a built-in scenario (eval_1..eval_6, default) or a scenario TOML file instead of a
    /// random configuration.
    #[arg(long)]
    scenario: Option<String>,
    /// Procedurally generated plants (seeded by --seed) instead of the 22 ICUAS models.
    #[arg(long)]
    procedural: bool,
    /// Wind gusts: standard deviation of the gust force, newtons (0: calm).
    #[arg(long, default_value_t = 0.0)]
    wind: f64,
    /// Odometry noise: standard deviation of the position error, metres (0: exact).
    #[arg(long, default_value_t = 0.0)]
    odometry_noise: f64,
    /// How the mission is flown: default (the project's) or paper (Szolc et al.'s: stop and
    /// hover at each viewpoint), as in `fruitcount eval`.
    #[arg(long, default_value = "default")]
    strategy: String,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    json: bool,
    /// Write the simulated flight at 50 Hz as CSV.
    #[arg(long)]
    trace: Option<PathBuf>,
    /// Draw the flight from above and from the side over the greenhouse (PNG).
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Record the mission as a ROS 2 bag (MCAP: camera images, odometry, path, detections,
    /// count and a 3-D scene) for Foxglove, ROS 2 tools and `fruitcount replay`.
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
}

#[derive(Args)]
struct PlanArgs {
    /// The species to count: Tomato, Pepper or Eggplant.
    plant: String,
    /// The beds to inspect (1..27; any order, no repeats).
    #[arg(required = true, allow_negative_numbers = true)]
    beds: Vec<i64>,
    /// Print one JSON object (order, length, duration, viewpoints, waypoints, 100 Hz trajectory).
    #[arg(long)]
    json: bool,
    /// Write the greenhouse from above with the route (SVG).
    #[arg(long)]
    svg: Option<PathBuf>,
    /// Write the 100 Hz trajectory as CSV.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Camera distance from the plant plane at the viewpoints, metres.
    #[arg(long, default_value_t = ViewParams::default().standoff_m)]
    standoff: f64,
    /// Camera height above the plant centre at the viewpoints, metres.
    #[arg(long, default_value_t = ViewParams::default().height_above_plant_m)]
    height: f64,
    /// Largest speed when passing a viewpoint, m/s (0 stops there).
    #[arg(long, default_value_t = PlanParams::default().view_speed)]
    view_speed: f64,
}

#[derive(Args)]
struct CountArgs {
    /// The colour image (PNG or JPEG).
    #[arg(long)]
    rgb: PathBuf,
    /// The depth image: .npy (float32 metres, NaN = no return; or uint16 millimetres), a
    /// 16-bit PNG in millimetres, or an 8-bit PNG in whole metres (0 = no return).
    #[arg(long)]
    depth: PathBuf,
    /// Count only this fruit (tomato, pepper or eggplant).
    #[arg(long)]
    fruit: Option<String>,
    /// Detector parameters (TOML; absent fields keep their defaults, see data/detector.toml).
    #[arg(long)]
    params: Option<PathBuf>,
    /// Print one JSON object instead of the text report.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
#[command(group(clap::ArgGroup::new("where").required(true).args(["bed", "pose"])))]
#[command(group(clap::ArgGroup::new("world").args(["scenario", "seed"])))]
struct RenderArgs {
    /// Look at this bed (1..27) from its standard viewpoint.
    #[arg(long, requires = "side")]
    bed: Option<i64>,
    /// Which aisle to look from: west (camera at low x, looking +x) or east.
    #[arg(long)]
    side: Option<AisleSide>,
    /// Explicit level UAV body pose `x,y,z,yaw` (metres, radians; yaw 0 looks along +x).
    #[arg(long, allow_hyphen_values = true)]
    pose: Option<String>,
    /// Camera distance from the plant plane for --bed, metres.
    #[arg(long, default_value_t = ViewParams::default().standoff_m)]
    standoff: f64,
    /// Camera height above the plant centre for --bed, metres.
    #[arg(long, default_value_t = ViewParams::default().height_above_plant_m)]
    height: f64,
    /// A built-in scenario (eval_1..eval_6, default) or a scenario TOML file.
    #[arg(long)]
    scenario: Option<String>,
    /// Seed of a random plant configuration (instead of --scenario).
    #[arg(long)]
    seed: Option<u64>,
    /// With --seed: procedurally generated plants instead of the 22 ICUAS models.
    #[arg(long, requires = "seed")]
    procedural: bool,
    /// Write the colour image here (PNG).
    #[arg(long)]
    rgb: Option<PathBuf>,
    /// Write the depth image here (.npy, float32 metres, NaN = no return).
    #[arg(long)]
    depth: Option<PathBuf>,
    /// Write the frame's ground truth here (JSON).
    #[arg(long)]
    truth: Option<PathBuf>,
    /// Seed of the image noise.
    #[arg(long, default_value_t = 0)]
    noise_seed: u64,
    /// Render without image noise.
    #[arg(long)]
    no_noise: bool,
    /// Render without the UAV's propellers.
    #[arg(long)]
    no_propellers: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => render(args),
        Command::Count(args) => count(args),
        Command::Plan(args) => plan(args),
        Command::Mission(args) => mission(args),
        Command::Eval(args) => eval(args),
        Command::Replay(args) => replay(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(if e.is_usage() { 2 } else { 1 })
        }
    }
}

fn plan(a: PlanArgs) -> Result<()> {
    let mission = MissionSpec::new(&a.plant, &a.beds)?;
    if !(a.standoff > 0.0 && a.standoff.is_finite() && a.height.is_finite()) {
        return Err(Error::Usage(
            "--standoff must be positive and --height finite".into(),
        ));
    }
    if !(a.view_speed >= 0.0 && a.view_speed.is_finite()) {
        return Err(Error::Usage(
            "--view-speed must be a finite speed ≥ 0".into(),
        ));
    }
    let world = fruitcount::sim::Greenhouse::icuas24()?;
    let camera = Camera::default();
    let view = ViewParams {
        standoff_m: a.standoff,
        height_above_plant_m: a.height,
    };
    let params = PlanParams {
        view_speed: a.view_speed,
        ..PlanParams::default()
    };
    let started = std::time::Instant::now();
    let p = fruitcount::plan::plan_mission(&world, &camera, &mission, &view, &params)?;
    let took = started.elapsed();
    if let Some(path) = &a.csv {
        fruitcount::io::write_text(path, &fruitcount::plan::trajectory_csv(&p))?;
    }
    if let Some(path) = &a.svg {
        let roadmap = fruitcount::plan::roadmap(&world)?;
        fruitcount::io::write_text(path, &fruitcount::plan::plan_svg(&world, &roadmap, &p))?;
    }
    if a.json {
        let report = fruitcount::plan::PlanReport::new(&mission, &p);
        let text = serde_json::to_string(&report).map_err(|e| Error::Usage(e.to_string()))?;
        println!("{text}");
        return Ok(());
    }
    let beds: Vec<String> = mission.beds.iter().map(|b| b.to_string()).collect();
    println!(
        "plan for {} {}: {} viewpoints, planned in {:.1} ms",
        mission.plant.mission_name(),
        beds.join(" "),
        p.order.len(),
        took.as_secs_f64() * 1e3
    );
    let mut route = vec!["start".to_string()];
    route.extend(
        p.order
            .iter()
            .zip(&p.view_times)
            .map(|(&i, t)| format!("{} ({t:.1} s)", p.viewpoints[i].label)),
    );
    route.push("start".into());
    println!("  route: {}", route.join(" → "));
    println!(
        "  length {:.1} m, duration {:.1} s (planned, not flown)",
        p.length_m, p.duration_s
    );
    Ok(())
}

fn mission(a: MissionArgs) -> Result<()> {
    use fruitcount::mission::{self, MissionOptions};
    // Without words, the scenario's own mission, in the world already built to read it.
    let (spec, world) = if a.mission.is_empty() {
        let (spec, world) = scenario_mission(a.scenario.as_deref())?;
        (spec, Some(world))
    } else {
        (mission::parse_words(&a.mission)?, None)
    };
    for (name, v) in [("--wind", a.wind), ("--odometry-noise", a.odometry_noise)] {
        if !(v >= 0.0 && v.is_finite()) {
            return Err(Error::Usage(format!(
                "{name} must be a finite value ≥ 0, not {v}"
            )));
        }
    }
    let strategy: fruitcount::eval::Strategy = a.strategy.parse()?;
    let mut options = MissionOptions::of_choices(
        a.scenario.as_deref(),
        a.procedural,
        a.seed,
        a.wind,
        a.odometry_noise,
    );
    strategy.apply(&mut options);
    if let Some(path) = &a.record {
        fruitcount::io::check_parent_dir(path)?;
        options.keep_images = true;
    }
    let started = std::time::Instant::now();
    let m = match world {
        Some(world) => mission::fly_mission(&spec, world, &options)?,
        None => mission::run_mission(&spec, &options)?,
    };
    let took = started.elapsed().as_secs_f64();
    if let Some(path) = &a.trace {
        fruitcount::io::write_text(path, &mission::trace_csv(&m.flight))?;
    }
    if let Some(path) = &a.plot {
        fruitcount::figure::write_png(path, &fruitcount::figure::mission_svg(&m)?)?;
    }
    if let Some(path) = &a.record {
        let r = fruitcount::record::record(&m, path)?;
        eprintln!(
            "recorded {}: {} messages, {} frames, {:.1} MB",
            r.path.display(),
            r.messages,
            r.frames,
            r.bytes as f64 / 1e6
        );
    }
    if a.json {
        let text = serde_json::to_string(&m.report).map_err(|e| Error::Usage(e.to_string()))?;
        println!("{text}");
        return Ok(());
    }
    print!("{}", mission::text_report(&m.report));
    println!(
        "simulated in {took:.2} s wall ({:.0}x real time)",
        m.report.time_s / took.max(1e-9)
    );
    Ok(())
}

fn print_summary(summary: &fruitcount::eval::Summary, json: bool, extra: &str) -> Result<()> {
    if json {
        let text = serde_json::to_string(summary).map_err(|e| Error::Usage(e.to_string()))?;
        println!("{text}");
    } else {
        print!("{}{extra}", summary.text());
    }
    Ok(())
}

fn write_plots(dir: Option<&std::path::Path>, records: &[fruitcount::eval::Record]) -> Result<()> {
    if let Some(dir) = dir {
        let paths = fruitcount::figure::write_eval_figures(dir, records)?;
        eprintln!("wrote {} figures into {}", paths.len(), dir.display());
    }
    Ok(())
}

/// Checks that figures can be written into `dir` before hours of missions are flown.
fn check_plot_dir(dir: &std::path::Path) -> Result<()> {
    let io = |e| Error::Io {
        action: "write into",
        path: dir.to_path_buf(),
        source: e,
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    let probe = dir.join(".fruitcount-write-test");
    std::fs::write(&probe, b"").map_err(io)?;
    std::fs::remove_file(&probe).map_err(io)
}

/// `fruitcount eval --summarize FILE...`.
fn summarize(paths: &[PathBuf], plots: Option<&std::path::Path>, json: bool) -> Result<()> {
    use fruitcount::eval::{self, Comparison, Summary};
    let mut all = Vec::with_capacity(paths.len());
    for path in paths {
        if !path.exists() {
            return Err(Error::Usage(format!(
                "{}: no such results file",
                path.display()
            )));
        }
        let records = eval::read_records(path)?;
        if records.is_empty() {
            return Err(Error::Usage(format!(
                "{}: holds no mission",
                path.display()
            )));
        }
        all.push(records);
    }
    if plots.is_some() && paths.len() > 1 {
        return Err(Error::Usage(
            "--plots draws one results file: give one with --summarize".into(),
        ));
    }
    if let Some(dir) = plots {
        check_plot_dir(dir)?;
    }
    if paths.len() == 1 {
        print_summary(&Summary::of(&all[0])?, json, "")?;
        return write_plots(plots, &all[0]);
    }
    let summaries = all
        .iter()
        .map(|r| Summary::of(r))
        .collect::<Result<Vec<_>>>()?;
    let against: Vec<Comparison> = all[1..]
        .iter()
        .map(|b| Comparison::of(&all[0], b))
        .collect();
    let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    if json {
        let v = serde_json::json!({
            "files": names,
            "summaries": summaries,
            "against_first": against,
        });
        println!("{v}");
    } else {
        print!("{}", eval::comparison_text(&names, &summaries, &against));
    }
    Ok(())
}

fn eval(a: EvalArgs) -> Result<()> {
    use fruitcount::eval::{self, EvalSpec, Record, Strategy, Summary};
    if !a.summarize.is_empty() {
        return summarize(&a.summarize, a.plots.as_deref(), a.json);
    }
    let missions = a.missions.unwrap_or(0);
    if missions == 0 {
        return Err(Error::Usage("--missions must be at least 1".into()));
    }
    let strategy: Strategy = a.strategy.parse()?;
    if a.jobs == Some(0) {
        return Err(Error::Usage("--jobs must be at least 1".into()));
    }
    if let Some(dir) = &a.plots {
        check_plot_dir(dir)?;
    }
    let recording = match &a.record_dir {
        Some(dir) => {
            if !dir.is_dir() {
                return Err(Error::Io {
                    action: "record into",
                    path: dir.clone(),
                    source: std::io::Error::new(
                        std::io::ErrorKind::NotFound,
                        "no such folder (create it first)",
                    ),
                });
            }
            let only = a
                .record_missions
                .as_deref()
                .map(eval::parse_indices)
                .transpose()?;
            if let Some(i) = only
                .as_ref()
                .and_then(|v| v.iter().find(|&&i| i >= missions))
            {
                return Err(Error::Usage(format!(
                    "--record-missions: mission {i} is not among the {missions} missions (0..{})",
                    missions - 1
                )));
            }
            Some(eval::Recording {
                dir: dir.clone(),
                only,
            })
        }
        None => None,
    };
    let spec = EvalSpec {
        missions,
        seed: a.seed,
        strategy,
    };
    // Earlier results: checked, never truncated; the file is only appended to.
    let (mut records, done, mut file) = match &a.out {
        Some(path) => {
            let old = eval::read_records(path)?;
            let done = eval::check_records(path, &old, &spec)?;
            let file = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(path)
                .map_err(|e| Error::Io {
                    action: "append to",
                    path: path.clone(),
                    source: e,
                })?;
            (old, done, Some((file, path.clone())))
        }
        None => (Vec::new(), Vec::new(), None),
    };
    // Missions beyond this run's range stay in the file but out of its tables.
    records.retain(|r| r.index < missions);
    let done: Vec<u64> = done.into_iter().filter(|&i| i < missions).collect();
    let todo = missions - done.len() as u64;
    if !done.is_empty() {
        eprintln!(
            "resuming: {} of {missions} missions already in the results file",
            done.len()
        );
    }
    let bar = indicatif::ProgressBar::new(todo);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} {bar:30} {pos}/{len} missions, {per_sec}, ETA {eta}  {msg}",
        )
        .map_err(|e| Error::Usage(e.to_string()))?,
    );
    let mut sum: f64 = records.iter().map(|r| r.points.total).sum();
    let mut count = records.len();
    let started = std::time::Instant::now();
    let mut new: Vec<Record> = Vec::new();
    let mut sink = |line: &str, record: &Record| -> Result<()> {
        if let Some((f, path)) = file.as_mut() {
            eval::append_line(f, path, line)?;
        }
        sum += record.points.total;
        count += 1;
        new.push(record.clone());
        bar.set_message(format!("mean score {:.2}", sum / count as f64));
        bar.inc(1);
        Ok(())
    };
    let threads = a.jobs.unwrap_or(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Usage(e.to_string()))?;
    let jobs = pool.current_num_threads();
    pool.install(|| eval::run_recorded(&spec, &done, recording.as_ref(), &mut sink))?;
    bar.finish_and_clear();
    let took = started.elapsed().as_secs_f64();
    records.extend(new);
    records.sort_by_key(|r| r.index);
    let summary = Summary::of(&records)?;
    let extra = format!(
        "flew {todo} missions in {took:.1} s on {jobs} threads ({:.2} s per mission); strategy {}, seed {}\n",
        took / (todo.max(1) as f64),
        strategy.name(),
        a.seed
    );
    eprintln!(
        "eval: {todo} missions flown in {took:.1} s ({} skipped)",
        done.len()
    );
    print_summary(&summary, a.json, &extra)?;
    write_plots(a.plots.as_deref(), &records)
}

/// The mission a scenario carries, for `fruitcount mission --scenario NAME` without words,
/// and the scenario's world.
fn scenario_mission(scenario: Option<&str>) -> Result<(MissionSpec, fruitcount::sim::World)> {
    let usage = "no mission: give `<Plant> <bed>...`, e.g. `fruitcount mission Tomato 2 3 8`";
    let Some(name) = scenario else {
        return Err(Error::Usage(usage.into()));
    };
    let world = fruitcount::sim::World::scenario(name)?;
    let m = world.config.mission.clone().ok_or_else(|| {
        Error::Usage(format!(
            "{usage} (scenario {name} has no mission of its own)"
        ))
    })?;
    let spec = MissionSpec {
        plant: m.plant,
        beds: m.beds,
    };
    Ok((spec, world))
}

fn replay(a: ReplayArgs) -> Result<()> {
    use fruitcount::replay::{self, ReplayOptions};
    let fruit = parse_fruit(a.fruit.as_deref())?;
    if !(a.pair_tolerance >= 0.0 && a.pair_tolerance.is_finite()) {
        return Err(Error::Usage(format!(
            "--pair-tolerance must be a finite time ≥ 0, not {}",
            a.pair_tolerance
        )));
    }
    let options = ReplayOptions {
        rgb_topic: a.rgb_topic,
        depth_topic: a.depth_topic,
        odom_topic: a.odom_topic,
        fruit,
        detector: fruitcount::count::load_detector(a.params.as_deref())?,
        pair_tolerance_s: a.pair_tolerance,
        thumbnails: a.sheet.is_some(),
        ..ReplayOptions::default()
    };
    if let Some(path) = &a.sheet {
        fruitcount::io::check_parent_dir(path)?;
    }
    let report = replay::replay(&a.file, &options)?;
    if let Some(path) = &a.sheet {
        replay::write_sheet(&report, path)?;
    }
    if a.json {
        let text = serde_json::to_string(&report).map_err(|e| Error::Usage(e.to_string()))?;
        println!("{text}");
    } else {
        print!("{}", replay::text_report(&report));
    }
    match &report.stopped {
        None => Ok(()),
        Some(s) => Err(Error::Format {
            path: a.file,
            message: format!("{s}; the report above covers what was read"),
        }),
    }
}

/// `--fruit NAME`.
fn parse_fruit(name: Option<&str>) -> Result<Option<Fruit>> {
    name.map(str::parse::<Fruit>)
        .transpose()
        .map_err(|e| Error::Usage(format!("--fruit: {e}")))
}

fn count(a: CountArgs) -> Result<()> {
    let fruit = parse_fruit(a.fruit.as_deref())?;
    let detector = fruitcount::count::load_detector(a.params.as_deref())?;
    let result = fruitcount::count::count_files(&a.rgb, &a.depth, fruit, &detector)?;
    let report = CountReport::new(&result, fruit);
    if a.json {
        let text =
            serde_json::to_string_pretty(&report).map_err(|e| Error::Usage(e.to_string()))?;
        println!("{text}");
        return Ok(());
    }
    let counts: Vec<String> = Fruit::ALL
        .into_iter()
        .filter(|f| fruit.is_none_or(|g| g == *f))
        .map(|f| format!("{} {}", result.count(f), f.name()))
        .collect();
    match result.plane_depth_m {
        Some(d) => println!("{} (plant plane at {d:.2} m)", counts.join(", ")),
        None => println!("{} (no plant plane found)", counts.join(", ")),
    }
    for f in &result.fruits {
        let depth = f
            .depth_m
            .map_or("no depth".to_string(), |d| format!("{d:.2} m"));
        println!(
            "  {:<8} at ({:6.1}, {:6.1}) px  {:5} px  box {}x{}  {depth}",
            f.fruit.name(),
            f.center_px[0],
            f.center_px[1],
            f.area_px,
            f.bbox.width(),
            f.bbox.height()
        );
    }
    Ok(())
}

fn render(a: RenderArgs) -> Result<()> {
    let source = match (a.scenario, a.seed) {
        (Some(s), _) => WorldSource::Scenario(s),
        (None, Some(seed)) if a.procedural => WorldSource::Procedural(seed),
        (None, Some(seed)) => WorldSource::Random(seed),
        (None, None) => WorldSource::Scenario("default".into()),
    };
    let pose = match (a.bed, a.side, a.pose) {
        (Some(bed), Some(side), None) => {
            if !(a.standoff > 0.0 && a.standoff.is_finite() && a.height.is_finite()) {
                return Err(Error::Usage(
                    "--standoff must be positive and --height finite".into(),
                ));
            }
            ViewPose::Bed {
                bed: BedId::new(bed)?,
                side,
                view: ViewParams {
                    standoff_m: a.standoff,
                    height_above_plant_m: a.height,
                },
            }
        }
        (None, None, Some(p)) => view::parse_pose(&p)?,
        _ => {
            return Err(Error::Usage(
                "give either --bed with --side, or --pose".into(),
            ));
        }
    };
    if a.rgb.is_none() && a.depth.is_none() && a.truth.is_none() {
        return Err(Error::Usage(
            "nothing to write: give --rgb, --depth and/or --truth".into(),
        ));
    }
    let world = source.build()?;
    let camera = Camera::default();
    let options = RenderOptions {
        noise_sigma: if a.no_noise {
            0.0
        } else {
            RenderOptions::default().noise_sigma
        },
        seed: a.noise_seed,
        propellers: !a.no_propellers,
    };
    let v = view::render_view(&world, &camera, &pose, &options)?;
    let f = &v.frame;
    if let Some(path) = &a.rgb {
        fruitcount::io::write_png_rgb(path, &f.rgb, f.width, f.height)?;
    }
    if let Some(path) = &a.depth {
        fruitcount::io::write_npy_f32(path, &f.depth, f.height, f.width)?;
    }
    let counts = v.truth.counts(1);
    if let Some(path) = &a.truth {
        let t = f.world_from_camera.translation.vector;
        let json = serde_json::json!({
            "scenario": world.config.name,
            "pose": {
                "position": [v.pose.position.x, v.pose.position.y, v.pose.position.z],
                "roll": v.pose.roll, "pitch": v.pose.pitch, "yaw": v.pose.yaw,
            },
            "camera": {"position": [t.x, t.y, t.z], "intrinsics": camera.intrinsics},
            "counts": Species::ALL.iter().map(|s| (s.name().to_string(), counts[s.index()].into())).collect::<serde_json::Map<String, serde_json::Value>>(),
            "fruits": v.truth.fruits,
            "pixel_counts": v.truth.pixel_counts,
        });
        let text = serde_json::to_string_pretty(&json).map_err(|e| Error::Usage(e.to_string()))?;
        fruitcount::io::write_text(
            path,
            &(text
                + "
"),
        )?;
    }
    let written: Vec<String> = [&a.rgb, &a.depth, &a.truth]
        .into_iter()
        .flatten()
        .map(|p| p.display().to_string())
        .collect();
    println!(
        "rendered {} from ({:.2}, {:.2}, {:.2}) yaw {:.2}: {} tomato, {} pepper, {} eggplant visible; wrote {}",
        world.config.name,
        v.pose.position.x,
        v.pose.position.y,
        v.pose.position.z,
        v.pose.yaw,
        counts[0],
        counts[1],
        counts[2],
        written.join(", ")
    );
    Ok(())
}
