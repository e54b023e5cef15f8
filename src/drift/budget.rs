//! The error budget of the drift report (issue 3, item 7): the static test with each error
//! source switched off in turn, and one line saying which source dominates and whether that is
//! the seed's conclusion (§7.3.1, §8: limited resolution).

use super::experiment::{DriftSample, Experiment, over_seeds, stats};
use crate::source::sim::errors::ErrorSwitches;
use anyhow::Result;

/// The label under which the budget lists the source that models the seed's "limited
/// resolution" (§7.3.1): the bias instability (see `source::sim::errors`).
const RESOLUTION_SOURCE: &str = "bias instability (resolution)";

/// The error budget's switch variants: every source on, each one off in turn (labelled by the
/// source), and only the converter's quantisation.
fn budget_variants() -> Vec<(&'static str, ErrorSwitches)> {
    let all = ErrorSwitches::default();
    let without = |label: &'static str, off: fn(&mut ErrorSwitches)| {
        let mut switches = all;
        off(&mut switches);
        (label, switches)
    };
    vec![
        ("all sources", all),
        without("noise", |s| s.noise = false),
        without("zero offsets", |s| s.zero_offset = false),
        without("sensitivity errors", |s| s.sensitivity = false),
        without("saturation", |s| s.saturation = false),
        without("temperature drift", |s| s.temperature = false),
        without("nonlinearity", |s| s.nonlinearity = false),
        without("misalignment", |s| s.misalignment = false),
        without(RESOLUTION_SOURCE, |s| *s = s.without_bias_instability()),
        without("rate random walk", |s| s.random_walk = false),
        without("the Earth's rotation", |s| s.earth_rotation = false),
        ("quantisation only", ErrorSwitches::none()),
    ]
}

/// Which source dominates one column of the budget: the one whose removal lowers the median
/// most, with the fraction of the all-sources median it removes. `rows[0]` is all sources; the
/// "without" rows follow; the last row (quantisation only) is not a single source.
fn dominant(rows: &[(&'static str, [f64; 4])], column: usize) -> (&'static str, f64) {
    let all = rows[0].1[column];
    let (label, lowest) = rows[1..rows.len() - 1]
        .iter()
        .map(|(l, v)| (*l, v[column]))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("the budget has single-source rows");
    (label, if all > 0.0 { 1.0 - lowest / all } else { 0.0 })
}

/// One line from the budget: which source dominates each column, and whether that is the
/// seed's conclusion (limited resolution dominates, §7.3.1, §8).
fn budget_verdict(rows: &[(&'static str, [f64; 4])]) -> String {
    let columns = ["tilt", "heading", "levelled position"];
    let found: Vec<(&str, f64)> = (0..columns.len()).map(|c| dominant(rows, c)).collect();
    let parts: Vec<String> = columns
        .iter()
        .zip(&found)
        .map(|(col, (src, share))| format!("{col}: {src} (−{:.0} % without it)", share * 100.0))
        .collect();
    let agreeing = found
        .iter()
        .filter(|(s, _)| *s == RESOLUTION_SOURCE)
        .count();
    let verdict = match agreeing {
        n if n == columns.len() => "agrees with the seed: limited resolution dominates".to_string(),
        0 => "disagrees with the seed, which found limited resolution dominant".to_string(),
        n => format!(
            "agrees with the seed (limited resolution dominates) in {n} of {} columns",
            columns.len()
        ),
    };
    format!(
        "Dominant source — {}; the model {verdict}.",
        parts.join(", ")
    )
}

/// Each error source switched off in turn, to see how much of the static drift it causes.
/// The seed concluded (§7.3) that limited resolution dominates; here resolution is the bias
/// instability, and the verdict line says whether the model agrees.
/// `base`: the static experiment without feedback, on the report's board and mechanisation.
pub fn error_budget(seeds: &[u64], base: &Experiment) -> Result<()> {
    outln!(
        "\nError budget — static, 300 Hz, 60 s after Initialize (median over seeds); each row switches one source off"
    )?;
    outln!(
        "{:40}{:>10}{:>10}{:>15}{:>15}",
        "",
        "tilt",
        "heading",
        "levelled pos.",
        "unlevelled*"
    )?;
    // Medians of one switch setting: tilt, heading, levelled and unlevelled position.
    let medians = |switches: ErrorSwitches| -> Result<[f64; 4]> {
        let experiment = |feedback| {
            Experiment {
                feedback,
                ..base.clone()
            }
            .with_errors(switches)
        };
        let runs = over_seeds(seeds, &experiment(false))?;
        let levelled = over_seeds(seeds, &experiment(true))?;
        let med = |runs: &[DriftSample], f: &dyn Fn(&DriftSample) -> f64| {
            stats(runs.iter().map(f).collect()).0
        };
        Ok([
            med(&runs, &|r| r.tilt_deg[1]),
            med(&runs, &|r| r.heading_deg[1]),
            med(&levelled, &|r| r.position_m[1]),
            med(&runs, &|r| r.position_m[1]),
        ])
    };
    let print_row = |name: &str, v: [f64; 4]| {
        outln!(
            "{name:40}{:>9.3}°{:>9.3}°{:>13.1} m{:>13.1} m",
            v[0],
            v[1],
            v[2],
            v[3]
        )
    };
    let mut rows = Vec::new();
    for (label, switches) in budget_variants() {
        let values = medians(switches)?;
        if matches!(label, "all sources" | "quantisation only") {
            print_row(label, values)?;
        } else {
            print_row(&format!("without {label}"), values)?;
        }
        if label == RESOLUTION_SOURCE {
            // Whose wander makes which drift: Table 5 is the accelerometers', Table 4 the
            // gyros'. These rows are parts of the one above, not sources of their own, so the
            // verdict does not weigh them.
            let all = ErrorSwitches::default();
            for (part, switches) in [
                (
                    "of the accelerometers only",
                    ErrorSwitches {
                        accel_bias_instability: false,
                        ..all
                    },
                ),
                (
                    "of the gyros only",
                    ErrorSwitches {
                        gyro_bias_instability: false,
                        ..all
                    },
                ),
            ] {
                print_row(&format!("  … {part}"), medians(switches)?)?;
            }
        }
        rows.push((label, values));
    }
    outln!(
        "* no levelling: the position shows the tilt's effect; levelled = Table 5's experiment"
    )?;
    outln!("{}", budget_verdict(&rows))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_verdict_names_the_source_whose_removal_helps_most() {
        let rows = [
            ("all sources", [5.0, 2.0, 8.0, 400.0]),
            ("noise", [4.9, 1.9, 7.9, 390.0]),
            (RESOLUTION_SOURCE, [2.0, 0.2, 2.0, 150.0]),
            ("temperature drift", [4.0, 2.0, 1.0, 300.0]),
            ("quantisation only", [0.0, 0.0, 0.0, 0.0]),
        ];
        let v = budget_verdict(&rows);
        assert!(
            v.contains("tilt: bias instability (resolution) (−60 %"),
            "{v}"
        );
        assert!(
            v.contains("levelled position: temperature drift (−88 %"),
            "{v}"
        );
        assert!(
            v.contains("agrees with the seed (limited resolution dominates) in 2 of 3"),
            "{v}"
        );
        let all_resolution = [rows[0], rows[1], rows[2], rows[4]];
        assert!(
            budget_verdict(&all_resolution).contains("the model agrees with the seed: limited")
        );
    }
}
