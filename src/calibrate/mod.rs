//! `lowcost-ins calibrate`: fit a board unit's calibration from recordings and write it into
//! a board file that the navigation reads with `--board FILE` — the seed's "factory
//! calibration" stored with the platform (§7.3.3), which the thesis asked for and never had.
//!
//! - `calibrate accel`: zero offsets, sensitivities and non-orthogonality from a
//!   multi-position static recording ([`accel`], still windows found by [`windows`]);
//! - `calibrate gyro`: zero offsets, sensitivities and misalignment from a rate table
//!   ([`gyro`], the table's rates and axes from its scenario file);
//! - `calibrate temperature`: each sensor's zero against temperature from a chamber run
//!   ([`temperature`]).
//!
//! Any source: the simulator (`--scenario multipos|turntable|chamber --seed N`), a raw
//! recording (from `record`), an imported log (printed only: a log in SI units has no board
//! file to hold the result). Each fit refuses what the data cannot determine. For a simulated
//! unit the fitted figures are printed beside the unit's true ones.

pub mod accel;
pub mod check;
pub mod gyro;
pub mod temperature;
pub mod windows;

use crate::board::calibration::{self, list, num};
use crate::board::{CHANNELS, Channel};
use crate::cli::{CalibrateArgs, CalibrateCmd, SeriesArgs};
use crate::series::Series;
use crate::source::sim::errors::BoardErrors;
use anyhow::{Result, anyhow, bail};
use nalgebra::{Matrix3, Vector3};
use std::path::Path;

pub fn run(args: &CalibrateArgs) -> Result<()> {
    match &args.what {
        CalibrateCmd::Accel(a) => {
            let s = load(&a.series, a.board_out.as_deref())?;
            let (fit, text) = fit_accel(&s)?;
            print!("{text}");
            if let Some(out) = &a.board_out {
                write(&s, out, "calibration.accel", &accel_table(&s, &fit))?;
            }
        }
        CalibrateCmd::Gyro(a) => {
            let s = load(&a.series, a.board_out.as_deref())?;
            let table = crate::source::sim::scenario::Scenario::resolve(&a.table)?;
            let (fit, text) = fit_gyro(&s, &table)?;
            print!("{text}");
            if let Some(out) = &a.board_out {
                write(&s, out, "calibration.gyro", &gyro_table(&s, &fit))?;
            }
        }
        CalibrateCmd::Check(a) => check::run(a.board.as_deref(), a.seeds)?,
        CalibrateCmd::Temperature(a) => {
            let s = load(&a.series, a.board_out.as_deref())?;
            let fits = temperature::fit(&s)?;
            print!("{}", temperature_report(&s, &fits));
            if let Some(out) = &a.board_out {
                let mut text = base_text(&s)?;
                for f in &fits {
                    text = calibration::with_table(
                        &text,
                        &format!("calibration.temperature.{}", f.channel),
                        &temperature_table(&s, f),
                    );
                }
                write_text(&s, out, text)?;
            }
        }
    }
    Ok(())
}

/// The series, refused before any work when the output would overwrite an input or cannot
/// hold the result.
fn load(args: &SeriesArgs, out: Option<&Path>) -> Result<Series> {
    if let Some(out) = out {
        for input in [args.file.as_deref(), args.board.as_deref()]
            .into_iter()
            .flatten()
        {
            if input == out || input.canonicalize().ok() == out.canonicalize().ok() && out.exists()
            {
                bail!(
                    "--board-out {} is an input of this run; write the calibrated board to a new file",
                    out.display()
                );
            }
        }
    }
    let s = Series::load_with_truth(args)?;
    s.require_finite()?;
    if s.is_empty() {
        bail!("{}: no samples", s.source);
    }
    Ok(s)
}

/// The board text a calibration is added to: the one the ticks were read with, checked
/// against the board the recording names.
fn base_text(s: &Series) -> Result<String> {
    // An IMU in SI units has no board description: its file holds the tables alone, read by
    // `import`/`serial --calibration`.
    let Some(board) = s.board.as_ref() else {
        return Ok(String::new());
    };
    if let Some(recorded) = &s.recorded_board
        && !calibration::names_board(&recorded.toml_hash, &board.toml)
    {
        bail!(
            "{}: recorded with board '{}' ({}), but read with a board file whose description \
             differs ({}): a calibration belongs to the board it was recorded with — pass that \
             board's file with --board",
            s.source,
            recorded.name,
            recorded.toml_hash,
            calibration::description_hash(&board.toml)
        );
    }
    Ok(board.toml.clone())
}

fn write(s: &Series, out: &Path, table: &str, body: &str) -> Result<()> {
    let text = calibration::with_table(&base_text(s)?, table, body);
    write_text(s, out, text)
}

/// Write the board file, after reading it back: a file the navigation would refuse is never
/// written.
fn write_text(s: &Series, out: &Path, text: String) -> Result<()> {
    let name = out.display().to_string();
    if s.board.is_none() {
        std::fs::write(out, &text).map_err(|e| anyhow!("cannot write {name}: {e}"))?;
        crate::board::calibration::load_si_calibration(out).map_err(|e| {
            let _ = std::fs::remove_file(out);
            anyhow!("the calibration would not read back: {e}")
        })?;
        println!(
            "Wrote {name} (the calibration of the IMU of {}; use it with `import`/`serial --calibration {name}`)",
            s.source
        );
        return Ok(());
    }
    crate::board::BoardDescription::parse(&text, &name)
        .map_err(|e| anyhow!("the calibrated board would not read back: {e}"))?;
    std::fs::write(out, &text).map_err(|e| anyhow!("cannot write {name}: {e}"))?;
    println!(
        "Wrote {name} (the board of {} with its calibration; use it with --board {name})",
        s.source
    );
    Ok(())
}

/// The provenance lines every table starts with.
fn provenance(s: &Series, command: &str, what: &str) -> Result<String> {
    let hash = s
        .board
        .as_ref()
        .map_or(calibration::SI_SOURCE_HASH.to_string(), |b| {
            calibration::description_hash(&b.toml)
        });
    let mut t = format!(
        "# Fitted by `lowcost-ins calibrate {command}` from {what}.\n\
         fitted_from = {}\n\
         board_hash = \"{}\"\n",
        toml::Value::String(s.source.clone()),
        hash
    );
    if let Some(seed) = s.sim_seed {
        t.push_str(&format!("sim_seed = {seed}\n"));
    }
    Ok(t)
}

fn matrix(m: &Matrix3<f64>) -> String {
    format!(
        "[{}]",
        (0..3)
            .map(|i| list(&[m[(i, 0)], m[(i, 1)], m[(i, 2)]]))
            .collect::<Vec<_>>()
            .join(", ")
    )
}

fn mean_temp(s: &Series) -> Option<f64> {
    s.has_temperature()
        .then(|| s.temp_c.iter().sum::<f64>() / s.len() as f64)
}

fn accel_table(s: &Series, f: &accel::AccelFit) -> String {
    let g = crate::consts::STANDARD_GRAVITY_M_S2;
    let mut t = provenance(s, "accel", &format!("{} still windows", f.windows)).unwrap_or_default();
    t.push_str("# true = correction · (raw − zero_offset); zero offsets in g; correction lower-triangular (the x sensor's axis, y in the x–y sensors' plane)\n");
    t.push_str(&format!(
        "zero_offset = {}\n",
        list(&(f.zero_offset_m_s2 / g).data.0[0])
    ));
    t.push_str(&format!(
        "zero_offset_sigma = {}\n",
        list(&(f.zero_offset_sigma_m_s2 / g).data.0[0])
    ));
    t.push_str(&format!("correction = {}\n", matrix(&f.correction)));
    t.push_str(&format!(
        "correction_sigma = {}\n",
        matrix(&f.correction_sigma)
    ));
    t.push_str(&format!(
        "residual_rms = {}  # g, of |f| − g over the windows\n",
        num(f.residual_rms_m_s2 / g)
    ));
    t.push_str(&format!("windows = {}\n", f.windows));
    if f.temp_c.is_finite() {
        t.push_str(&format!("temperature_c = {:.2}\n", f.temp_c));
    }
    t
}

fn gyro_table(s: &Series, f: &gyro::GyroFit) -> String {
    let d = 180.0 / std::f64::consts::PI;
    let mut t =
        provenance(s, "gyro", &format!("{} windows of known rate", f.windows)).unwrap_or_default();
    t.push_str("# true = correction · (raw − zero_offset); zero offsets in °/s\n");
    t.push_str(&format!(
        "zero_offset = {}\n",
        list(&(f.zero_offset_rad_s * d).data.0[0])
    ));
    t.push_str(&format!(
        "zero_offset_sigma = {}\n",
        list(&(f.zero_offset_sigma_rad_s * d).data.0[0])
    ));
    t.push_str(&format!("correction = {}\n", matrix(&f.correction)));
    t.push_str(&format!(
        "correction_sigma = {}\n",
        matrix(&f.correction_sigma)
    ));
    t.push_str(&format!(
        "residual_rms = {}  # °/s, of the windows' means\n",
        num(f.residual_rms_rad_s * d)
    ));
    t.push_str(&format!("windows = {}\n", f.windows));
    if let Some(tc) = mean_temp(s) {
        t.push_str(&format!("temperature_c = {tc:.2}\n"));
    }
    t
}

/// The part's file unit per SI unit of a channel (g, °/s).
fn file_unit(ch: usize) -> (f64, &'static str) {
    if ch < 3 {
        (1.0 / crate::consts::STANDARD_GRAVITY_M_S2, "g")
    } else {
        (180.0 / std::f64::consts::PI, "°/s")
    }
}

fn temperature_table(s: &Series, f: &temperature::TemperatureFit) -> String {
    let ch = CHANNELS
        .iter()
        .position(|c| c.name() == f.channel)
        .unwrap_or(0);
    let (u, unit) = file_unit(ch);
    let mut t = provenance(
        s,
        "temperature",
        &format!(
            "a chamber run; degree {} chosen by held-out error{}{}",
            f.degree,
            if f.rate_coefficient_si_per_c_s != 0.0 {
                ", with the dT/dt term"
            } else {
                ""
            },
            f.lag_phrase()
        ),
    )
    .unwrap_or_default();
    t.push_str(&format!("# zero = Σ coefficients[k]·(Ts − 25 °C)^k + rate_coefficient·dT/dt; {unit} per °C^k, {unit} per (°C/min);\n# Ts the sensor's temperature, the board's T through a first-order lag of lag_s\n"));
    let scaled: Vec<f64> = f.coefficients_si.iter().map(|c| c * u).collect();
    let sigma: Vec<f64> = f.coefficients_sigma_si.iter().map(|c| c * u).collect();
    t.push_str(&format!("coefficients = {}\n", list(&scaled)));
    t.push_str(&format!("coefficients_sigma = {}\n", list(&sigma)));
    t.push_str(&format!(
        "rate_coefficient = {}\n",
        num(f.rate_coefficient_si_per_c_s * u / 60.0)
    ));
    t.push_str(&format!("lag_s = {}\n", num(f.lag_s)));
    t.push_str(&format!(
        "held_out_rms = {}  # {unit}\n",
        num(f.held_out_rms_si * u)
    ));
    t.push_str(&format!(
        "uncompensated_rms = {}  # {unit}\n",
        num(f.uncompensated_rms_si * u)
    ));
    t
}

/// The unit's true zeros during a simulated run (zero offset, temperature effect, wander of
/// the moment), from the truth the simulation kept.
fn true_zeros(s: &Series) -> Option<(Vector3<f64>, Vector3<f64>)> {
    if s.true_bias.is_empty() {
        return None;
    }
    let n = s.true_bias.len() as f64;
    Some(
        s.true_bias
            .iter()
            .fold((Vector3::zeros(), Vector3::zeros()), |(a, g), b| {
                (a + b.accel_m_s2 / n, g + b.gyro_rad_s / n)
            }),
    )
}

/// The simulated unit's true errors, for a simulated series read with its own board.
fn truth(s: &Series) -> Option<BoardErrors> {
    let seed = s.sim_seed?;
    let board = s.board.as_ref()?;
    Some(crate::source::sim::unit_errors(&board.description, seed))
}

/// The correction that undoes a simulated unit's sensitivities and axes on the triad from
/// `first` (the inverse of the sensing matrix, rows (1 + s_i)·axis_iᵀ). Its zeros come from
/// the run's truth instead ([`true_zeros`]): they move with temperature and wander.
pub fn true_correction(e: &BoardErrors, first: Channel) -> Matrix3<f64> {
    let k0 = first.index();
    let mut sensing = Matrix3::zeros();
    for k in 0..3 {
        let c = &e.channels[k0 + k];
        sensing.set_row(k, &(c.axis_body.transpose() * (1.0 + c.sensitivity_error)));
    }
    sensing.try_inverse().unwrap_or_else(Matrix3::identity)
}

fn fit_accel(s: &Series) -> Result<(accel::AccelFit, String)> {
    let g = crate::consts::STANDARD_GRAVITY_M_S2;
    let w = windows::still_windows(s);
    let fit = accel::fit(&w, g)?;
    let mg = 1e3 / g;
    let mut out = format!(
        "Accelerometers from {} still windows of {}\n  |f| − g rms: {:.2} mg nominal → {:.2} mg fitted\n",
        fit.windows,
        s.source,
        fit.nominal_rms_m_s2 * mg,
        fit.residual_rms_m_s2 * mg
    );
    let metric = fit.correction.transpose() * fit.correction;
    let truth = truth(s).map(|e| true_correction(&e, Channel::Ax));
    let zeros = true_zeros(s);
    for k in 0..3 {
        out.push_str(&format!(
            "  {}: zero {:+8.2} ± {:.2} mg, scale {:+7.3} ± {:.3} %",
            ["ax", "ay", "az"][k],
            fit.zero_offset_m_s2[k] * mg,
            fit.zero_offset_sigma_m_s2[k] * mg,
            (1.0 / fit.correction[(k, k)] - 1.0) * 100.0,
            fit.correction_sigma[(k, k)] * 100.0,
        ));
        if let (Some(c), Some((z, _))) = (&truth, &zeros) {
            let m = c.transpose() * c;
            out.push_str(&format!(
                "   (true: zero {:+8.2} mg, metric {:+.4} vs fitted {:+.4})",
                z[k] * mg,
                m[(k, k)],
                metric[(k, k)]
            ));
        }
        out.push('\n');
    }
    let skew = |i: usize, j: usize| fit.correction[(i, j)].atan().to_degrees();
    out.push_str(&format!(
        "  non-orthogonality: y from x {:+.3}°, z from x {:+.3}°, z from y {:+.3}°\n",
        skew(1, 0),
        skew(2, 0),
        skew(2, 1)
    ));
    Ok((fit, out))
}

fn fit_gyro(
    s: &Series,
    table: &crate::source::sim::scenario::Scenario,
) -> Result<(gyro::GyroFit, String)> {
    let w = gyro::rate_windows(s, table)?;
    let fit = gyro::fit(&w)?;
    let d = 180.0 / std::f64::consts::PI;
    let mut out = format!(
        "Gyros from {} windows of known rate ({} in table '{}')\n  window means vs the table, rms: {:.3} °/s nominal → {:.4} °/s fitted\n",
        fit.windows,
        s.source,
        table.name,
        fit.nominal_rms_rad_s * d,
        fit.residual_rms_rad_s * d
    );
    let truth = truth(s).map(|e| true_correction(&e, Channel::Wx));
    let zeros = true_zeros(s);
    for k in 0..3 {
        out.push_str(&format!(
            "  {}: zero {:+7.3} ± {:.3} °/s, scale {:+7.3} ± {:.3} %",
            ["wx", "wy", "wz"][k],
            fit.zero_offset_rad_s[k] * d,
            fit.zero_offset_sigma_rad_s[k] * d,
            (1.0 / fit.correction[(k, k)] - 1.0) * 100.0,
            fit.correction_sigma[(k, k)] * 100.0,
        ));
        if let (Some(c), Some((_, z))) = (&truth, &zeros) {
            out.push_str(&format!(
                "   (true: zero {:+7.3} °/s, scale {:+7.3} %)",
                z[k] * d,
                (1.0 / c[(k, k)] - 1.0) * 100.0
            ));
        }
        out.push('\n');
    }
    let off = |i: usize, j: usize| fit.correction[(i, j)].to_degrees();
    out.push_str(&format!(
        "  cross-axis (correction's off-diagonal, °): xy {:+.3} xz {:+.3} yx {:+.3} yz {:+.3} zx {:+.3} zy {:+.3}\n",
        off(0, 1), off(0, 2), off(1, 0), off(1, 2), off(2, 0), off(2, 1)
    ));
    Ok((fit, out))
}

fn temperature_report(s: &Series, fits: &[temperature::TemperatureFit]) -> String {
    let mut out = format!("Zero offsets against temperature, {}\n", s.source);
    for f in fits {
        let ch = CHANNELS
            .iter()
            .position(|c| c.name() == f.channel)
            .unwrap_or(0);
        let (u, unit) = file_unit(ch);
        let (u, unit) = if ch < 3 { (u * 1e3, "mg") } else { (u, unit) };
        out.push_str(&format!(
            "  {}: degree {}{}{}, held-out rms {:.4} {unit} (uncompensated {:.4} {unit}, ×{:.1})\n",
            f.channel,
            f.degree,
            if f.rate_coefficient_si_per_c_s != 0.0 {
                format!(
                    " + dT/dt ({:+.3} {unit} per °C/min)",
                    f.rate_coefficient_si_per_c_s * u / 60.0
                )
            } else {
                String::new()
            },
            f.lag_phrase(),
            f.held_out_rms_si * u,
            f.uncompensated_rms_si * u,
            if f.held_out_rms_si > 0.0 {
                f.uncompensated_rms_si / f.held_out_rms_si
            } else {
                f64::NAN
            }
        ));
    }
    out.push_str(&format!("  (model chosen per channel among degrees 0–{} with and without dT/dt, the sensor's thermal lag none or 10–{:.0} s, by 5-fold held-out error over {} s blocks)\n", temperature::MAX_DEGREE, temperature::max_grid_lag_s(), temperature::BLOCK_S));
    let passages = temperature::span_passages(s);
    if passages < temperature::FEW_PASSAGES {
        out.push_str(&format!(
            "  note: the board's temperature crossed its span {passages} time(s); a sensor's in-run wander \
             that does not repeat stays in a curve fitted through so few passages (the seed's ADXL210: \
             ×2–3 from its one staircase, ×12–38 from `chambercal`'s 16) — cycle the chamber \
             several times over (README, \"Calibration\")\n"
        ));
    }
    out
}
