//! The `allan` subcommand: load the recording whole, check it, compute and fit every motion
//! channel, print the table, and on request write a board file and the log–log curves.

use super::{AllanSettings, analyse, board_file, checks, report};
use crate::cli::{AllanArgs, SeriesArgs, check_not_an_input};
use crate::series::Series;
use anyhow::{Context, Result, bail};
use std::path::Path;

/// The source in a few words, for the marks in a written board file.
pub fn source_label(args: &SeriesArgs) -> String {
    match (&args.file, &args.scenario) {
        (Some(file), _) => file.file_name().map_or_else(
            || file.display().to_string(),
            |n| n.to_string_lossy().into(),
        ),
        (None, Some(scenario)) => format!(
            "the simulator (--scenario {scenario}{} --rate {} --seed {})",
            args.duration
                .map(|d| format!(" --duration {d}"))
                .unwrap_or_default(),
            args.rate,
            args.seed
        ),
        (None, None) => "?".into(),
    }
}

/// Refuse outputs on the inputs and on each other, before the (possibly long) load.
fn check_outputs(args: &AllanArgs) -> Result<()> {
    let s = &args.series;
    let mut inputs: Vec<(&str, &Path)> = Vec::new();
    inputs.extend(s.file.as_deref().map(|f| ("the recording analysed", f)));
    inputs.extend(s.board.as_deref().map(|b| ("the --board file", b)));
    inputs.extend(
        args.template
            .as_deref()
            .map(|b| ("the --template board", b)),
    );
    if let Some(scenario) = &s.scenario {
        inputs.extend(
            crate::source::sim::scenario::Scenario::file_arg(scenario)
                .map(|f| ("the --scenario file", f)),
        );
    }
    if let Some(out) = &args.write_board {
        check_not_an_input("--write-board", out, &inputs)?;
    }
    if let Some(rrd) = &args.save {
        check_not_an_input("--save", rrd, &inputs)?;
        if let Some(out) = &args.write_board
            && crate::cli::same_file(out, rrd)
        {
            bail!(
                "--save and --write-board both name {}: give each its own file",
                rrd.display()
            );
        }
    }
    Ok(())
}

pub fn run(args: &AllanArgs) -> Result<()> {
    check_outputs(args)?;
    // The .rrd target is checked (writable) before the data is read.
    let rrd_target = args
        .save
        .as_ref()
        .map(|p| crate::viz::sink::resolve(&crate::viz::sink::SinkRequest::Save(p.clone())))
        .transpose()?;
    // The board a written file copies: --template, else the one the source was read with.
    let template = args
        .template
        .as_deref()
        .map(|t| crate::app::board(Some(t)))
        .transpose()?;
    let series = Series::load(&args.series)?;
    series.require_finite()?;
    if series.is_empty() {
        bail!("{}: no samples", series.source);
    }
    if !(series.rate_hz.is_finite() && series.rate_hz > 0.0) {
        bail!("{}: no sample rate known", series.source);
    }
    let tau0_s = 1.0 / series.rate_hz;
    let settings = AllanSettings::default();
    let sizes = checks::cluster_sizes(&series, tau0_s, args.max_tau, &settings)?;
    for w in checks::sampling_warnings(&series, tau0_s)
        .into_iter()
        .chain(checks::static_warnings(&series, series.rate_hz))
    {
        eprintln!("lowcost-ins: warning: {}: {w}", series.source);
    }
    let analysis = analyse(&series, tau0_s, &sizes, settings)?;
    for line in report::lines(&analysis) {
        outln!("{line}")?;
    }
    if let Some(out) = &args.write_board {
        let board = template
            .as_ref()
            .or(series.board.as_ref())
            .with_context(|| {
                format!(
                    "--write-board copies a board file, and {} has none (another IMU's log in SI): \
                 name the board to copy with --template NAME|FILE.toml",
                    series.source
                )
            })?;
        // The source's own board unless --template names another: then its chain (filter,
        // converter) did not make the data.
        let own_chain = template.is_none() && series.board.is_some();
        let parts =
            board_file::measured_parts(&analysis, &board.description, &board.toml, own_chain)?;
        let text = board_file::rewrite(
            &board.toml,
            &parts,
            &source_label(&args.series),
            &series.source,
        )?;
        board_file::verify(&text, &out.display().to_string(), &parts)?;
        std::fs::write(out, &text).with_context(|| format!("writing {}", out.display()))?;
        outln!()?;
        outln!(
            "wrote {} (a copy of '{}' with the measured figures):",
            out.display(),
            board.description.name
        )?;
        for p in &parts {
            outln!(
                "  {:<12} ({}) noise_density {:.3e}, bias_instability {:.3e}, rate_random_walk {:.3e}{}",
                p.part,
                p.channels.join(", "),
                p.noise_density,
                p.bias_instability,
                p.rate_random_walk,
                if p.band_inserted {
                    format!(
                        ", bias_correlation_s [{}, {}] written in",
                        p.band_s.0, p.band_s.1
                    )
                } else {
                    String::new()
                }
            )?;
        }
    }
    if let Some(target) = rrd_target {
        crate::viz::allan_plot::save(&analysis, target)?;
        if let Some(path) = &args.save {
            outln!()?;
            outln!(
                "wrote {} (the log–log curves; open it with `rerun {}`)",
                path.display(),
                path.display()
            )?;
        }
    }
    Ok(())
}
