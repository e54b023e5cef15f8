//! `calibrate check`: the whole calibration run on simulated board units and checked against
//! their truth (issue 12's recovery test). For each seed (one board unit, its errors drawn
//! from the board file): the multi-position, rate-table and chamber runs are simulated, each
//! fit made as a user's `calibrate` would, and then
//!
//! - every fitted figure compared with the unit's true one, in units of its stated
//!   uncertainty (the zero offsets with the unit's true zero during the run — zero offset,
//!   temperature effect and the wander of the moment, which no fit can split);
//! - the chamber models, fitted on the calibration profile (`chambercal`), compared on the
//!   seed's own chamber run with the unit's true temperature effect there (the same run with
//!   the wander off), as the residual against the uncompensated spread — beside the models
//!   fitted on that run itself;
//! - the seed's static drift test (Table 4: Null, Initialize, 60 s without feedback at
//!   300 Hz) run on the calibrated and the uncalibrated board.

use super::{accel, gyro, temperature, windows};
use crate::app::Board;
use crate::board::calibration::with_table;
use crate::board::{BoardDescription, Channel};
use crate::drift::{Experiment, in_parallel};
use crate::series::Series;
use anyhow::{Result, anyhow};
use nalgebra::Vector3;
use std::sync::Arc;

/// What calibrating one simulated unit gave.
pub struct UnitCalibration {
    pub seed: u64,
    pub board: Board,
    pub motion: MotionCalibration,
    pub temperature: Vec<temperature::TemperatureFit>,
    /// Per motion channel: (uncompensated, residual) rms of the true temperature effect on
    /// the seed's chamber run, the models fitted on the calibration profile.
    pub chamber: [(f64, f64); 6],
    /// The same with the models fitted on the seed's chamber run itself.
    pub chamber_in_sample: [(f64, f64); 6],
}

/// The rates the calibration runs are simulated at (the chamber slowly: its zeros change over
/// minutes; the seed sampled them at 1 Hz).
const MULTIPOS_HZ: f64 = 150.0;
const TURNTABLE_HZ: f64 = 300.0;
const CHAMBER_HZ: f64 = 10.0;

fn simulate(
    board: &Board,
    scenario: &str,
    rate_hz: f64,
    seed: u64,
    wander: bool,
) -> Result<Series> {
    use crate::source::sim::errors::ErrorSwitches;
    let scenario = crate::source::sim::scenario::Scenario::resolve(scenario)?;
    let errors = if wander {
        ErrorSwitches::default()
    } else {
        ErrorSwitches::default().without_wander()
    };
    let mut sim = crate::source::sim::SimBoard::new(
        board.description.clone(),
        crate::source::sim::SimConfig {
            duration_s: scenario.duration_s(),
            scenario,
            rate_hz,
            seed,
            powered_before_s: crate::source::sim::DEFAULT_POWERED_BEFORE_S,
            errors,
            feedback: false,
        },
    );
    let mut s = Series::read_with_truth(&mut sim, Some(board.clone()))?;
    s.sim_seed = Some(seed);
    Ok(s)
}

fn reparse(text: String) -> Result<Board> {
    let description = BoardDescription::parse(&text, "the calibrated board")?;
    Ok(Board {
        description,
        toml: text,
    })
}

/// The motion sensors' fits of one simulated unit, as a user makes them: `calibrate accel`
/// on the multi-position run, then `calibrate gyro` on the rate table read with the board
/// file the first wrote. Returns the board with both tables, and the fits.
pub fn calibrate_motion(base: &Board, seed: u64) -> Result<MotionCalibration> {
    let multipos = simulate(base, "multipos", MULTIPOS_HZ, seed, true)?;
    let accel = accel::fit(
        &windows::still_windows(&multipos),
        crate::consts::STANDARD_GRAVITY_M_S2,
    )?;
    let board = reparse(with_table(
        &base.toml,
        "calibration.accel",
        &super::accel_table(&multipos, &accel),
    ))?;
    let turntable = simulate(&board, "turntable", TURNTABLE_HZ, seed, true)?;
    let table = crate::source::sim::scenario::Scenario::resolve("turntable")?;
    let gyro = gyro::fit(&gyro::rate_windows(&turntable, &table)?)?;
    let board = reparse(with_table(
        &board.toml,
        "calibration.gyro",
        &super::gyro_table(&turntable, &gyro),
    ))?;
    Ok(MotionCalibration {
        board,
        accel,
        gyro,
        accel_true_zero_m_s2: mean_true_bias(&multipos).0,
        gyro_true_zero_rad_s: mean_true_bias(&turntable).1,
    })
}

/// The motion fits of one unit, and the unit's true zeros during each run.
pub struct MotionCalibration {
    pub board: Board,
    pub accel: accel::AccelFit,
    pub gyro: gyro::GyroFit,
    /// The mean of the sensors' true biases over the run (zero offset, the temperature
    /// effect at the run's true temperatures, the wander of the moment): the zero the fit
    /// is to find.
    pub accel_true_zero_m_s2: Vector3<f64>,
    pub gyro_true_zero_rad_s: Vector3<f64>,
}

fn mean_true_bias(s: &Series) -> (Vector3<f64>, Vector3<f64>) {
    let n = s.true_bias.len().max(1) as f64;
    let (a, g) = s
        .true_bias
        .iter()
        .fold((Vector3::zeros(), Vector3::zeros()), |(a, g), b| {
            (a + b.accel_m_s2, g + b.gyro_rad_s)
        });
    (a / n, g / n)
}

/// Calibrate one simulated unit of `base` as a user would: accel, then gyro, then
/// temperature on the calibration profile (`chambercal`), each run read with the board file
/// the last step wrote. The temperature models are then measured on another run, the seed's
/// own chamber staircase (`chamber`): its true temperature effect (the same run with the
/// wander off) against what the models leave of it. For comparison, the models fitted on that
/// staircase itself are measured there too (`chamber_in_sample`): the seed's two hours are
/// too short a run to calibrate on (`source::sim::thermal`).
pub fn calibrate_unit(base: &Board, seed: u64) -> Result<UnitCalibration> {
    let motion = calibrate_motion(base, seed)?;
    let board = motion.board.clone();
    let cycles = simulate(&board, "chambercal", CHAMBER_HZ, seed, true)?;
    let temps = temperature::fit(&cycles)?;
    let mut text = board.toml.clone();
    for f in &temps {
        text = with_table(
            &text,
            &format!("calibration.temperature.{}", f.channel),
            &super::temperature_table(&cycles, f),
        );
    }
    let board = reparse(text)?;
    let staircase = simulate(&board, "chamber", CHAMBER_HZ, seed, true)?;
    let truth = simulate(&board, "chamber", CHAMBER_HZ, seed, false)?;
    let recovery = temperature::recovery(&staircase, &truth, &temps);
    let in_sample = temperature::recovery(&staircase, &truth, &temperature::fit(&staircase)?);
    Ok(UnitCalibration {
        seed,
        board,
        motion,
        temperature: temps,
        chamber: recovery,
        chamber_in_sample: in_sample,
    })
}

/// One unit's check: fitted against true, and Table 4 before and after.
pub struct UnitCheck {
    pub seed: u64,
    /// Largest |fitted − true| / uncertainty over the accelerometer and the gyro figures.
    pub accel_worst_sigma: f64,
    pub gyro_worst_sigma: f64,
    /// Smallest uncompensated/residual ratio over the six channels, and the channel; and
    /// every channel's ratio (ax … wz).
    pub chamber_worst: (f64, &'static str),
    pub chamber_ratio: [f64; 6],
    /// Every channel's ratio with the models fitted on the seed's run itself.
    pub chamber_in_sample_ratio: [f64; 6],
    /// Table 4 at 60 s: (tilt °, heading °), uncalibrated and calibrated.
    pub table4_before: (f64, f64),
    pub table4_after: (f64, f64),
}

pub fn check_unit(base: &Board, seed: u64) -> Result<UnitCheck> {
    let cal = calibrate_unit(base, seed)?;
    let e = crate::source::sim::unit_errors(&base.description, seed);
    let (fa, fg) = (&cal.motion.accel, &cal.motion.gyro);
    // The accelerometers: zero offsets against the unit's true zero during the run, and the
    // metric LᵀL, which a rotation of the triad leaves alone.
    let c_true = super::true_correction(&e, Channel::Ax);
    let z_true = cal.motion.accel_true_zero_m_s2;
    let mut accel_worst: f64 = 0.0;
    for k in 0..3 {
        let s = fa.zero_offset_sigma_m_s2[k];
        accel_worst = accel_worst.max((fa.zero_offset_m_s2[k] - z_true[k]).abs() / s);
    }
    let m_fit = fa.correction.transpose() * fa.correction;
    let m_true = c_true.transpose() * c_true;
    for i in 0..3 {
        for j in 0..=i {
            // d(LᵀL)ᵢⱼ ≈ dLᵢⱼ·Lⱼⱼ + Lᵢᵢ·dLⱼᵢ… to first order about L ≈ I: twice the diagonal's
            // σ on the diagonal, the sum of the two terms' σ off it (the non-orthogonality).
            let s = if i == j {
                2.0 * fa.correction_sigma[(i, i)]
            } else {
                fa.correction_sigma[(i, j)] + fa.correction_sigma[(j, i)]
            };
            accel_worst = accel_worst.max((m_fit[(i, j)] - m_true[(i, j)]).abs() / s);
        }
    }
    let cg_true = super::true_correction(&e, Channel::Wx);
    let zg_true = cal.motion.gyro_true_zero_rad_s;
    let mut gyro_worst: f64 = 0.0;
    for k in 0..3 {
        let s = fg.zero_offset_sigma_rad_s[k];
        gyro_worst = gyro_worst.max((fg.zero_offset_rad_s[k] - zg_true[k]).abs() / s);
        for j in 0..3 {
            // Sensitivity and axes: K⁻¹ against the true correction, with the ENV05's and
            // ENC03's nonlinearity bending the response by up to 0.1 % at the table's rates.
            let s = fg.correction_sigma[(k, j)].hypot(1e-3);
            gyro_worst = gyro_worst.max((fg.correction[(k, j)] - cg_true[(k, j)]).abs() / s);
        }
    }
    let ratio = |(u, r): (f64, f64)| u / r.max(1e-300);
    let chamber_ratio = cal.chamber.map(ratio);
    let chamber_in_sample_ratio = cal.chamber_in_sample.map(ratio);
    let chamber_worst = chamber_ratio
        .iter()
        .zip(crate::board::MOTION_CHANNELS.map(Channel::name))
        .map(|(&ratio, n)| (ratio, n))
        .fold((f64::MAX, ""), |a, b| if b.0 < a.0 { b } else { a });
    let table4 = |board: &BoardDescription| -> Result<(f64, f64)> {
        let r = Experiment::on(Arc::new(board.clone()), "still", 300.0, false).run(seed)?;
        Ok((r.tilt_deg[1], r.heading_deg[1]))
    };
    Ok(UnitCheck {
        seed,
        accel_worst_sigma: accel_worst,
        gyro_worst_sigma: gyro_worst,
        chamber_worst,
        chamber_ratio,
        chamber_in_sample_ratio,
        table4_before: table4(&base.description)?,
        table4_after: table4(&cal.board.description)?,
    })
}

/// `calibrate check`: over seeds, printed.
pub fn run(board: Option<&std::path::Path>, seeds: u64) -> Result<()> {
    let base = crate::app::board(board)?;
    if !base.description.spec.calibration.is_empty() {
        return Err(anyhow!(
            "calibrate check starts from an uncalibrated board file; this one has a calibration"
        ));
    }
    let list: Vec<u64> = (1..=seeds).collect();
    let checks = in_parallel(&list, |seed| check_unit(&base, seed))?;
    println!(
        "Calibration of {} simulated units of {} (multipos at {MULTIPOS_HZ} Hz, turntable at {TURNTABLE_HZ} Hz, chambercal and chamber at {CHAMBER_HZ} Hz)",
        checks.len(),
        base.description.name
    );
    println!(
        "  seed  accel worst  gyro worst  chamber worst      Table 4 tilt / heading, 60 s, 300 Hz: uncalibrated → calibrated"
    );
    for c in &checks {
        println!(
            "  {:4}  {:8.2} σ  {:8.2} σ  ×{:6.1} ({})     {:6.2}° / {:5.2}° → {:6.2}° / {:5.2}°",
            c.seed,
            c.accel_worst_sigma,
            c.gyro_worst_sigma,
            c.chamber_worst.0,
            c.chamber_worst.1,
            c.table4_before.0,
            c.table4_before.1,
            c.table4_after.0,
            c.table4_after.1
        );
    }
    let median = crate::accuracy::median;
    let tilt_before = median(checks.iter().map(|c| c.table4_before.0).collect());
    let tilt_after = median(checks.iter().map(|c| c.table4_after.0).collect());
    let head_before = median(checks.iter().map(|c| c.table4_before.1).collect());
    let head_after = median(checks.iter().map(|c| c.table4_after.1).collect());
    println!(
        "  medians: Table 4 tilt {tilt_before:.2}° → {tilt_after:.2}° (×{:.2}), heading {head_before:.2}° → {head_after:.2}° (×{:.2})",
        tilt_before / tilt_after,
        head_before / head_after
    );
    let ratios = |of: fn(&UnitCheck) -> &[f64; 6]| -> String {
        crate::board::MOTION_CHANNELS
            .map(Channel::name)
            .iter()
            .enumerate()
            .map(|(k, n)| {
                format!(
                    "{n} ×{:.1}",
                    median(checks.iter().map(|c| of(c)[k]).collect())
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    println!(
        "  chamber (the seed's run), the true temperature effect's spread over the residual after the model (median):"
    );
    println!(
        "    models from chambercal (eight cycles 60 → 10 → 60 °C): {}",
        ratios(|c| &c.chamber_ratio)
    );
    println!(
        "    models from the seed's run itself, for comparison:     {}",
        ratios(|c| &c.chamber_in_sample_ratio)
    );
    println!(
        "  worst over units: accel {:.2} σ, gyro {:.2} σ, chamber ×{:.1}",
        checks
            .iter()
            .map(|c| c.accel_worst_sigma)
            .fold(0.0, f64::max),
        checks
            .iter()
            .map(|c| c.gyro_worst_sigma)
            .fold(0.0, f64::max),
        checks
            .iter()
            .map(|c| c.chamber_worst.0)
            .fold(f64::MAX, f64::min)
    );
    Ok(())
}

/// Each fit's wall time on unit `seed`'s simulated recordings (the simulations themselves
/// not counted), for `bench`: (fit, samples it read, seconds).
pub fn time_fits(base: &Board, seed: u64) -> Result<Vec<(&'static str, usize, f64)>> {
    use std::time::Instant;
    let multipos = simulate(base, "multipos", MULTIPOS_HZ, seed, true)?;
    let turntable = simulate(base, "turntable", TURNTABLE_HZ, seed, true)?;
    let chamber = simulate(base, "chambercal", CHAMBER_HZ, seed, true)?;
    let table = crate::source::sim::scenario::Scenario::resolve("turntable")?;
    let g = crate::consts::STANDARD_GRAVITY_M_S2;
    let t = Instant::now();
    accel::fit(&windows::still_windows(&multipos), g)?;
    let accel_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    gyro::fit(&gyro::rate_windows(&turntable, &table)?)?;
    let gyro_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    temperature::fit(&chamber)?;
    let temp_s = t.elapsed().as_secs_f64();
    Ok(vec![
        ("accel (multipos)", multipos.len(), accel_s),
        ("gyro (turntable)", turntable.len(), gyro_s),
        ("temperature (chambercal)", chamber.len(), temp_s),
    ])
}
