//! `fruitcount`: the command line of the fruitcount project.
//!
//! A thin shell over the `fruitcount` library: [`args`] parses the command line, each command
//! here turns its arguments into the library's request (`fruitcount::request`), runs it and
//! prints. Every rule on the values lives in the request, shared with Python. Every failure
//! becomes one `error: ...` line on stderr and a non-zero exit: 2 for the user's input, 1 for
//! anything else (an unwritable file, a bug).

mod args;

use args::{
    CalibrateArgs, Cli, Command, CountArgs, EvalArgs, MissionArgs, NodeArgs, PlanArgs, RenderArgs,
    ReplayArgs, SimArgs,
};
use clap::Parser;
use fruitcount::count::CountReport;
use fruitcount::request::{
    CalibrateRequest, EvalRequest, MissionRequest, PlanRequest, RenderRequest, ReplayRequest,
};
use fruitcount::{Error, Result, to_json};
use std::process::ExitCode;

/// Writes to standard output. A reader that has gone away (`fruitcount … | head`) ends the
/// program quietly with status 0, as ripgrep does, instead of a panic; any other write error is
/// one `error:` line and status 1.
macro_rules! out {
    ($($arg:tt)*) => {
        write_stdout(format_args!($($arg)*), false)
    };
}

/// [`out!`] with a newline.
macro_rules! outln {
    ($($arg:tt)*) => {
        write_stdout(format_args!($($arg)*), true)
    };
}

fn write_stdout(args: std::fmt::Arguments<'_>, newline: bool) {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    let written = stdout
        .write_fmt(args)
        .and_then(|()| {
            if newline {
                stdout.write_all(b"\n")
            } else {
                Ok(())
            }
        })
        .and_then(|()| stdout.flush());
    if let Err(e) = written {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: writing to standard output: {e}");
        std::process::exit(1);
    }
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
        Command::Calibrate(args) => calibrate(args),
        Command::Node(args) => node(args),
        Command::Sim(args) => sim(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(if e.is_usage() { 2 } else { 1 })
        }
    }
}

fn calibrate(a: CalibrateArgs) -> Result<()> {
    let report = CalibrateRequest {
        images: a.images,
        labels: a.labels,
        map: a.map,
        params: fruitcount::count::ParamsSource::file(a.params.as_deref()),
        out: Some(a.out),
    }
    .validate()?
    .run()?;
    if a.json {
        outln!("{}", to_json(&report)?);
    } else {
        outln!("{}", report.text());
    }
    Ok(())
}

fn plan(a: PlanArgs) -> Result<()> {
    let done = PlanRequest {
        plant: a.plant,
        beds: a.beds,
        standoff_m: a.standoff,
        height_m: a.height,
        view_speed: a.view_speed,
        camera: camera_source(a.camera),
        csv: a.csv,
        svg: a.svg,
    }
    .run()?;
    if a.json {
        outln!("{}", done.report_json(false)?);
        return Ok(());
    }
    let (mission, p) = (&done.mission, &done.plan);
    let beds: Vec<String> = mission.beds.iter().map(|b| b.to_string()).collect();
    outln!(
        "plan for {} {}: {} viewpoints, planned in {:.1} ms",
        mission.plant.mission_name(),
        beds.join(" "),
        p.order.len(),
        done.wall_s * 1e3
    );
    let mut route = vec!["start".to_string()];
    route.extend(
        p.order
            .iter()
            .zip(&p.view_times)
            .map(|(&i, t)| format!("{} ({t:.1} s)", p.viewpoints[i].label)),
    );
    route.push("start".into());
    outln!("  route: {}", route.join(" → "));
    outln!(
        "  length {:.1} m, duration {:.1} s (planned, not flown)",
        p.length_m,
        p.duration_s
    );
    let (least, most) = (
        p.choices.iter().copied().min().unwrap_or(1),
        p.choices.iter().copied().max().unwrap_or(1),
    );
    if most > 1 {
        outln!(
            "  views: each face's chosen among the viewpoints that cover it ({least}–{most} a face, {} in all)",
            p.choices.iter().sum::<usize>()
        );
    } else {
        outln!("  views: the standard view of each face");
    }
    for line in fruitcount::plan::uncovered_lines(&done.uncovered) {
        outln!("  uncovered: {line}");
    }
    let b = &done.bound;
    outln!(
        "  bound: no flight through these views is shorter than {:.1} m or faster than {:.1} s (best score {:.2}); from anywhere a frame counts, {:.1} m and {:.1} s (best {:.2})",
        b.views.distance_m,
        b.views.time_s,
        b.views.best,
        b.anywhere.distance_m,
        b.anywhere.time_s,
        b.anywhere.best
    );
    Ok(())
}

fn mission(a: MissionArgs) -> Result<()> {
    if a.ros2 {
        return mission_ros2(a);
    }
    let done = MissionRequest {
        mission: a.mission,
        scenario: a.scenario,
        procedural: a.procedural,
        world: a.world,
        seed: a.seed,
        wind_n: a.wind,
        odometry_noise_m: a.odometry_noise,
        strategy: a.strategy,
        camera: camera_source(a.camera),
        faults: a.faults,
        fault: a.fault,
        record: a.record,
        trace: a.trace,
        plot: a.plot,
        stream_hz: a.stream.unwrap_or(0.0),
    }
    .validate()?
    .run()?;
    if let Some(r) = &done.recording {
        eprintln!(
            "recorded {}: {} messages, {} frames, {:.1} MB",
            r.path.display(),
            r.messages,
            r.frames,
            r.bytes as f64 / 1e6
        );
    }
    let report = &done.mission.report;
    if a.json {
        outln!("{}", to_json(report)?);
        return Ok(());
    }
    out!("{}", fruitcount::mission::text_report(report));
    outln!(
        "simulated in {:.2} s wall ({:.0}x real time)",
        done.wall_s,
        report.time_s / done.wall_s.max(1e-9)
    );
    Ok(())
}

fn eval(a: EvalArgs) -> Result<()> {
    if !a.summarize.is_empty() {
        let (summarized, figures) =
            fruitcount::request::summarize(&a.summarize, a.plots.as_deref())?;
        if a.json {
            outln!("{}", summarized.to_json()?);
        } else {
            out!("{}", summarized.text());
        }
        report_figures(a.plots.as_deref(), &figures);
        return Ok(());
    }
    let job = EvalRequest {
        missions: a.missions.unwrap_or(0),
        seed: a.seed,
        jobs: a.jobs,
        strategy: a.strategy,
        settings: a
            .settings
            .as_deref()
            .map(fruitcount::settings::Settings::load)
            .transpose()?,
        set: a.set,
        faults: a.faults,
        fault: a.fault,
        camera: a.camera,
        world: a.world,
        out: a.out,
        plots: a.plots.clone(),
        record_dir: a.record_dir,
        record_missions: a.record_missions,
    }
    .validate()?;
    let spec = job.spec.clone();
    if let Some(w) = job.resume_warning() {
        eprintln!("warning: {w}");
    }
    if !job.done.is_empty() {
        eprintln!(
            "resuming: {} of {} missions already in the results file",
            job.done.len(),
            spec.missions
        );
    }
    let bar = indicatif::ProgressBar::new(job.todo());
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} {bar:30} {pos}/{len} missions, {per_sec}, ETA {eta}  {msg}",
        )
        .map_err(Error::internal)?,
    );
    let done = job.run(&mut |p| {
        bar.set_message(format!("mean score {:.2}", p.mean_total));
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    eprintln!(
        "eval: {} missions flown in {:.1} s ({} skipped)",
        done.flown, done.wall_s, done.skipped
    );
    if a.json {
        outln!("{}", to_json(&done.summary)?);
    } else {
        out!("{}{}", done.summary.text(), done.footer(&spec));
    }
    report_figures(a.plots.as_deref(), &done.figures);
    Ok(())
}

fn report_figures(dir: Option<&std::path::Path>, figures: &[std::path::PathBuf]) {
    if let Some(dir) = dir {
        eprintln!("wrote {} figures into {}", figures.len(), dir.display());
    }
}

/// A flag set by Ctrl-C (SIGINT) or SIGTERM, so that a node stops cleanly with its summary.
fn stop_on_ctrl_c() -> Result<&'static std::sync::atomic::AtomicBool> {
    static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    ctrlc::set_handler(|| STOP.store(true, std::sync::atomic::Ordering::Relaxed))
        .map_err(|e| Error::Usage(format!("cannot watch for Ctrl-C: {e}")))?;
    Ok(&STOP)
}

/// ROS 2's console format on stderr: `[LEVEL] [seconds] [node]: message`.
fn ros_log(node: &'static str) -> impl FnMut(fruitcount::replay::Level, &str) {
    let start = std::time::Instant::now();
    move |level, line| {
        eprintln!(
            "[{}] [{:.3}] [{node}]: {line}",
            level.word(),
            start.elapsed().as_secs_f64()
        );
    }
}

/// `mission --ros2`: the strategy as a ROS 2 stack.
fn mission_ros2(a: MissionArgs) -> Result<()> {
    let in_process = [
        (a.scenario.is_some(), "--scenario"),
        (a.procedural, "--procedural"),
        (a.world.is_some(), "--world"),
        (a.seed != 0, "--seed"),
        (a.wind != 0.0, "--wind"),
        (a.odometry_noise != 0.0, "--odometry-noise"),
        (a.strategy != "default", "--strategy"),
        (a.trace.is_some(), "--trace"),
        (a.plot.is_some(), "--plot"),
        (
            a.faults.is_some() || !a.fault.is_empty(),
            "--faults/--fault",
        ),
    ];
    if let Some((_, flag)) = in_process.iter().find(|(given, _)| *given) {
        return Err(Error::Usage(format!(
            "{flag} is the world's, not the stack's: with --ros2 give it to `fruitcount sim --ros2`"
        )));
    }
    let job = fruitcount::request::StackRequest {
        mission: a.mission,
        domain_id: a.domain_id,
        camera: camera_source(a.camera),
        remap: a.remap,
        record: a.record,
    }
    .validate()?;
    let stop = stop_on_ctrl_c()?;
    let start = std::time::Instant::now();
    let log = move |who: &str, level: fruitcount::replay::Level, line: &str| {
        eprintln!(
            "[{}] [{:.3}] [{who}]: {line}",
            level.word(),
            start.elapsed().as_secs_f64()
        );
    };
    let summary = fruitcount::serve::stack::run(&job, stop, &log)?;
    if a.json {
        outln!("{}", to_json(&summary)?);
        return Ok(());
    }
    let node = summary.node.as_ref();
    outln!(
        "{}: counted {}{}, {} legs flown in {:.1} s of wall time; stopped: {}",
        summary.mission.as_deref().unwrap_or("no mission"),
        node.and_then(|n| n.count)
            .map_or("nothing".to_string(), |c| c.to_string()),
        if summary.triggered {
            " (triggered at home)"
        } else {
            ""
        },
        summary.legs,
        summary.wall_s,
        summary.stopped
    );
    if let Some(s) = &summary.score {
        outln!("referee: {s}");
    }
    Ok(())
}

fn sim(a: SimArgs) -> Result<()> {
    if !a.ros2 {
        return Err(Error::Usage(
            "sim serves the world over a middleware: give --ros2 (the only one so far)".into(),
        ));
    }
    let job = fruitcount::request::SimRequest {
        world: MissionRequest {
            mission: a.mission,
            scenario: a.scenario,
            procedural: a.procedural,
            world: a.world,
            seed: a.seed,
            wind_n: a.wind,
            odometry_noise_m: a.odometry_noise,
            camera: camera_source(a.camera),
            faults: a.faults,
            fault: a.fault,
            ..MissionRequest::default()
        },
        domain_id: a.domain_id,
        remap: a.remap,
        rate: a.rate,
        camera_hz: a.camera_hz,
        duration_s: a.duration,
        record: a.record,
    }
    .validate()?;
    let stop = stop_on_ctrl_c()?;
    let summary = fruitcount::serve::run(&job, stop, &mut ros_log("fruitcount_sim"))?;
    if a.json {
        outln!("{}", to_json(&summary)?);
        return Ok(());
    }
    match &summary.score {
        Some(r) => outln!("{}: {r}", r.mission),
        None => outln!("{}: no run ended", summary.mission),
    }
    outln!(
        "{:.1} s of sim time in {:.1} s of wall time ({:.2}x real time), {} frames, {} tracker inputs; stopped: {}",
        summary.sim_time_s,
        summary.wall_s,
        summary.real_time_factor,
        summary.frames,
        summary.commands,
        summary.stopped
    );
    Ok(())
}

fn node(a: NodeArgs) -> Result<()> {
    let job = fruitcount::request::NodeRequest {
        domain_id: a.domain_id,
        remap: a.remap,
        use_sim_time: a.use_sim_time,
        no_depth: a.no_depth,
        mission: a.mission,
        fruit: a.fruit,
        params: fruitcount::count::ParamsSource::file(a.params.as_deref()),
        pair_tolerance_s: Some(a.pair_tolerance),
        duration_s: a.duration,
        exit_after_count: a.exit_after_count,
        record: a.record,
    }
    .validate()?;
    let stop = stop_on_ctrl_c()?;
    let status = fruitcount::node::NodeStatus::new();
    let summary = fruitcount::node::run(&job, stop, &status, &mut ros_log("fruitcount_node"))?;
    if a.json {
        outln!("{}", to_json(&summary)?);
        return Ok(());
    }
    let count = match (summary.count, summary.published) {
        (Some(c), true) => format!("count {c} published on /fruit_count"),
        (Some(c), false) => format!("count {c}, not published"),
        (None, _) => "no count".to_string(),
    };
    outln!(
        "{count} ({}), {} frames; stopped: {}",
        summary.mission.as_deref().unwrap_or("no mission"),
        summary.frames,
        summary.stopped
    );
    if let (Some(m), Some(p)) = (summary.latency_median_ms, summary.latency_p95_ms) {
        outln!(
            "detections published {m:.2} ms after their images were taken (median; 95th percentile {p:.2} ms)"
        );
    }
    Ok(())
}

fn replay(a: ReplayArgs) -> Result<()> {
    let job = ReplayRequest {
        file: a.file,
        rgb_topic: a.rgb_topic,
        depth_topic: a.depth_topic,
        no_depth: a.no_depth,
        odom_topic: a.odom_topic,
        fruit: a.fruit,
        params: fruitcount::count::ParamsSource::file(a.params.as_deref()),
        pair_tolerance_s: a.pair_tolerance,
        sheet: a.sheet,
    }
    .validate()?;
    let report = job.run()?;
    if a.json {
        outln!("{}", to_json(&report)?);
    } else {
        out!("{}", fruitcount::replay::text_report(&report));
    }
    match &report.stopped {
        None => Ok(()),
        Some(s) => Err(Error::Format {
            path: job.file().to_path_buf(),
            message: format!("{s}; the report above covers what was read"),
        }),
    }
}

fn count(a: CountArgs) -> Result<()> {
    let fruit = fruitcount::request::parse_fruit(a.fruit.as_deref())?;
    let detector = fruitcount::count::ParamsSource::file(a.params.as_deref()).detector()?;
    let result = fruitcount::count::count_files(&a.rgb, a.depth.as_deref(), fruit, &detector)?;
    let report = CountReport::new(&result, fruit);
    if a.json {
        let text = serde_json::to_string_pretty(&report).map_err(Error::internal)?;
        outln!("{text}");
        return Ok(());
    }
    out!(
        "{}",
        fruitcount::count::text_report(&result, fruit, a.depth.is_some())
    );
    Ok(())
}

fn camera_source(name: Option<String>) -> fruitcount::cameras::CameraSource {
    name.map_or(
        fruitcount::cameras::CameraSource::Ideal,
        fruitcount::cameras::CameraSource::Named,
    )
}

fn render(a: RenderArgs) -> Result<()> {
    let done = RenderRequest {
        bed: a.bed,
        side: a.side,
        pose: a.pose,
        standoff_m: a.standoff,
        height_m: a.height,
        scenario: a.scenario,
        seed: a.seed,
        procedural: a.procedural,
        world: a.world,
        mission: a.mission,
        noise_seed: a.noise_seed,
        noise: !a.no_noise,
        propellers: !a.no_propellers,
        camera: camera_source(a.camera),
        velocity: match &a.velocity {
            Some(v) => fruitcount::view::parse_vector(v, "velocity")?,
            None => [0.0; 3],
        },
        rgb: a.rgb.clone(),
        depth: a.depth.clone(),
        truth: a.truth.clone(),
        coco: a.coco.clone(),
        needs_output: true,
    }
    .run()?;
    let counts = done.view.truth.counts(1);
    let written: Vec<String> = [&a.rgb, &a.depth, &a.truth, &a.coco]
        .into_iter()
        .flatten()
        .map(|p| p.display().to_string())
        .collect();
    let pose = &done.view.pose;
    outln!(
        "rendered {} from ({:.2}, {:.2}, {:.2}) yaw {:.2}: {} tomato, {} pepper, {} eggplant visible; wrote {}",
        done.world.config.name,
        pose.position.x,
        pose.position.y,
        pose.position.z,
        pose.yaw,
        counts[0],
        counts[1],
        counts[2],
        written.join(", ")
    );
    Ok(())
}
