//! NMEA 0183 sentences as a u-blox receiver sends them (GGA position fix, RMC recommended
//! minimum), written for the simulated GPS; [`parse`] reads them (and VTG) back from a real
//! receiver. The checksum is the XOR of every byte between `$` and `*`, as two upper-case
//! hex digits.

pub mod parse;

use std::fmt::Write;

/// The NMEA checksum of a sentence body (the text between `$` and `*`).
pub fn checksum(body: &str) -> u8 {
    body.bytes().fold(0, |acc, b| acc ^ b)
}

/// `$BODY*CS`.
pub fn sentence(body: &str) -> String {
    format!("${body}*{:02X}", checksum(body))
}

/// Degrees as NMEA `ddmm.mmmmm` (latitude, 2 degree digits) or `dddmm.mmmmm` (longitude).
fn degrees_minutes(value_deg: f64, degree_digits: usize) -> String {
    let a = value_deg.abs();
    let mut d = a.trunc();
    let mut m = (a - d) * 60.0;
    if m >= 59.999_995 {
        // Rounding to 5 decimals would print 60.00000.
        d += 1.0;
        m = 0.0;
    }
    format!("{:0width$}{:08.5}", d as u32, m, width = degree_digits)
}

/// The position fields `lat,N|S,lon,E|W` of GGA and RMC.
fn lat_lon(lat_deg: f64, lon_deg: f64) -> String {
    format!(
        "{},{},{},{}",
        degrees_minutes(lat_deg, 2),
        if lat_deg >= 0.0 { 'N' } else { 'S' },
        degrees_minutes(lon_deg, 3),
        if lon_deg >= 0.0 { 'E' } else { 'W' }
    )
}

/// UTC time of day as `hhmmss.ss`. The seconds of the day are rounded to the printed 0.01 s
/// first: rounding after splitting off hours and minutes would print 59.996 s as `60.00`.
fn utc(seconds_of_day: f64) -> String {
    let s = ((seconds_of_day * 100.0).round() / 100.0).rem_euclid(86_400.0);
    let h = (s / 3600.0).floor();
    let m = ((s - h * 3600.0) / 60.0).floor();
    let sec = s - h * 3600.0 - m * 60.0;
    format!("{:02}{:02}{:05.2}", h as u32, m as u32, sec)
}

/// What a fix says, for formatting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixFields {
    pub utc_s: f64,
    /// Latitude, longitude (degrees) and height above the WGS-84 ellipsoid (m); `None`: no fix
    /// (an outage), the sentences then carry empty position fields.
    pub position: Option<(f64, f64, f64)>,
    pub satellites: u32,
    pub hdop: f64,
    pub speed_m_s: f64,
    pub course_deg: f64,
}

/// Geoid height above the ellipsoid GGA states, m (Zurich's, EGM96 ≈ 47.4 m; chosen for every
/// position: a receiver's own model would say more, and a reader adds it back exactly).
pub const GEOID_SEPARATION_M: f64 = 47.4;

/// `$GPGGA`: time, position, fix quality, satellites, HDOP, altitude above the geoid (the
/// height less [`GEOID_SEPARATION_M`]) and the separation.
pub fn gga(f: &FixFields) -> String {
    let mut body = format!("GPGGA,{}", utc(f.utc_s));
    match f.position {
        Some((lat, lon, alt)) => {
            let _ = write!(
                body,
                ",{},1,{:02},{:.1},{:.1},M,{GEOID_SEPARATION_M:.1},M,,",
                lat_lon(lat, lon),
                f.satellites,
                f.hdop,
                alt - GEOID_SEPARATION_M
            );
        }
        None => body.push_str(",,,,,0,00,99.9,,M,,M,,"),
    }
    sentence(&body)
}

/// `$GPGST`: the receiver's error estimate — range RMS, error ellipse, and the 1 σ of
/// latitude, longitude and height (m). `sigma_enu_m` is (east, north, up).
pub fn gst(f: &FixFields, sigma_enu_m: &nalgebra::Vector3<f64>) -> String {
    let s = sigma_enu_m;
    let body = format!(
        "GPGST,{},{:.1},{:.1},{:.1},0.0,{:.2},{:.2},{:.2}",
        utc(f.utc_s),
        (s.x * s.x + s.y * s.y).sqrt(),
        s.x.max(s.y),
        s.x.min(s.y),
        s.y,
        s.x,
        s.z
    );
    sentence(&body)
}

/// `$GPRMC`: time, status, position, speed over ground (knots), course, date.
pub fn rmc(f: &FixFields) -> String {
    let mut body = format!("GPRMC,{}", utc(f.utc_s));
    match f.position {
        Some((lat, lon, _)) => {
            let _ = write!(
                body,
                ",A,{},{:.2},{:.1},121226,,,A",
                lat_lon(lat, lon),
                f.speed_m_s / 0.514_444,
                f.course_deg.rem_euclid(360.0)
            );
        }
        None => body.push_str(",V,,,,,,,121226,,,N"),
    }
    sentence(&body)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_textbook_gga_checksum() {
        // The classic example sentence, checksum 47.
        let body = "GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,";
        assert_eq!(checksum(body), 0x47);
        assert_eq!(sentence(body), format!("${body}*47"));
    }

    #[test]
    fn fields_are_formatted_as_a_receiver_does() {
        let f = FixFields {
            utc_s: 12.0 * 3600.0 + 35.0 * 60.0 + 19.5,
            position: Some((47.376_9, -8.541_7, 455.6)),
            satellites: 8,
            hdop: 0.9,
            speed_m_s: 10.0,
            course_deg: -90.0,
        };
        let g = gga(&f);
        assert!(
            g.starts_with("$GPGGA,123519.50,4722.61400,N,00832.50200,W,1,08,0.9,408.2,M,47.4,M,"),
            "{g}"
        );
        let r = rmc(&f);
        assert!(
            r.contains(",A,4722.61400,N,00832.50200,W,19.44,270.0,"),
            "{r}"
        );
        for s in [g, r] {
            let (body, cs) = s[1..].split_once('*').unwrap();
            assert_eq!(u8::from_str_radix(cs, 16).unwrap(), checksum(body));
        }
        let lost = gga(&FixFields {
            position: None,
            ..f
        });
        assert!(lost.contains(",,,,,0,00,"), "{lost}");
        assert!(
            rmc(&FixFields {
                position: None,
                ..f
            })
            .contains(",V,")
        );
    }
}
