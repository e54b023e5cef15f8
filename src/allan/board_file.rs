//! `allan --write-board OUT.toml`: a copy of a board file's text with each motion part's
//! `noise_density`, `bias_instability` and `rate_random_walk` replaced by the measured figures
//! (the median over the part's channels), in the file's own units and meaning — so the
//! simulator run on the copy reproduces the measured Allan curve — each changed line marked,
//! the rest of the file (comments included) as it was.
//!
//! The file's `bias_instability` is not the datasheet's B: it is the stationary σ of the bias
//! wander, a sum of Gauss–Markov terms over `bias_correlation_s`. It is found by fitting the
//! board's own model to the measured curve ([`super::fit::fit_board`]): white noise, the
//! analytic curve of that sum, the rate random walk, and the converter's quantisation as a
//! known term; the white noise as the sensor's, before the anti-alias filter folds it at the
//! sample rate (the simulator folds it again). A part without a band gets the seed's parts'
//! [1 s, 1000 s], written in.

use super::fit::{Chain, fit_board};
use super::model::{alias_factor, datasheet_density};
use super::units::sig3;
use super::{Analysis, ChannelAllan};
use crate::accuracy::median;
use crate::board::{BoardDescription, PartKind};
use anyhow::{Context, Result, bail};

/// The band a part without `bias_correlation_s` gets (the seed's parts', assets/board.toml).
pub const DEFAULT_BAND_S: (f64, f64) = (1.0, 1000.0);

/// The measured figures of one part, in the board file's units (g or °/s based).
#[derive(Debug, Clone, PartialEq)]
pub struct PartFigures {
    pub part: String,
    pub kind: PartKind,
    pub channels: Vec<&'static str>,
    /// One-sided white-noise density, unit/√Hz.
    pub noise_density: f64,
    /// Stationary σ of the bias wander, unit.
    pub bias_instability: f64,
    /// Rate random walk, unit/√s.
    pub rate_random_walk: f64,
    /// The wander's band, and whether it had to be written in.
    pub band_s: (f64, f64),
    pub band_inserted: bool,
    /// The datasheet's B (IEEE flicker fit), unit, median over the channels: for the comment.
    pub datasheet_b: f64,
    /// Whether this board's filter and quantisation were taken out of the white noise.
    pub own_chain: bool,
}

/// The lines of the table `[part.NAME]`: (first line after the header, end line).
fn part_table(lines: &[&str], part: &str) -> Option<(usize, usize)> {
    let header = format!("[part.{part}]");
    let start = lines.iter().position(|l| {
        let code = l.split('#').next().unwrap_or("").trim();
        code == header
    })?;
    let end = lines[start + 1..]
        .iter()
        .position(|l| l.trim_start().starts_with('['))
        .map_or(lines.len(), |k| start + 1 + k);
    Some((start + 1, end))
}

/// The line of `key = …` within `range`.
fn key_line(lines: &[&str], (from, to): (usize, usize), key: &str) -> Option<usize> {
    (from..to).find(|&i| {
        lines[i]
            .trim_start()
            .strip_prefix(key)
            .is_some_and(|rest| rest.trim_start().starts_with('='))
    })
}

/// The value written on a `key = value  # comment` line.
fn value_text(line: &str) -> &str {
    let after = line.split_once('=').map_or("", |(_, v)| v);
    after.split('#').next().unwrap_or("").trim()
}

/// Per motion part of `board`, the measured figures from `analysis` (the channels reading
/// that part). A part whose table names no band gets [`DEFAULT_BAND_S`], written in.
/// `own_chain`: the data came through this board's chain (the simulator, or a raw recording
/// read with it), so its filter's aliasing and loss and its converter's quantisation are taken
/// out of the white noise; for another IMU's log copied onto a template they are not — that
/// chain did not make the data, whose own is unknown: the white noise is written as measured.
pub fn measured_parts(
    analysis: &Analysis,
    board: &BoardDescription,
    text: &str,
    own_chain: bool,
) -> Result<Vec<PartFigures>> {
    let lines: Vec<&str> = text.lines().collect();
    let mut parts: Vec<PartFigures> = Vec::new();
    for c in &analysis.channels {
        let part_name = &board.spec.channel(c.channel).part;
        if parts.iter().any(|p| &p.part == part_name) {
            continue;
        }
        let readers: Vec<&ChannelAllan> = analysis
            .channels
            .iter()
            .filter(|o| &board.spec.channel(o.channel).part == part_name)
            .collect();
        let errors = board.part_errors(c.channel);
        let table = part_table(&lines, part_name).with_context(|| {
            format!("the board file has no [part.{part_name}] table on a line of its own")
        })?;
        let band_inserted = key_line(&lines, table, "bias_correlation_s").is_none();
        let band_s = if band_inserted {
            DEFAULT_BAND_S
        } else {
            errors.bias_correlation_s
        };
        let per_unit = errors.kind.si_per_unit();
        let mut fits = Vec::new();
        for r in &readers {
            let cutoff_hz = board.spec.channel(r.channel).filter_cutoff_hz;
            let chain = if own_chain {
                Chain {
                    alias: alias_factor(cutoff_hz, 1.0 / analysis.tau0_s),
                    cutoff_hz,
                    lsb: board.spec.si_per_tick(r.channel),
                    tau0_s: analysis.tau0_s,
                }
            } else {
                Chain {
                    alias: 1.0,
                    cutoff_hz: None,
                    lsb: 0.0,
                    tau0_s: analysis.tau0_s,
                }
            };
            let f = fit_board(&r.curve, r.fit.tau_range_s.0, band_s, chain)
                .with_context(|| format!("channel {}: too few τ to fit", r.channel.name()))?;
            fits.push(f);
        }
        parts.push(PartFigures {
            part: part_name.clone(),
            kind: errors.kind,
            channels: readers.iter().map(|r| r.channel.name()).collect(),
            noise_density: median(fits.iter().map(|f| datasheet_density(f.white_n)).collect())
                / per_unit,
            bias_instability: median(fits.iter().map(|f| f.wander_sigma).collect()) / per_unit,
            rate_random_walk: median(fits.iter().map(|f| f.random_walk_k).collect()) / per_unit,
            band_s,
            band_inserted,
            datasheet_b: median(readers.iter().map(|r| r.fit.bias_instability_b).collect())
                / per_unit,
            own_chain,
        });
    }
    Ok(parts)
}

fn unit(kind: PartKind) -> &'static str {
    match kind {
        PartKind::Accelerometer => "g",
        PartKind::Gyro => "°/s",
        PartKind::Temperature => "°C",
    }
}

/// The board text with the measured figures written in. `label` names the source in each
/// mark; `source` is the full description for the header.
pub fn rewrite(text: &str, parts: &[PartFigures], label: &str, source: &str) -> Result<String> {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for p in parts {
        let view: Vec<&str> = lines.iter().map(String::as_str).collect();
        let table = part_table(&view, &p.part)
            .with_context(|| format!("the board file has no [part.{}] table", p.part))?;
        let mark = format!("measured by `allan` from {label}");
        let mut edits: Vec<(Option<usize>, String)> = Vec::new();
        let figures = [
            (
                "noise_density",
                p.noise_density,
                format!("{}/√Hz, one-sided (√2·N)", unit(p.kind)),
            ),
            (
                "bias_instability",
                p.bias_instability,
                format!(
                    "{}: σ of the wander; datasheet B = {} {}",
                    unit(p.kind),
                    sig3(p.datasheet_b),
                    unit(p.kind)
                ),
            ),
            (
                "rate_random_walk",
                p.rate_random_walk,
                format!("{}/√s", unit(p.kind)),
            ),
        ];
        for (key, value, what) in figures {
            let at = key_line(&view, table, key);
            let was = at.map_or("absent".to_string(), |i| value_text(view[i]).to_string());
            edits.push((
                at,
                format!("{key} = {value:.4e}  # {what}; {mark} (was {was})"),
            ));
        }
        if p.band_inserted {
            edits.push((
                None,
                format!(
                    "bias_correlation_s = [{:.1}, {:.1}]  # band of the wander (the seed's parts'), \
                     written by `allan`",
                    p.band_s.0, p.band_s.1
                ),
            ));
        }
        // Replace in place; new keys go after the table's last key line.
        let last_key = (table.0..table.1)
            .rev()
            .find(|&i| {
                let t = view[i].trim_start();
                !t.is_empty() && !t.starts_with('#')
            })
            .unwrap_or(table.0 - 1);
        let indent: String = view
            .get(last_key)
            .map(|l| l.chars().take_while(|c| c.is_whitespace()).collect())
            .unwrap_or_default();
        let mut inserted = Vec::new();
        for (at, line) in edits {
            match at {
                Some(i) => {
                    let own: String = lines[i].chars().take_while(|c| c.is_whitespace()).collect();
                    lines[i] = format!("{own}{line}");
                }
                None => inserted.push(format!("{indent}{line}")),
            }
        }
        for (k, line) in inserted.into_iter().enumerate() {
            lines.insert(last_key + 1 + k, line);
        }
    }
    let names: Vec<&str> = parts.iter().map(|p| p.part.as_str()).collect();
    let header = [
        format!(
            "# Noise figures of {} measured by `lowcost-ins allan` from",
            names.join(", ")
        ),
        format!("#   {source}"),
        "# (the lines marked \"measured by `allan`\"; the median over each part's channels). \
         noise_density is the"
            .to_string(),
        "# one-sided density √2·N of the IEEE white-noise coefficient N. bias_instability is \
         the board's stationary"
            .to_string(),
        "# σ of the bias wander, not the datasheet's B: the σ of the Gauss–Markov sum over the \
         part's bias_correlation_s"
            .to_string(),
        "# whose analytic Allan variance — with the white noise, the rate random walk and this \
         board's quantisation —"
            .to_string(),
        "# fits the measured one best (weighted least squares), so the simulator run on this \
         file reproduces the curve;"
            .to_string(),
        "# the datasheet B (flicker floor / 0.664) is noted beside it.".to_string(),
    ];
    let mut header = header.to_vec();
    if parts.iter().any(|p| !p.own_chain) {
        header.push(
            "# The data are another IMU's log: this board's filter and converter did not make \
             them, so the white noise is written as measured (no aliasing or quantisation \
             taken out)."
                .to_string(),
        );
    }
    header.push(String::new());
    let mut out = header.join("\n");
    out.push('\n');
    out.push_str(&lines.join("\n"));
    out.push('\n');
    Ok(out)
}

/// Check the written text reads back, as a board, with the figures written.
pub fn verify(text: &str, name: &str, parts: &[PartFigures]) -> Result<BoardDescription> {
    let board = BoardDescription::parse(text, name)
        .with_context(|| format!("the board written to {name} does not read back"))?;
    for p in parts {
        let Some(e) = board.parts.get(&p.part) else {
            bail!("{name}: part {} is missing after writing", p.part);
        };
        let per_unit = p.kind.si_per_unit();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-3 * b.abs().max(1e-300);
        if !(close(e.noise_density_si_per_sqrt_hz / per_unit, p.noise_density)
            && close(e.bias_instability_si / per_unit, p.bias_instability)
            && close(
                e.rate_random_walk_si_per_sqrt_s / per_unit,
                p.rate_random_walk,
            )
            && e.bias_correlation_s == p.band_s)
        {
            bail!(
                "{name}: part {} reads back with other figures than were written (is a key \
                 written twice, or in another table?)",
                p.part
            );
        }
    }
    Ok(board)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_found_in_their_own_table() {
        let text = "[part.A]\nkind = \"gyro\"\nnoise_density = 0.03   # x\n\n[part.A.sub]\nnoise_density = 9\n[part.B]\n  noise_density=1e-3\n";
        let lines: Vec<&str> = text.lines().collect();
        let a = part_table(&lines, "A").unwrap();
        assert_eq!(a, (1, 4));
        assert_eq!(key_line(&lines, a, "noise_density"), Some(2));
        assert_eq!(value_text(lines[2]), "0.03");
        let b = part_table(&lines, "B").unwrap();
        assert_eq!(key_line(&lines, b, "noise_density"), Some(7));
        assert!(part_table(&lines, "C").is_none());
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![3.0, 1.0]), 2.0);
    }
}
