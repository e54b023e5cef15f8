//! The fitted coefficients in a datasheet's units, from the SI ones the analysis works in.
//!
//! | | white noise N | bias instability B | rate random walk K |
//! |---|---|---|---|
//! | gyro (rad/s) | ARW °/√h | °/h | RRW °/h/√h |
//! | accelerometer (m/s²) | VRW m/s/√h | µg | µg/√s |
//!
//! N in rad/s/√Hz is rad/√s, and 1/√s = 60/√h; K in rad/s/√s times 3600 s/h and 60 √s/√h is
//! °/h/√h. The accelerometer's K is given in µg/√s (its datasheet rarely gives one; µg/√s
//! reads against the bias instability in µg directly).

use crate::consts::STANDARD_GRAVITY_M_S2;

/// Which sensor a channel is: sets the units of its figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sensor {
    Accelerometer,
    Gyro,
}

/// √(s/h): converts per-√s to per-√h.
const ROOT_S_PER_ROOT_H: f64 = 60.0;

impl Sensor {
    /// White noise N (SI unit/√Hz) → ARW °/√h or VRW m/s/√h.
    pub fn random_walk(self, n_si: f64) -> f64 {
        match self {
            Sensor::Gyro => n_si.to_degrees() * ROOT_S_PER_ROOT_H,
            Sensor::Accelerometer => n_si * ROOT_S_PER_ROOT_H,
        }
    }

    /// A rate or specific force (SI) → °/h or µg: bias instability, Allan deviation.
    pub fn level(self, si: f64) -> f64 {
        match self {
            Sensor::Gyro => si.to_degrees() * 3600.0,
            Sensor::Accelerometer => si / STANDARD_GRAVITY_M_S2 * 1e6,
        }
    }

    /// Rate random walk K (SI unit/√s) → °/h/√h or µg/√s.
    pub fn rate_random_walk(self, k_si: f64) -> f64 {
        match self {
            Sensor::Gyro => k_si.to_degrees() * 3600.0 * ROOT_S_PER_ROOT_H,
            Sensor::Accelerometer => k_si / STANDARD_GRAVITY_M_S2 * 1e6,
        }
    }

    pub fn random_walk_unit(self) -> &'static str {
        match self {
            Sensor::Gyro => "°/√h",
            Sensor::Accelerometer => "m/s/√h",
        }
    }

    pub fn level_unit(self) -> &'static str {
        match self {
            Sensor::Gyro => "°/h",
            Sensor::Accelerometer => "µg",
        }
    }

    pub fn rate_random_walk_unit(self) -> &'static str {
        match self {
            Sensor::Gyro => "°/h/√h",
            Sensor::Accelerometer => "µg/√s",
        }
    }

    /// "ARW" or "VRW".
    pub fn random_walk_name(self) -> &'static str {
        match self {
            Sensor::Gyro => "ARW",
            Sensor::Accelerometer => "VRW",
        }
    }
}

/// A figure with three significant digits, in plain notation where that is short.
pub fn sig3(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    if !v.is_finite() {
        return format!("{v}");
    }
    let magnitude = v.abs().log10().floor() as i32;
    if (-3..5).contains(&magnitude) {
        let decimals = (2 - magnitude).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.2e}")
    }
}

/// [`sig3`] without trailing zeros, for sentences: 0.08, 262, 1.5.
pub fn plain(v: f64) -> String {
    let s = sig3(v);
    if s.contains('.') && !s.contains('e') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn datasheet_units() {
        // 1 °/s/√Hz of white rate noise is 60 °/√h; 1 °/s is 3600 °/h.
        assert!((Sensor::Gyro.random_walk(1f64.to_radians()) - 60.0).abs() < 1e-12);
        assert!((Sensor::Gyro.level(1f64.to_radians()) - 3600.0).abs() < 1e-9);
        assert!((Sensor::Gyro.rate_random_walk(1f64.to_radians()) - 216_000.0).abs() < 1e-6);
        assert!((Sensor::Accelerometer.level(STANDARD_GRAVITY_M_S2 * 1e-3) - 1000.0).abs() < 1e-9);
        assert!((Sensor::Accelerometer.random_walk(0.001) - 0.06).abs() < 1e-15);
    }

    #[test]
    fn three_significant_digits() {
        assert_eq!(sig3(0.0123456), "0.0123");
        assert_eq!(sig3(1.23456), "1.23");
        assert_eq!(sig3(1234.56), "1235");
        assert_eq!(sig3(123456.0), "1.23e5");
        assert_eq!(sig3(0.000123), "1.23e-4");
        assert_eq!(plain(0.08), "0.08");
        assert_eq!(plain(2.56), "2.56");
        assert_eq!(plain(1000.0), "1000");
        assert_eq!(plain(0.002), "0.002");
    }
}
