//! The seven channels of the sensor board and their analog chains (seed §4.2, Table 2).
//!
//! Every channel maps a physical quantity `x` (SI) to the converter input
//! `v = working_point_v + gain · sensitivity_v_per_si · (x − si_at_working_point)`,
//! i.e. the amplifier shifts the sensor's own zero to the 2.5 V working point of the AD780 and
//! amplifies so that the sensor's range fills the DAQ's 0–5 V. The inverse (`ticks_to_si`) is
//! what the navigation's sensor model starts from.
//!
//! The figures themselves (sensitivities, gains, cut-offs, each with its source) are in the
//! board description file, `assets/board.toml`, read by `board::description`.

use super::adc::Adc;

/// Number of channels in a record.
pub const CHANNEL_COUNT: usize = 7;

/// One analog channel of the board, in the order the DAQ delivered them: (ax, ay, az, wx, wy, wz, T).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    Ax,
    Ay,
    Az,
    Wx,
    Wy,
    Wz,
    Temp,
}

/// All channels in record order.
pub const CHANNELS: [Channel; CHANNEL_COUNT] = [
    Channel::Ax,
    Channel::Ay,
    Channel::Az,
    Channel::Wx,
    Channel::Wy,
    Channel::Wz,
    Channel::Temp,
];

/// The motion channels (all but the temperature, which is last), in record order.
pub const MOTION_CHANNELS: [Channel; 6] = *CHANNELS.first_chunk::<6>().unwrap();

/// The accelerometers' channels, x, y, z.
pub const ACCEL_CHANNELS: [Channel; 3] = [Channel::Ax, Channel::Ay, Channel::Az];

/// The gyros' channels, x, y, z.
pub const GYRO_CHANNELS: [Channel; 3] = [Channel::Wx, Channel::Wy, Channel::Wz];

impl Channel {
    /// Position in a record.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Short name used in files, entity paths and plots.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Ax => "ax",
            Channel::Ay => "ay",
            Channel::Az => "az",
            Channel::Wx => "wx",
            Channel::Wy => "wy",
            Channel::Wz => "wz",
            Channel::Temp => "T",
        }
    }
}

/// The analog chain of one channel.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSpec {
    /// The part on this channel.
    pub part: String,
    /// SI unit of the physical quantity.
    pub unit: String,
    /// Sensor output change per SI unit, volts (before the amplifier).
    pub sensitivity_v_per_si: f64,
    /// Amplifier gain after the filter (Table 2).
    pub gain: f64,
    /// The physical value that sits on the working point (0 for motion sensors, 25 °C for T).
    pub si_at_working_point: f64,
    /// −3 dB frequency of the 2nd-order Butterworth anti-aliasing filter (Table 2), Hz.
    pub filter_cutoff_hz: Option<f64>,
}

impl ChannelSpec {
    /// Volts at the converter input per SI unit.
    pub fn volts_per_si(&self) -> f64 {
        self.sensitivity_v_per_si * self.gain
    }
}

/// The whole board: one spec per channel, the working point and the converter.
#[derive(Debug, Clone, PartialEq)]
pub struct BoardSpec {
    pub channels: [ChannelSpec; CHANNEL_COUNT],
    /// The AD780 reference every amplifier shifts to, volts.
    pub working_point_v: f64,
    pub adc: Adc,
    /// The unit's calibration from its board file (empty: the nominal chain alone). The
    /// simulator ignores it — it describes what the navigation knows, not the sensors.
    pub calibration: super::calibration::Calibration,
}

impl BoardSpec {
    /// The sensor board of the seed's §5.2 with the gains of Table 2 (the shipped
    /// `assets/board.toml`).
    pub fn seed_board() -> Self {
        super::description::BoardDescription::seed().spec
    }

    pub fn channel(&self, ch: Channel) -> &ChannelSpec {
        &self.channels[ch.index()]
    }

    /// Converter input voltage for a physical value on a channel (no clipping: the ADC clips).
    pub fn si_to_volts(&self, ch: Channel, si: f64) -> f64 {
        let spec = self.channel(ch);
        self.working_point_v + spec.volts_per_si() * (si - spec.si_at_working_point)
    }

    /// Ticks for a physical value: the ideal chain, quantised and clipped.
    pub fn si_to_ticks(&self, ch: Channel, si: f64) -> u16 {
        self.adc.volts_to_ticks(self.si_to_volts(ch, si))
    }

    /// Physical value for a (possibly fractional, e.g. offset-corrected) tick count.
    pub fn ticks_to_si(&self, ch: Channel, ticks: f64) -> f64 {
        let spec = self.channel(ch);
        spec.si_at_working_point
            + (self.adc.ticks_to_volts(ticks) - self.working_point_v) / spec.volts_per_si()
    }

    /// SI units per tick on a channel: the resolution the converter allows.
    pub fn si_per_tick(&self, ch: Channel) -> f64 {
        self.adc.lsb_v() / self.channel(ch).volts_per_si()
    }

    /// Ticks at which a channel reads the value at the working point (its nominal zero).
    pub fn working_point_ticks(&self) -> f64 {
        self.working_point_v / self.adc.lsb_v()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::consts::STANDARD_GRAVITY_M_S2 as G0_M_S2;
    const DEG: f64 = std::f64::consts::PI / 180.0;

    #[test]
    fn ticks_si_round_trip_on_every_channel() {
        let board = BoardSpec::seed_board();
        for ch in CHANNELS {
            for ticks in [0.0, 1.0, 1000.5, 2048.0, 3071.25, 4095.0] {
                let si = board.ticks_to_si(ch, ticks);
                let back = (board.si_to_volts(ch, si)) / board.adc.lsb_v();
                assert!(
                    (back - ticks).abs() < 1e-9,
                    "{ch:?}: {ticks} -> {si} -> {back}"
                );
            }
            // Integer ticks survive the quantiser exactly.
            let si = board.ticks_to_si(ch, 1234.0);
            assert_eq!(board.si_to_ticks(ch, si), 1234);
        }
    }

    #[test]
    fn ranges_and_resolutions_match_the_datasheets() {
        let board = BoardSpec::seed_board();
        // +1 g on the accelerometer: 2.5 V + 2.2 · 0.1 V.
        let one_g = board.si_to_volts(Channel::Az, G0_M_S2);
        assert!((one_g - 2.72).abs() < 1e-12);
        // ±10 g fit inside 0–5 V; the ENV05's ±80 °/s too.
        assert!(board.si_to_volts(Channel::Ax, 10.0 * G0_M_S2) < 5.0);
        assert!(board.si_to_volts(Channel::Wz, -80.0 * DEG) > 0.0);
        // One tick: ~5.5 mg, ~0.18 °/s (ENC03), ~0.04 °/s (ENV05), ~0.08 °C.
        let mg = board.si_per_tick(Channel::Ax) / G0_M_S2 * 1e3;
        assert!((mg - 5.55).abs() < 0.01, "{mg}");
        let enc = board.si_per_tick(Channel::Wx) / DEG;
        assert!((enc - 0.182).abs() < 0.001, "{enc}");
        let env = board.si_per_tick(Channel::Wz) / DEG;
        assert!((env - 0.0407).abs() < 0.0001, "{env}");
        assert!((board.ticks_to_si(Channel::Temp, 2048.0) - 25.0).abs() < 1e-12);
    }
}
