//! `lowcost-ins bench`: the speed and memory figures of issue 2, measured on the whole program.
//!
//! 1. The whole run: simulated board → navigation → Rerun logging into a .rrd, for `--hours` of
//!    sensor time at `--rate`; wall time, speed relative to real time, and the process's peak
//!    resident memory (Linux `VmHWM`; the simulator and navigation are streaming, so this is the
//!    logger's and Rerun's footprint).
//! 2. Replay (issue 4): the same hour written to a binary raw recording, then replayed from it
//!    through navigation into a second .rrd — wall time as a ratio to the simulated run above
//!    (same machine, same run) and its own peak memory; and the file read alone by the
//!    recording reader, in MB/s, beside a plain `read` of the same bytes (the speed of the
//!    disk, or of the page cache that holds the file just written).
//! 3. The parts alone, on 60 s of records held in memory: the simulator's and the navigation
//!    core's throughput in records per second, each as a multiple of the sample rate; and
//!    `allan` on `--hours` at `--rate` held in memory (issue 12: an hour at 500 Hz in < 2 s).
//!
//! A bench command rather than a timed test: these machines are shared, so the figures are
//! printed for a person to read, never asserted.

use crate::app;
use crate::board::{BoardDescription, BoardSpec};
use crate::cli::{BenchArgs, RunArgs};
use crate::nav::filter::FilterSettings;
use crate::nav::{Fed, ModeId, NavSettings, Navigator};
use crate::pipeline::Shutdown;
use crate::recording::{RecordingWriter, ReplaySource, header_for};
use crate::sample::SourceItem;
use crate::source::Source;
use crate::viz::sink::SinkTarget;
use anyhow::{Context, Result};
use std::time::Instant;

/// Peak resident set size of this process in MB, from /proc (None elsewhere).
pub fn peak_rss_mb() -> Option<f64> {
    status_mb("VmHWM:")
}

/// Resident set size of this process now, MB (`VmRSS`; None off Linux).
pub fn rss_mb() -> Option<f64> {
    status_mb("VmRSS:")
}

/// A memory figure of /proc/self/status (given in kB), MB.
fn status_mb(key: &str) -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with(key))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

fn run_args(rate_hz: f64, duration_s: f64, save: std::path::PathBuf) -> RunArgs {
    RunArgs::to_file("demo", rate_hz, Some(duration_s), true, save)
}

/// Reset the peak resident set size (Linux: writing 5 to clear_refs), so the next part's peak
/// is its own. Returns whether it worked.
fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

fn mb_s(bytes: u64, seconds: f64) -> f64 {
    bytes as f64 / 1e6 / seconds
}

/// Part 2: record the hour, read it back alone, replay it to a .rrd.
fn replay(args: &BenchArgs, duration_s: f64, sim_wall_s: f64, dir: &std::path::Path) -> Result<()> {
    let lcr = dir.join("bench.lcr");
    let rrd = dir.join("replay.rrd");
    let board = app::board(None)?;
    let run = run_args(args.rate, duration_s, rrd.clone());
    let mut source = app::sim_source(&run.sim, true, board.description.clone())?;
    let header = header_for(&source, &board.description, &board.toml);
    let t0 = Instant::now();
    let mut writer = RecordingWriter::create_for_path(&lcr, &header)?;
    while let Some(item) = source.next_item()? {
        writer.write(&item)?;
    }
    writer.finish()?;
    let record_s = t0.elapsed().as_secs_f64();
    let bytes = std::fs::metadata(&lcr)?.len();

    // The plain read first: it also brings the file into the page cache for both.
    let t1 = Instant::now();
    let raw = std::fs::read(&lcr)?;
    let plain_s = t1.elapsed().as_secs_f64();
    drop(raw);
    let t2 = Instant::now();
    let mut reader = ReplaySource::open(&lcr)?;
    let mut samples = 0u64;
    while let Some(item) = reader.next_item()? {
        samples += u64::from(matches!(item, SourceItem::Sample { .. }));
    }
    let read_s = t2.elapsed().as_secs_f64();

    let peak_reset = reset_peak_rss();
    let t3 = Instant::now();
    let session = app::Session {
        source: Box::new(ReplaySource::open(&lcr)?),
        board,
        nav: run.nav.clone(),
        out: run.out.clone(),
    };
    let report = app::run_session(
        session,
        SinkTarget::Save(rrd.clone()),
        &Shutdown::default(),
        false,
    )?;
    let replay_s = t3.elapsed().as_secs_f64();
    let rrd_mb = std::fs::metadata(&rrd).map_or(f64::NAN, |m| m.len() as f64 / 1e6);

    outln!("replay of the same run from a binary raw recording:")?;
    outln!(
        "  recording written  {:8.1} MB in {record_s:.2} s ({samples} samples, simulating included)",
        bytes as f64 / 1e6
    )?;
    outln!(
        "  file read alone    {:8.0} MB/s ({:.1} M samples/s); a plain read of the same file: {:.0} MB/s (×{:.2})",
        mb_s(bytes, read_s),
        samples as f64 / read_s / 1e6,
        mb_s(bytes, plain_s),
        plain_s / read_s
    )?;
    outln!(
        "  replay to .rrd     {replay_s:8.2} s   ({:.0}× real time; ×{:.2} the simulated run's wall time; {} records, {rrd_mb:.1} MB)",
        duration_s / replay_s,
        replay_s / sim_wall_s,
        report.summary.records
    )?;
    match (peak_reset, peak_rss_mb()) {
        (true, Some(p)) => outln!(
            "  peak memory        {p:8.1} MB   (VmHWM during the replay; what the allocator kept from the first run counts too — `replay` alone in its own process peaks lower)"
        ),
        _ => outln!("  peak memory        unavailable (cannot reset VmHWM here)"),
    }?;
    Ok(())
}

/// Part 3: reading another IMU's log alone — one million lines of an x-io style CSV (seven
/// columns), through the import's file source, in lines per second and MB/s.
fn import_speed(dir: &std::path::Path) -> Result<()> {
    use std::io::Write;
    let path = dir.join("import.csv");
    let lines = 1_000_000u64;
    {
        let mut out = std::io::BufWriter::new(std::fs::File::create(&path)?);
        writeln!(
            out,
            "Time (s),Gyroscope X (deg/s),Gyroscope Y (deg/s),Gyroscope Z (deg/s),Accelerometer X (g),Accelerometer Y (g),Accelerometer Z (g)"
        )?;
        for k in 0..lines {
            let x = (k % 1000) as f64 * 1e-4;
            writeln!(
                out,
                "{:.4},{:.6},-0.2,0.3,{:.6},-0.02,0.998",
                k as f64 * 0.002,
                0.1 + x,
                0.01 + x
            )?;
        }
    }
    let bytes = std::fs::metadata(&path)?.len();
    let spec = crate::source::import::ImportSpec::parse("xio")
        .map_err(|e| anyhow::anyhow!("the xio preset: {e}"))?;
    let t0 = Instant::now();
    let mut source = crate::source::import::ImportSource::open(&path, &spec)?;
    let mut samples = 0u64;
    while let Some(item) = source.next_item()? {
        samples += u64::from(matches!(item, SourceItem::Sample { .. }));
    }
    let s = t0.elapsed().as_secs_f64();
    outln!("import of a CSV log (x-io layout, 7 columns, {lines} lines):")?;
    outln!(
        "  read alone         {:8.2} M lines/s ({:.0} MB/s; {samples} samples)",
        lines as f64 / s / 1e6,
        mb_s(bytes, s)
    )?;
    Ok(())
}

pub fn run(args: &BenchArgs) -> Result<()> {
    if let Some(hours) = args.soak {
        return crate::soak::run(hours, args.rate);
    }
    let duration_s = args.hours * 3600.0;
    let tmp = tempfile::tempdir().context("creating a temporary directory")?;
    let path = args
        .save
        .clone()
        .unwrap_or_else(|| tmp.path().join("bench.rrd"));
    // The same checks as the main job's --save, before an hour is simulated for nothing.
    let target = crate::viz::sink::resolve(&crate::viz::sink::SinkRequest::Save(path.clone()))?;
    if let Some(warning) = crate::viz::sink::name_warning(&path) {
        eprintln!("lowcost-ins: warning: {warning}");
    }
    let records = (duration_s * args.rate).floor() as u64;
    outln!(
        "bench: {:.2} h of the 'demo' scenario at {} Hz = {records} records, to {}",
        args.hours,
        args.rate,
        path.display()
    )?;

    let rss_before_mb = peak_rss_mb();
    let started = Instant::now();
    let report = app::run(
        &run_args(args.rate, duration_s, path.clone()),
        target,
        &Shutdown::default(),
        false,
    )?;
    let wall_s = started.elapsed().as_secs_f64();
    let peak_mb = peak_rss_mb();
    let file_mb = std::fs::metadata(&path)
        .map(|m| m.len() as f64 / 1e6)
        .unwrap_or(f64::NAN);
    outln!("whole run (simulate + navigate + log to .rrd):")?;
    outln!(
        "  wall time          {wall_s:8.2} s   ({:.0}× real time)",
        duration_s / wall_s
    )?;
    outln!("  records logged     {:8}", report.summary.records)?;
    outln!("  .rrd size          {file_mb:8.1} MB")?;
    match (peak_mb, rss_before_mb) {
        (Some(p), Some(b)) => {
            outln!("  peak memory        {p:8.1} MB   (VmHWM; {b:.1} MB before the run)")
        }
        _ => outln!("  peak memory        unavailable (no /proc/self/status)"),
    }?;

    // The baseline in the same bench run: the same hour with the levelling alone (the seed's
    // navigation; the filter off), into a scratch file.
    let baseline_path = tmp.path().join("bench-levelling.rrd");
    let baseline_target =
        crate::viz::sink::resolve(&crate::viz::sink::SinkRequest::Save(baseline_path.clone()))?;
    let mut baseline_args = run_args(args.rate, duration_s, baseline_path);
    baseline_args.nav.filter = crate::cli::OnOff::Off;
    let started = Instant::now();
    app::run(&baseline_args, baseline_target, &Shutdown::default(), false)?;
    let baseline_s = started.elapsed().as_secs_f64();
    outln!(
        "  levelling alone    {baseline_s:8.2} s   (the same hour with the filter off; both modes ×{:.2} of it)",
        wall_s / baseline_s
    )?;

    with_gps(args, duration_s, tmp.path())?;

    if !args.no_replay {
        replay(args, duration_s, wall_s, tmp.path())?;
    }
    import_speed(tmp.path())?;
    calibration_speed()?;
    allan_speed(duration_s, args.rate)?;

    // The parts alone, on one minute of records in memory.
    let part_s = 60.0f64.min(duration_s);
    let mut source = app::sim_source(
        &run_args(args.rate, part_s, path.clone()).sim,
        true,
        BoardDescription::seed(),
    )?;
    let t0 = Instant::now();
    let mut items = Vec::with_capacity((part_s * args.rate) as usize + 16);
    while let Some(item) = source.next_item()? {
        items.push(item);
    }
    let sim_s = t0.elapsed().as_secs_f64();
    let n = items
        .iter()
        .filter(|i| matches!(i, SourceItem::Sample { .. }))
        .count() as f64;

    // The board description is read once, outside the timed loops.
    let spec = BoardSpec::seed_board();
    let levelling_only = NavSettings::default();
    let both = NavSettings {
        // At the simulator's site, as a run of the main job is (the Earth's rotation).
        filter: Some(FilterSettings {
            earth: crate::nav::earth::EarthRotation::AtLatitude(
                crate::source::sim::gps::SIM_ORIGIN.lat_deg,
            ),
            ..FilterSettings::from_board(&BoardDescription::seed())
        }),
        cockpit: ModeId::Filter,
        ..NavSettings::default()
    };
    let (lev_s, lev_passes, lev_sum) = time_navigation(&spec, levelling_only, &items);
    let (both_s, both_passes, both_sum) = time_navigation(&spec, both, &items);
    outln!("parts alone ({part_s:.0} s of records in memory):")?;
    outln!(
        "  simulator          {:10.0} records/s  ({:.0}× the sample rate)",
        n / sim_s,
        n / sim_s / args.rate
    )?;
    // The results are printed so the optimiser cannot drop the work being timed.
    outln!(
        "  navigation core    {:10.0} records/s  ({:.0}× the sample rate; levelling alone; {lev_passes} passes, mean bank {:.4} rad)",
        n / lev_s,
        n / lev_s / args.rate,
        lev_sum / (f64::from(lev_passes) * n)
    )?;
    outln!(
        "  with the filter    {:10.0} records/s  ({:.0}× the sample rate; levelling and filter; {both_passes} passes, mean bank {:.4} rad)",
        n / both_s,
        n / both_s / args.rate,
        both_sum / (f64::from(both_passes) * n)
    )?;
    outln!(
        "  filter's cost      {:10.3} µs per record  (both modes ×{:.2} the levelling alone)",
        (both_s - lev_s) / n * 1e6,
        both_s / lev_s
    )?;
    Ok(())
}

/// The calibration fits on the simulated calibration runs of one unit (issue 12: under a
/// second each).
fn calibration_speed() -> Result<()> {
    let base = app::board(None)?;
    outln!("calibration fits on one simulated unit's runs (the simulation not counted):")?;
    for (name, samples, s) in crate::calibrate::check::time_fits(&base, 1)? {
        outln!("  {name:<25} {s:8.3} s   ({samples} samples; target < 1 s)")?;
    }
    Ok(())
}

/// `allan`'s analysis alone (all six channels: octave τ, overlapping estimator, the fits) on
/// `duration_s` at `rate_hz` of white noise and a random walk held in memory — the data are
/// made before the clock starts.
fn allan_speed(duration_s: f64, rate_hz: f64) -> Result<()> {
    use nalgebra::Vector3;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    let n = (duration_s * rate_hz) as usize;
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(12);
    let mut walk = [0.0f64; 6];
    let mut draw = |k: usize, rng: &mut rand_pcg::Pcg64Mcg| -> f64 {
        let [w, r]: [f64; 2] = [StandardNormal.sample(rng), StandardNormal.sample(rng)];
        walk[k] += 1e-4 * r;
        1e-2 * w + walk[k]
    };
    let mut accel = Vec::with_capacity(n);
    let mut gyro = Vec::with_capacity(n);
    for _ in 0..n {
        accel.push(Vector3::new(
            draw(0, &mut rng),
            draw(1, &mut rng),
            9.81 + draw(2, &mut rng),
        ));
        gyro.push(Vector3::new(
            draw(3, &mut rng),
            draw(4, &mut rng),
            draw(5, &mut rng),
        ));
    }
    let series = crate::series::Series::from_motion(
        "bench: white noise and a random walk",
        rate_hz,
        accel,
        gyro,
    );
    let settings = crate::allan::AllanSettings::default();
    let tau0_s = 1.0 / rate_hz;
    let t0 = Instant::now();
    let sizes = crate::allan::checks::cluster_sizes(&series, tau0_s, None, &settings)?;
    let analysis = crate::allan::analyse(&series, tau0_s, &sizes, settings)?;
    let s = t0.elapsed().as_secs_f64();
    outln!(
        "allan (6 channels × {n} samples, {} octave τ, overlapping, fits included):",
        sizes.len()
    )?;
    // The fitted white noise is printed so the work cannot be optimised away.
    outln!(
        "  analysis           {s:8.3} s   (target < 2 s for an hour at 500 Hz; ax white noise {:.4} /√Hz)",
        analysis.channels[0].fit.white_n
    )?;
    Ok(())
}

/// GPS noise and rate of the bench's receiver: the GPS issue's drive (1 Hz, 3 m).
const BENCH_GPS: &str = "\n[gps]\nrate_hz = 1.0\nnoise_m = 3.0\n";

/// The same hour with a 1 Hz GPS on the board (the `demo` scenario with a `[gps]` table, in a
/// scratch scenario file): both modes with the filter using every fix, and the levelling alone
/// on the same records, in this bench run (the GPS issue's "at most 1.5×").
fn with_gps(args: &BenchArgs, duration_s: f64, dir: &std::path::Path) -> Result<()> {
    let demo = crate::source::sim::scenario_file::builtin_text("demo")
        .context("the built-in demo scenario")?;
    let scenario = dir.join("demo-gps.toml");
    std::fs::write(&scenario, format!("{demo}{BENCH_GPS}"))
        .with_context(|| format!("writing {}", scenario.display()))?;
    let mut times = [0.0; 2];
    for (k, filter) in [crate::cli::OnOff::On, crate::cli::OnOff::Off]
        .into_iter()
        .enumerate()
    {
        let path = dir.join(format!("bench-gps-{k}.rrd"));
        let target = crate::viz::sink::resolve(&crate::viz::sink::SinkRequest::Save(path.clone()))?;
        let mut run = run_args(args.rate, duration_s, path);
        run.sim.scenario = scenario.display().to_string();
        run.nav.filter = filter;
        let started = Instant::now();
        app::run(&run, target, &Shutdown::default(), false)?;
        times[k] = started.elapsed().as_secs_f64();
    }
    outln!("with a 1 Hz GPS (3 m) on the board, the same hour:")?;
    outln!(
        "  both modes, GPS/INS {:8.2} s   levelling alone {:.2} s   (×{:.2} of it)",
        times[0],
        times[1],
        times[0] / times[1]
    )?;
    Ok(())
}

/// Navigate `items` repeatedly for at least a second; returns the seconds per pass, the
/// passes and a checksum of the cockpit's bank (so the work cannot be optimised away).
fn time_navigation(
    spec: &BoardSpec,
    settings: NavSettings,
    items: &[SourceItem],
) -> (f64, u32, f64) {
    let mut passes = 0u32;
    let mut events = Vec::new();
    let t1 = Instant::now();
    let mut checksum = 0.0;
    while passes == 0 || t1.elapsed().as_secs_f64() < 1.0 {
        let mut nav = Navigator::new(spec.clone(), settings);
        for item in items {
            if let Fed::State(state) = nav.feed(item, &mut events) {
                checksum += state.cockpit_solution().angles.bank_rad;
            }
        }
        events.clear();
        passes += 1;
    }
    (
        t1.elapsed().as_secs_f64() / f64::from(passes),
        passes,
        checksum,
    )
}
