//! Entry point: parse the command line, run, map errors to a one-line message and exit code.

use clap::Parser;
use clap::error::ErrorKind;
use lowcost_ins::cli::{Cli, Cmd, OutputArgs};
use lowcost_ins::pipeline::Shutdown;
use lowcost_ins::source::sim::scenario::{SCENARIO_NAMES, Scenario};
use lowcost_ins::{app, bench, commands, drift, outln, viz};
use std::io::IsTerminal;
use std::process::ExitCode;

/// Logging an hour of data allocates tens of millions of small buffers on several threads at
/// once (ours and Rerun's); glibc's allocator spent a quarter of the run in locks and
/// bookkeeping there (measured with `perf`), mimalloc's thread-local heaps do not.
#[global_allocator]
static GLOBAL: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// mimalloc v3 keeps freed memory for a second before it returns it to the system; an hour
/// logged to a `.rrd` — Rerun's chunks and its growing file index, the navigation's batches,
/// most freed on another thread than the one that made them — then peaks at 320–460 MB of
/// resident memory, where the live data are ~60 MB (massif, on the system allocator). A purge
/// delay of 10 ms (the figure mimalloc's own header gives as its default) holds the hour to
/// 276–279 MB (1 ms: 249–269 MB, 100 ms: 285–308 MB), the wall time within the machine's
/// noise (`bench`, README "Speed and memory"). The bindings name only mimalloc's stable
/// options, so this is its v3 `mi_option_e` number — changed only if it reads its v3 default
/// (1000 ms), so that another numbering leaves the allocator as it was.
fn tune_allocator() {
    use libmimalloc_sys::{mi_option_get, mi_option_set, mi_option_t};
    const PURGE_DELAY: mi_option_t = 15;
    const PURGE_DELAY_DEFAULT_MS: std::ffi::c_long = 1000;
    const PURGE_DELAY_MS: std::ffi::c_long = 10;
    // SAFETY: a read and a write of mimalloc's option table, before any other thread starts.
    unsafe {
        if mi_option_get(PURGE_DELAY) == PURGE_DELAY_DEFAULT_MS {
            mi_option_set(PURGE_DELAY, PURGE_DELAY_MS);
        }
    }
}

fn main() -> ExitCode {
    tune_allocator();
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // Help asked for, or given because a subcommand is missing (`calibrate`): the help,
        // with clap's exit code (2 for the missing subcommand, a usage error).
        Err(e)
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) =>
        {
            e.exit()
        }
        Err(e) => {
            // One line (what, why, the possible values), then the usage error's exit code.
            eprintln!("lowcost-ins: {}", lowcost_ins::usage::one_line(&e));
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of a report went away (`drift | head`): what it wanted it has.
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("lowcost-ins: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn is_broken_pipe(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    })
}

fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Some(Cmd::Scenarios) => {
            for name in SCENARIO_NAMES {
                let s = Scenario::builtin(name).expect("built-in scenario");
                outln!("{name:8} {:6.1} s  {}", s.duration_s(), s.description)?;
            }
            Ok(())
        }
        Some(Cmd::Bench(args)) => bench::run(&args),
        Some(Cmd::Drift(args)) => drift::run(&args),
        Some(Cmd::Accuracy(args)) => {
            lowcost_ins::accuracy::report(args.seeds, args.board.as_deref(), args.part)
        }
        Some(Cmd::Score(args)) => lowcost_ins::score::run(&args.paths, args.start_in_motion),
        Some(Cmd::Calibrate(args)) => lowcost_ins::calibrate::run(&args),
        Some(Cmd::Allan(args)) => lowcost_ins::allan::command::run(&args),
        Some(Cmd::Convert(args)) => commands::convert(&args),
        Some(Cmd::Record(args)) => commands::record(&args, &stop_on_ctrl_c()?),
        Some(Cmd::Replay(args)) => {
            let mut inputs = vec![("the recording replayed", args.file.as_path())];
            inputs.extend(args.board.as_deref().map(|b| ("the --board file", b)));
            navigate(&args.out, &inputs, |out| commands::replay(&args, out))
        }
        Some(Cmd::Import(args)) => {
            // A gnss-ins-sim directory: every file in it is read. (Any other directory is
            // refused by the import itself, with the reason.)
            let dir_files: Vec<std::path::PathBuf> = match (
                commands::reads_a_directory(&args),
                std::fs::read_dir(&args.path),
            ) {
                (true, Ok(entries)) => entries.filter_map(|e| e.ok().map(|e| e.path())).collect(),
                _ => Vec::new(),
            };
            let mut inputs = vec![("the log imported", args.path.as_path())];
            inputs.extend(
                dir_files
                    .iter()
                    .map(|f| ("a file of the log imported", f.as_path())),
            );
            navigate(&args.out, &inputs, |out| commands::import(&args, out))
        }
        Some(Cmd::Serial(args)) => {
            // Before the port is opened: a live recording never replaces a file.
            if let Some(path) = &args.out.record {
                lowcost_ins::recording::check_live_target(path)?;
            }
            let mut inputs = vec![("the serial port", std::path::Path::new(&args.port.port))];
            inputs.extend(
                args.port
                    .gps_port
                    .as_deref()
                    .map(|p| ("the GPS port", std::path::Path::new(p))),
            );
            navigate(&args.out, &inputs, |out| commands::serial(&args, out))
        }
        None => {
            let inputs = cli.run.sim.input_files();
            navigate(&cli.run.out, &inputs, |_| app::sim_session(&cli.run))
        }
    }
}

/// First Ctrl-C: stop acquiring, finish the recording. Second: leave at once.
fn stop_on_ctrl_c() -> anyhow::Result<Shutdown> {
    let shutdown = Shutdown::default();
    let handler = shutdown.clone();
    ctrlc::set_handler(move || {
        if handler.stop_requested() {
            // Said, so the unfinished file is not a surprise: the .rrd being written stays as
            // NAME.partial (a valid prefix the viewer opens), the rename never happens.
            eprintln!(
                "\nlowcost-ins: aborted; a recording being written is left unfinished as its .partial file"
            );
            std::process::exit(130);
        }
        eprintln!("lowcost-ins: stopping, finishing the recording (Ctrl-C again to abort)");
        handler.request_stop();
    })?;
    Ok(shutdown)
}

/// A navigating subcommand: resolve the output first (a bad sink fails before the source is
/// opened), build the session, run it, report.
fn navigate(
    out: &OutputArgs,
    inputs: &[(&str, &std::path::Path)],
    session: impl FnOnce(&OutputArgs) -> anyhow::Result<app::Session>,
) -> anyhow::Result<()> {
    let target = viz::sink::resolve(&out.sink_request())?;
    let rrd = match &target {
        viz::sink::SinkTarget::Save(path) => Some(path.as_path()),
        _ => None,
    };
    out.check_distinct(rrd, inputs)?;
    if let Some(warning) = rrd.and_then(viz::sink::name_warning) {
        eprintln!("lowcost-ins: warning: {warning}");
    }
    let shutdown = stop_on_ctrl_c()?;
    let interactive = std::io::stdin().is_terminal();
    let session = session(out)?;
    if let (viz::sink::SinkRequest::Auto, viz::sink::SinkTarget::Save(path)) =
        (out.sink_request(), &target)
    {
        // Say why there is no viewer, so a user who expected one knows what to change.
        let why = if viz::sink::screen_available() {
            "no `rerun` on PATH"
        } else {
            "no screen"
        };
        eprintln!(
            "lowcost-ins: no viewer listening at {} and {why}: writing {}",
            viz::sink::auto_viewer_url(),
            path.display()
        );
    }
    let report = app::run_session(session, target, &shutdown, interactive)?;
    eprintln!("{}", app::report(&report));
    Ok(())
}
