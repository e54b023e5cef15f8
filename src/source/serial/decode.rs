//! The line decoder the serial source plugs in: the same column mapping as the log import
//! ([`crate::source::import::LineDecoder`]), behind a small trait so the source's tests can
//! use a fixed layout of their own.
//!
//! Under `cfg(test)` it also holds `TestCsvDecoder`, a fixed layout for the tests.

pub use crate::source::import::{Geodetic, ImuValues, LineOutcome};

/// Turns one line (without its line end) into an outcome. Stateful: a decoder may learn the
/// layout from a header line.
pub trait DecodeLine: Send {
    fn decode(&mut self, line: &str) -> LineOutcome;
}

impl DecodeLine for crate::source::import::LineDecoder {
    fn decode(&mut self, line: &str) -> LineOutcome {
        crate::source::import::LineDecoder::decode(self, line)
    }
}

#[cfg(test)]
pub use test_decoder::TestCsvDecoder;

#[cfg(test)]
mod test_decoder {
    use super::*;
    use crate::source::import::SkipKind;
    use nalgebra::Vector3;

    /// `t_ms,gx,gy,gz,ax,ay,az` (rad/s, m/s²), or the same without `t_ms`; optionally
    /// followed by `lat,lon,alt`. A line starting with a letter or `#` is a header.
    pub struct TestCsvDecoder {
        pub has_time: bool,
    }

    impl DecodeLine for TestCsvDecoder {
        fn decode(&mut self, line: &str) -> LineOutcome {
            if line.starts_with(|c: char| c.is_ascii_alphabetic() || c == '#') {
                return LineOutcome::Header;
            }
            let mut values = Vec::new();
            for (i, field) in line.split(',').enumerate() {
                match field.trim().parse::<f64>() {
                    Ok(v) if v.is_finite() => values.push(v),
                    _ => {
                        return LineOutcome::Skip {
                            kind: SkipKind::NotANumber,
                            reason: format!("column {}: '{field}'", i + 1),
                        };
                    }
                }
            }
            let (device_t_s, rest) = match (self.has_time, values.split_first()) {
                (true, Some((t_ms, rest))) => (Some(t_ms / 1000.0), rest),
                _ => (None, values.as_slice()),
            };
            if rest.len() != 6 && rest.len() != 9 {
                return LineOutcome::Skip {
                    kind: SkipKind::TooFewFields,
                    reason: format!("{} columns", values.len()),
                };
            }
            LineOutcome::Sample {
                device_t_s,
                values: ImuValues {
                    gyro_body_rad_s: Vector3::new(rest[0], rest[1], rest[2]),
                    accel_body_m_s2: Vector3::new(rest[3], rest[4], rest[5]),
                    mag_body_ut: None,
                    temp_c: None,
                    position: (rest.len() == 9).then(|| Geodetic {
                        lat_deg: rest[6],
                        lon_deg: rest[7],
                        alt_m: rest[8],
                    }),
                },
            }
        }
    }
}
