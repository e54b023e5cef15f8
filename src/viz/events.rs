//! The navigation's events in words: the navigation hands the viewer structured events
//! ([`NavEvent`]); this is where they become the event log's and the terminal's sentences.

use crate::nav::NavEvent;
use crate::nav::sensor_model::NullOffsets;
use crate::output::EventLevel;

/// How loud a navigation event is, and what the event log and the terminal say of it.
pub fn describe(e: &NavEvent) -> (EventLevel, String) {
    use crate::board::CHANNELS;
    match e {
        NavEvent::NullStarted => (
            EventLevel::Info,
            "Null: averaging started (keep the board still and level)".into(),
        ),
        NavEvent::NullFinished { samples, offsets } => {
            let offsets = match offsets {
                NullOffsets::Ticks(ticks) => {
                    let channels: Vec<String> = CHANNELS
                        .iter()
                        .zip(ticks)
                        .take(6)
                        .map(|(c, o)| format!("{} {o:+.2}", c.name()))
                        .collect();
                    format!(
                        "offsets (ticks from the working point): {}",
                        channels.join(", ")
                    )
                }
                NullOffsets::Si {
                    accel_m_s2: a,
                    gyro_rad_s: w,
                } => format!(
                    "offsets: accel ({:+.4}, {:+.4}, {:+.4}) m/s², gyro ({:+.4}, {:+.4}, {:+.4}) °/s",
                    a.x,
                    a.y,
                    a.z,
                    w.x.to_degrees(),
                    w.y.to_degrees(),
                    w.z.to_degrees()
                ),
            };
            (
                EventLevel::Info,
                format!("Null: averaged {samples} records; {offsets}"),
            )
        }
        NavEvent::NullMoved { samples, stillness } => {
            let why = match stillness {
                crate::nav::stillness::Stillness::Moved {
                    spread_rad_s,
                    white_rad_s,
                } => format!(
                    " (its rates spread by {:.2} °/s where their noise explains {:.2} °/s)",
                    spread_rad_s.to_degrees(),
                    white_rad_s.to_degrees()
                ),
                crate::nav::stillness::Stillness::Accelerated { deviation_m_s2 } => format!(
                    " (its mean force lies {:.3} g from 1 g: an acceleration held through it)",
                    deviation_m_s2 / crate::consts::STANDARD_GRAVITY_M_S2
                ),
                crate::nav::stillness::Stillness::Turned {
                    spread_ut,
                    white_ut,
                } => format!(
                    " (its magnetic field swept round the board by {spread_ut:.2} µT where its \
                     noise explains {white_ut:.2} µT, the rates steady: a steady turn)"
                ),
                _ => String::new(),
            };
            (
                EventLevel::Warn,
                format!(
                    "Null: the board moved during its {samples} records{why}: its means are the \
                     motion's, no offsets taken"
                ),
            )
        }
        NavEvent::NullEmpty => (
            EventLevel::Warn,
            "Null: stopped before any record was averaged; offsets unchanged".into(),
        ),
        NavEvent::Initialized { temp_ref_c } => (
            EventLevel::Info,
            format!(
                "Initialize: level, heading 000°, at rest at the origin{}",
                temp_ref_c.map_or(String::new(), |t| format!("; T_ref {t:.1} °C"))
            ),
        ),
        NavEvent::Feedback(on) => (
            EventLevel::Info,
            format!(
                "Feedback (gravity levelling) {}",
                if *on { "on" } else { "off" }
            ),
        ),
        NavEvent::EulerSingular { pitch_deg } => (
            EventLevel::Warn,
            format!(
                "Euler mechanisation singular at pitch {pitch_deg:.1}° (cos β → 0): angles held; use --attitude quaternion"
            ),
        ),
        NavEvent::Filter(f) => describe_filter_event(f),
        NavEvent::AtRail { channel, ticks } => (
            EventLevel::Warn,
            format!(
                "channel {} reads {ticks} ticks, the converter's {} rail: its values are clipped \
                 (a gain too high for the range, or a motion beyond it)",
                channel.name(),
                if *ticks == 0 { "bottom" } else { "top" }
            ),
        ),
    }
}

/// A figure with two significant digits, in fixed notation: a consumer gyro's 0.0040 °/s/√Hz
/// and a fibre-optic one's 0.000050 alike (four decimals showed the latter as 0.0001).
fn two_digits(x: f64) -> String {
    let decimals = if x > 0.0 && x.is_finite() {
        (1 - x.log10().floor() as i32).max(0) as usize
    } else {
        0
    };
    format!("{x:.decimals$}")
}

fn describe_filter_event(e: &crate::nav::filter::FilterEvent) -> (EventLevel, String) {
    use crate::nav::filter::{FilterEvent, HeadingStart, STUCK_S};
    match e {
        FilterEvent::Started {
            heading,
            tilt_deg,
            in_motion,
            gyro_noise_deg_s_rt_hz,
            accel_noise_ug_rt_hz,
            stance,
        } => (
            if in_motion.is_some() {
                EventLevel::Warn
            } else {
                EventLevel::Info
            },
            format!(
                "filter: started{}, tilted {tilt_deg:.2}° from level (from the accelerometers), heading {}; \
                 noise gyro {} °/s/√Hz, accelerometer {} µg/√Hz{}",
                match in_motion {
                    None => String::new(),
                    Some(m) => format!(
                        " in motion ({}: tilt ±{:.1}°, gyro offsets ±{:.2} °/s until a rest or \
                         the plumb line finds them; noise at the floors)",
                        match m.stillness {
                            crate::nav::stillness::Stillness::Unknown { samples: 0 | 1 } =>
                                "no rest window: aligned on the first sample".into(),
                            crate::nav::stillness::Stillness::Unknown { samples } =>
                                format!("a rest window of only {samples} samples"),
                            _ => "the rest window moved".into(),
                        },
                        m.tilt_sigma_deg,
                        m.gyro_bias_sigma_deg_s
                    ),
                },
                match heading {
                    HeadingStart::Compass => "from the magnetometer (magnetic north)",
                    HeadingStart::Declared => "declared: the long axis is north",
                    HeadingStart::EarthRotation =>
                        "from the Earth's rotation as the still gyros read it (gyrocompassing: true north)",
                    HeadingStart::Unknown =>
                        "unknown (no compass, none declared): shown from the long axis at \
                         Initialize until the GPS course gives it",
                },
                two_digits(*gyro_noise_deg_s_rt_hz),
                two_digits(*accel_noise_ug_rt_hz),
                if *stance {
                    "; foot-mounted: zero velocity at every footfall"
                } else {
                    ""
                }
            ),
        ),
        FilterEvent::MagUnusable { norm_ut } => (
            EventLevel::Warn,
            format!(
                "filter: the magnetic field at Initialize is {norm_ut:.1} µT, no Earth field \
                 (22–67 µT): the magnetometer is not used this run"
            ),
        ),
        FilterEvent::Saturated { gyro } => (
            EventLevel::Warn,
            format!(
                "filter: {} at its full scale: aiding refused while it is",
                if *gyro {
                    "a gyro reads"
                } else {
                    "an accelerometer reads"
                }
            ),
        ),
        FilterEvent::Stuck { channel } => (
            EventLevel::Warn,
            format!(
                "filter: channel {channel} has read the same value for {STUCK_S} s (stuck?): \
                 aiding refused until it changes"
            ),
        ),
        FilterEvent::NonFinite => (
            EventLevel::Warn,
            "filter: a record that is not a number was skipped (further ones silently)".into(),
        ),
        FilterEvent::GpsPositionSet { sigma_m } => (
            EventLevel::Info,
            // Two decimals for RTK's centimetres, one for a receiver's metres.
            format!(
                "filter: position set from the first GPS fix (σ {sigma_m:.*} m)",
                if *sigma_m < 1.0 { 2 } else { 1 }
            ),
        ),
        FilterEvent::GpsReestablished {
            velocity,
            offset,
            after_s,
        } => (
            EventLevel::Warn,
            if *velocity {
                format!(
                    "filter: GPS velocity refused by the gate for {after_s:.0} s; velocity re-established \
                     from the fix ({offset:.2} m/s away)"
                )
            } else {
                format!(
                    "filter: GPS positions refused by the gate for {after_s:.0} s; position re-established \
                     from the fix ({offset:.1} m away)"
                )
            },
        ),
        FilterEvent::VelocityWidened {
            fixes_m_s,
            velocity_m_s,
            sigma_m_s,
        } => (
            EventLevel::Warn,
            format!(
                "filter: the GPS fixes move at {fixes_m_s:.1} m/s where the velocity said                  {velocity_m_s:.1} m/s: its σ widened to {sigma_m_s:.1} m/s for the fixes to correct it"
            ),
        ),
        FilterEvent::HeadingFromCourse { correction_deg } => (
            EventLevel::Info,
            format!(
                "filter: heading taken from the GPS course over ground ({correction_deg:+.1}°)"
            ),
        ),
        FilterEvent::NorthRefined {
            correction_deg,
            window_s,
            sigma_deg,
        } => (
            EventLevel::Info,
            format!(
                "filter: north found again from the Earth's rotation over {window_s:.0} s at rest \
                 ({correction_deg:+.2}°, σ {sigma_deg:.1}°)"
            ),
        ),
        FilterEvent::GpsLost { .. } => (
            EventLevel::Warn,
            "filter: GPS fix lost — inertial only, position σ grows".into(),
        ),
        FilterEvent::GpsRegained { gap_s } => (
            EventLevel::Info,
            format!("filter: GPS fix regained after {gap_s:.1} s"),
        ),
        FilterEvent::EarthRotation { lat_deg, from_fix } => (
            EventLevel::Info,
            format!(
                "filter: the Earth's rotation taken off the gyros and the Coriolis force off the \
                 accelerometers at {:.2}° {} ({})",
                lat_deg.abs(),
                if *lat_deg < 0.0 { "S" } else { "N" },
                if *from_fix {
                    "the first GPS fix's latitude"
                } else {
                    "the latitude given: --latitude, or the simulator's site"
                }
            ),
        ),
        FilterEvent::ImuGrade(j) => {
            use crate::nav::filter::grade::{Grade, MAX_LAG_ONE_CORRELATION};
            // Angle random walk, °/√h, as datasheets give it.
            let arw_deg_rt_h = j.gyro_noise_rad_s_rt_hz.to_degrees() * 60.0;
            if j.grade == Grade::Navigation {
                (
                    EventLevel::Info,
                    format!(
                        "filter: the rest window's gyros are white at {arw_deg_rt_h:.4} °/√h, \
                         quieter than any consumer MEMS part: a fibre-optic or navigation-grade \
                         IMU — its class's figures taken for what the window cannot show \
                         (bias 0.1 °/h and 100 µg, scale factor 500 ppm; --imu-grade consumer \
                         keeps the consumer ones)"
                    ),
                )
            } else {
                let why = if !j.gyro_resolved {
                    "repeat a few values (a quantised log)".to_string()
                } else {
                    format!(
                        "are not white (lag-one correlation {:+.2}, beyond ±\
                         {MAX_LAG_ONE_CORRELATION}: a low-passed log?)",
                        j.gyro_lag_one
                    )
                };
                (
                    EventLevel::Info,
                    format!(
                        "filter: the rest window's gyros read only {arw_deg_rt_h:.4} °/√h but \
                         {why}: consumer figures kept (--imu-grade navigation if the IMU is one)"
                    ),
                )
            }
        }
        FilterEvent::GpsRefused(r) => (
            EventLevel::Warn,
            format!(
                "filter: GPS fix refused: {} (further ones of this kind counted, not shown)",
                r.describe()
            ),
        ),
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn figures_keep_two_significant_digits_at_every_size() {
        assert_eq!(super::two_digits(0.004), "0.0040");
        assert_eq!(super::two_digits(5.0e-5), "0.000050");
        assert_eq!(super::two_digits(0.03), "0.030");
        assert_eq!(super::two_digits(180.0), "180");
        assert_eq!(super::two_digits(51.2), "51");
        assert_eq!(super::two_digits(0.0), "0");
    }
}
