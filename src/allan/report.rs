//! The `allan` table: per channel the fitted figures in datasheet units, grouped by sensor (the
//! units differ), and under each channel the same fit of the board file's own model where the
//! source has a board.

use super::Analysis;
use super::fit::NoiseFit;
use super::model::datasheet_density;
use super::units::{Sensor, plain, sig3};
use crate::consts::STANDARD_GRAVITY_M_S2;

/// The noise density in the units `--imu-noise` takes: (°/s)/√Hz or µg/√Hz (one-sided,
/// √2·N).
fn density(sensor: Sensor, n_si: f64) -> f64 {
    let d = datasheet_density(n_si);
    match sensor {
        Sensor::Gyro => d.to_degrees(),
        Sensor::Accelerometer => d / STANDARD_GRAVITY_M_S2 * 1e6,
    }
}

fn density_unit(sensor: Sensor) -> &'static str {
    match sensor {
        Sensor::Gyro => "(°/s)/√Hz",
        Sensor::Accelerometer => "µg/√Hz",
    }
}

/// One row: white noise, density, B (an upper bound "<" where the curve still falls at the
/// longest τ), the floor's τ, K.
fn row(label: &str, sensor: Sensor, fit: &NoiseFit) -> String {
    let bound = if fit.floor_at_end { "<" } else { "" };
    format!(
        "  {label:<8} {:>7} {:>10} {:>8} {:>7} {:>8}",
        sig3(sensor.random_walk(fit.white_n)),
        sig3(density(sensor, fit.white_n)),
        format!("{bound}{}", sig3(sensor.level(fit.bias_instability_b))),
        sig3(fit.floor_tau_s),
        sig3(sensor.rate_random_walk(fit.random_walk_k)),
    )
}

/// The whole report, lines without trailing newlines.
pub fn lines(a: &Analysis) -> Vec<String> {
    let mut out = Vec::new();
    let first = &a.channels[0];
    let (tau_lo, tau_hi) = (
        first.curve.first().map_or(f64::NAN, |p| p.tau_s),
        first.curve.last().map_or(f64::NAN, |p| p.tau_s),
    );
    out.push(format!("allan: {}", a.source));
    out.push(format!(
        "  {} samples every {} s ({:.1} s); overlapping Allan deviation",
        a.samples,
        plain(a.tau0_s),
        a.samples as f64 * a.tau0_s,
    ));
    let starts = a.channels.iter().map(|c| c.fit.tau_range_s.0);
    let (lo, hi) = starts.fold((f64::INFINITY, 0.0f64), |(lo, hi), t| {
        (lo.min(t), hi.max(t))
    });
    let from = if hi > lo {
        format!("{}–{}", plain(lo), plain(hi))
    } else {
        plain(lo)
    };
    out.push(format!(
        "  at {} octave τ from {} to {} s, fitted from {from} s",
        first.curve.len(),
        plain(tau_lo),
        plain(tau_hi),
    ));
    for sensor in [Sensor::Gyro, Sensor::Accelerometer] {
        out.push(String::new());
        let (head, n_name) = match sensor {
            Sensor::Gyro => ("gyros", "ARW"),
            Sensor::Accelerometer => ("accels", "VRW"),
        };
        out.push(format!(
            "  {head:<8} {:>7} {:>10} {:>8} {:>7} {:>8}",
            n_name, "density", "B", "floor τ", "RRW"
        ));
        out.push(format!(
            "  {:<8} {:>7} {:>10} {:>8} {:>7} {:>8}",
            "",
            sensor.random_walk_unit(),
            density_unit(sensor),
            sensor.level_unit(),
            "s",
            sensor.rate_random_walk_unit()
        ));
        for c in a.channels.iter().filter(|c| c.sensor == sensor) {
            out.push(row(c.channel.name(), sensor, &c.fit));
            if let Some((_, fit)) = &c.model {
                out.push(row(" board", sensor, fit));
            }
        }
    }
    out.push(String::new());
    for line in [
        "  N (ARW, VRW): IEEE 952's white-noise coefficient, AVAR = N²/τ;",
        "  density = √2·N, a datasheet's one-sided density (the board",
        "  file's noise_density; --imu-noise takes these units).",
        "  B: the fitted curve's floor / 0.664 (\"<\": still falling at",
        "  the longest τ). RRW K: AVAR = K²τ/3. Fit: N²/τ + Gauss–Markov",
        "  terms half a decade apart + K²τ/3, non-negative least squares,",
        "  each τ weighted by its degrees of freedom.",
    ] {
        out.push(line.into());
    }
    if a.channels.iter().any(|c| c.model.is_some()) {
        for line in [
            "  board: the same fit of the analytic curve of the board file's",
            "  figures (the simulator's model, quantisation included).",
        ] {
            out.push(line.into());
        }
    }
    out
}
