//! The subcommands besides the main job: each builds a [`Session`] from its source (a raw
//! recording, another IMU's log, a serial port) for [`crate::app::run_session`], or, for
//! `record` and `convert`, writes a raw recording without navigating.

use crate::app::{self, Session};
use crate::cli::DEFAULT_NULL_S;
use crate::cli::{
    ConvertArgs, ImportArgs, LayoutArgs, NavArgs, OnOff, OutputArgs, RecordArgs, ReplayArgs,
    SerialArgs, SerialPortArgs, StartArgs,
};
use crate::pipeline::Shutdown;
use crate::progress::Progress;
use crate::recording::{self, BoardRef, RecordingWriter, ReplaySource, header_for};
use crate::sample::SourceItem;
use crate::source::Source;
use crate::source::import::{
    ImportSource, ImportSpec, Layout, LineDecoder, PresetName, detect_preset,
};
use crate::source::schedule::StartSchedule;
use crate::source::serial::{SerialConfig, SerialImuSource};
use anyhow::{Result, anyhow, bail};
use std::io::IsTerminal;
use std::path::Path;

/// The layout of an IMU's lines: `--preset`, `--columns`, both (the mapping changes the
/// preset), or for a file whose header gives it away, the preset it matches.
pub(crate) fn import_spec(layout: &LayoutArgs, path: Option<&Path>) -> Result<ImportSpec> {
    if let Some(spec) = given_layout(layout) {
        return spec;
    }
    match path.and_then(detect_preset) {
        Some(p) => {
            eprintln!("lowcost-ins: the log looks like the '{p}' layout (--preset {p})");
            Ok(p.spec())
        }
        None => bail!(
            "{}say how the log's columns are laid out: --preset {} or --columns MAPPING (see the README)",
            path.map(undetected).unwrap_or_default(),
            crate::source::import::presets::names().join("|")
        ),
    }
}

/// Whether `import` reads its path as a directory of files (the gnss-ins-sim layout), each of
/// them an input that no output may overwrite. Decided as `import` decides, without its notes.
pub fn reads_a_directory(args: &ImportArgs) -> bool {
    if !args.path.is_dir() {
        return false;
    }
    match given_layout(&args.layout) {
        Some(spec) => spec.is_ok_and(|s| s.layout == Layout::GnssInsSimDir),
        None => detect_preset(&args.path) == Some(PresetName::GnssInsSim),
    }
}

/// The layout the flags give, if any: `--preset`, `--columns`, or both (the columns then
/// change the preset).
fn given_layout(layout: &LayoutArgs) -> Option<Result<ImportSpec>> {
    let columns = layout.columns.as_deref();
    let spec = match (layout.preset, columns) {
        (Some(p), Some(c)) => {
            let base = p.spec();
            base.map
                .with_overrides(c)
                .map(|map| ImportSpec { map, ..base })
        }
        (Some(p), None) => Ok(p.spec()),
        (None, Some(c)) => ImportSpec::parse(c),
        (None, None) => return None,
    };
    Some(spec.map_err(|e| anyhow!("--columns/--preset: {e}")))
}

/// What a log whose layout was not recognised is, where that helps: "X is a directory, …; ".
fn undetected(path: &Path) -> String {
    let name = path.display();
    if path.is_dir() {
        format!(
            "{name} is a directory, but not a gnss-ins-sim one (time.csv, accel-0.csv, gyro-0.csv); "
        )
    } else {
        format!("{name}: the layout was not recognised; ")
    }
}

pub fn import(args: &ImportArgs, out: &OutputArgs) -> Result<Session> {
    if !args.path.exists() {
        bail!("{}: no such file or directory", args.path.display());
    }
    if std::fs::metadata(&args.path).is_ok_and(|m| m.is_file() && m.len() == 0) {
        bail!(
            "{} is empty: there is nothing to import",
            args.path.display()
        );
    }
    if crate::recording::looks_like_recording(&args.path) {
        bail!(
            "{0} is a raw recording of this program, not another IMU's log: navigate it with \
             `lowcost-ins replay {0}`",
            args.path.display()
        );
    }
    let spec = import_spec(&args.layout, Some(&args.path))?;
    if let Some(given) = &args.layout.preset
        && let Some(looks) = detect_preset(&args.path)
        && looks != *given
    {
        eprintln!(
            "lowcost-ins: warning: {} looks like the '{looks}' layout, not '{given}'; its columns are read as '{given}' says",
            args.path.display()
        );
    }
    let mut source = ImportSource::open(&args.path, &spec)?;
    if let Some(gps) = &args.gps {
        if !gps.is_file() {
            bail!("{}: no such GPS file", gps.display());
        }
        source = source.with_gps_file(gps)?;
    }
    si_session(Box::new(source), &args.start, &args.nav, out)
}

pub fn serial(args: &SerialArgs, out: &OutputArgs) -> Result<Session> {
    let source = open_serial(&args.port)?;
    si_session(Box::new(source), &args.start, &args.nav, out)
}

/// A session of a source in SI units without a schedule of its own (a log, a device): Null
/// and Initialize at its start, as `--null-s` says.
fn si_session(
    source: Box<dyn Source>,
    start: &StartArgs,
    nav: &NavArgs,
    out: &OutputArgs,
) -> Result<Session> {
    let source = StartSchedule::new(source, start.null_s, nav.feedback == OnOff::On);
    // SI sources do not use the board's analog chain; the seed's board is what the
    // navigation is built with, carrying the IMU's own calibration if one is given.
    let mut board = app::board(None)?;
    if let Some(path) = &start.calibration {
        board.description.spec.calibration = crate::board::calibration::load_si_calibration(path)?;
    }
    Ok(Session {
        source: Box::new(source),
        board,
        nav: nav.clone(),
        out: out.clone(),
    })
}

fn open_serial(args: &SerialPortArgs) -> Result<SerialImuSource> {
    // Without a time column the lines are stamped on arrival and the rate is only nominal:
    // `--rate` stands in for the mapping's `rate=`.
    let mut layout = args.layout.clone();
    if let (Some(rate), Some(columns)) = (args.rate, &layout.columns)
        && !columns.contains("time")
        && !columns.contains("rate")
    {
        layout.columns = Some(format!("{columns},rate={rate}"));
    }
    let spec = import_spec(&layout, None)?;
    if spec.layout == Layout::GnssInsSimDir {
        bail!(
            "the '{}' layout is a directory of files, not the lines of a serial device",
            spec.name
        );
    }
    let mut config = SerialConfig::new(args.port.clone());
    config.baud = args.baud;
    config.gps_port = args.gps_port.clone();
    config.gps_baud = args.gps_baud;
    config.rate_hz = args.rate.or(spec.map.rate_hz);
    eprintln!(
        "lowcost-ins: opening {} at {} baud (waiting for the first lines)",
        args.port, args.baud
    );
    SerialImuSource::open(config, Box::new(LineDecoder::new(&spec)))
}

/// Replay: the recording's own commands (Null, Initialize, Feedback) drive the navigation, as
/// they did when it was recorded.
pub fn replay(args: &ReplayArgs, out: &OutputArgs) -> Result<Session> {
    let source = ReplaySource::open(&args.file)?;
    let board = recording_board(&source, args.board.as_deref(), &args.file)?;
    Ok(Session {
        source: Box::new(source),
        board,
        nav: args.nav.clone(),
        out: out.clone(),
    })
}

/// The board a raw recording's ticks are read with: `--board`, else the built-in board the
/// recording was made with (found by its text's hash), else the seed's; a warning when the
/// recording names a different board text.
pub(crate) fn recording_board(
    source: &ReplaySource,
    given: Option<&Path>,
    file: &Path,
) -> Result<app::Board> {
    let builtin = source.header().board.as_ref().and_then(|recorded| {
        crate::board::description::BUILTIN_BOARDS
            .iter()
            .find(|(_, _, text)| BoardRef::from_toml("", text).toml_hash == recorded.toml_hash)
            .map(|(name, _, _)| std::path::PathBuf::from(name))
    });
    let board = app::board(given.or(builtin.as_deref()))?;
    let calibration = &board.description.spec.calibration;
    if let Some(recorded) = &source.header().board
        && !calibration.is_empty()
    {
        // A calibration read onto another board's ticks would be wrong everywhere, quietly.
        if !crate::board::calibration::names_board(&recorded.toml_hash, &board.toml) {
            bail!(
                "{} was recorded with board '{}' ({}); the calibration in {} belongs to the board \
                 description {}: it is another board's calibration",
                file.display(),
                recorded.name,
                recorded.toml_hash,
                given.map_or("the board file".into(), |p| p.display().to_string()),
                crate::board::calibration::description_hash(&board.toml)
            );
        }
        let recorded_seed = crate::series::sim_seed_of(&source.header().source);
        if let (Some(unit), Some(seed)) = (calibration.sim_seed, recorded_seed)
            && unit != seed
        {
            bail!(
                "{} is a recording of the simulated unit of seed {seed}; the calibration in the \
                 board file was fitted on seed {unit}",
                file.display()
            );
        }
    }
    if let Some(recorded) = &source.header().board {
        let ours = BoardRef::from_toml(&board.description.name, &board.toml);
        if ours.toml_hash != recorded.toml_hash
            && !crate::board::calibration::names_board(&recorded.toml_hash, &board.toml)
        {
            let which = match given {
                Some(path) => format!("{}", path.display()),
                None => "the seed's board (assets/board.toml)".into(),
            };
            eprintln!(
                "lowcost-ins: warning: {} was recorded with board '{}' ({}); its ticks are converted with {which} ({}), whose text differs — pass the recording's board file with --board",
                file.display(),
                recorded.name,
                recorded.toml_hash,
                ours.toml_hash
            );
        }
    }
    Ok(board)
}

/// Write a source to a raw recording without navigating: the simulator (as the main job
/// would run it) or a serial IMU, until the data ends, `--seconds` pass, or Ctrl-C.
pub fn record(args: &RecordArgs, shutdown: &Shutdown) -> Result<()> {
    // Which options go with which source, clap checks (`RecordArgs`'s group and conflicts).
    if args.serial.is_some() {
        recording::check_live_target(&args.out)?;
    }
    let mut inputs = args.sim.input_files();
    if let Some(port) = &args.serial {
        inputs.push(("the serial port", std::path::Path::new(port)));
    }
    crate::cli::check_not_an_input("the recording", &args.out, &inputs)?;
    let board = app::sim_board(&args.sim)?;
    let mut source: Box<dyn Source> = match &args.serial {
        // The start a live `serial` run makes (Null, Initialize, Feedback on) is recorded with
        // the data, so a replay navigates as that run would have.
        Some(port) => Box::new(StartSchedule::new(
            Box::new(open_serial(&SerialPortArgs {
                port: port.clone(),
                layout: args.layout.clone(),
                baud: args.baud.unwrap_or(115_200),
                gps_port: None,
                gps_baud: 9_600,
                rate: None,
            })?),
            DEFAULT_NULL_S,
            true,
        )),
        None => Box::new(app::sim_source(&args.sim, true, board.description.clone())?),
    };
    let header = header_for(source.as_ref(), &board.description, &board.toml);
    let mut writer = RecordingWriter::create_for_path(&args.out, &header)?;
    eprintln!(
        "lowcost-ins: recording to {}: {}",
        args.out.display(),
        source.describe()
    );
    let limit_s = args.seconds.unwrap_or(f64::INFINITY);
    let mut progress = Progress::new(
        std::io::stderr().is_terminal(),
        source
            .expected_samples()
            .map(|n| n as f64 / source.rate_hz())
            .or(args.seconds),
    );
    let (mut samples, mut last_t_s) = (0u64, 0.0);
    let mut first_t_s = None;
    let result = loop {
        if shutdown.stop_requested() {
            break Ok(());
        }
        let item = match source.next_item() {
            Ok(Some(item)) => item,
            Ok(None) => break Ok(()),
            Err(e) => break Err(e),
        };
        if let SourceItem::Sample { reading, .. } = &item {
            let t_s = reading.t_s();
            if t_s - *first_t_s.get_or_insert(t_s) > limit_s {
                break Ok(());
            }
            samples += 1;
            last_t_s = t_s;
            if samples % 1024 == 0 {
                progress.update(t_s);
            }
        }
        if let SourceItem::Note { level, text, .. } = &item {
            progress.note(*level, text);
        }
        if let Err(e) = writer.write(&item) {
            break Err(e);
        }
    };
    progress.finish();
    // Whatever stopped it, the recording so far is finished and readable.
    let finished = writer.finish();
    result?;
    finished?;
    let mb = std::fs::metadata(&args.out).map_or(f64::NAN, |m| m.len() as f64 / 1e6);
    eprintln!(
        "lowcost-ins: recorded {samples} samples ({last_t_s:.1} s of sensor time) to {} ({mb:.1} MB). Replay it with: lowcost-ins replay {}",
        args.out.display(),
        args.out.display()
    );
    Ok(())
}

/// Binary ↔ ASCII, lossless; the output's extension picks its form.
pub fn convert(args: &ConvertArgs) -> Result<()> {
    let summary = recording::convert(&args.input, &args.output)?;
    eprintln!(
        "lowcost-ins: converted {} items ({} samples) from {} to {}",
        summary.items,
        summary.samples,
        args.input.display(),
        args.output.display()
    );
    let d = &summary.diagnostics;
    for region in &d.damaged {
        eprintln!(
            "lowcost-ins: warning: {}: damaged at byte {} ({} bytes skipped: {})",
            args.input.display(),
            region.at_byte,
            region.bytes,
            region.reason
        );
    }
    if let Some(at) = d.truncated_at_byte {
        eprintln!(
            "lowcost-ins: warning: {}: truncated at byte {at}; everything before it was converted",
            args.input.display()
        );
    }
    Ok(())
}
