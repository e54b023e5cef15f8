//! Command line: clap definitions and their validation into run settings. Every limit is
//! checked here so a bad value fails in one line before anything is opened or written.

use crate::nav::Mechanisation;
use crate::viz::sink::{DEFAULT_VIEWER_URL, SinkRequest};
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

/// The recorder's range of sample rates (MajorScan offered 1 to 2000 Hz).
pub const RATE_RANGE_HZ: std::ops::RangeInclusive<f64> = 1.0..=2000.0;

#[derive(Debug, Parser)]
#[command(
    name = "lowcost-ins",
    version,
    about = "Strapdown INS of a low-cost MEMS sensor board with a live Rerun Cockpit",
    long_about = "Runs the simulated sensor board of the ETH Zurich 2000 thesis through the Espresso navigation \
                  chain and logs the Cockpit (artificial horizon, compass), the 3D trajectory and every raw \
                  channel to Rerun: live to a viewer, or to a .rrd file when there is no screen.",
    args_conflicts_with_subcommands = true
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Cmd>,
    #[command(flatten)]
    pub run: RunArgs,
}

#[derive(Debug, Subcommand)]
pub enum Cmd {
    /// Navigate a raw recording (made by `record` or `--record`), as fast as possible or paced.
    Replay(ReplayArgs),
    /// Navigate another IMU's log (CSV or whitespace text) without converting it first.
    Import(ImportArgs),
    /// Navigate a live IMU (and GPS) streaming text lines over a serial port.
    Serial(SerialArgs),
    /// Write a source (the simulator, or a serial IMU) to a raw recording, without navigating.
    Record(RecordArgs),
    /// Convert a raw recording between its binary and ASCII forms (lossless).
    Convert(ConvertArgs),
    /// Time a long simulated run to a .rrd (wall time, peak memory), a replay of the same hour,
    /// and the parts alone.
    Bench(BenchArgs),
    /// List the built-in motion scenarios.
    Scenarios,
    /// Rerun the seed's drift experiments (Tables 4 and 5) on the simulator over several seeds.
    Drift(DriftArgs),
    /// The error-state filter's accuracy on the simulated board over seeds (rest, circling and
    /// swinging at 70°, consistency), beside the levelling and the seed's figures.
    Accuracy(AccuracyArgs),
    /// Score the navigation modes against optical truth: BROAD benchmark trials (files or
    /// directories of `.csv`/`.csv.gz`), beside the published filters on the same files.
    Score(ScoreArgs),
    /// Fit the board unit's calibration from recordings (multi-position, rate table,
    /// temperature chamber) into a board file for `--board`.
    Calibrate(CalibrateArgs),
    /// Allan deviation of a static recording (any source): white noise, bias instability and
    /// rate random walk per channel in datasheet units; a board file, log–log curves.
    Allan(AllanArgs),
}

#[derive(Debug, Args)]
pub struct CalibrateArgs {
    #[command(subcommand)]
    pub what: CalibrateCmd,
}

#[derive(Debug, Subcommand)]
pub enum CalibrateCmd {
    /// Accelerometers' zero offsets, sensitivities and non-orthogonality from a recording of
    /// the board still in many orientations (e.g. `--scenario multipos`).
    Accel(CalibrateFitArgs),
    /// Gyros' zero offsets, sensitivities and misalignment from a rate-table recording whose
    /// rates and axes a table file gives (e.g. `--scenario turntable --table turntable`).
    Gyro(CalibrateGyroArgs),
    /// Each sensor's zero offset against temperature from a chamber run at rest (e.g.
    /// `--scenario chamber --rate 10`).
    Temperature(CalibrateFitArgs),
    /// The whole calibration on simulated board units, checked against their truth: fitted
    /// figures against true ones, the chamber models against the true temperature effect,
    /// and the seed's static drift test (Table 4) before and after.
    Check(CalibrateCheckArgs),
}

#[derive(Debug, Args)]
pub struct CalibrateCheckArgs {
    /// Number of simulated units (seeds 1…N).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(SEED_COUNT_RANGE))]
    pub seeds: u64,
    /// The board file the units are drawn from (default: the seed's).
    #[arg(long, value_name = "NAME|FILE.toml")]
    pub board: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct CalibrateFitArgs {
    #[command(flatten)]
    pub series: SeriesArgs,
    /// Write the board file with this calibration added (the board the ticks were read with;
    /// its other calibration tables kept).
    #[arg(long, value_name = "OUT.toml")]
    pub board_out: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct CalibrateGyroArgs {
    #[command(flatten)]
    pub series: SeriesArgs,
    /// The rate table's runs: a scenario (built-in name or FILE.toml) whose `spin` segments
    /// give each rate and, by their pose, its axis, timed from the recording's start.
    #[arg(long, value_name = "NAME|FILE.toml", default_value = "turntable")]
    pub table: String,
    #[arg(long, value_name = "OUT.toml")]
    pub board_out: Option<PathBuf>,
}

#[derive(Debug, Clone, Args)]
pub struct AllanArgs {
    #[command(flatten)]
    pub series: SeriesArgs,
    /// Longest averaging time τ, s (default: the longest with 8 clusters, an eighth of the
    /// recording).
    #[arg(long, value_name = "S", value_parser = parse_duration_s, allow_negative_numbers = true)]
    pub max_tau: Option<f64>,
    /// Write a copy of the board file with each motion part's noise_density,
    /// bias_instability and rate_random_walk replaced by the measured figures, marked.
    #[arg(long, value_name = "OUT.toml")]
    pub write_board: Option<PathBuf>,
    /// The board file --write-board copies (default: the one the source was read with; needed
    /// for another IMU's log).
    #[arg(long, value_name = "NAME|FILE.toml", requires = "write_board")]
    pub template: Option<PathBuf>,
    /// Write the log–log Allan curves to this .rrd file.
    #[arg(long, value_name = "FILE.rrd")]
    pub save: Option<PathBuf>,
}

#[derive(Debug, Clone, Args)]
pub struct AccuracyArgs {
    /// Number of random seeds (simulated board units) per scenario.
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(SEED_COUNT_RANGE), allow_negative_numbers = true)]
    pub seeds: u64,
    /// Board description to simulate (default: the seed's board, assets/board.toml).
    #[arg(long, value_name = "FILE.toml")]
    pub board: Option<PathBuf>,
    /// Which read-outs: the filter without GPS (rest, dynamic, consistency), the GPS/INS drive,
    /// or both.
    #[arg(long, value_enum, default_value_t = AccuracyPart::All)]
    pub part: AccuracyPart,
}

/// The parts of the `accuracy` report.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum AccuracyPart {
    All,
    /// At rest, circling and swinging at 70°, attitude NEES (no GPS).
    Attitude,
    /// The car drive with 1 Hz GPS: RMS, outages, position and velocity NEES.
    Gps,
    /// The foot-mounted walk on its consumer IMU: loop error with zero velocity at every step.
    Walk,
}

#[derive(Debug, Clone, Args)]
pub struct ScoreArgs {
    /// BROAD trial files, or directories holding them.
    #[arg(required = true, value_name = "FILE|DIR")]
    pub paths: Vec<PathBuf>,
    /// Start each trial this many seconds into its movement phase instead of at its
    /// beginning, so that the log starts in motion, without a rest (scored from there; the
    /// peers' published figures are for the whole trials and are not shown).
    #[arg(long, value_name = "S", value_parser = parse_duration_s, allow_negative_numbers = true)]
    pub start_in_motion: Option<f64>,
}

#[derive(Debug, Clone, Args)]
pub struct DriftArgs {
    /// Number of random seeds (board units) per experiment. Ten leave a median uncertain by
    /// about a third; forty settle it to about a sixth.
    #[arg(long, default_value_t = 40, value_parser = clap::value_parser!(u64).range(SEED_COUNT_RANGE), allow_negative_numbers = true)]
    pub seeds: u64,
    /// Also write one recording per experiment (seed 1) into this directory, to look at.
    #[arg(long, value_name = "DIR")]
    pub save: Option<PathBuf>,
    /// Attitude mechanisation of every experiment: quaternion, or the seed's Euler angles (the
    /// algorithm its tables were measured with).
    #[arg(long, value_enum, default_value_t = AttitudeArg::Quaternion)]
    pub attitude: AttitudeArg,
    /// Board description to simulate (default: the seed's board, assets/board.toml): the seed's
    /// experiments rerun with other error figures, e.g. a bias instability you have measured.
    #[arg(long, value_name = "FILE.toml")]
    pub board: Option<PathBuf>,
    /// Instead of the report: identify the accelerometers' bias instability from the seed's
    /// Table 5 (one parameter fitted to its six cells, the same seeds for every candidate) and
    /// print the fit, its uncertainty and the lines for the board file. About a minute with
    /// the default seeds.
    #[arg(long, conflicts_with = "save")]
    pub identify: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum OnOff {
    On,
    Off,
}

/// The main job's scenario, rate and seed when none is given.
pub const DEFAULT_SCENARIO: &str = "demo";
pub const DEFAULT_RATE_HZ: f64 = 300.0;
pub const DEFAULT_SEED: u64 = 1;

/// The simulated board and its scenario.
#[derive(Debug, Clone, Args)]
pub struct SimArgs {
    /// Motion scenario of the simulated board: a built-in name (see `scenarios`) or a scenario
    /// file (FILE.toml).
    #[arg(long, default_value = DEFAULT_SCENARIO, value_name = "NAME|FILE.toml")]
    pub scenario: String,
    /// Sample rate in Hz (1–2000, the recorder's range).
    #[arg(long, default_value_t = DEFAULT_RATE_HZ, value_parser = parse_rate_hz, allow_negative_numbers = true)]
    pub rate: f64,
    /// Length of the run in seconds (default: the scenario's length; after its end the board rests).
    #[arg(long, value_parser = parse_duration_s, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Board description: a built-in name (seed, icm42688) or a file (default: the board the
    /// scenario names, else the seed's, assets/board.toml).
    #[arg(long, value_name = "NAME|FILE.toml")]
    pub board: Option<PathBuf>,
    /// Random seed of the simulated board (sensor errors and noise): same seed, same recording.
    #[arg(long, default_value_t = DEFAULT_SEED, allow_negative_numbers = true, value_parser = clap::value_parser!(u64))]
    pub seed: u64,
    /// The Earth's rotation at the simulator's site (47.4° N) in the gyros and the Coriolis
    /// force in the accelerometers (on), or the seed's non-rotating Earth (off).
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    pub earth_rotation: OnOff,
}

impl SimArgs {
    /// The files the simulator reads (a `--board` file, a scenario file), each with the name
    /// the user gave it by: outputs must not overwrite them.
    pub fn input_files(&self) -> Vec<(&'static str, &std::path::Path)> {
        let mut inputs = Vec::new();
        inputs.extend(self.board.as_deref().map(|b| ("the --board file", b)));
        inputs.extend(
            crate::source::sim::scenario::Scenario::file_arg(&self.scenario)
                .map(|s| ("the --scenario file", s)),
        );
        inputs
    }
}

/// How the navigation runs.
#[derive(Debug, Clone, Args)]
pub struct NavArgs {
    /// Gravity levelling (the Cockpit's Feedback) as the scenario or recording schedules it, or never.
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    pub feedback: OnOff,
    /// Attitude mechanisation: quaternion, or the seed's Euler angles (singular at ±90° pitch).
    #[arg(long, value_enum, default_value_t = AttitudeArg::Quaternion)]
    pub attitude: AttitudeArg,
    /// The error-state Kalman filter beside the seed's levelling (on), or the levelling alone.
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    pub filter: OnOff,
    /// The mode the Cockpit and the 3D boards follow (the plots show every mode).
    #[arg(long, value_enum, default_value_t = CockpitMode::Filter)]
    pub cockpit: CockpitMode,
    /// The filter's white-noise figures, GYRO,ACCEL in °/s/√Hz and µg/√Hz (a datasheet's noise
    /// densities), e.g. 0.007,180; default: the board description's for the seed's board,
    /// measured in the Null's rest window for any other source.
    #[arg(long, value_name = "GYRO,ACCEL", value_parser = parse_imu_noise)]
    pub imu_noise: Option<ImuNoise>,
    /// The filter's in-run bias instability, GYRO,ACCEL in °/h and µg (a datasheet's bias
    /// stability), e.g. 0.027,15 for a navigation-grade IMU; default: the board description's
    /// for the seed's board, a consumer MEMS part's (18 °/h, 200 µg) for any other source.
    #[arg(long, value_name = "GYRO,ACCEL", value_parser = parse_imu_bias)]
    pub imu_bias: Option<ImuBias>,
    /// The filter's scale-factor uncertainty, GYRO,ACCEL in ppm (a datasheet's sensitivity
    /// error and nonlinearity), e.g. 300,300 for a navigation-grade IMU; default: the board
    /// description's for the seed's board, a consumer MEMS part's 2 % (20000) for any other.
    #[arg(long, value_name = "GYRO,ACCEL", value_parser = parse_imu_scale)]
    pub imu_scale: Option<ImuScale>,
    /// The class of IMU whose figures the filter assumes for what a rest window cannot show
    /// (bias wander, scale factor) where the figures above are not given: auto judges it from
    /// the Null's rest window (white gyros below 0.02 °/√h: navigation), consumer or
    /// navigation say it. The seed's board has its board description instead.
    #[arg(long, value_enum, default_value_t = ImuGradeArg::Auto)]
    pub imu_grade: ImuGradeArg,
    /// Where the GPS antenna sits from the IMU, X,Y,Z in metres in the board's frame (x right,
    /// y forward, z up), e.g. 0.30,0.14,0.18; default: the board file's `[mounting]
    /// gps_antenna_body_m` for the seed's board, zero for any other source.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_lever_arm, allow_hyphen_values = true)]
    pub lever_arm: Option<[f64; 3]>,
    /// The non-holonomic constraint of a wheeled vehicle (no sideways or vertical velocity in
    /// the body frame): for a board mounted in a car with its long axis forward.
    #[arg(long, value_enum, default_value_t = OnOff::Off)]
    pub nhc: OnOff,
    /// A zero-velocity update at every footfall (the SHOE stance detector): for a board
    /// strapped to a foot, e.g. `--scenario foot`.
    #[arg(long, value_enum, default_value_t = OnOff::Off)]
    pub stance: OnOff,
    /// Where the board is, latitude in degrees (north positive), for the Earth's rotation
    /// (15 °/h: what a navigation-grade gyro reads most); default: the first GPS fix's, the
    /// simulator's site for a simulation, and none (a non-rotating Earth) without either.
    #[arg(long = "latitude", value_name = "DEG", value_parser = parse_latitude, allow_hyphen_values = true)]
    pub latitude_deg: Option<f64>,
}

fn parse_latitude(s: &str) -> Result<f64, String> {
    let lat: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("the latitude {s:?} is not a number (degrees, north positive)"))?;
    if lat.is_finite() && lat.abs() <= 90.0 {
        Ok(lat)
    } else {
        Err(format!("the latitude {lat}° must be within ±90°"))
    }
}

/// White-noise densities given on the command line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuNoise {
    pub gyro_deg_s_rt_hz: f64,
    pub accel_ug_rt_hz: f64,
}

/// In-run bias instabilities given on the command line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuBias {
    pub gyro_deg_h: f64,
    pub accel_ug: f64,
}

/// Scale-factor uncertainties given on the command line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuScale {
    pub gyro_ppm: f64,
    pub accel_ppm: f64,
}

/// Two positive numbers `GYRO,ACCEL`, each at most its bound: `what` names them in the
/// messages, `units` and `example` show the form when the pair is not one.
fn parse_pair(
    s: &str,
    what: [&str; 2],
    max: [f64; 2],
    units: &str,
    example: &str,
) -> Result<(f64, f64), String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [a, b] = parts[..] else {
        return Err(format!(
            "{s:?}: expected GYRO,ACCEL ({units}), e.g. {example}"
        ));
    };
    let num = |v: &str, what: &str, max: f64| -> Result<f64, String> {
        let x: f64 = v
            .parse()
            .map_err(|_| format!("{what} {v:?} is not a number"))?;
        if x.is_finite() && x > 0.0 && x <= max {
            Ok(x)
        } else {
            Err(format!("{what} {v} must be positive and at most {max}"))
        }
    };
    Ok((num(a, what[0], max[0])?, num(b, what[1], max[1])?))
}

fn parse_imu_bias(s: &str) -> Result<ImuBias, String> {
    let (gyro_deg_h, accel_ug) = parse_pair(
        s,
        [
            "the gyro bias instability (°/h)",
            "the accelerometer bias instability (µg)",
        ],
        [3600.0, 1e5],
        "°/h, µg",
        "0.027,15",
    )?;
    Ok(ImuBias {
        gyro_deg_h,
        accel_ug,
    })
}

fn parse_imu_scale(s: &str) -> Result<ImuScale, String> {
    let (gyro_ppm, accel_ppm) = parse_pair(
        s,
        [
            "the gyro scale-factor error (ppm)",
            "the accelerometer scale-factor error (ppm)",
        ],
        [1e5, 1e5],
        "ppm, ppm",
        "300,300",
    )?;
    Ok(ImuScale {
        gyro_ppm,
        accel_ppm,
    })
}

fn parse_imu_noise(s: &str) -> Result<ImuNoise, String> {
    let (gyro_deg_s_rt_hz, accel_ug_rt_hz) = parse_pair(
        s,
        [
            "the gyro noise (°/s/√Hz)",
            "the accelerometer noise (µg/√Hz)",
        ],
        [10.0, 1e5],
        "°/s/√Hz, µg/√Hz",
        "0.007,180",
    )?;
    Ok(ImuNoise {
        gyro_deg_s_rt_hz,
        accel_ug_rt_hz,
    })
}

/// The largest lever arm taken, m: an antenna further than this from its IMU is a typing
/// error (a car's roof is 1–2 m from its IMU, a survey mast 5 m).
const LEVER_ARM_MAX_M: f64 = 100.0;

fn parse_lever_arm(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [x, y, z] = parts[..] else {
        return Err(format!(
            "{s:?}: expected X,Y,Z in metres (x right, y forward, z up), e.g. 0.30,0.14,0.18"
        ));
    };
    let num = |v: &str, axis: &str| -> Result<f64, String> {
        let m: f64 = v
            .parse()
            .map_err(|_| format!("the lever arm's {axis} {v:?} is not a number"))?;
        if m.is_finite() && m.abs() <= LEVER_ARM_MAX_M {
            Ok(m)
        } else {
            Err(format!(
                "the lever arm's {axis} {v} m must be within ±{LEVER_ARM_MAX_M} m"
            ))
        }
    };
    Ok([num(x, "x")?, num(y, "y")?, num(z, "z")?])
}

/// `--attitude`: the levelling's mechanisation (the navigation itself knows nothing of the
/// command line).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum AttitudeArg {
    /// Unit quaternion with the two-sample coning algorithm (no singularity).
    Quaternion,
    /// The seed's Euler-angle rates, summed (singular at ±90° pitch).
    Euler,
}

impl AttitudeArg {
    pub fn mechanisation(self) -> Mechanisation {
        match self {
            AttitudeArg::Quaternion => Mechanisation::Quaternion,
            AttitudeArg::Euler => Mechanisation::Euler,
        }
    }
}

/// `--imu-grade`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ImuGradeArg {
    /// Judged from the rest window: a consumer MEMS part unless its gyros are white and
    /// quieter than any (`nav::filter::grade`).
    Auto,
    /// A consumer MEMS part: 18 °/h and 200 µg of bias wander, 2 % scale factor.
    Consumer,
    /// A fibre-optic, ring-laser or navigation-grade IMU: 0.1 °/h, 100 µg, 500 ppm.
    Navigation,
}

/// The navigation mode the Cockpit follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CockpitMode {
    /// The error-state Kalman filter (the levelling while the filter is off).
    Filter,
    /// The seed's gravity levelling.
    Levelling,
}

impl CockpitMode {
    pub fn mode(self) -> crate::nav::ModeId {
        match self {
            CockpitMode::Filter => crate::nav::ModeId::Filter,
            CockpitMode::Levelling => crate::nav::ModeId::Levelling,
        }
    }
}

/// Where the results go and how fast.
#[derive(Debug, Clone, Args)]
pub struct OutputArgs {
    /// Pace the run to the wall clock (default when streaming to a viewer).
    #[arg(long, conflicts_with = "fast")]
    pub realtime: bool,
    /// Run as fast as possible (default when writing a file).
    #[arg(long)]
    pub fast: bool,
    /// Write the recording to this .rrd file.
    #[arg(long, value_name = "FILE.rrd", conflicts_with_all = ["connect", "spawn"])]
    pub save: Option<PathBuf>,
    /// Stream to a running viewer (default address: Rerun's local one).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = DEFAULT_VIEWER_URL, conflicts_with = "spawn")]
    pub connect: Option<String>,
    /// Start a viewer and stream to it (needs a screen and `rerun` on PATH).
    #[arg(long)]
    pub spawn: bool,
    /// Also write the navigation solution to this CSV file (columns: see the README).
    #[arg(long, value_name = "FILE.csv")]
    pub export: Option<PathBuf>,
    /// Rows per second of sensor time in the export (default: one per record).
    #[arg(long, value_name = "HZ", requires = "export", value_parser = parse_export_rate_hz, allow_negative_numbers = true)]
    pub export_rate: Option<f64>,
    /// Also write everything the source delivers to a raw recording (.lcr binary, .lca or .txt
    /// ASCII).
    #[arg(long, value_name = "FILE.lcr")]
    pub record: Option<PathBuf>,
}

/// The main job: the simulated board through the navigation into Rerun.
#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub sim: SimArgs,
    #[command(flatten)]
    pub nav: NavArgs,
    #[command(flatten)]
    pub out: OutputArgs,
}

#[derive(Debug, Clone, Args)]
pub struct ReplayArgs {
    /// The raw recording (binary .lcr or its ASCII form).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    /// Board description the recording's ticks are converted with (default: the seed's board;
    /// the recording names the board it was made with).
    #[arg(long, value_name = "FILE.toml")]
    pub board: Option<PathBuf>,
    #[command(flatten)]
    pub nav: NavArgs,
    #[command(flatten)]
    pub out: OutputArgs,
}

/// How an IMU's text lines are laid out (a preset or a column mapping).
#[derive(Debug, Clone, Args)]
pub struct LayoutArgs {
    /// A known layout: xio, euroc, gnss-ins-sim (a directory of CSVs).
    #[arg(long, value_name = "NAME", ignore_case = true)]
    pub preset: Option<crate::source::import::PresetName>,
    /// A column mapping, e.g. "time=1:s,gyro=2..4:deg/s,accel=5..7:g,frame=frd,skip=1"
    /// (syntax in the README); with --preset, it changes the preset (e.g. "frame=flu").
    #[arg(long, value_name = "MAPPING")]
    pub columns: Option<String>,
}

/// Seconds a source without a schedule of its own is nulled for at the start.
pub const DEFAULT_NULL_S: f64 = 1.0;

/// When the navigation nulls and initialises a source without a schedule of its own.
#[derive(Debug, Clone, Args)]
pub struct StartArgs {
    /// Null over the first this many seconds (the board must rest), then Initialize; 0: no
    /// Null, Initialize at once.
    #[arg(long, value_name = "S", default_value_t = DEFAULT_NULL_S, value_parser = parse_non_negative_s, allow_negative_numbers = true)]
    pub null_s: f64,
    /// The IMU's calibration: the tables `calibrate accel|gyro|temperature … --board-out`
    /// wrote from a log of this IMU, applied to every record before the Null.
    #[arg(long, value_name = "FILE.toml")]
    pub calibration: Option<PathBuf>,
}

#[derive(Debug, Clone, Args)]
pub struct ImportArgs {
    /// The log file (or, for the gnss-ins-sim preset, its directory).
    #[arg(value_name = "PATH")]
    pub path: PathBuf,
    /// A GPS log beside the IMU log, merged in by time: columns time, latitude °, longitude °,
    /// height m [, σ latitude, σ longitude, σ height m] in the IMU log's clock and time unit,
    /// or NMEA (GGA with its RMC/VTG/GST; time = UTC time of day, s).
    #[arg(long, value_name = "FILE")]
    pub gps: Option<PathBuf>,
    #[command(flatten)]
    pub layout: LayoutArgs,
    #[command(flatten)]
    pub start: StartArgs,
    #[command(flatten)]
    pub nav: NavArgs,
    #[command(flatten)]
    pub out: OutputArgs,
}

/// What an offline analysis (`allan`, `calibrate`) reads, whole: a raw recording or another
/// IMU's log, else the simulated board — one of the two, which clap's group asks for.
#[derive(Debug, Clone, Args)]
#[command(group(clap::ArgGroup::new("series_input").args(["file", "scenario"]).required(true)))]
pub struct SeriesArgs {
    /// A raw recording (from `record`), or another IMU's log (with --preset or --columns).
    #[arg(value_name = "FILE")]
    pub file: Option<PathBuf>,
    #[command(flatten)]
    pub layout: LayoutArgs,
    /// Without FILE: simulate the board in this scenario (a built-in name or FILE.toml).
    #[arg(long, value_name = "NAME|FILE.toml", conflicts_with = "file")]
    pub scenario: Option<String>,
    /// The simulation's sample rate, Hz (1–2000).
    #[arg(long, default_value_t = DEFAULT_RATE_HZ, value_parser = parse_rate_hz, allow_negative_numbers = true, conflicts_with = "file")]
    pub rate: f64,
    /// The simulation's length, s (default: the scenario's).
    #[arg(long, value_parser = parse_duration_s, allow_negative_numbers = true, conflicts_with = "file")]
    pub duration: Option<f64>,
    /// The simulation's random seed: the board unit.
    #[arg(long, default_value_t = DEFAULT_SEED, allow_negative_numbers = true, value_parser = clap::value_parser!(u64), conflicts_with = "file")]
    pub seed: u64,
    /// Board description: the simulated board, or the one a raw recording's ticks are read
    /// with (default: the recording's built-in board, else the seed's).
    #[arg(long, value_name = "NAME|FILE.toml")]
    pub board: Option<PathBuf>,
}

/// A serial IMU (and GPS).
#[derive(Debug, Clone, Args)]
pub struct SerialPortArgs {
    /// The IMU's serial port (e.g. /dev/ttyUSB0, /dev/ttyACM0).
    #[arg(value_name = "PORT")]
    pub port: String,
    #[command(flatten)]
    pub layout: LayoutArgs,
    /// Baud rate of the IMU port.
    #[arg(long, default_value_t = 115_200, value_parser = clap::value_parser!(u32).range(BAUD_RANGE))]
    pub baud: u32,
    /// A GPS sending NMEA on a second port (NMEA lines on the IMU port are read too).
    #[arg(long, value_name = "PORT")]
    pub gps_port: Option<String>,
    /// Baud rate of the GPS port.
    #[arg(long, default_value_t = 9_600, value_parser = clap::value_parser!(u32).range(BAUD_RANGE))]
    pub gps_baud: u32,
    /// The IMU's nominal sample rate, Hz (default: measured over the first second).
    #[arg(long, value_parser = parse_rate_hz, allow_negative_numbers = true)]
    pub rate: Option<f64>,
}

#[derive(Debug, Clone, Args)]
pub struct SerialArgs {
    #[command(flatten)]
    pub port: SerialPortArgs,
    #[command(flatten)]
    pub start: StartArgs,
    #[command(flatten)]
    pub nav: NavArgs,
    #[command(flatten)]
    pub out: OutputArgs,
}

/// `record`: the simulator, or with `--serial` a serial IMU. Each source's options are refused
/// with the other (they would be read and then ignored): the layout, baud rate and length of a
/// serial recording require `--serial`, the simulator's options conflict with it.
#[derive(Debug, Clone, Args)]
#[command(group(
    clap::ArgGroup::new("serial_options")
        .args(["preset", "columns", "baud", "seconds"])
        .multiple(true)
        .requires("serial")
))]
pub struct RecordArgs {
    /// The recording to write: binary (.lcr) or ASCII (.lca or .txt).
    #[arg(value_name = "FILE")]
    pub out: PathBuf,
    /// Record a serial IMU on this port instead of the simulator (with --preset/--columns,
    /// --baud and --seconds; the simulator's options do not apply).
    #[arg(long, value_name = "PORT", conflicts_with_all = ["scenario", "rate", "duration", "board", "seed"])]
    pub serial: Option<String>,
    #[command(flatten)]
    pub layout: LayoutArgs,
    /// Baud rate of the serial port (default 115200).
    #[arg(long, value_parser = clap::value_parser!(u32).range(BAUD_RANGE))]
    pub baud: Option<u32>,
    /// Stop a serial recording after this many seconds (default: until Ctrl-C or the device
    /// goes; the simulator's length is --duration).
    #[arg(long, value_parser = parse_duration_s, allow_negative_numbers = true)]
    pub seconds: Option<f64>,
    #[command(flatten)]
    pub sim: SimArgs,
}

#[derive(Debug, Clone, Args)]
pub struct ConvertArgs {
    /// The recording to read (binary or ASCII).
    pub input: PathBuf,
    /// The recording to write; its extension picks the form (.lcr binary, .lca or .txt ASCII).
    pub output: PathBuf,
}

impl OutputArgs {
    /// Output to a file, as fast as possible, nothing else (the bench and the drift report).
    pub fn to_file(save: PathBuf) -> Self {
        Self {
            realtime: false,
            fast: true,
            save: Some(save),
            connect: None,
            spawn: false,
            export: None,
            export_rate: None,
            record: None,
        }
    }

    /// Refuse two outputs on one file (the second would overwrite the first without a word),
    /// and an output on one of the run's inputs (it would be destroyed while being read).
    /// `rrd`: the .rrd the run will write, if it writes one; `inputs`: the files it reads,
    /// each with the name the user gave it by.
    pub fn check_distinct(
        &self,
        rrd: Option<&std::path::Path>,
        inputs: &[(&str, &std::path::Path)],
    ) -> anyhow::Result<()> {
        let named = [
            ("the recording (--save)", rrd),
            ("--export", self.export.as_deref()),
            ("--record", self.record.as_deref()),
        ];
        for (output, path) in &named {
            if let Some(path) = path {
                check_not_an_input(output, path, inputs)?;
            }
        }
        for (i, (a, pa)) in named.iter().enumerate() {
            for (b, pb) in &named[i + 1..] {
                // Two outputs may share a device (`/dev/null`): nothing is overwritten there.
                if let (Some(pa), Some(pb)) = (pa, pb)
                    && same_file(pa, pb)
                    && !crate::viz::sink::is_special(pa)
                {
                    anyhow::bail!(
                        "{a} and {b} both name {}: give each its own file",
                        pa.display()
                    );
                }
            }
        }
        Ok(())
    }

    pub fn sink_request(&self) -> SinkRequest {
        if let Some(path) = &self.save {
            SinkRequest::Save(path.clone())
        } else if let Some(url) = &self.connect {
            SinkRequest::Connect(url.clone())
        } else if self.spawn {
            SinkRequest::Spawn
        } else {
            SinkRequest::Auto
        }
    }

    /// Real-time pacing: explicit flags win, else live viewers are paced and files are not.
    pub fn realtime(&self, live: bool) -> bool {
        if self.realtime {
            true
        } else if self.fast {
            false
        } else {
            live
        }
    }
}

impl RunArgs {
    /// The arguments of a run to a file, as fast as possible, with defaults otherwise (for the
    /// bench and the drift report).
    pub fn to_file(
        scenario: &str,
        rate_hz: f64,
        duration_s: Option<f64>,
        feedback: bool,
        save: PathBuf,
    ) -> Self {
        Self {
            sim: SimArgs {
                scenario: scenario.into(),
                rate: rate_hz,
                duration: duration_s,
                board: None,
                seed: 1,
                earth_rotation: OnOff::On,
            },
            nav: NavArgs {
                feedback: if feedback { OnOff::On } else { OnOff::Off },
                attitude: AttitudeArg::Quaternion,
                filter: OnOff::On,
                cockpit: CockpitMode::Filter,
                imu_noise: None,
                imu_bias: None,
                imu_scale: None,
                imu_grade: ImuGradeArg::Auto,
                lever_arm: None,
                nhc: OnOff::Off,
                stance: OnOff::Off,
                latitude_deg: None,
            },
            out: OutputArgs::to_file(save),
        }
    }
}

#[derive(Debug, Clone, Args)]
pub struct BenchArgs {
    /// Simulated hours to run.
    #[arg(long, default_value_t = 1.0, value_parser = parse_hours, allow_negative_numbers = true)]
    pub hours: f64,
    /// Sample rate in Hz (1–2000).
    #[arg(long, default_value_t = 500.0, value_parser = parse_rate_hz, allow_negative_numbers = true)]
    pub rate: f64,
    /// Where to write the benchmark's recording (default: a temporary file, removed after).
    #[arg(long, value_name = "FILE.rrd")]
    pub save: Option<PathBuf>,
    /// Skip the replay part (record the hour to a raw recording, replay it to a .rrd).
    #[arg(long)]
    pub no_replay: bool,
    /// Instead of the timings: the long-run check — the car drive's loop with its 1 Hz GPS for
    /// this many hours at --rate, navigated in memory, its error, σ, non-finite values and
    /// memory printed every hour (e.g. 24).
    #[arg(long, value_name = "HOURS", value_parser = parse_hours, allow_negative_numbers = true)]
    pub soak: Option<f64>,
}

/// Refuse an output (`output` names it for the message) on one of the files a run reads: it
/// would be destroyed while being read.
pub fn check_not_an_input(
    output: &str,
    path: &std::path::Path,
    inputs: &[(&str, &std::path::Path)],
) -> anyhow::Result<()> {
    match inputs.iter().find(|(_, p)| same_file(p, path)) {
        Some((input, _)) => anyhow::bail!(
            "{output} names {}, which is {input}: writing it would destroy it; give the output its own file",
            path.display()
        ),
        None => Ok(()),
    }
}

/// Whether two paths name one file: the same text, the same inode (two existing paths: links
/// included), or the same place once resolved (a path not there yet, by its directory).
pub fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    #[cfg(unix)]
    if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
        use std::os::unix::fs::MetadataExt;
        return ma.dev() == mb.dev() && ma.ino() == mb.ino();
    }
    // An existing file canonicalises whole (a symbolic link resolves to its target); one not
    // there yet by its directory and name.
    let resolve = |p: &std::path::Path| {
        if let Ok(full) = p.canonicalize() {
            return Some(full);
        }
        let dir = p.parent().filter(|d| !d.as_os_str().is_empty());
        let dir = dir.map_or_else(|| std::path::PathBuf::from("."), |d| d.to_path_buf());
        dir.canonicalize()
            .ok()
            .zip(p.file_name())
            .map(|(d, n)| d.join(n))
    };
    a == b || matches!((resolve(a), resolve(b)), (Some(x), Some(y)) if x == y)
}

fn parse_number(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if !v.is_finite() {
        return Err(format!("'{s}' is not a finite number"));
    }
    Ok(v)
}

fn parse_export_rate_hz(s: &str) -> Result<f64, String> {
    let v = parse_number(s)?;
    if !(v > 0.0 && v <= *RATE_RANGE_HZ.end()) {
        return Err(format!(
            "{} rows/s: the export rate must be more than 0 and at most {} (one row per record at most)",
            s.trim(),
            RATE_RANGE_HZ.end()
        ));
    }
    Ok(v)
}

pub fn parse_rate_hz(s: &str) -> Result<f64, String> {
    let v = parse_number(s)?;
    if !RATE_RANGE_HZ.contains(&v) {
        return Err(format!(
            "{} Hz is outside the recorder's range of {}–{} Hz",
            s.trim(),
            RATE_RANGE_HZ.start(),
            RATE_RANGE_HZ.end()
        ));
    }
    Ok(v)
}

/// How many seeds a report runs (clap's ranged parser checks it).
pub const SEED_COUNT_RANGE: std::ops::RangeInclusive<u64> = 1..=1000;

/// A serial baud rate: from 50 (the slowest standard rate) to 4 Mbaud.
pub const BAUD_RANGE: std::ops::RangeInclusive<i64> = 50..=4_000_000;

fn parse_duration_s(s: &str) -> Result<f64, String> {
    let v = parse_number(s)?;
    if !(v > 0.0 && v <= 7.0 * 86_400.0) {
        return Err(format!(
            "{} s: a duration must be more than 0 s and at most one week",
            s.trim()
        ));
    }
    Ok(v)
}

fn parse_non_negative_s(s: &str) -> Result<f64, String> {
    let v = parse_number(s)?;
    if !(0.0..=3600.0).contains(&v) {
        return Err(format!("{} s: must be from 0 to 3600 s", s.trim()));
    }
    Ok(v)
}

fn parse_hours(s: &str) -> Result<f64, String> {
    let v = parse_number(s)?;
    if !(v > 0.0 && v <= 24.0) {
        return Err(format!(
            "{} h: must be more than 0 and at most 24 hours",
            s.trim()
        ));
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<Cli, clap::Error> {
        Cli::try_parse_from(std::iter::once("lowcost-ins").chain(args.iter().copied()))
    }

    #[test]
    fn a_lever_arm_is_three_metres_within_reach() {
        let arm = |v: &str| parse(&["import", "log.csv", "--lever-arm", v]);
        let nav = |c: Cli| match c.command {
            Some(Cmd::Import(i)) => i.nav.lever_arm,
            _ => None,
        };
        assert_eq!(
            nav(arm("-0.301,0.136,0.184").unwrap()),
            Some([-0.301, 0.136, 0.184])
        );
        for (bad, why) in [
            ("1,2", "expected X,Y,Z"),
            ("1,2,x", "z \"x\" is not a number"),
            ("0,101,0", "within ±100 m"),
            ("0,0,NaN", "within ±100 m"),
        ] {
            let e = arm(bad).unwrap_err().to_string();
            assert!(e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn an_imus_bias_scale_and_latitude_are_read_with_their_ranges() {
        let import = |flag: &str, v: &str| match parse(&["import", "log.csv", flag, v]) {
            Ok(Cli {
                command: Some(Cmd::Import(i)),
                ..
            }) => Ok(i.nav),
            Ok(_) => panic!("not an import"),
            Err(e) => Err(e.to_string()),
        };
        let nav = import("--imu-bias", "0.027,15").unwrap();
        assert_eq!(
            nav.imu_bias,
            Some(ImuBias {
                gyro_deg_h: 0.027,
                accel_ug: 15.0
            })
        );
        let nav = import("--imu-scale", "300,250").unwrap();
        assert_eq!(
            nav.imu_scale,
            Some(ImuScale {
                gyro_ppm: 300.0,
                accel_ppm: 250.0
            })
        );
        assert_eq!(
            import("--latitude", "-33.9").unwrap().latitude_deg,
            Some(-33.9)
        );
        for (flag, bad, why) in [
            ("--imu-bias", "0.027", "expected GYRO,ACCEL"),
            ("--imu-bias", "0,15", "must be positive"),
            ("--imu-bias", "1,x", "is not a number"),
            ("--imu-scale", "300,200000", "at most 100000"),
            ("--latitude", "91", "within ±90°"),
            ("--latitude", "north", "not a number"),
        ] {
            let e = import(flag, bad).unwrap_err();
            assert!(e.contains(why), "{flag} {bad}: {e}");
        }
    }

    #[test]
    fn seeds_counts_and_baud_rates_are_checked_by_their_ranged_parsers() {
        for ok in [["drift", "--seeds", "1"], ["drift", "--seeds", "1000"]] {
            assert!(parse(&ok).is_ok(), "{ok:?}");
        }
        for bad in [
            ["drift", "--seeds", "0"],
            ["drift", "--seeds", "1001"],
            ["drift", "--seeds", "x"],
        ] {
            let e = parse(&bad).unwrap_err();
            assert_eq!(e.kind(), clap::error::ErrorKind::ValueValidation, "{bad:?}");
        }
        assert!(parse(&["--seed", "-1"]).is_err());
        assert_eq!(
            parse(&["--seed", "18446744073709551615"])
                .unwrap()
                .run
                .sim
                .seed,
            u64::MAX
        );
        let serial = |baud: &str| parse(&["serial", "/dev/ttyUSB0", "--baud", baud]);
        assert!(serial("50").is_ok() && serial("4000000").is_ok());
        assert!(serial("49").is_err() && serial("4000001").is_err());
    }

    #[test]
    fn defaults_are_the_demo_at_300_hz() {
        let cli = parse(&[]).unwrap();
        assert!(cli.command.is_none());
        assert_eq!(cli.run.sim.scenario, "demo");
        assert_eq!(cli.run.sim.rate, 300.0);
        assert_eq!(cli.run.out.sink_request(), SinkRequest::Auto);
        assert!(cli.run.out.realtime(true) && !cli.run.out.realtime(false));
    }

    #[test]
    fn impossible_values_are_refused() {
        for bad in [
            &["--rate", "0"][..],
            &["--rate", "-5"],
            &["--rate", "2000.5"],
            &["--rate", "fast"],
            &["--rate", "NaN"],
            &["--duration", "0"],
            &["--realtime", "--fast"],
            &["--save", "a.rrd", "--spawn"],
        ] {
            assert!(parse(bad).is_err(), "{bad:?} was accepted");
        }
        assert_eq!(parse(&["--rate", "2000"]).unwrap().run.sim.rate, 2000.0);
    }

    #[test]
    fn connect_without_a_value_means_the_local_viewer() {
        let cli = parse(&["--connect"]).unwrap();
        assert_eq!(
            cli.run.out.sink_request(),
            SinkRequest::Connect(DEFAULT_VIEWER_URL.into())
        );
        let cli = parse(&["--save", "x.rrd"]).unwrap();
        assert_eq!(
            cli.run.out.sink_request(),
            SinkRequest::Save("x.rrd".into())
        );
    }
}
