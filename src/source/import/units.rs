//! The units other people's logs use, and their factors to the project's SI units (s, rad/s,
//! m/s², µT, °C, degrees of latitude/longitude).
//!
//! One parser per physical quantity reads a unit both from the mapping string (`gyro=2..4:deg/s`)
//! and from a header's hint (`Gyroscope X (deg/s)`, `w_RS_S_x [rad s^-1]`, `time (sec)`).
//! Spellings are compared case-insensitively: within one quantity that is unambiguous (`G` is
//! gravity for an accelerometer and gauss for a magnetometer, and the two never meet).

use std::fmt;

pub use crate::consts::STANDARD_GRAVITY_M_S2;

/// A unit of one quantity: how it is spelt and what it is worth in SI.
pub trait Unit: Copy + PartialEq + fmt::Debug + 'static {
    /// What the quantity is called in messages ("gyro", "time").
    const QUANTITY: &'static str;
    /// Every unit of the quantity, for parsing and for the "expected …" part of an error.
    const ALL: &'static [Self];
    /// The canonical spelling, as the mapping string's `Display` writes it.
    fn name(self) -> &'static str;
    /// Other accepted spellings (lower case).
    fn aliases(self) -> &'static [&'static str];

    /// The unit a spelling names, if any.
    fn parse(text: &str) -> Option<Self> {
        let text = text.trim();
        Self::ALL.iter().copied().find(|u| {
            u.name().eq_ignore_ascii_case(text)
                || u.aliases().iter().any(|a| a.eq_ignore_ascii_case(text))
        })
    }

    /// The unit a header name carries at its end, in parentheses or brackets:
    /// `Gyroscope X (deg/s)` → deg/s, `a_RS_S_x [m s^-2]` → m/s², `time (sec)` → s.
    fn from_header(header_name: &str) -> Option<Self> {
        let name = header_name.trim_end();
        let close = name.chars().last()?;
        let open = match close {
            ')' => '(',
            ']' => '[',
            _ => return None,
        };
        let start = name.rfind(open)?;
        Self::parse(&name[start + open.len_utf8()..name.len() - close.len_utf8()])
    }

    /// "deg/s, rad/s or mdeg/s", for error messages.
    fn expected() -> String {
        let names: Vec<&str> = Self::ALL.iter().map(|u| u.name()).collect();
        match names.split_last() {
            Some((last, [])) => (*last).to_string(),
            Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
            None => String::new(),
        }
    }
}

/// Unit of a time column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TimeUnit {
    S,
    Ms,
    Us,
    Ns,
}

impl TimeUnit {
    /// Seconds per unit.
    pub fn seconds(self) -> f64 {
        match self {
            TimeUnit::S => 1.0,
            TimeUnit::Ms => 1e-3,
            TimeUnit::Us => 1e-6,
            TimeUnit::Ns => 1e-9,
        }
    }
}

impl Unit for TimeUnit {
    const QUANTITY: &'static str = "time";
    const ALL: &'static [Self] = &[TimeUnit::S, TimeUnit::Ms, TimeUnit::Us, TimeUnit::Ns];
    fn name(self) -> &'static str {
        match self {
            TimeUnit::S => "s",
            TimeUnit::Ms => "ms",
            TimeUnit::Us => "us",
            TimeUnit::Ns => "ns",
        }
    }
    fn aliases(self) -> &'static [&'static str] {
        match self {
            TimeUnit::S => &["sec", "secs", "second", "seconds"],
            TimeUnit::Ms => &["msec", "millisecond", "milliseconds"],
            TimeUnit::Us => &["µs", "μs", "usec", "microsecond", "microseconds"],
            TimeUnit::Ns => &["nsec", "nanosecond", "nanoseconds"],
        }
    }
}

/// Unit of angular rate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GyroUnit {
    DegPerS,
    RadPerS,
    /// Millidegrees per second (what many MEMS gyros' registers scale to).
    MilliDegPerS,
    /// Angle increments: the turn over the interval that ends at the sample, rad (the output
    /// of navigation-grade IMUs and of the GNSS/INS toolboxes' data sets, e.g. KF-GINS).
    Rad,
    /// Angle increments in degrees.
    Deg,
}

impl GyroUnit {
    /// rad/s per unit — for an increment unit, rad per unit (the reader divides by the
    /// sample's interval, see [`GyroUnit::per_sample`]).
    pub fn rad_s(self) -> f64 {
        match self {
            GyroUnit::DegPerS | GyroUnit::Deg => 1f64.to_radians(),
            GyroUnit::RadPerS | GyroUnit::Rad => 1.0,
            GyroUnit::MilliDegPerS => 1e-3f64.to_radians(),
        }
    }

    /// The values are increments over each sample's interval, not rates.
    pub fn per_sample(self) -> bool {
        matches!(self, GyroUnit::Rad | GyroUnit::Deg)
    }
}

impl Unit for GyroUnit {
    const QUANTITY: &'static str = "gyro";
    const ALL: &'static [Self] = &[
        GyroUnit::DegPerS,
        GyroUnit::RadPerS,
        GyroUnit::MilliDegPerS,
        GyroUnit::Rad,
        GyroUnit::Deg,
    ];
    fn name(self) -> &'static str {
        match self {
            GyroUnit::DegPerS => "deg/s",
            GyroUnit::RadPerS => "rad/s",
            GyroUnit::MilliDegPerS => "mdeg/s",
            GyroUnit::Rad => "rad",
            GyroUnit::Deg => "deg",
        }
    }
    fn aliases(self) -> &'static [&'static str] {
        match self {
            GyroUnit::DegPerS => &["dps", "°/s", "deg s^-1", "deg/sec", "degree/s", "degrees/s"],
            GyroUnit::RadPerS => &["rad s^-1", "rad/sec", "rps"],
            GyroUnit::MilliDegPerS => &["mdps", "mdeg s^-1"],
            GyroUnit::Rad => &["rad/sample"],
            GyroUnit::Deg => &["deg/sample", "°"],
        }
    }
}

/// Unit of specific force.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AccelUnit {
    /// Multiples of standard gravity (9.806 65 m/s²).
    G,
    MPerS2,
    MilliG,
    /// Velocity increments: the specific force integrated over the interval that ends at the
    /// sample, m/s.
    MPerS,
}

impl AccelUnit {
    /// m/s² per unit — for an increment unit, m/s per unit (divided by the interval).
    pub fn m_s2(self) -> f64 {
        match self {
            AccelUnit::G => STANDARD_GRAVITY_M_S2,
            AccelUnit::MPerS2 | AccelUnit::MPerS => 1.0,
            AccelUnit::MilliG => 1e-3 * STANDARD_GRAVITY_M_S2,
        }
    }

    /// The values are increments over each sample's interval, not specific forces.
    pub fn per_sample(self) -> bool {
        self == AccelUnit::MPerS
    }
}

impl Unit for AccelUnit {
    const QUANTITY: &'static str = "accel";
    const ALL: &'static [Self] = &[
        AccelUnit::G,
        AccelUnit::MPerS2,
        AccelUnit::MilliG,
        AccelUnit::MPerS,
    ];
    fn name(self) -> &'static str {
        match self {
            AccelUnit::G => "g",
            AccelUnit::MPerS2 => "m/s2",
            AccelUnit::MilliG => "mg",
            AccelUnit::MPerS => "m/s",
        }
    }
    fn aliases(self) -> &'static [&'static str] {
        match self {
            AccelUnit::G => &["gee"],
            AccelUnit::MPerS2 => &["m/s^2", "m/s²", "m s^-2", "mps2", "m/sec^2", "m/s/s"],
            AccelUnit::MilliG => &["milli-g"],
            AccelUnit::MPerS => &["m s^-1", "m/sample"],
        }
    }
}

/// Unit of magnetic flux density.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MagUnit {
    MicroTesla,
    /// 1 gauss = 100 µT.
    Gauss,
    MilliGauss,
    NanoTesla,
}

impl MagUnit {
    /// µT per unit.
    pub fn micro_tesla(self) -> f64 {
        match self {
            MagUnit::MicroTesla => 1.0,
            MagUnit::Gauss => 100.0,
            MagUnit::MilliGauss => 0.1,
            MagUnit::NanoTesla => 1e-3,
        }
    }
}

impl Unit for MagUnit {
    const QUANTITY: &'static str = "mag";
    const ALL: &'static [Self] = &[
        MagUnit::MicroTesla,
        MagUnit::Gauss,
        MagUnit::MilliGauss,
        MagUnit::NanoTesla,
    ];
    fn name(self) -> &'static str {
        match self {
            MagUnit::MicroTesla => "uT",
            MagUnit::Gauss => "gauss",
            MagUnit::MilliGauss => "mgauss",
            MagUnit::NanoTesla => "nT",
        }
    }
    fn aliases(self) -> &'static [&'static str] {
        match self {
            MagUnit::MicroTesla => &["µT", "μT", "microtesla"],
            MagUnit::Gauss => &["G", "Gs"],
            MagUnit::MilliGauss => &["mG", "milligauss"],
            MagUnit::NanoTesla => &["nanotesla"],
        }
    }
}

/// Unit of temperature.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TempUnit {
    Celsius,
    Kelvin,
    Fahrenheit,
}

impl TempUnit {
    pub fn to_celsius(self, value: f64) -> f64 {
        match self {
            TempUnit::Celsius => value,
            TempUnit::Kelvin => value - 273.15,
            TempUnit::Fahrenheit => (value - 32.0) / 1.8,
        }
    }
}

impl Unit for TempUnit {
    const QUANTITY: &'static str = "temp";
    const ALL: &'static [Self] = &[TempUnit::Celsius, TempUnit::Kelvin, TempUnit::Fahrenheit];
    fn name(self) -> &'static str {
        match self {
            TempUnit::Celsius => "C",
            TempUnit::Kelvin => "K",
            TempUnit::Fahrenheit => "F",
        }
    }
    fn aliases(self) -> &'static [&'static str] {
        match self {
            TempUnit::Celsius => &["°C", "degC", "deg C", "celsius"],
            TempUnit::Kelvin => &["kelvin"],
            TempUnit::Fahrenheit => &["°F", "degF", "fahrenheit"],
        }
    }
}

/// Unit of latitude and longitude (altitude is always metres).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AngleUnit {
    Deg,
    Rad,
}

impl AngleUnit {
    /// Degrees per unit.
    pub fn degrees(self) -> f64 {
        match self {
            AngleUnit::Deg => 1.0,
            AngleUnit::Rad => 1f64.to_degrees(),
        }
    }
}

impl Unit for AngleUnit {
    const QUANTITY: &'static str = "gps";
    const ALL: &'static [Self] = &[AngleUnit::Deg, AngleUnit::Rad];
    fn name(self) -> &'static str {
        match self {
            AngleUnit::Deg => "deg",
            AngleUnit::Rad => "rad",
        }
    }
    fn aliases(self) -> &'static [&'static str] {
        match self {
            AngleUnit::Deg => &["°", "degree", "degrees"],
            AngleUnit::Rad => &["radian", "radians"],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spellings_parse_case_insensitively() {
        assert_eq!(GyroUnit::parse("DEG/S"), Some(GyroUnit::DegPerS));
        assert_eq!(GyroUnit::parse(" rad s^-1 "), Some(GyroUnit::RadPerS));
        assert_eq!(AccelUnit::parse("G"), Some(AccelUnit::G));
        assert_eq!(AccelUnit::parse("m/s^2"), Some(AccelUnit::MPerS2));
        assert_eq!(MagUnit::parse("G"), Some(MagUnit::Gauss));
        assert_eq!(MagUnit::parse("µT"), Some(MagUnit::MicroTesla));
        assert_eq!(TimeUnit::parse("sec"), Some(TimeUnit::S));
        assert_eq!(TimeUnit::parse("µs"), Some(TimeUnit::Us));
        assert_eq!(GyroUnit::parse("dps2"), None);
    }

    #[test]
    fn header_hints() {
        assert_eq!(
            GyroUnit::from_header("Gyroscope X (deg/s)"),
            Some(GyroUnit::DegPerS)
        );
        assert_eq!(
            GyroUnit::from_header("w_RS_S_x [rad s^-1]"),
            Some(GyroUnit::RadPerS)
        );
        assert_eq!(
            AccelUnit::from_header("a_RS_S_x [m s^-2]"),
            Some(AccelUnit::MPerS2)
        );
        assert_eq!(TimeUnit::from_header("#timestamp [ns]"), Some(TimeUnit::Ns));
        assert_eq!(TimeUnit::from_header("time (sec)"), Some(TimeUnit::S));
        assert_eq!(
            AngleUnit::from_header("gps_lat (rad)"),
            Some(AngleUnit::Rad)
        );
        assert_eq!(GyroUnit::from_header("gx"), None);
        assert_eq!(GyroUnit::from_header("gx (furlongs)"), None);
        assert_eq!(GyroUnit::from_header(")"), None);
    }

    #[test]
    fn factors() {
        assert_eq!(AccelUnit::G.m_s2(), 9.80665);
        assert_eq!(MagUnit::Gauss.micro_tesla(), 100.0);
        assert!((GyroUnit::DegPerS.rad_s() * 180.0 - std::f64::consts::PI).abs() < 1e-15);
        assert!((TempUnit::Fahrenheit.to_celsius(212.0) - 100.0).abs() < 1e-12);
        assert_eq!(GyroUnit::expected(), "deg/s, rad/s, mdeg/s, rad or deg");
        assert!(GyroUnit::Rad.per_sample() && !GyroUnit::RadPerS.per_sample());
        assert!(AccelUnit::parse("m/s").unwrap().per_sample());
        assert!(!AccelUnit::parse("m/s2").unwrap().per_sample());
    }
}
