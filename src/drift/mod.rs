//! `lowcost-ins drift`: the seed's drift experiments (§7, Tables 4 and 5) rerun on the
//! simulated board, over several seeds, printed in the seed's layout beside its measured
//! figures.
//!
//! Each experiment is a built-in scenario (Null 18 s, Initialize, then the test) run through
//! the navigation in memory, without Rerun: the simulated board and the navigator are the same
//! code as in a normal run. Errors are read 30 s and 60 s after Initialize:
//! - tilt: the angle between the estimated and the true vertical (bank and pitch together);
//! - heading: |estimated − true| heading;
//! - position: |estimated − true| position.
//!
//! The simulator's error model (`source::sim::errors`) takes its figures from the seed and the
//! datasheets, with one exception: no datasheet gives the ADXL210's in-run bias stability, so
//! that one figure is identified from Table 5, the seed's own measurement of that part on that
//! board (`drift --identify`, see [`identify`]). The report marks Table 5's six cells as fitted
//! and counts Table 4 and the dynamic tests apart, as the validation that was not fitted. The
//! seed's "limited resolution" is the bias instability. The error budget switches each source
//! off in turn and says, in one line computed from it, which source dominates and whether that
//! agrees with the seed.
//!
//! Parts: [`experiment`] runs one experiment over seeds, [`budget`] the error budget,
//! [`identify`] the fit to Table 5 (its numerics in [`fit`]); this module prints the tables
//! beside the seed's figures and writes the recordings.

mod budget;
mod experiment;
mod fit;
mod identify;

pub use experiment::{DriftSample, Experiment, READ_OUT_S, in_parallel};

use crate::cli::DriftArgs;
use crate::nav::Mechanisation;
use anyhow::{Result, anyhow};
use experiment::{over_seeds, stats};
use std::sync::Arc;

/// One table cell, and the median's ratio to the seed's figure.
fn cell(values: Vec<f64>, unit: &str, seed_figure: f64) -> (String, f64) {
    let (m, lo, hi) = stats(values);
    let ratio = m / seed_figure;
    (
        format!("{m:7.2}{unit} [{lo:.2}–{hi:.2}] ({seed_figure}{unit}, ×{ratio:.2})"),
        ratio,
    )
}

/// The constant accelerometer error, mg, that a position error of `z_m` after 60 s means
/// (z = ½·b·t²): Table 5 read as a bias, to set beside the parts' figures.
fn constant_bias_mg(z_m: f64) -> f64 {
    let t_s = READ_OUT_S[1];
    2.0 * z_m / (t_s * t_s) / crate::consts::STANDARD_GRAVITY_M_S2 * 1e3
}

/// The seed's sample rates in Tables 4 and 5, Hz.
const RATES_HZ: [f64; 3] = [150.0, 300.0, 500.0];

/// Table 5: the position drift with levelling 30 s and 60 s after Initialize, m, the same at
/// every rate.
const TABLE5_M: [f64; 2] = [8.0, 40.0];

/// The fidelity target: every median within a factor of 2 of the seed's figure.
const FIDELITY_FACTOR: f64 = 2.0;

/// What a cell is to the board's figures: the data a figure was fitted to, or a check that was
/// not fitted (the validation). A fitted cell's agreement shows only that the fit worked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Validation,
    Fitted,
}

/// One median of the report beside the seed's figure, for the fidelity line.
#[derive(Debug, Clone)]
struct Compared {
    /// Where the seed's figure is: "Table 4", "Table 5", "dynamic".
    table: &'static str,
    label: String,
    /// Median / the seed's figure.
    ratio: f64,
    role: Role,
}

impl Compared {
    fn new(table: &'static str, label: String, ratio: f64, role: Role) -> Self {
        Self {
            table,
            label,
            ratio,
            role,
        }
    }
}

/// One line: per role (validation first), which tables it holds, how many cells meet the
/// target, and which do not (with their ratios).
fn fidelity_verdict(cells: &[Compared]) -> String {
    let group = |role: Role| {
        let of: Vec<&Compared> = cells.iter().filter(|c| c.role == role).collect();
        if of.is_empty() {
            return None;
        }
        let outside: Vec<String> = of
            .iter()
            .filter(|c| !(1.0 / FIDELITY_FACTOR..=FIDELITY_FACTOR).contains(&c.ratio))
            .map(|c| format!("{} (×{:.2})", c.label, c.ratio))
            .collect();
        let mut tables: Vec<&str> = Vec::new();
        for c in &of {
            if !tables.contains(&c.table) {
                tables.push(c.table);
            }
        }
        let tables = tables.join(", ");
        let name = match role {
            Role::Validation => format!("validation, not fitted ({tables})"),
            Role::Fitted => format!(
                "fitted ({tables}: the accelerometers' bias instability is identified from it)"
            ),
        };
        let mut part = format!("{name}: {} of {}", of.len() - outside.len(), of.len());
        if !outside.is_empty() {
            part.push_str(&format!(" — outside: {}", outside.join(", ")));
        }
        Some(part)
    };
    let parts: Vec<String> = [Role::Validation, Role::Fitted]
        .into_iter()
        .filter_map(group)
        .collect();
    format!(
        "Fidelity — medians within ×{FIDELITY_FACTOR} of the seed's figures; {}",
        parts.join("; ")
    )
}

/// The seed's dynamic figures (§7.1.6): the tilt error of slow circling as a multiple of the
/// static one — about the same under 30°, about 3× at 150 Hz and 2× at 500 Hz at 70°.
const DYNAMIC_FIGURES: [(&str, [f64; 2]); 2] = [("circle30", [1.0, 1.0]), ("circle70", [3.0, 2.0])];

/// Rates of the seed's dynamic test, with their index in the static runs (150, 300, 500 Hz).
const DYNAMIC_RATES: [(usize, f64); 2] = [(0, 150.0), (2, 500.0)];

pub fn run(args: &DriftArgs) -> Result<()> {
    // A board file with a mistake, or a directory that cannot be made, fails now, not after
    // the experiments.
    let loaded = crate::app::board(args.board.as_deref())?;
    loaded
        .description
        .spec
        .calibration
        .refuse_for_many_units("drift")?;
    // Table 5 was fitted on the seed's board; another board's figures are its own, and there
    // its cells check them like the others.
    let table5_role = if loaded.toml == crate::board::description::SEED_BOARD_TOML {
        Role::Fitted
    } else {
        Role::Validation
    };
    let board = Arc::new(loaded.description);
    if let Some(dir) = &args.save {
        make_save_dir(dir)?;
    }
    let seeds: Vec<u64> = (1..=args.seeds).collect();
    let mechanisation = args.attitude.mechanisation();
    if args.identify {
        return identify::run(&board, seeds, mechanisation);
    }
    let rates = RATES_HZ;
    let experiment = |scenario, rate, feedback| {
        Experiment::on(board.clone(), scenario, rate, feedback).with_mechanisation(mechanisation)
    };
    outln!(
        "Drift of the simulated board ({}), {} seed{}, {} mechanisation; each cell: median [min–max] (seed's figure, ratio)",
        args.board
            .as_ref()
            .map_or("the seed's, assets/board.toml".to_string(), |p| p
                .display()
                .to_string()),
        seeds.len(),
        if seeds.len() == 1 { "" } else { "s" },
        match mechanisation {
            Mechanisation::Quaternion => "quaternion",
            Mechanisation::Euler => "the seed's Euler",
        }
    )?;

    // Table 4: static attitude, no feedback.
    let mut static_runs = Vec::new();
    for &rate in &rates {
        static_runs.push(over_seeds(&seeds, &experiment("still", rate, false))?);
    }
    outln!("\nTable 4 — static attitude drift, no feedback, board on the floor")?;
    outln!("{:16}  {:<42}{:<42}500 Hz", "", "150 Hz", "300 Hz")?;
    let table4: [(&str, usize, bool, [f64; 3]); 4] = [
        ("tilt, 30 s", 0, true, [2.5, 2.0, 2.0]),
        ("heading, 30 s", 0, false, [0.7, 0.5, 0.5]),
        ("tilt, 60 s", 1, true, [5.0, 5.0, 5.0]),
        ("heading, 60 s", 1, false, [1.5, 1.1, 1.1]),
    ];
    let mut fidelity = Vec::new();
    for (label, k, tilt, figures) in table4 {
        let cells: Vec<(String, f64)> = static_runs
            .iter()
            .zip(figures)
            .map(|(runs, fig)| {
                let v = runs
                    .iter()
                    .map(|r| {
                        if tilt {
                            r.tilt_deg[k]
                        } else {
                            r.heading_deg[k]
                        }
                    })
                    .collect();
                cell(v, "°", fig)
            })
            .collect();
        outln!(
            "{label:16}{:<42}{:<42}{}",
            cells[0].0,
            cells[1].0,
            cells[2].0
        )?;
        for ((_, ratio), rate) in cells.iter().zip(rates) {
            fidelity.push(Compared::new(
                "Table 4",
                format!("Table 4 {label} at {rate} Hz"),
                *ratio,
                Role::Validation,
            ));
        }
    }

    // Table 5: static position with gravity levelling.
    outln!(
        "\nTable 5 — static position drift, gravity levelling on — {}",
        match table5_role {
            Role::Fitted =>
                "FITTED: the ADXL210's bias instability is identified from these six cells \
                 (drift --identify); Table 4 and the dynamic tests validate",
            Role::Validation =>
                "on the seed's board these six cells are fitted; this board's figures are its \
                 own, so here they count as validation",
        }
    )?;
    outln!("{:16}  {:<42}{:<42}500 Hz", "", "150 Hz", "300 Hz")?;
    let mut rows = [Vec::new(), Vec::new()];
    let mut vertical_60s = Vec::new();
    for &rate in &rates {
        let runs = over_seeds(&seeds, &experiment("still", rate, true))?;
        for (k, figure) in TABLE5_M.into_iter().enumerate() {
            let (text, ratio) = cell(runs.iter().map(|r| r.position_m[k]).collect(), " m", figure);
            rows[k].push(text);
            let label = ["position, 30 s", "position, 60 s"][k];
            fidelity.push(Compared::new(
                "Table 5",
                format!("Table 5 {label} at {rate} Hz"),
                ratio,
                table5_role,
            ));
        }
        vertical_60s.push(stats(runs.iter().map(|r| r.vertical_m[1]).collect()).0);
    }
    for (k, label) in ["position, 30 s", "position, 60 s"].iter().enumerate() {
        outln!(
            "{label:16}{:<42}{:<42}{}",
            rows[k][0],
            rows[k][1],
            rows[k][2]
        )?;
    }
    let vertical = |z_m: f64| format!("{z_m:7.2} m ≈ {:.2} mg", constant_bias_mg(z_m));
    outln!(
        "{:16}{:<42}{:<42}{}",
        "  vertical, 60 s",
        vertical(vertical_60s[0]),
        vertical(vertical_60s[1]),
        vertical(vertical_60s[2])
    )?;
    outln!(
        "(vertical: median |Δz|, and the constant vertical accelerometer error that gives it in \
         60 s — the seed's 40 m is {:.2} mg; levelling turns the board until the accelerometers \
         read no horizontal force, so their horizontal bias cancels and what is left is mostly \
         vertical)",
        constant_bias_mg(TABLE5_M[1])
    )?;

    // Dynamic attitude: the seed's slow circling, then single-axis swings, against the static tilt.
    outln!(
        "\nDynamic attitude, no feedback — tilt 60 s after Initialize, as a multiple of the static tilt"
    )?;
    outln!(
        "(seed §7.1.6, the board moved in slow circles to all sides: under 30° as static; at 70° about 3× at 150 Hz, 2× at 500 Hz)"
    )?;
    let static_tilt = |rate_index: usize| {
        stats(
            static_runs[rate_index]
                .iter()
                .map(|r| r.tilt_deg[1])
                .collect(),
        )
        .0
    };
    for (scenario, figures) in DYNAMIC_FIGURES {
        for (k, (rate_index, rate)) in DYNAMIC_RATES.into_iter().enumerate() {
            let runs = over_seeds(&seeds, &experiment(scenario, rate, false))?;
            let (m, lo, hi) = stats(runs.iter().map(|r| r.tilt_deg[1]).collect());
            let multiple = m / static_tilt(rate_index);
            let heading = stats(runs.iter().map(|r| r.heading_deg[1]).collect()).0;
            outln!(
                "  {scenario} at {rate:3} Hz: tilt {m:6.2}° [{lo:.2}–{hi:.2}] = ×{multiple:.2} static (seed ×{}, ratio ×{:.2}); heading {heading:.1}°",
                figures[k],
                multiple / figures[k]
            )?;
            fidelity.push(Compared::new(
                "dynamic",
                format!("{scenario} at {rate} Hz"),
                multiple / figures[k],
                Role::Validation,
            ));
        }
    }
    outln!(
        "(heading: the seed gives no dynamic figure; circling — a coning motion — turns the gyros' scale and axis errors \
         into a drift about the vertical)"
    )?;
    outln!(
        "Single-axis swings (not the seed's motion; rotations about one axis commute, so the sensors' scale and axis errors undo themselves on the way back):"
    )?;
    for scenario in ["swing30", "swing70"] {
        for (rate_index, rate) in DYNAMIC_RATES {
            let runs = over_seeds(&seeds, &experiment(scenario, rate, false))?;
            let (m, lo, hi) = stats(runs.iter().map(|r| r.tilt_deg[1]).collect());
            outln!(
                "  {scenario} at {rate:3} Hz: tilt {m:6.2}° [{lo:.2}–{hi:.2}] = ×{:.2} static",
                m / static_tilt(rate_index)
            )?;
        }
    }
    outln!("\n{}", fidelity_verdict(&fidelity))?;
    budget::error_budget(&seeds, &experiment("still", 300.0, false))?;
    if let Some(dir) = &args.save {
        save_recordings(dir, args.board.as_deref(), mechanisation)?;
    }
    Ok(())
}

/// The `--save` directory: an existing one, or a new one in an existing folder (a typo should
/// not grow a tree of folders), never a file.
fn make_save_dir(dir: &std::path::Path) -> Result<()> {
    if dir.is_dir() {
        return Ok(());
    }
    if dir.exists() {
        return Err(anyhow!(
            "--save takes a directory for the recordings; {} is a file",
            dir.display()
        ));
    }
    std::fs::create_dir(dir).map_err(|e| anyhow!("cannot create {}: {e}", dir.display()))
}

/// One recording per experiment (seed 1), through the normal pipeline and logger, on the
/// report's board and mechanisation.
fn save_recordings(
    dir: &std::path::Path,
    board: Option<&std::path::Path>,
    mechanisation: Mechanisation,
) -> Result<()> {
    make_save_dir(dir)?;
    outln!("\nRecordings (seed 1):")?;
    // The Euler runs get their own names, so that they sit beside the quaternion ones.
    let suffix = match mechanisation {
        Mechanisation::Quaternion => "",
        Mechanisation::Euler => "-euler",
    };
    for (name, scenario, rate, feedback) in [
        ("static-300hz-no-feedback", "still", 300.0, false),
        ("static-300hz-levelling", "still", 300.0, true),
        ("circle30-150hz-no-feedback", "circle30", 150.0, false),
        ("circle70-150hz-no-feedback", "circle70", 150.0, false),
    ] {
        let path = dir.join(format!("{name}{suffix}.rrd"));
        let mut args = crate::cli::RunArgs::to_file(scenario, rate, None, feedback, path.clone());
        args.sim.board = board.map(std::path::Path::to_path_buf);
        args.nav.attitude = match mechanisation {
            Mechanisation::Quaternion => crate::cli::AttitudeArg::Quaternion,
            Mechanisation::Euler => crate::cli::AttitudeArg::Euler,
        };
        let target = crate::viz::sink::resolve(&args.out.sink_request())?;
        crate::app::run(&args, target, &crate::pipeline::Shutdown::default(), false)?;
        outln!("  {}", path.display())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_5_reads_as_a_constant_bias() {
        // ½ · 2.27 mg · g · (60 s)² = 40 m.
        assert!((constant_bias_mg(40.0) - 2.266).abs() < 1e-3);
    }

    #[test]
    fn the_fidelity_line_counts_fitted_and_validating_cells_apart() {
        let (v, f) = (Role::Validation, Role::Fitted);
        let c = |table, label: &str, ratio, role| Compared::new(table, label.into(), ratio, role);
        let cells = [
            c("Table 4", "a", 1.0, v),
            c("dynamic", "b", 0.5, v),
            c("Table 5", "c", 2.0, f),
            c("Table 4", "d", 0.32, v),
            c("Table 5", "e", 2.5, f),
            c("Table 5", "g", 1.2, f),
        ];
        let line = fidelity_verdict(&cells);
        assert!(
            line.contains(
                "validation, not fitted (Table 4, dynamic): 2 of 3 — outside: d (×0.32); fitted (Table 5: "
            ),
            "{line}"
        );
        assert!(
            line.ends_with("identified from it): 2 of 3 — outside: e (×2.50)"),
            "{line}"
        );
        // Validation comes first, and a role without cells is left out.
        let only_validation = fidelity_verdict(&cells[..2]);
        assert!(
            only_validation.ends_with("validation, not fitted (Table 4, dynamic): 2 of 2"),
            "{only_validation}"
        );
        let only_fitted = fidelity_verdict(&cells[4..]);
        assert!(!only_fitted.contains("validation"), "{only_fitted}");
    }

    #[test]
    fn table_5_is_the_seed_board_fitted_to_and_its_figures_are_the_seeds() {
        // Table 5 of the seed: 8 m at 30 s, 40 m at 60 s, at every rate of Table 4.
        assert_eq!(TABLE5_M, [8.0, 40.0]);
        assert_eq!(RATES_HZ, [150.0, 300.0, 500.0]);
        // The shipped board says where its ADXL210 figure came from, how to reproduce it, and
        // what it was before.
        let toml = crate::board::description::SEED_BOARD_TOML;
        assert!(toml.contains("# g (identified from Table 5"));
        assert!(toml.contains("lowcost-ins drift --identify"));
        assert!(toml.contains("Before: bias_instability = 2.25e-3 g"));
        // Its walk followed σ by the rule every other part keeps (K/σ alike to the two digits
        // the file gives the gyros' walks, 5 %).
        let board = crate::board::BoardDescription::seed();
        let ratio = |part: &str| {
            let p = &board.parts[part];
            p.rate_random_walk_si_per_sqrt_s / p.bias_instability_si
        };
        for gyro in ["ENC03", "ENV05"] {
            assert!(
                (ratio("ADXL210") / ratio(gyro) - 1.0).abs() < 0.05,
                "{gyro}"
            );
        }
    }
}
