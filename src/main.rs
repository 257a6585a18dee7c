//! `icgvins`: the command line. Thin: every command calls into the library.
use clap::{Args, Parser, Subcommand, ValueEnum};
use icgvins::config::Config;
use icgvins::config::Mode;
use icgvins::eval::{self, Alignment};
use icgvins::io::IoError;
use icgvins::pipeline::frontend_sim;
use icgvins::pipeline::replay;
use icgvins::sim::scenario::Scenario;
use icgvins::sim::sequence::write_sequence;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "icgvins", version, about = "INS-centric GNSS-visual-inertial navigation (IC-GVINS) in Rust")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
    /// More log: debug messages too.
    #[arg(short, long, global = true, conflicts_with = "quiet")]
    verbose: bool,
    /// Less log: warnings and errors only.
    #[arg(short, long, global = true)]
    quiet: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum ModeArg {
    Gvins,
    Vins,
    Gins,
}

#[derive(Clone, Copy, ValueEnum)]
enum BenchArg {
    Frontend,
}

#[derive(Clone, Copy, ValueEnum)]
enum AlignArg {
    Se3,
    None,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run the estimator on recorded data and write trajectory.tum, keyframes.tum, gvins.nav, summary.json.
    Run(RunArgs),
    /// Simulate a sequence: sequence.bag (IMU, GNSS, rendered camera images), groundtruth.tum, config.yaml.
    Sim(SimArgs),
    /// Convert a KAIST Complex Urban sequence (its own folder layout: sensor_data/, image/,
    /// calibration/, global_pose.csv) into kaist.bag (/imu0, /gnss0, /cam0, and /cam1 with
    /// image/stereo_right and calibration/right.yaml), groundtruth.tum and config.yaml in --out.
    Kaist(KaistArgs),
    /// The live ROS 1 node: subscribes the config's IMU, GNSS and image topics, publishes
    /// ~odometry (every IMU sample), ~path, ~landmarks and /tf, and writes the output files into
    /// --out (complete on SIGINT). Under roslaunch: `args="ros --config $(arg config)"`.
    Ros(RosArgs),
    /// Benchmarks that print figures (release build): `frontend` runs the visual front end on a
    /// rendered scenario with truth priors, INS-aided and not, and prints per-frame times and tracking.
    Bench(BenchArgs),
    /// Damaged copies of a bag for the fault-injection suite: one `<fault>.bag` per fault (IMU gaps,
    /// time going backwards, duplicated stamps, NaN/Inf readings, a camera blackout, corrupt,
    /// unsupported and wrongly sized images, GNSS jumps and absurd std, a 120 s GNSS outage, a
    /// truncated bag, a corrupt chunk, a damaged header), clean.bag and faults.json in --out.
    Faults(FaultsArgs),
    /// ATE (m) and ARE (deg) of an estimate against ground truth (TUM or EuRoC ASL files).
    Eval(EvalArgs),
    /// Consistency over Monte-Carlo runs: the averaged NEES of the newest window node's position,
    /// attitude and yaw (each run's `covariance.txt`, from `output_covariance: true`) against its
    /// truth, and the share of the run inside the 95 % chi-square band.
    Nees(NeesArgs),
}

#[derive(Args)]
struct NeesArgs {
    /// Each run's truth (TUM or EuRoC ASL), in the order of --cov; one truth serves every run.
    #[arg(long, required = true, num_args = 1..)]
    gt: Vec<PathBuf>,
    /// Each run's covariance.txt.
    #[arg(long, required = true, num_args = 1..)]
    cov: Vec<PathBuf>,
    /// Width of the time bins the runs are averaged in (s).
    #[arg(long, default_value_t = 1.0)]
    bin: f64,
    /// Only the bins from this many seconds after the truth's start (the initialization's first
    /// seconds are not the steady state).
    #[arg(long, default_value_t = 0.0)]
    from: f64,
    #[arg(long)]
    json: Option<PathBuf>,
    /// An SVG of the averaged NEES over time with its bands.
    #[arg(long)]
    plot: Option<PathBuf>,
}

#[derive(Args)]
struct RunArgs {
    #[arg(long)]
    config: PathBuf,
    /// A ROS 1 bag with the config's topics (instead of --imu/--gnss).
    #[arg(long, conflicts_with_all = ["imu", "gnss"], required_unless_present_all = ["imu", "gnss"])]
    bag: Option<PathBuf>,
    /// IMU file: EuRoC ASL data.csv (rates) or i2Nav text (increments).
    #[arg(long, requires = "gnss")]
    imu: Option<PathBuf>,
    /// GNSS file: t lat lon h std_n std_e std_d.
    #[arg(long, requires = "imu")]
    gnss: Option<PathBuf>,
    #[arg(long)]
    out: PathBuf,
    /// gvins (camera, IMU, GNSS), vins (GNSS only to initialize), gins (no camera). Default:
    /// gvins when the config has a `cam0`, else gins.
    #[arg(long, value_enum)]
    mode: Option<ModeArg>,
    /// Process at the data's pace, dropping (and counting) frames the front end cannot keep up
    /// with; the default is as fast as possible and deterministic.
    #[arg(long)]
    realtime: bool,
    /// Ground truth (TUM or EuRoC ASL): prints the real-time output's ATE/ARE (SE3-aligned).
    #[arg(long)]
    gt: Option<PathBuf>,
    /// With --gt: an SVG of the trajectory against the truth and the error over time.
    #[arg(long, requires = "gt")]
    plot: Option<PathBuf>,
}

#[derive(Args)]
struct SimArgs {
    /// A built-in scenario: urban, robot, robot-hard, euroc, or one of the first three with
    /// `-stereo` (the same plus a second camera). The sequence's scenario.yaml is its spec.
    #[arg(long, conflicts_with = "spec", required_unless_present = "spec")]
    scenario: Option<String>,
    /// A scenario spec in YAML.
    #[arg(long)]
    spec: Option<PathBuf>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Length in seconds (the scenario's own when absent).
    #[arg(long)]
    duration: Option<f64>,
    /// IMU and GNSS only: skip the camera even if the scenario has one.
    #[arg(long)]
    no_camera: bool,
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args)]
struct FaultsArgs {
    #[arg(long)]
    bag: PathBuf,
    #[arg(long)]
    out: PathBuf,
    /// Chooses the random bytes of the corrupt chunk and the damaged header.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Only these faults (comma-separated names; all when absent).
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
}

#[derive(Args)]
struct KaistArgs {
    /// The sequence's folder (the one holding sensor_data/ and calibration/).
    #[arg(long)]
    root: PathBuf,
    #[arg(long)]
    out: PathBuf,
    /// Seconds after the first IMU sample to start from.
    #[arg(long, default_value_t = 0.0)]
    start: f64,
    /// Seconds to convert (all when absent).
    #[arg(long)]
    duration: Option<f64>,
    /// IMU and GPS only.
    #[arg(long)]
    no_images: bool,
}

#[derive(Args)]
struct RosArgs {
    #[arg(long)]
    config: PathBuf,
    /// Output directory (default: the config's `outputpath`, else ./icgvins_output).
    #[arg(long)]
    out: Option<PathBuf>,
    #[arg(long, value_enum)]
    mode: Option<ModeArg>,
}

#[derive(Args)]
struct BenchArgs {
    #[arg(value_enum)]
    what: BenchArg,
    #[arg(long, default_value = "robot")]
    scenario: String,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Camera time span `[from, to)` in s; statistics from `measure_from`.
    #[arg(long, default_value_t = 12.0)]
    from: f64,
    #[arg(long, default_value_t = 60.0)]
    to: f64,
    #[arg(long, default_value_t = 17.0)]
    measure_from: f64,
    /// Feature budget (the paper: 120 for the robot, 200 for KAIST).
    #[arg(long)]
    features: Option<usize>,
    #[arg(long)]
    json: Option<PathBuf>,
}

#[derive(Args)]
struct EvalArgs {
    #[arg(long)]
    gt: PathBuf,
    #[arg(long)]
    est: PathBuf,
    #[arg(long, value_enum, default_value = "se3")]
    align: AlignArg,
    #[arg(long)]
    json: Option<PathBuf>,
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Only the truth between T0 and T1 seconds after its first pose (an outage's stretch; with
    /// `--align none` the errors there are the ones the run had, not ones an alignment spread).
    #[arg(long, num_args = 2, value_names = ["T0", "T1"])]
    span: Option<Vec<f64>>,
}

/// Where the time of a run went, one row a stage.
fn timing_table(s: &icgvins::pipeline::summary::Summary) -> String {
    let ms = |v: Option<f64>| v.map(|x| format!("{x:9.2}")).unwrap_or_else(|| format!("{:>9}", "-"));
    let mut t = format!("{:<22}{:>9}{:>9}{:>9}\n", "stage", "median", "p95", "count");
    t += &format!("{:<22}{}{}{:>9}\n", "front end (ms/frame)", ms(s.frontend_ms.median), ms(s.frontend_ms.p95), s.frames);
    t += &format!("{:<22}{}{}{:>9}\n", "FGO (ms/node)", ms(s.fgo_ms.median), ms(s.fgo_ms.p95), s.keyframes);
    t += &format!(
        "{:<22}{:>9.2} s for {:.1} s of data: {:.1}x real time, {} frames dropped\n",
        "wall",
        s.wall_s,
        s.data_s,
        s.data_s / s.wall_s.max(1e-9),
        s.dropped_frames
    );
    t
}

/// The mode asked for, else gvins when there is a camera to use, else gins.
fn mode_of(arg: Option<ModeArg>, camera: bool) -> Mode {
    match arg {
        Some(ModeArg::Gvins) => Mode::Gvins,
        Some(ModeArg::Vins) => Mode::Vins,
        Some(ModeArg::Gins) => Mode::Gins,
        None if camera => Mode::Gvins,
        None => Mode::Gins,
    }
}

fn run(cli: Cli) -> Result<(), Box<dyn std::error::Error>> {
    match cli.cmd {
        Cmd::Run(a) => run_cmd(a),
        Cmd::Sim(a) => sim_cmd(a),
        Cmd::Kaist(a) => kaist_cmd(a),
        Cmd::Ros(a) => ros_cmd(a),
        Cmd::Bench(a) => bench_cmd(a),
        Cmd::Eval(a) => eval_cmd(a),
        Cmd::Nees(a) => nees_cmd(a),
        Cmd::Faults(a) => faults_cmd(a),
    }
}

fn run_cmd(a: RunArgs) -> Result<(), Box<dyn std::error::Error>> {
    let RunArgs { config, bag, imu, gnss, out, mode, realtime, gt, plot } = a;
    let cfg = Config::load(&config)?;
    let mode = mode_of(mode, cfg.cam0.is_some() && bag.is_some());
    // Ctrl-C: the replay stops at the next sample and finishes every file; a second one exits at once.
    // Without a handler (one already installed) Ctrl-C still stops the run, only less cleanly.
    if let Err(e) = ctrlc::set_handler(|| {
        if icgvins::pipeline::stop::request_stop() {
            std::process::exit(130);
        }
    }) {
        log::warn!("cannot catch Ctrl-C ({e}); an interrupted run leaves its files cut");
    }
    let s = match (bag, imu, gnss) {
        (Some(bag), _, _) => replay::run_bag(&cfg, &bag, &out, mode, realtime)?,
        (None, Some(imu), Some(gnss)) => replay::run_files(&cfg, &imu, &gnss, &out, mode)?,
        _ => return Err("give --bag, or --imu and --gnss".into()),
    };
    let init = s.init_time_s.map(|t| format!("initialized after {t:.2} s")).unwrap_or_else(|| "never initialized".into());
    let fgo = s.fgo_ms.median.map(|m| format!("FGO median {m:.2} ms")).unwrap_or_else(|| "no FGO ran".into());
    println!(
        "{} IMU samples, {} GNSS fixes ({} used), {} keyframes; {init}; {:.1} s of data in {:.2} s ({:.0}x real time); {fgo}",
        s.imu_samples,
        s.gnss_fixes,
        s.gnss_used,
        s.keyframes,
        s.data_s,
        s.wall_s,
        s.data_s / s.wall_s.max(1e-9),
    );
    if !s.anomalies.is_empty() {
        println!("anomalies: {:?}", s.anomalies);
    }
    print!("{}", timing_table(&s));
    if let Some(gt) = gt {
        let reference = icgvins::io::read_trajectory(&gt)?;
        let estimate = icgvins::io::read_trajectory(&out.join("trajectory.tum"))?;
        let m = eval::evaluate(&reference, &estimate, Alignment::Se3)?;
        println!("against {}: ATE {:.4} m  ARE {:.4} deg ({} poses, SE3-aligned)", gt.display(), m.ate_m, m.are_deg, m.pairs);
        if let Some(w) = &m.warning {
            log::warn!("{w}");
        }
        if let Some(p) = plot {
            std::fs::write(&p, eval::plot_svg(&reference, &estimate, Alignment::Se3)?).map_err(|e| IoError::write(&p, e))?;
            println!("plot: {}", p.display());
        }
    }
    if s.interrupted {
        return Err(format!("interrupted; the outputs in {} hold what was processed", out.display()).into());
    }
    if s.frontend_panicked {
        return Err(format!("the front-end thread panicked; the outputs in {} hold what was processed", out.display()).into());
    }
    Ok(())
}

fn faults_cmd(a: FaultsArgs) -> Result<(), Box<dyn std::error::Error>> {
    use icgvins::faults::{write_faults, Fault};
    let mut faults = Vec::new();
    for name in &a.only {
        let names: Vec<&str> = Fault::ALL.iter().map(|f| f.name()).collect();
        faults.push(Fault::from_name(name).ok_or_else(|| format!("unknown fault `{name}` (known: {})", names.join(", ")))?);
    }
    let m = write_faults(&a.bag, &a.out, &faults, a.seed)?;
    for w in &m.faults {
        let at = w.window_s.map(|[a, b]| format!(" over [{a:.1}, {b:.1}) s")).unwrap_or_default();
        println!("{:<22} {} ({} changed{at})", w.fault, w.what, w.changed);
    }
    Ok(())
}

fn sim_cmd(a: SimArgs) -> Result<(), Box<dyn std::error::Error>> {
    let SimArgs { scenario, spec, seed, duration, no_camera, out } = a;
    let mut s = match (scenario, spec) {
        (Some(name), _) => {
            Scenario::builtin(&name).ok_or_else(|| format!("unknown scenario `{name}` (built in: {})", Scenario::BUILTINS.join(", ")))?
        }
        (None, Some(path)) => {
            let text = std::fs::read_to_string(&path).map_err(|e| IoError::read(&path, e))?;
            Scenario::from_yaml(&text).map_err(|e| format!("spec {}: {e}", path.display()))?
        }
        (None, None) => return Err("give --scenario or --spec".into()),
    };
    if no_camera {
        s.camera = None;
    }
    let r = write_sequence(&s, duration, seed, &out)?;
    println!(
        "{:.0} s, {:.0} m: {} images, {} IMU and {} GNSS messages ({} multipath outliers) in {}",
        r.duration,
        r.distance,
        r.images,
        r.imu_messages,
        r.gnss_messages,
        r.outliers,
        out.join("sequence.bag").display()
    );
    Ok(())
}

fn kaist_cmd(a: KaistArgs) -> Result<(), Box<dyn std::error::Error>> {
    let KaistArgs { root, out, start, duration, no_images } = a;
    let r = icgvins::io::kaist::convert(&root, &out, &icgvins::io::kaist::Options { start, duration, images: !no_images })?;
    println!(
        "{:.0} s: {} IMU samples, {} GPS fixes, {} images, {} truth poses in {}",
        r.duration,
        r.imu,
        r.fixes,
        r.images,
        r.truth,
        out.display()
    );
    if !r.anomalies.by_name().is_empty() {
        println!("skipped: {:?}", r.anomalies.by_name());
    }
    Ok(())
}

fn ros_cmd(a: RosArgs) -> Result<(), Box<dyn std::error::Error>> {
    let RosArgs { config, out, mode } = a;
    let cfg = Config::load(&config)?;
    let mode = mode_of(mode, cfg.cam0.is_some());
    if mode != Mode::Gins {
        cfg.camera()?;
    }
    let out =
        out.unwrap_or_else(|| if cfg.outputpath.is_empty() { PathBuf::from("icgvins_output") } else { PathBuf::from(&cfg.outputpath) });
    let s = icgvins::ros::node::run(&cfg, &out, mode)?;
    println!(
        "{} IMU samples, {} GNSS fixes, {} frames ({} dropped), {} nodes; outputs in {}",
        s.imu_samples,
        s.gnss_fixes,
        s.frames,
        s.dropped_frames,
        s.keyframes,
        out.display()
    );
    Ok(())
}

fn bench_cmd(a: BenchArgs) -> Result<(), Box<dyn std::error::Error>> {
    let BenchArgs { what: BenchArg::Frontend, scenario, seed, from, to, measure_from, features, json } = a;
    let s = Scenario::builtin(&scenario)
        .ok_or_else(|| format!("unknown scenario `{scenario}` (built in: {})", Scenario::BUILTINS.join(", ")))?;
    let n = features.unwrap_or(if scenario == "urban" { 200 } else { 120 });
    let variants = [
        frontend_sim::Variant { name: "ins-aided".into(), ins_aided: true, max_features: n, fb_levels: None },
        frontend_sim::Variant { name: "no-aiding".into(), ins_aided: false, max_features: n, fb_levels: None },
        // The backward check on the image alone (`frontend.fb_levels: 0`), beside the default.
        frontend_sim::Variant { name: "fb-base".into(), ins_aided: true, max_features: n, fb_levels: Some(0) },
    ];
    let (reports, base) = frontend_sim::run(&s, seed, from, to, measure_from, &variants, Some(n))?;
    let res = s.camera.as_ref().map(|c| format!("{}x{}", c.resolution[0], c.resolution[1])).unwrap_or_default();
    println!("front end on `{scenario}` {res}, {n} features, camera time {from}-{to} s (measured from {measure_from} s), truth priors:");
    for r in &reports {
        println!(
            "  {:<10} {} frames, {} keyframes | ms/frame median {:.2} p95 {:.2} (track {:.2}, detect {:.2}) | tracked/frame {:.1} of {:.1} | track length {:.1} keyframes | landmarks/keyframe min {} mean {:.1} | depth error median {:.2} % p90 {:.2} % ({} landmarks)",
            r.name, r.frames, r.keyframes, r.frontend_ms_median, r.frontend_ms_p95, r.track_ms_median, r.detect_ms_median, r.tracked_per_frame_mean, r.features_per_frame_mean, r.mean_track_keyframes, r.landmarks_per_keyframe_min, r.landmarks_per_keyframe_mean, 100.0 * r.depth_rel_error_median, 100.0 * r.depth_rel_error_p90, r.landmarks
        );
    }
    // The machine's speed varies several-fold between sessions: the figures that carry are ratios
    // to OpenCV itself on the same frames, in the same run.
    if let Some(b) = &base {
        let lk_and_st = b.lk_ms_median + b.detect_ms_median;
        println!(
            "  bare OpenCV on the same frames ({} frames, {:.0} corners): Shi-Tomasi {:.2} ms, LK forward + backward {:.2} ms, both {:.2} ms (medians)",
            b.frames, b.corners_mean, b.detect_ms_median, b.lk_ms_median, lk_and_st
        );
        for r in &reports {
            println!(
                "  {:<10} per frame {:.2}x bare LK, {:.2}x bare LK + Shi-Tomasi; its tracking {:.2}x bare LK; its detection (frames that detect) {:.2}x bare Shi-Tomasi",
                r.name,
                r.frontend_ms_median / b.lk_ms_median,
                r.frontend_ms_median / lk_and_st,
                r.track_ms_median / b.lk_ms_median,
                r.detect_ms_median_detecting / b.detect_ms_median
            );
        }
    }
    if let Some(j) = json {
        let doc = serde_json::json!({ "variants": reports, "bare_opencv": base });
        std::fs::write(&j, serde_json::to_string_pretty(&doc)?).map_err(|e| IoError::write(&j, e))?;
    }
    Ok(())
}

fn eval_cmd(a: EvalArgs) -> Result<(), Box<dyn std::error::Error>> {
    let EvalArgs { gt, est, align, json, plot, span } = a;
    let mut reference = icgvins::io::read_trajectory(&gt)?;
    if let (Some(s), Some(first)) = (span.as_deref(), reference.first().map(|p| p.0)) {
        let (t0, t1) = (first + s[0], first + s[1]);
        reference.retain(|p| (t0..=t1).contains(&p.0));
        if reference.is_empty() {
            return Err(format!("--span {} {}: no truth pose in it", s[0], s[1]).into());
        }
    }
    let estimate = icgvins::io::read_trajectory(&est)?;
    let alignment = match align {
        AlignArg::Se3 => Alignment::Se3,
        AlignArg::None => Alignment::None,
    };
    let m = eval::evaluate(&reference, &estimate, alignment)?;
    // A truth that never moves has no distance to quote the error against.
    let share = m.ate_percent.map(|p| format!("; {p:.2} % of {:.0} m travelled", m.distance_m)).unwrap_or_default();
    println!(
        "ATE {:.4} m  ARE {:.4} deg  ({} pairs, alignment {}, max {:.4} m{share}; largest step error {:.4} m at {:.2} s)",
        m.ate_m,
        m.are_deg,
        m.pairs,
        m.alignment,
        m.ate_max_m,
        m.step_max_m,
        m.step_max_t - reference.first().map_or(0.0, |p| p.0)
    );
    if let Some(w) = &m.warning {
        log::warn!("{w}");
    }
    if let Some(j) = json {
        std::fs::write(&j, serde_json::to_string_pretty(&m)?).map_err(|e| IoError::write(&j, e))?;
    }
    if let Some(p) = plot {
        let svg = eval::plot_svg(&reference, &estimate, alignment)?;
        std::fs::write(&p, svg).map_err(|e| IoError::write(&p, e))?;
    }
    Ok(())
}

fn nees_cmd(a: NeesArgs) -> Result<(), Box<dyn std::error::Error>> {
    let NeesArgs { gt, cov, bin, from, json, plot } = a;
    if gt.len() != 1 && gt.len() != cov.len() {
        return Err(format!("--gt: {} truths for {} runs (give one, or one per --cov)", gt.len(), cov.len()).into());
    }
    if !(bin.is_finite() && bin > 0.0) {
        return Err(format!("--bin {bin}: must be a positive number of seconds").into());
    }
    let mut runs = Vec::new();
    for (i, c) in cov.iter().enumerate() {
        let truth = icgvins::io::read_trajectory(&gt[if gt.len() == 1 { 0 } else { i }])?;
        let rows = icgvins::io::covariance::read(c)?;
        let mut r = eval::nees::run_nees(&truth, &rows, i + 1)?;
        r.retain(|x| x.t >= from);
        runs.push(r);
    }
    let rep = eval::nees::average(&runs, bin)?;
    println!("{} runs, {} bins of {bin} s from {from} s; averaged NEES against its 95 % band:", rep.runs, rep.bins);
    for (name, q) in [("position", &rep.position), ("attitude", &rep.attitude), ("yaw", &rep.yaw)] {
        println!(
            "{name:<9} ({} dof) mean {:8.2} median {:8.2}  band [{:.2}, {:.2}]: {:5.1} % inside, {:5.1} % above, {:5.1} % below",
            q.dof,
            q.mean,
            q.median,
            q.band.0,
            q.band.1,
            q.inside * 100.0,
            q.above * 100.0,
            q.below * 100.0
        );
    }
    if let Some(j) = json {
        std::fs::write(&j, serde_json::to_string_pretty(&rep)?).map_err(|e| IoError::write(&j, e))?;
    }
    if let Some(p) = plot {
        std::fs::write(&p, eval::nees::svg(&rep, "icgvins nees")).map_err(|e| IoError::write(&p, e))?;
    }
    Ok(())
}

fn main() -> ExitCode {
    // roslaunch and rosrun append remappings (`__name:=...`, `__log:=...`); rosrust reads them from
    // the environment's argv itself, the command line here ignores them.
    let args = std::env::args().filter(|a| !a.contains(":="));
    let cli = Cli::parse_from(args);
    icgvins::logging::init(match (cli.verbose, cli.quiet) {
        (true, _) => log::LevelFilter::Debug,
        (_, true) => log::LevelFilter::Warn,
        _ => log::LevelFilter::Info,
    });
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("icgvins: {e}");
            ExitCode::FAILURE
        }
    }
}
